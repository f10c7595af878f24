//! The checks of a scenario: every field in its range, the first bad one named.

use super::{Scenario, ScenarioError};

impl Scenario {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        fn positive(name: &str, v: f64) -> Result<(), ScenarioError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::new(
                    name,
                    format!("must be a finite positive number, got {v}"),
                ))
            }
        }
        fn non_negative(name: &str, v: f64) -> Result<(), ScenarioError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::new(
                    name,
                    format!("must be finite and ≥ 0, got {v}"),
                ))
            }
        }
        fn finite(name: &str, v: f64) -> Result<(), ScenarioError> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ScenarioError::new(name, format!("must be finite, got {v}")))
            }
        }
        if self.num_uavs == 0 || self.num_uavs > onboard::MAX_UAV {
            return Err(ScenarioError::new(
                "num_uavs",
                format!("must be 1..={}, got {}", onboard::MAX_UAV, self.num_uavs),
            ));
        }
        if self.num_gts == 0 || self.num_gts > onboard::MAX_GT {
            return Err(ScenarioError::new(
                "num_gts",
                format!("must be 1..={}, got {}", onboard::MAX_GT, self.num_gts),
            ));
        }
        if self.slots == 0 {
            return Err(ScenarioError::new("slots", "must be at least 1"));
        }
        for (name, v) in [
            ("area_m", self.area_m),
            ("altitude_m", self.altitude_m),
            ("v_max_mps", self.v_max_mps),
            ("e_init_j", self.e_init_j),
            ("p0_w", self.p0_w),
            ("pi_w", self.pi_w),
            ("u_tip_mps", self.u_tip_mps),
            ("v0_mps", self.v0_mps),
            ("air_density", self.air_density),
            ("rotor_solidity", self.rotor_solidity),
            ("rotor_area_m2", self.rotor_area_m2),
            ("pa_efficiency", self.pa_efficiency),
            ("a_s", self.a_s),
            ("b_s", self.b_s),
            ("bandwidth_hz", self.bandwidth_hz),
            ("carrier_hz", self.carrier_hz),
            ("tau_s", self.tau_s),
            ("tau_mini_s", self.tau_mini_s),
            ("aoi_th_lp_s", self.aoi_th_lp_s),
            ("aoi_th_sp_s", self.aoi_th_sp_s),
            ("lp_bits_min", self.lp_bits_min),
            ("sp_bits_min", self.sp_bits_min),
        ] {
            positive(name, v)?;
        }
        for (name, v) in [
            ("gt_height_m", self.gt_height_m),
            ("e_min_j", self.e_min_j),
            ("p_cir_w", self.p_cir_w),
            ("d0", self.d0),
            ("d_safe_m", self.d_safe_m),
            ("overhead_rho", self.overhead_rho),
        ] {
            non_negative(name, v)?;
        }
        for (name, v) in [
            ("xi_los_db", self.xi_los_db),
            ("xi_nlos_db", self.xi_nlos_db),
            ("tx_power_dbm", self.tx_power_dbm),
            ("noise_dbm", self.noise_dbm),
            ("gamma_th_db", self.gamma_th_db),
        ] {
            finite(name, v)?;
        }
        if self.gt_height_m >= self.altitude_m {
            return Err(ScenarioError::new(
                "gt_height_m",
                "must be below altitude_m",
            ));
        }
        if !(self.eps_target > 0.0 && self.eps_target < 0.5) {
            return Err(ScenarioError::new(
                "eps_target",
                format!("must be in (0, 0.5), got {}", self.eps_target),
            ));
        }
        if self.pa_efficiency > 1.0 {
            return Err(ScenarioError::new("pa_efficiency", "must be at most 1"));
        }
        if self.e_min_j >= self.e_init_j {
            return Err(ScenarioError::new("e_min_j", "must be below e_init_j"));
        }
        let l = self.tau_s / self.tau_mini_s;
        if (l - l.round()).abs() > 1e-9 * l || l.round() < 1.0 || l.round() > f64::from(u16::MAX) {
            return Err(ScenarioError::new(
                "tau_mini_s",
                format!("τ/τ_mini must be a whole number of mini-slots, got {l}"),
            ));
        }
        if !(self.lp_bits_max.is_finite() && self.lp_bits_max >= self.lp_bits_min) {
            return Err(ScenarioError::new(
                "lp_bits_max",
                "must be finite and ≥ lp_bits_min",
            ));
        }
        if !(self.sp_bits_max.is_finite() && self.sp_bits_max >= self.sp_bits_min) {
            return Err(ScenarioError::new(
                "sp_bits_max",
                "must be finite and ≥ sp_bits_min",
            ));
        }
        let sum: f64 = self.type_shares.iter().sum();
        if self
            .type_shares
            .iter()
            .any(|s| !(s.is_finite() && *s >= 0.0))
            || (sum - 1.0).abs() > 1e-6
        {
            return Err(ScenarioError::new(
                "type_shares",
                format!(
                    "must be three non-negative shares summing to 1, got {:?}",
                    self.type_shares
                ),
            ));
        }
        for (name, m) in [
            ("people", &self.people),
            ("responder", &self.responder),
            ("sensor", &self.sensor),
        ] {
            m.validate()
                .map_err(|(f, r)| ScenarioError::new(format!("{name}.{f}"), r))?;
        }
        if let Some(r) = self.burstiness {
            positive("burstiness", r)?;
        }
        let lmax = self.minislots() as u16;
        if self.intervals.is_empty()
            || self.intervals.len() > onboard::MAX_INTERVALS
            || !self.intervals.windows(2).all(|w| w[0] < w[1])
            || self.intervals.iter().any(|&v| v == 0 || v > lmax)
        {
            return Err(ScenarioError::new(
                "intervals",
                format!(
                    "must be 1..={} ascending distinct values in 1..={lmax}",
                    onboard::MAX_INTERVALS
                ),
            ));
        }
        if self.q_max_lp == 0 {
            return Err(ScenarioError::new("q_max_lp", "must be at least 1"));
        }
        if self.q_max_sp == Some(0) {
            return Err(ScenarioError::new("q_max_sp", "must be at least 1"));
        }
        if let Some(r) = self.neighbor_radius_m {
            positive("neighbor_radius_m", r)?;
            // Two UAVs outside each other's radius must not meet within one slot, with the
            // mask's rounding allowance ε (`onboard::mask::rounding_allowance_m`) on top.
            let eps = f64::from(onboard::mask::rounding_allowance_m(&self.onboard_params()));
            let reach = self.d_safe_m + 2.0 * self.v_max_mps * self.tau_s + eps;
            if self.mask.collision == super::Collision::Reachable && r < reach {
                return Err(ScenarioError::new(
                    "neighbor_radius_m",
                    format!(
                        "{r} m is less than d_safe + 2 V_max τ + ε = {reach:.3} m: the collision-free mask \
                         (mask.collision = \"reachable\") needs every UAV that can come within \
                         d_safe in one slot to be a neighbour"
                    ),
                ));
            }
        }
        if self.layout == super::Layout::Random && self.layout_seed != 1 {
            return Err(ScenarioError::new(
                "layout",
                format!(
                    "layout = \"random\" draws every episode's layout from its seed, and \
                     layout_seed = {} selects fixed layout {}: set one of the two",
                    self.layout_seed, self.layout_seed
                ),
            ));
        }
        if self.num_uavs >= 2 {
            // The start positions themselves (a circle of radius d/4), every pair at the
            // distance the simulator counts collisions with, not the chord formula: rounding
            // can put two starts just below d_safe where 2 r sin(π/U) is just above it.
            let starts = self.start_positions();
            let mut gap = f64::INFINITY;
            for (i, a) in starts.iter().enumerate() {
                for b in &starts[i + 1..] {
                    gap = gap.min(onboard::channel::horizontal_distance(a.0, a.1, b.0, b.1));
                }
            }
            if !(gap >= self.d_safe_m) {
                // One decimal unless it would print the gap as d_safe or more.
                let shown = if (gap * 10.0).round() / 10.0 < self.d_safe_m {
                    format!("{gap:.1}")
                } else {
                    format!("{gap}")
                };
                return Err(ScenarioError::new(
                    "num_uavs",
                    format!(
                        "{} UAVs start {shown} m apart on the circle of radius d/4, less than \
                         d_safe = {} m",
                        self.num_uavs, self.d_safe_m
                    ),
                ));
            }
        }
        let f = &self.faults;
        match (f.loss_uav, f.loss_slot) {
            (Some(u), Some(t)) => {
                if u >= self.num_uavs {
                    return Err(ScenarioError::new(
                        "faults.loss_uav",
                        format!("UAV {u} does not exist (U = {})", self.num_uavs),
                    ));
                }
                if t == 0 {
                    return Err(ScenarioError::new("faults.loss_slot", "slots count from 1"));
                }
            }
            (None, None) => {}
            (Some(_), None) => {
                return Err(ScenarioError::new(
                    "faults.loss_slot",
                    "must be set with faults.loss_uav",
                ))
            }
            (None, Some(_)) => {
                return Err(ScenarioError::new(
                    "faults.loss_uav",
                    "must be set with faults.loss_slot",
                ))
            }
        }
        for (name, v) in [
            ("faults.loss_hazard", f.loss_hazard),
            ("faults.report_p", f.report_p),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(ScenarioError::new(name, format!("{v}: must be in [0, 1]")));
            }
        }
        if !(f.gnss_sigma_m.is_finite() && f.gnss_sigma_m >= 0.0) {
            return Err(ScenarioError::new(
                "faults.gnss_sigma_m",
                format!("{}: must be a non-negative number", f.gnss_sigma_m),
            ));
        }
        if f.loss_timeout_slots == 0 {
            return Err(ScenarioError::new(
                "faults.loss_timeout_slots",
                "must be at least 1 (a report is one slot old when it arrives the slot before)",
            ));
        }
        let p = self.mask.gnss_risk;
        if !(p > 0.0 && p < 1.0) {
            return Err(ScenarioError::new(
                "mask.gnss_risk",
                format!("{p}: must be a probability in (0, 1), e.g. 1e-6"),
            ));
        }
        let c = &self.reward;
        for (name, v) in [
            ("reward.c_aoi", c.c_aoi),
            ("reward.c_th", c.c_th),
            ("reward.c_b", c.c_b),
            ("reward.c_coll", c.c_coll),
            ("reward.c_e", c.c_e),
            ("reward.c_succ_lp", c.c_succ_lp),
            ("reward.c_succ_sp", c.c_succ_sp),
            ("reward.c_aoi_lp", c.c_aoi_lp),
            ("reward.c_aoi_sp", c.c_aoi_sp),
        ] {
            non_negative(name, v)?;
        }
        self.onboard_params()
            .check()
            .map_err(|e| ScenarioError::new("onboard", e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Six UAVs in a 120 m area start on a circle of radius 30 m: the chord 2 r sin(π/6) is
    /// 30 m, but the rounded start positions are 29.999999999999993 m apart at the closest,
    /// so d_safe = 29.999999999999996 m is refused (the chord formula let it through, and every
    /// slot counted a collision); the pairs themselves decide.
    #[test]
    fn starts_are_checked_at_the_positions_the_simulator_flies() {
        let mut s = Scenario::default();
        for kv in [
            "U=6",
            "d=120",
            "d_safe_m=29.999999999999996",
            "neighbor_radius_m=1000",
        ] {
            s.set(kv).unwrap();
        }
        let starts = s.start_positions();
        let closest = (0..6)
            .flat_map(|i| (i + 1..6).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (a, b) = (starts[i], starts[j]);
                onboard::channel::horizontal_distance(a.0, a.1, b.0, b.1)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(closest < s.d_safe_m, "{closest}");
        let e = s.validate().unwrap_err();
        assert_eq!(e.field, "num_uavs");
        assert!(e.to_string().contains(&format!("{closest}")), "{e}");
        // 30 m exactly is no collision (strictly below d_safe is one): accepted.
        s.set("d_safe_m=29.99999999999999").unwrap();
        s.validate().unwrap();
    }

    #[test]
    fn validation_names_the_field() {
        let cases: [(&str, &str); 7] = [
            ("area_m=-5", "area_m"),
            ("K=0", "num_gts"),
            ("K=129", "num_gts"),
            ("tau_mini_s=0.003", "tau_mini_s"),
            ("intervals=[5, 2]", "intervals"),
            ("people.beta_lh=-1", "people.beta_lh"),
            ("eps_target=0", "eps_target"),
        ];
        for (set, field) in cases {
            let mut s = Scenario::default();
            s.set(set).unwrap();
            assert_eq!(s.validate().unwrap_err().field, field, "{set}");
        }
        let s = Scenario {
            area_m: f64::NAN,
            ..Scenario::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "area_m");
    }
}
