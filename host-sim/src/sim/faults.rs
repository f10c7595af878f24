//! The faults of `Scenario::faults` at slot start (before the views of step 2): UAVs lost by
//! schedule or hazard, this slot's GNSS errors, and which neighbour reports arrive. Nothing is
//! drawn for a fault that is off, so with every fault off the run is the paper's bit for bit.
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
                ev.lost.push(u);
            }
        }
        if f.loss_hazard > 0.0 {
            for (u, uav) in self.uavs.iter_mut().enumerate() {
                if !uav.lost && uniform(&mut self.rng_faults) < f.loss_hazard {
                    uav.lost = true;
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
    use crate::rng::{stream, Purpose};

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
