//! Faults on (UAV loss, GNSS error, lossy neighbour reports): the simulator keeps its
//! invariants (energy never rises, the masks the policy sees are `onboard::mask::compute` of
//! its view), no masked action is executed, no pair within its bounds collides, a lost UAV
//! falls silent, holds its position and leaves the views after the loss timeout; the fields
//! are read from `--set` by the binary and written to the trace only when on.

mod common;
use common::host_sim;
use host_sim::policy::{by_name, Decision, Policy, SlotContext};
use host_sim::rng::Rng;
use host_sim::scenario::Scenario;
use host_sim::sim::Env;

/// Checks, before the policy decides, what every view holds: report ages at most the slot
/// and the loss timeout, fresh reports from UAVs still flying when reports cannot be lost,
/// and a lost UAV's report older every slot until it is dropped.
struct ViewsChecked {
    inner: Box<dyn Policy>,
    report_p: f64,
    timeout: usize,
}

impl Policy for ViewsChecked {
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
            for n in &v.neighbors {
                assert!(usize::from(n.age_slots) <= ctx.t);
                assert!(
                    usize::from(n.age_slots) <= self.timeout,
                    "kept past the timeout"
                );
                if self.report_p >= 1.0 && ctx.active[usize::from(n.id)] {
                    assert_eq!(n.age_slots, 0);
                }
                if !ctx.active[usize::from(n.id)] {
                    assert!(n.age_slots >= 1, "a lost UAV reported");
                }
            }
        }
        self.inner.act(ctx, rng, out);
    }
}

fn scenario(sets: &[&str]) -> Scenario {
    host_sim::cli::load("paper-k20-a1000", sets).unwrap()
}

/// Runs one episode and checks every slot (no pair within its bounds collides); returns
/// (collisions, boundary violations, slots).
fn run_checked(s: &Scenario, policy: &str, seed: u64) -> (u64, u64, usize) {
    let mut env = Env::new(s, seed).unwrap();
    let mut pol = ViewsChecked {
        inner: by_name(policy).unwrap(),
        report_p: s.faults.report_p,
        timeout: s.faults.loss_timeout_slots,
    };
    let mut lost_at: Vec<Option<(f64, f64, f64)>> = vec![None; s.num_uavs];
    let mut prev_aoi: Vec<(Option<f64>, Option<f64>)> = Vec::new();
    while !env.done() {
        let before = env.uav_states();
        let r = env.step(&mut pol, true);
        let after = env.uav_states();
        // AoI grows by τ per slot unless a delivery to that GT resets it.
        for (g, gs) in r.gts.iter().enumerate() {
            if let Some(&(plp, psp)) = prev_aoi.get(g) {
                for (p, a, served) in [
                    (plp, gs.aoi_lp, r.uavs.iter().any(|u| u.gt == Some(g))),
                    (
                        psp,
                        gs.aoi_sp,
                        r.uavs.iter().any(|u| u.sp_served.contains(&g)),
                    ),
                ] {
                    if let (Some(p), Some(a)) = (p, a) {
                        if (a - (p + s.tau_s)).abs() > 1e-9 {
                            assert!(a < p + s.tau_s && served, "AoI of GT {g} at t = {}", r.t);
                        }
                    }
                }
            }
        }
        prev_aoi = r.gts.iter().map(|g| (g.aoi_lp, g.aoi_sp)).collect();
        assert_eq!(r.mask_violations, 0, "{policy} t = {}", r.t);
        for (u, us) in r.uavs.iter().enumerate() {
            // Energy never rises; a UAV still flying spends some every slot.
            assert!(after[u].2 <= before[u].2);
            if us.lost {
                // Stopped where it was lost: no service, no move, no energy.
                let frozen = *lost_at[u].get_or_insert(after[u]);
                assert_eq!(after[u], frozen, "UAV {u} moved after its loss");
                assert_eq!(us.gt, None);
                assert_eq!(us.speed, 0.0);
            } else {
                assert!(lost_at[u].is_none(), "UAV {u} came back");
                assert!(after[u].2 < before[u].2);
                assert!(us.masks.tra()[us.mv], "masked move at t = {}", r.t);
                if let Some(g) = us.gt {
                    assert!(us.masks.sch()[g], "masked GT at t = {}", r.t);
                }
            }
        }
        for &u in &r.faults.lost {
            assert!(r.uavs[u].lost);
        }
    }
    let t = env.totals();
    assert_eq!(t.collisions_within_bounds, 0, "{policy}: {t:?}");
    (t.collisions, t.boundary, t.slots)
}

