//! Invariants of the system model over long seeded runs (issue #2, "Tests and measures").

use host_sim::energy::total_power_w;
use host_sim::policy::{by_name, Decision, DecisionDetails, Policy, SlotContext, POLICY_NAMES};
use host_sim::rng::Rng;
use host_sim::scenario::Scenario;
use host_sim::sim::Env;
use host_sim::traffic::GtType;

/// A policy that checks the masks the simulator hands it (computed from one shared power table)
/// against `onboard::mask::compute` of each view, then lets `inner` decide.
struct MasksChecked {
    inner: Box<dyn Policy>,
}

impl Policy for MasksChecked {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]) {
        for (u, v) in ctx.views.iter().enumerate() {
            assert_eq!(
                ctx.masks[u],
                onboard::mask::compute(v, ctx.params),
                "UAV {u} at t = {}",
                ctx.t
            );
        }
        self.inner.act(ctx, rng, out);
    }
    fn record_details(&mut self, on: bool) {
        self.inner.record_details(on);
    }
    fn details(&self, u: usize) -> Option<&DecisionDetails> {
        self.inner.details(u)
    }
}

/// Runs `slots` slots of `scenario` with `policy` and checks every invariant on every slot.
fn check_invariants(scenario: &Scenario, policy: &str, seed: u64) {
    let mut env = Env::new(scenario, seed).unwrap();
    let mut pol: Box<dyn Policy> = Box::new(MasksChecked {
        inner: by_name(policy).unwrap(),
    });
    let tau = scenario.tau_s;
    let k = scenario.num_gts;
    let mut prev_aoi: Vec<(Option<f64>, Option<f64>)> = vec![(Some(0.0), Some(0.0)); k];
    let layout = env.gt_layout();
    for (i, (_, _, t)) in layout.iter().enumerate() {
        if *t != GtType::People {
            prev_aoi[i].0 = None;
        }
    }
    let (mut delivered, mut generated) = ([0u64; 2], [0u64; 2]);
    while !env.done() {
        let before = env.uav_states();
        let r = env.step(pol.as_mut(), true);
        let after = env.uav_states();
        assert_eq!(
            r.mask_violations, 0,
            "{policy}: a decision broke its masks at t = {}",
            r.t
        );
        for (u, us) in r.uavs.iter().enumerate() {
            // No masked action is executed.
            assert!(
                us.masks.tra()[us.mv],
                "{policy}: masked move executed at t = {}",
                r.t
            );
            if let Some(g) = us.gt {
                assert!(
                    us.masks.sch()[g],
                    "{policy}: masked GT scheduled at t = {}",
                    r.t
                );
            }
            // Energy only falls, by exactly P_total·τ (eq:energy_update).
            let spent = before[u].2 - after[u].2;
            let want = total_power_w(scenario, us.speed, us.gt.is_some()) * tau;
            assert!(spent > 0.0);
            assert!(
                (spent - want).abs() < 1e-9,
                "energy fell by {spent}, want {want}"
            );
            // Inside the area.
            assert!(after[u].0 >= 0.0 && after[u].0 <= scenario.area_m);
            assert!(after[u].1 >= 0.0 && after[u].1 <= scenario.area_m);
        }
        // Two UAVs never keep the same GT.
        let mut seen = vec![false; k];
        for us in &r.uavs {
            if let Some(g) = us.gt {
                assert!(!seen[g], "two UAVs on GT {g}");
                seen[g] = true;
            }
        }
        // AoI grows by τ per slot unless a delivery to that GT resets it.
        for (g, gs) in r.gts.iter().enumerate() {
            let (plp, psp) = prev_aoi[g];
            assert_eq!(plp.is_some(), gs.aoi_lp.is_some());
            if let (Some(p), Some(a)) = (plp, gs.aoi_lp) {
                assert!(a >= 0.0 && a <= r.t as f64 * tau + 1e-9);
                if (a - (p + tau)).abs() > 1e-9 {
                    assert!(a < p + tau, "LP AoI jumped up at GT {g}");
                    let served = r.uavs.iter().any(|u| u.gt == Some(g));
                    assert!(
                        served && r.delivered[0] > 0,
                        "LP AoI of GT {g} reset without delivery"
                    );
                }
            }
            if let (Some(p), Some(a)) = (psp, gs.aoi_sp) {
                assert!(a >= 0.0 && a <= r.t as f64 * tau + 1e-9);
                if (a - (p + tau)).abs() > 1e-9 {
                    assert!(a < p + tau, "SP AoI jumped up at GT {g}");
                    let served = r.uavs.iter().any(|u| u.sp_served.contains(&g));
                    assert!(served, "SP AoI of GT {g} reset without delivery");
                }
            }
            prev_aoi[g] = (gs.aoi_lp, gs.aoi_sp);
        }
        for c in 0..2 {
            delivered[c] += u64::from(r.delivered[c]);
            generated[c] += u64::from(r.generated[c]);
            assert!(
                delivered[c] <= generated[c],
                "delivered more than generated"
            );
        }
        let sp_served: usize = r.uavs.iter().map(|u| u.sp_served.len()).sum();
        assert_eq!(sp_served as u32, r.delivered[1]);
    }
    assert_eq!(env.t(), scenario.slots);
}

