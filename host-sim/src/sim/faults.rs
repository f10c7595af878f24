//! The faults of `Scenario::faults` at slot start (before the views of step 2): UAVs lost by
//! schedule or hazard, this slot's GNSS errors, and which neighbour reports arrive. Nothing is
//! drawn for a fault that is off, so with every fault off the run is the paper's bit for bit.
//!
//! A lost UAV falls silent: it sends no report from the slot it is lost, holds its position
//! (its autopilot's lost-link hold) and lands [`Faults::loss_timeout_slots`] slots after it
//! is lost (timeout + 1 after its last report, sent at the start of the slot before). The others keep that last report, older each slot (its margin grows by
//! V_max τ a slot, as for any late report), and drop it from their views once it is older
//! than the timeout: the slot it lands. Its hull counts in the collisions until then.
//!
//! [`Faults::loss_timeout_slots`]: crate::scenario::Faults::loss_timeout_slots
//!
//! Physics audit contract: true positions decide SINR, motion, boundary and collisions; the
//! onboard side sees only believed positions (own: true + GNSS error) and the reports it
//! received (a neighbour's believed position when it reported, with its age).

use super::state::Report;
use super::Env;
use crate::rng::{gaussian, uniform};

/// What happened to the swarm at the start of one slot (for the trace).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultEvents {
    /// UAVs lost at the start of this slot.
    pub lost: Vec<usize>,
    /// Reports that did not arrive this slot (over ordered receiver–sender pairs).
    pub missed_reports: u32,
}

impl Env {
    /// Whether the view of a UAV carries believed positions and received reports rather than
    /// the true positions (some GNSS error or report loss is on).
    pub(super) fn degraded_views(&self) -> bool {
        let f = &self.sc.faults;
        f.gnss_sigma_m > 0.0 || f.report_p < 1.0
    }

    /// Losses, GNSS errors and report deliveries at the start of slot `t`.
    pub(super) fn apply_faults(&mut self, t: usize) -> FaultEvents {
        let f = self.sc.faults;
        let mut ev = FaultEvents::default();
        if let (Some(u), Some(slot)) = (f.loss_uav, f.loss_slot) {
            if slot == t && !self.uavs[u].lost {
                self.uavs[u].lost = true;
                self.uavs[u].lost_at = t;
                ev.lost.push(u);
            }
        }
        if f.loss_hazard > 0.0 {
            for (u, uav) in self.uavs.iter_mut().enumerate() {
                if !uav.lost && uniform(&mut self.rng_faults) < f.loss_hazard {
                    uav.lost = true;
                    uav.lost_at = t;
                    ev.lost.push(u);
                }
            }
        }
        ev.lost.sort_unstable();
        ev.lost.dedup();
        if f.gnss_sigma_m > 0.0 {
            for uav in self.uavs.iter_mut() {
                let ex = f.gnss_sigma_m * gaussian(&mut self.rng_faults);
                let ey = f.gnss_sigma_m * gaussian(&mut self.rng_faults);
                uav.gnss_err = (ex, ey);
            }
        }
        // With exact views every UAV still flying reports its true position; a lost one's
        // last report stays where it was.
        for uav in self.uavs.iter_mut().filter(|a| !a.lost) {
            uav.sent = Report {
                x: uav.x,
                y: uav.y,
                slot: t,
            };
        }
        if self.degraded_views() {
            let n = self.uavs.len();
            for u in 0..n {
                for j in 0..n {
                    if j == u || self.uavs[j].lost {
                        continue;
                    }
                    let arrives = f.report_p >= 1.0 || uniform(&mut self.rng_faults) < f.report_p;
                    if arrives {
                        let (bx, by) = self.believed(j);
                        self.reports[u * n + j] = Report {
                            x: bx,
                            y: by,
                            slot: t,
                        };
                    } else {
                        ev.missed_reports += 1;
                    }
                }
            }
        }
        ev
    }

    /// Where UAV `u` believes it is: its true position plus this slot's GNSS error.
    pub(super) fn believed(&self, u: usize) -> (f64, f64) {
        let a = &self.uavs[u];
        (a.x + a.gnss_err.0, a.y + a.gnss_err.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{Decision, Policy, SlotContext};
    use crate::rng::{stream, Purpose, Rng};
    use crate::scenario::Scenario;

    /// Every UAV hovers.
    struct Hover;
    impl Policy for Hover {
        fn name(&self) -> &str {
            "hover"
        }
        fn act(&mut self, ctx: &SlotContext<'_>, _: &mut Rng, out: &mut [Decision]) {
            for (d, m) in out.iter_mut().zip(ctx.masks) {
                *d = Decision {
                    gt: m.no_gt(),
                    mv: onboard::moves::HOVER,
                    interval: 0,
                };
            }
        }
    }

    #[test]
    fn a_lost_uav_is_heard_going_silent_and_its_hull_counts_until_it_lands() {
        let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
        for f in ["U=3", "T=40", "faults.loss_uav=1", "faults.loss_slot=5"] {
            s.set(f).unwrap();
        }
        s.set("faults.loss_timeout_slots=10").unwrap();
        let mut env = Env::new(&s, 1).unwrap();
        let mut pol = Hover;
        // UAV 0 parked 10 m from where UAV 1 will stop (only the simulator could put it
        // there): a collision every slot while UAV 1's hull is in the air.
        let mut collisions = Vec::new();
        for t in 1..=30usize {
            if t == 5 {
                let (x, y) = (env.uavs[1].x, env.uavs[1].y);
                env.uavs[0].x = x + 10.0;
                env.uavs[0].y = y;
            }
            let before = env.totals().collisions;
            env.step(&mut pol, false);
            collisions.push(env.totals().collisions - before);
            let seen = env.views()[2].neighbors.iter().find(|n| n.id == 1);
            match t {
                // Lost at the start of slot 5: its last report is from slot 4.
                1..=4 => assert_eq!(seen.map(|n| n.age_slots), Some(0), "t = {t}"),
                5..=14 => assert_eq!(seen.map(|n| n.age_slots), Some((t - 4) as u16), "t = {t}"),
                _ => assert!(seen.is_none(), "t = {t}: dropped after the timeout"),
            }
        }
        // Collisions with the hull from slot 5 to slot 14; it lands at the start of slot 15.
        let expect: Vec<u64> = (1..=30).map(|t| u64::from((5..=14).contains(&t))).collect();
        assert_eq!(collisions, expect);
    }

    #[test]
    fn gaussian_draws_have_unit_variance() {
        let mut r = stream(3, 0, Purpose::Faults);
        let xs: Vec<f64> = (0..20_000).map(|_| gaussian(&mut r)).collect();
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / xs.len() as f64;
        assert!(m.abs() < 0.03, "mean {m}");
        assert!((v - 1.0).abs() < 0.04, "variance {v}");
    }
}