#[test]
fn a_scheduled_loss_stops_the_uav_and_the_others_go_on() {
    let s = scenario(&["U=3", "T=300", "faults.loss_uav=1", "faults.loss_slot=100"]);
    for p in ["rule-only", "wi-lyap", "aoi-hungarian", "aoi-sto-lite"] {
        // Without GNSS error the masks keep every UAV inside the area.
        let (_, bound, slots) = run_checked(&s, p, 3);
        assert_eq!((bound, slots), (0, 300), "{p}");
    }
    // Exactly one loss event, at slot 100.
    let mut env = Env::new(&s, 3).unwrap();
    let mut pol = by_name("wi-lyap").unwrap();
    let mut events = Vec::new();
    while !env.done() {
        let r = env.step(pol.as_mut(), true);
        if !r.faults.lost.is_empty() {
            events.push((r.t, r.faults.lost.clone()));
        }
    }
    assert_eq!(events, [(100, vec![1])]);
    assert_eq!(env.active(), [true, false, true]);
}

#[test]
fn gnss_error_and_lost_reports_keep_the_masks_safe() {
    for sets in [
        &["T=300", "faults.gnss_sigma_m=10"][..],
        &["T=300", "faults.report_p=0.3"],
        &[
            "T=300",
            "U=3",
            "faults.gnss_sigma_m=5",
            "faults.report_p=0.5",
        ],
        &[
            "T=300",
            "U=3",
            "faults.loss_hazard=0.003",
            "faults.report_p=0.8",
        ],
    ] {
        // No pair within its bounds collides (`run_checked`); collisions outside them are
        // counted, and with these margins (p = 10⁻⁶) there are none either.
        let s = scenario(sets);
        for p in ["rule-only", "wi-lyap", "aoi-hungarian", "random"] {
            let (collisions, _, slots) = run_checked(&s, p, 7);
            assert_eq!((collisions, slots), (0, 300), "{p} {sets:?}");
        }
    }
    // The same check can fail: the paper's mask lets pairs within their bounds collide.
    let s = scenario(&[
        "T=300",
        "U=8",
        "d=200",
        "faults.gnss_sigma_m=1",
        "mask.collision=paper",
    ]);
    let mut env = Env::new(&s, 7).unwrap();
    let mut pol = by_name("random").unwrap();
    while !env.done() {
        env.step(pol.as_mut(), false);
    }
    assert!(
        env.totals().collisions_within_bounds > 0,
        "{:?}",
        env.totals()
    );
}

#[test]
fn the_own_bound_fails_as_often_as_its_risk_says_and_only_then_a_uav_leaves_the_area() {
    // At p = 10⁻² the own margin is k σ with k = √(2 ln 100) = 3.035: one axis's error passes
    // it with probability 2 Q(3.035) = 0.0024, so a UAV's own bound fails in 0.48 % of slots.
    let (own, uav_slots, _) = own_bounds(&["U=8", "d=400", "mask.gnss_risk=0.01"], 8);
    let rate = own as f64 / uav_slots as f64;
    // 16 000 UAV-slots: 77 expected, σ ≈ 8.8.
    assert!(
        (0.0030..0.0068).contains(&rate),
        "own-bound miss rate {rate}"
    );
    // At p = 0.3 (k = 1.55) a small area sees UAVs leave it, but only on slots where some
    // UAV's own bound failed: while it holds, the masks keep the true position inside.
    let (_, _, boundary) = own_bounds(&["U=2", "d=150", "mask.gnss_risk=0.3"], 8);
    assert!(boundary > 0, "no boundary violation to check");
    // Without GNSS error it never fails.
    let (own, _, _) = own_bounds(&["U=8", "d=400", "faults.gnss_sigma_m=0"], 1);
    assert_eq!(own, 0);
}

/// `random` for 250 slots per seed 1..=seeds at σ = 10 m (unless `sets` says otherwise):
/// (own-bound misses, UAV-slots, boundary slots), each boundary slot checked to have a miss.
fn own_bounds(sets: &[&str], seeds: u64) -> (u64, u64, u64) {
    let mut all = vec!["T=250", "faults.gnss_sigma_m=10"];
    all.extend_from_slice(sets);
    let s = scenario(&all);
    let (mut own, mut uav_slots, mut boundary) = (0u64, 0u64, 0u64);
    for seed in 1..=seeds {
        let mut env = Env::new(&s, seed).unwrap();
        let mut pol = by_name("random").unwrap();
        let mut episode = 0u64;
        while !env.done() {
            let r = env.step(pol.as_mut(), false);
            episode += u64::from(r.own_bound_misses);
            uav_slots += s.num_uavs as u64;
            if r.boundary {
                boundary += 1;
                assert!(
                    r.own_bound_misses > 0,
                    "left the area within bounds, t = {}",
                    r.t
                );
            }
        }
        assert_eq!(env.totals().collisions_within_bounds, 0);
        // The summary's count is the slots' sum.
        assert_eq!(env.totals().own_bound_misses, episode);
        own += episode;
    }
    (own, uav_slots, boundary)
}

