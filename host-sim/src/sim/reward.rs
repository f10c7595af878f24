//! Step 7 of SPEC §3, at slot end: the AoI terms, the objective term of P1, the penalty
//! indicators and the reward r_t (paper Section IV-A-4).

use super::report::GtSlot;
use super::Env;
use crate::scenario::RewardCoefficients;
use onboard::channel::horizontal_distance;

/// What step 7 finds at slot end.
pub(super) struct Score {
    /// r_t.
    pub reward: f64,
    /// The P1 term Σ_k (Δ^LP_k/Δ^LP_th + Δ^SP_k/Δ^SP_th).
    pub objective: f64,
    /// Ordered UAV pairs closer than d_safe (I^coll).
    pub collision_pairs: u32,
    /// Unordered pairs that collided although they started the slot d_safe apart with both
    /// bounds held.
    pub within_bounds: u32,
    /// Unordered pairs in the air with a failed bound this slot.
    pub bound_misses: u32,
    /// UAVs in the air whose own bound failed this slot (`Env::own_bounds`).
    pub own_bound_misses: u32,
    /// Whether some UAV's energy is below E_min.
    pub energy_out: bool,
    /// I^e: energy below E_min before T.
    pub energy_violation: bool,
    /// Per-GT records (with details).
    pub gts: Vec<GtSlot>,
}

/// The AoI part of the reward and the P1 term, accumulated over GTs: class c contributes
/// c_aoi^c Δ^c/Δ^c_th to the first and Δ^c/Δ^c_th to the second, and counts a threshold
/// violation when Δ^c > Δ^c_th.
#[derive(Debug, Clone, Copy, Default)]
struct AoiTerms {
    reward: f64,
    objective: f64,
    violations: u32,
}

impl AoiTerms {
    #[inline]
    fn add(&mut self, aoi: f64, threshold: f64, weight: f64) {
        self.reward += weight * aoi / threshold;
        self.objective += aoi / threshold;
        self.violations += u32::from(aoi > threshold);
    }
}

/// r_t = c_succ^LP N^LP + c_succ^SP N^SP − c_aoi Σ_k Σ_c c_aoi^c Δ^c_k/Δ^c_th − c_th N^viol
/// − c_b I^b − c_coll I^coll − c_e I^e.
#[allow(clippy::too_many_arguments)]
fn reward(
    c: &RewardCoefficients,
    delivered: [u32; 2],
    aoi_reward: f64,
    violations: u32,
    boundary: bool,
    collision_pairs: u32,
    energy_violation: bool,
) -> f64 {
    let r_succ = c.c_succ_lp * f64::from(delivered[0]) + c.c_succ_sp * f64::from(delivered[1]);
    r_succ
        - c.c_aoi * aoi_reward
        - c.c_th * f64::from(violations)
        - c.c_b * f64::from(u8::from(boundary))
        - c.c_coll * f64::from(collision_pairs)
        - c.c_e * f64::from(u8::from(energy_violation))
}

impl Env {
    /// Step 7 for slot `t` (after the moves): AoI at slot end (also added to the episode's
    /// AoI sums), collisions on the new positions, the energy check, r_t and the P1 term.
    pub(super) fn score(
        &mut self,
        t: usize,
        delivered: [u32; 2],
        boundary: bool,
        details: bool,
    ) -> Score {
        let sc = &self.sc;
        let now = t as f64 * sc.tau_s;
        let c = &sc.reward;
        let mut terms = AoiTerms::default();
        let mut gt_slots = Vec::new();
        for g in &self.gts {
            let (lp, sp) = Env::aoi(g, now);
            if let Some(a) = lp {
                terms.add(a, sc.aoi_th_lp_s, c.c_aoi_lp);
                self.totals.aoi_lp_sum += a;
                self.totals.aoi_lp_n += 1;
            }
            if let Some(a) = sp {
                terms.add(a, sc.aoi_th_sp_s, c.c_aoi_sp);
                self.totals.aoi_sp_sum += a;
                self.totals.aoi_sp_n += 1;
            }
            if details {
                gt_slots.push(GtSlot {
                    aoi_lp: lp,
                    aoi_sp: sp,
                    q_lp: g.lp.len(),
                    q_sp: usize::from(g.sp.is_some()),
                    high: g.high,
                });
            }
        }
        let n_uav = self.uavs.len();
        let mut collision_pairs = 0u32;
        let (mut within_bounds, mut bound_misses) = (0u32, 0u32);
        // Collisions between UAVs in the air (a lost UAV's hull counts until it lands), on
        // true positions, strictly closer than d_safe: the one definition of a collision.
        let timeout = sc.faults.loss_timeout_slots;
        for u in 0..n_uav {
            for j in 0..n_uav {
                let (a, b) = (self.uavs[u], self.uavs[j]);
                if u == j || a.landed(t, timeout) || b.landed(t, timeout) {
                    continue;
                }
                let hit = horizontal_distance(a.x, a.y, b.x, b.y) < sc.d_safe_m;
                collision_pairs += u32::from(hit);
                if u < j {
                    let held = self.bounds[u * n_uav + j] && self.bounds[j * n_uav + u];
                    bound_misses += u32::from(!held);
                    // The pair's guarantee also needs both own bounds (the rounding budget).
                    let own = self.own_bounds[u] && self.own_bounds[j];
                    let (s, r) = (self.starts[u], self.starts[j]);
                    let apart = horizontal_distance(s.0, s.1, r.0, r.1) >= sc.d_safe_m;
                    within_bounds += u32::from(hit && held && own && apart);
                }
            }
        }
        let own_bound_misses = (0..n_uav)
            .filter(|&u| !self.uavs[u].landed(t, timeout) && !self.own_bounds[u])
            .count() as u32;
        let min_energy = self
            .uavs
            .iter()
            .filter(|u| !u.lost)
            .map(|u| u.energy_j)
            .fold(f64::INFINITY, f64::min);
        // `eq:energy_min`: E ≥ E_min (E(0) = E_init at reset); falling below it is penalized
        // and ends the episode.
        let energy_out = min_energy < sc.e_min_j;
        let energy_violation = energy_out && t < sc.slots;
        Score {
            reward: reward(
                c,
                delivered,
                terms.reward,
                terms.violations,
                boundary,
                collision_pairs,
                energy_violation,
            ),
            objective: terms.objective,
            collision_pairs,
            within_bounds,
            bound_misses,
            own_bound_misses,
            energy_out,
            energy_violation,
            gts: gt_slots,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reward_by_hand() {
        let c = RewardCoefficients::default();
        // 3 LPs and 1 SP delivered, AoI part 2.5, 4 violations, a boundary violation, one
        // colliding pair (2 ordered), no energy violation.
        let r = reward(&c, [3, 1], 2.5, 4, true, 2, false);
        let want =
            c.c_succ_lp * 3.0 + c.c_succ_sp - c.c_aoi * 2.5 - c.c_th * 4.0 - c.c_b - c.c_coll * 2.0;
        assert_eq!(r, want);
        assert_eq!(reward(&c, [0, 0], 0.0, 0, false, 0, true), -c.c_e);
    }

    #[test]
    fn aoi_terms_by_hand() {
        let mut t = AoiTerms::default();
        // LP AoI 30 s over a 20 s threshold with weight 1, SP AoI 0.5 s over 1 s, weight 2.
        t.add(30.0, 20.0, 1.0);
        t.add(0.5, 1.0, 2.0);
        assert_eq!(t.objective, 1.5 + 0.5);
        assert_eq!(t.reward, 1.5 + 1.0);
        assert_eq!(t.violations, 1);
    }
}
