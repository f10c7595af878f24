//! Step 6 of SPEC §3: every UAV flies its trajectory action (`eq:trajectory`, the same
//! function `onboard` uses, here in f64) and spends the slot's energy (`eq:energy_update`).

use super::report::UavSlot;
use super::state::BOUNDARY_TOLERANCE_SHARE;
use super::Env;
use crate::energy::total_power_w;
use crate::policy::Decision;
use onboard::moves::{trajectory, HOVER};

impl Env {
    /// Moves every UAV still flying and charges its energy (a lost UAV stays where it stopped); returns the per-UAV records (with `details`;
    /// `decided` and `sinr_db` are the slot's records of each UAV) and whether a UAV left the
    /// area (I^b). A position outside [0, d] by less than the rounding tolerance is clamped.
    pub(super) fn move_and_spend(
        &mut self,
        details: bool,
        decided: &[Decision],
        sinr_db: &[Option<f64>],
    ) -> (Vec<UavSlot>, bool) {
        let tau = self.sc.tau_s;
        let mut uav_slots = Vec::new();
        let mut boundary = false;
        for u in 0..self.uavs.len() {
            let d = self.decisions[u];
            let believed = self.believed(u);
            let uav = &mut self.uavs[u];
            let (x0, y0) = (uav.x, uav.y);
            // A lost UAV has stopped: it neither moves nor spends energy.
            let speed = if d.mv == HOVER || uav.lost {
                0.0
            } else {
                self.sc.v_max_mps
            };
            let mv = if uav.lost { HOVER } else { d.mv };
            let (mut nx, mut ny) = trajectory(uav.x, uav.y, mv, speed, tau);
            // `eq:move`: 0 ≤ x, y ≤ d_area; past the rounding tolerance it is a boundary violation.
            let area = self.sc.area_m;
            let tolerance = area * BOUNDARY_TOLERANCE_SHARE;
            for c in [&mut nx, &mut ny] {
                if *c < -tolerance || *c > area + tolerance {
                    boundary = true;
                } else {
                    *c = c.clamp(0.0, area);
                }
            }
            uav.x = nx;
            uav.y = ny;
            let transmitting = self.service[u].sched.is_some();
            if !uav.lost {
                uav.energy_j = energy_update(
                    uav.energy_j,
                    total_power_w(&self.sc, speed, transmitting),
                    tau,
                );
            }
            if details {
                let s = &self.service[u];
                uav_slots.push(UavSlot {
                    x: x0,
                    y: y0,
                    energy_j: uav.energy_j,
                    mv: d.mv,
                    speed,
                    gt: s.sched,
                    interval: s.interval as u16,
                    sinr_db: sinr_db[u],
                    lp_bits: s.lp_bits,
                    sp_served: s.sp_served.clone(),
                    decided: decided[u],
                    masks: self.masks[u].clone(),
                    believed,
                    lost: uav.lost,
                });
            }
        }
        (uav_slots, boundary)
    }
}

/// `eq:energy_update`: E(t + 1) = E(t) − P_total τ.
#[inline]
pub fn energy_update(energy_j: f64, power_w: f64, tau_s: f64) -> f64 {
    energy_j - power_w * tau_s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn energy_falls_by_power_times_tau() {
        // 180 W for τ = 1 s from 5 kJ; then hovering at 0 W keeps it.
        assert_eq!(energy_update(5000.0, 180.0, 1.0), 4820.0);
        assert_eq!(energy_update(4820.0, 0.0, 1.0), 4820.0);
    }

    #[test]
    fn trajectory_is_one_definition_in_f32_and_f64() {
        // Action 2 is north-east: (1/√2, 1/√2) · 20 m/s · 1 s from (100, 200).
        let (x, y) = trajectory(100.0f64, 200.0, 2, 20.0, 1.0);
        let step = f64::from(core::f32::consts::FRAC_1_SQRT_2) * 20.0;
        assert_eq!((x, y), (100.0 + step, 200.0 + step));
        assert!((step - 14.142135).abs() < 1e-5);
        // The onboard f32 path is the same function.
        for a in 0..onboard::N_MOVES + 1 {
            let (fx, fy) = trajectory(100.0f32, 200.0f32, a, 20.0, 1.0);
            assert_eq!(
                (fx, fy),
                onboard::moves::next_position(100.0, 200.0, a, 20.0, 1.0)
            );
        }
        // Hover (and any out-of-range action) stays.
        assert_eq!(trajectory(3.0f64, 4.0, HOVER, 0.0, 1.0), (3.0, 4.0));
        assert_eq!(trajectory(3.0f64, 4.0, 99, 20.0, 1.0), (3.0, 4.0));
    }
}