#[test]
fn invariants_hold_for_every_policy_k20() {
    let s = Scenario::builtin("paper-k20-a1000").unwrap();
    for p in POLICY_NAMES {
        check_invariants(&s, p, 11);
    }
}

#[test]
fn invariants_hold_in_a_crowded_swarm() {
    // U = 6, K = 90, small area: masks bind often (neighbours, boundaries).
    let mut s = Scenario::builtin("paper-k40-a500").unwrap();
    s.set("U=6").unwrap();
    s.set("K=90").unwrap();
    s.set("T=300").unwrap();
    s.set("rho_oh=0.1").unwrap();
    for p in POLICY_NAMES {
        check_invariants(&s, p, 5);
    }
    // Neighbours only within 150 m: views see different subsets of the swarm.
    s.neighbor_radius_m = Some(150.0);
    for p in ["wi-lyap", "rule-only"] {
        check_invariants(&s, p, 6);
    }
}

#[test]
fn arrivals_match_the_stationary_mmpp_rates() {
    let s = Scenario::builtin("paper-k20-a1000").unwrap();
    let layout = host_sim::sim::layout(&s);
    let mut want = [0.0f64; 2];
    for (_, _, t) in &layout {
        let m = s.mmpp(*t);
        want[0] += m.mean_rate() * m.p_lp * s.tau_s;
        want[1] += m.mean_rate() * (1.0 - m.p_lp) * s.tau_s;
    }
    let episodes = 12u64;
    let mut got = [0u64; 2];
    let mut pol = by_name("random").unwrap();
    for e in 0..episodes {
        let mut env = Env::new(&s, 1000 + e).unwrap();
        while !env.done() {
            let r = env.step(pol.as_mut(), false);
            got[0] += u64::from(r.generated[0]);
            got[1] += u64::from(r.generated[1]);
        }
    }
    let slots = (episodes as usize * s.slots) as f64;
    for c in 0..2 {
        let expected = want[c] * slots;
        // Counts are over-dispersed by the slow MMPP switching: allow 4 % (≫ the Poisson
        // standard error of ~0.4 % for LPs and ~0.2 % for SPs).
        let rel = (got[c] as f64 - expected).abs() / expected;
        assert!(
            rel < 0.04,
            "class {c}: {} arrivals, expected {expected:.0}",
            got[c]
        );
    }
}

#[test]
fn mmpp_spends_the_stationary_share_in_the_high_state() {
    let s = Scenario::builtin("paper-k20-a1000").unwrap();
    let layout = host_sim::sim::layout(&s);
    let mut high = 0u64;
    let mut n = 0u64;
    let mut pol = by_name("random").unwrap();
    for e in 0..6 {
        let mut env = Env::new(&s, 50 + e).unwrap();
        while !env.done() {
            let r = env.step(pol.as_mut(), true);
            for (g, (_, _, t)) in r.gts.iter().zip(&layout) {
                if *t == GtType::People {
                    high += u64::from(g.high);
                    n += 1;
                }
            }
        }
    }
    // People: π_H = β_LH/(β_LH+β_HL) = 1/6.
    let share = high as f64 / n as f64;
    assert!((share - 1.0 / 6.0).abs() < 0.02, "high share {share}");
}
