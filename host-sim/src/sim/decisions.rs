//! Step 4 of SPEC §3: the policy decides on the views and masks; a decision the masks do not
//! allow is replaced by the safe action and counted; two UAVs on one GT: the higher coverage
//! SINR keeps it (ties: the lower UAV id); the service of the slot starts from the result.

use super::Env;
use crate::policy::{Decision, Policy, SlotContext};
use onboard::mask;
use onboard::moves::HOVER;

impl Env {
    /// Every UAV's decision for slot `t` (the safe default where the policy writes none);
    /// returns them as written when `details` asks for a record.
    pub(super) fn decide(
        &mut self,
        policy: &mut dyn Policy,
        t: usize,
        details: bool,
    ) -> Vec<Decision> {
        let k_total = self.gts.len();
        for d in self.decisions.iter_mut() {
            *d = Decision {
                gt: k_total,
                mv: HOVER,
                interval: 0,
            };
        }
        for (a, uav) in self.active.iter_mut().zip(&self.uavs) {
            *a = !uav.lost;
        }
        let ctx = SlotContext {
            t,
            scenario: &self.sc,
            params: &self.params,
            views: &self.views,
            masks: &self.masks,
            active: &self.active,
        };
        policy.act(&ctx, &mut self.rng_policy, &mut self.decisions);
        // A lost UAV's decision is not executed: it serves nothing and stays.
        for (d, uav) in self.decisions.iter_mut().zip(&self.uavs) {
            if uav.lost {
                *d = Decision {
                    gt: k_total,
                    mv: HOVER,
                    interval: 0,
                };
            }
        }
        if details {
            self.decisions.clone()
        } else {
            Vec::new()
        }
    }

    /// Replaces every part of a decision its masks do not allow by the safe action ("no GT",
    /// hover, the longest interval); returns the number of decisions that needed it.
    pub(super) fn enforce_masks(&mut self) -> u32 {
        let k_total = self.gts.len();
        let n_int = self.params.intervals.len();
        let mut mask_violations = 0u32;
        for (u, d) in self.decisions.iter_mut().enumerate() {
            if self.uavs[u].lost {
                continue;
            }
            let m = &self.masks[u];
            let mut bad = false;
            if !m.sch().get(d.gt).copied().unwrap_or(false) {
                bad = true;
                d.gt = k_total;
            }
            if !m.tra().get(d.mv).copied().unwrap_or(false) {
                bad = true;
                d.mv = HOVER;
            }
            // `eq:checkpoint_interval`: an index outside 𝓛^int becomes its longest interval.
            if d.interval >= n_int {
                bad = true;
                d.interval = n_int - 1;
            }
            mask_violations += u32::from(bad);
        }
        mask_violations
    }

    /// Two UAVs scheduled on one GT: the higher coverage SINR keeps it (ties: lower UAV id), so
    /// each GT is served by at most one UAV (`eq:UAV_only_one`).
    pub(super) fn resolve_conflicts(&mut self) {
        let k_total = self.gts.len();
        let n_uav = self.uavs.len();
        for u in 0..n_uav {
            let k = self.decisions[u].gt;
            if k >= k_total {
                continue;
            }
            for j in (u + 1)..n_uav {
                if self.decisions[j].gt == k {
                    let su = mask::coverage_sinr(&self.views[u], &self.params, k);
                    let sj = mask::coverage_sinr(&self.views[j], &self.params, k);
                    if sj > su {
                        self.decisions[u].gt = k_total;
                        break;
                    }
                    self.decisions[j].gt = k_total;
                }
            }
        }
    }

    /// Tells `policy` the slot's final decisions (after the masks and the conflicts).
    pub(super) fn tell_served(&mut self, policy: &mut dyn Policy) {
        let ctx = SlotContext {
            t: self.t + 1,
            scenario: &self.sc,
            params: &self.params,
            views: &self.views,
            masks: &self.masks,
            active: &self.active,
        };
        policy.served(&ctx, &self.decisions);
    }

    /// The slot's service state from the final decisions; the realized gains are recomputed
    /// on first use (positions changed since the last slot).
    pub(super) fn start_service(&mut self) {
        let k_total = self.gts.len();
        for (u, s) in self.service.iter_mut().enumerate() {
            let d = self.decisions[u];
            s.sched = (d.gt < k_total).then_some(d.gt);
            s.interval = usize::from(self.params.intervals[d.interval]);
            s.next_cp = 0;
            s.flight = None;
            s.seg = None;
            s.lp_bits = 0.0;
            s.sp_served.clear();
        }
        self.gain.fill(f64::NAN);
    }
}
