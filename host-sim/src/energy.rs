//! Rotary-wing propulsion power and the total power of a UAV (paper Section II-B, after Zeng
//! et al.), used by `eq:energy_update`: E_u(t+1) = E_u(t) − P^total_u(t)·τ.
//!
//! Units: speeds in m/s, powers in W.

use crate::scenario::Scenario;

/// Propulsion power of a rotary-wing UAV at speed `v`:
/// P^prop(v) = ½ d₀ ρ S A v³ + P₀ (1 + 3v²/U_tip²) + P_i (√(1 + v⁴/(4v₀⁴)) − v²/(2v₀²))^½.
pub fn propulsion_power_w(s: &Scenario, v: f64) -> f64 {
    let v2 = v * v;
    let v0sq = s.v0_mps * s.v0_mps;
    let parasite = 0.5 * s.d0 * s.air_density * s.rotor_solidity * s.rotor_area_m2 * v2 * v;
    let blade = s.p0_w * (1.0 + 3.0 * v2 / (s.u_tip_mps * s.u_tip_mps));
    let induced_arg = (1.0 + v2 * v2 / (4.0 * v0sq * v0sq)).sqrt() - v2 / (2.0 * v0sq);
    // The argument is positive in exact arithmetic; clamp the rounding residue at high speed.
    let induced = s.pi_w * induced_arg.max(0.0).sqrt();
    parasite + blade + induced
}

/// Total power P^total = P^prop + P_cir + (Σ_k α_{u,k}) P_u / η, with `transmitting` the
/// indicator that the UAV has a scheduled GT this slot.
pub fn total_power_w(s: &Scenario, v: f64, transmitting: bool) -> f64 {
    let tx = if transmitting {
        s.tx_power_w() / s.pa_efficiency
    } else {
        0.0
    };
    propulsion_power_w(s, v) + s.p_cir_w + tx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_power_is_p0_plus_pi() {
        let s = Scenario::default();
        assert!((propulsion_power_w(&s, 0.0) - 168.49).abs() < 1e-12);
        // Hover, transmitting: + 0.2 W circuit + 0.1 W / 0.5.
        assert!((total_power_w(&s, 0.0, true) - 168.89).abs() < 1e-12);
        assert!((total_power_w(&s, 0.0, false) - 168.69).abs() < 1e-12);
    }

    #[test]
    fn power_at_v_max_hand_value() {
        let s = Scenario::default();
        // v = 20: parasite ½·0.6·1.225·0.05·0.503·8000 = 73.941; blade 79.86·(1 + 1200/14400)
        // = 86.515; induced 88.63·(√(1 + 160000/(4·263.766)) − 400/32.4818)^½ = 17.844.
        let v0 = 4.03f64;
        let induced = 88.63
            * ((1.0 + 160_000.0 / (4.0 * v0.powi(4))).sqrt() - 400.0 / (2.0 * v0 * v0)).sqrt();
        let want =
            0.5 * 0.6 * 1.225 * 0.05 * 0.503 * 8000.0 + 79.86 * (1.0 + 1200.0 / 14400.0) + induced;
        assert!((propulsion_power_w(&s, 20.0) - want).abs() < 1e-9);
        assert!((propulsion_power_w(&s, 20.0) - 178.300).abs() < 1e-3);
    }
}