/// A GNSS margin that leaves the allowed box narrower than one step is refused with one line
/// (a UAV outside such a box could step across it and out of the area).
#[test]
fn a_margin_that_leaves_no_room_to_move_is_refused() {
    // d = 1000, p = 10⁻⁶ (k = 5.26): 2 k σ + V τ = 1072 m > 1000 m at σ = 100 m.
    common::check_rejected(
        &["run", "--set", "faults.gnss_sigma_m=100", "--episodes", "1"],
        "no room to move",
    );
    // At σ = 90 m it fits (967 m), and the run flies.
    let (code, _, err) = host_sim(&[
        "run",
        "--set",
        "faults.gnss_sigma_m=90",
        "--set",
        "T=20",
        "--episodes",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_model_flies_degraded_views_without_breaking_masks() {
    let s = scenario(&["T=200", "faults.gnss_sigma_m=10", "faults.report_p=0.5"]);
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/paper-k20-a1000/ma-head-net/policy.q8"
    );
    for p in [format!("model:{model}"), "rule-only".to_string()] {
        let (_, _, slots) = run_checked(&s, &p, 2);
        assert_eq!(slots, 200, "{p}");
    }
}

#[test]
fn faults_are_seeded() {
    let s = scenario(&[
        "T=120",
        "U=3",
        "faults.loss_hazard=0.01",
        "faults.gnss_sigma_m=3",
        "faults.report_p=0.6",
    ]);
    let run = || {
        let mut env = Env::new(&s, 9).unwrap();
        let mut pol = by_name("wi-lyap").unwrap();
        let mut states = Vec::new();
        while !env.done() {
            let r = env.step(pol.as_mut(), true);
            states.push((env.uav_states(), r.faults.clone()));
        }
        states
    };
    assert_eq!(run(), run());
}

#[test]
fn fault_fields_through_the_binary_and_the_trace() {
    let dir = std::env::temp_dir().join(format!("host-sim-faults-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("t.jsonl");
    let t = trace.to_str().unwrap();
    let (code, _, err) = host_sim(&[
        "run",
        "--set",
        "T=40",
        "--set",
        "U=3",
        "--set",
        "faults.loss_uav=2",
        "--set",
        "faults.loss_slot=10",
        "--set",
        "sigma_gnss=4",
        "--episodes",
        "1",
        "--trace",
        t,
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // The header's scenario carries the faults, read back through the typed struct.
    let sc: Scenario = serde_json::from_value(lines[0]["scenario"].clone()).unwrap();
    assert_eq!(sc.faults.loss_uav, Some(2));
    assert_eq!(sc.faults.gnss_sigma_m, 4.0);
    let slot = |t: usize| &lines[t];
    assert_eq!(slot(10)["faults"]["lost"], serde_json::json!([2]));
    assert_eq!(slot(9)["faults"]["lost"], serde_json::json!([]));
    assert_eq!(slot(10)["uavs"][2]["lost"], true);
    assert_eq!(slot(9)["uavs"][2]["lost"], false);
    // Believed positions differ from the true ones by the GNSS error.
    let u = &slot(5)["uavs"][0];
    let (dx, dy) = (
        u["believed"][0].as_f64().unwrap() - u["x"].as_f64().unwrap(),
        u["believed"][1].as_f64().unwrap() - u["y"].as_f64().unwrap(),
    );
    assert!(dx != 0.0 && dy != 0.0 && dx.abs() < 40.0 && dy.abs() < 40.0);
    // Faults off: no fault field anywhere in the trace.
    let (code, _, err) = host_sim(&["run", "--set", "T=5", "--episodes", "1", "--trace", t]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&trace).unwrap();
    assert!(
        !text.contains("\"believed\"")
            && !text.contains("\"faults\"")
            && !text.contains("\"lost\"")
    );
    // Bad values are refused on one line naming the field.
    for (set, field) in [
        ("faults.loss_uav=5", "faults.loss_slot"),
        ("faults.report_p=1.5", "faults.report_p"),
        ("faults.gnss_sigma_m=-1", "faults.gnss_sigma_m"),
    ] {
        let (code, _, err) = host_sim(&["run", "--set", set, "--episodes", "1"]);
        assert_eq!(code, 2, "{set}");
        assert!(
            err.contains(field) && err.trim_end().lines().count() == 1,
            "{set}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
