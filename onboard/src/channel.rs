//! The air-to-ground channel of the paper (Section II-A), written once for `f32` and `f64`.
//!
//! Units: distances in metres, frequencies in hertz, powers in watts, losses in dB.

use crate::real::{exp10_f32_each, expf_each, Real};

/// Speed of light in vacuum, m/s.
pub const SPEED_OF_LIGHT: f64 = 299_792_458.0;

/// Parameters of the probabilistic LoS/NLoS channel (paper Table I).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Channel<F> {
    /// Environment constant a_s of the LoS probability (11.95).
    pub a_s: F,
    /// Environment constant b_s of the LoS probability (0.14).
    pub b_s: F,
    /// Additional LoS loss ξ_LoS, dB (3).
    pub xi_los_db: F,
    /// Additional NLoS loss ξ_NLoS, dB (23).
    pub xi_nlos_db: F,
    /// Carrier frequency f_c, Hz (2e9).
    pub carrier_hz: F,
    /// Height of the UAV minus height of the GT, H − z_k, m (50).
    pub height_diff_m: F,
    /// UAV transmit power P_u, W (20 dBm = 0.1 W).
    pub tx_power_w: F,
    /// Noise power σ², W (−104 dBm).
    pub noise_w: F,
}

impl<F: Real> Channel<F> {
    /// The channel of the paper's Table I: a_s = 11.95, b_s = 0.14, ξ_LoS = 3 dB,
    /// ξ_NLoS = 23 dB, f_c = 2 GHz, H − z_k = 50 m, P_u = 20 dBm, σ² = −104 dBm.
    pub fn paper() -> Self {
        let f = F::from_f64;
        Channel {
            a_s: f(11.95),
            b_s: f(0.14),
            xi_los_db: f(3.0),
            xi_nlos_db: f(23.0),
            carrier_hz: f(2e9),
            height_diff_m: f(50.0),
            tx_power_w: f(0.1),
            noise_w: db_to_linear(f(-134.0)),
        }
    }

    /// Elevation angle θ_{u,k} = arctan((H − z_k)/r_{u,k}) in **degrees** (the a_s, b_s pair
    /// is fitted in degrees), for horizontal distance `r_m`.
    #[inline]
    pub fn elevation_deg(&self, r_m: F) -> F {
        let rad_to_deg = F::from_f64(180.0 / core::f64::consts::PI);
        self.height_diff_m.atan2(r_m) * rad_to_deg
    }

    /// LoS probability p^LoS_{u,k} = 1 / (1 + a_s exp(−b_s (θ − a_s))) (paper Section II-A).
    #[inline]
    pub fn los_probability(&self, r_m: F) -> F {
        let theta = self.elevation_deg(r_m);
        let one = F::from_f64(1.0);
        one / (one + self.a_s * (-(self.b_s * (theta - self.a_s))).exp())
    }

    /// Mean path loss L̄_{u,k} = p^LoS L^LoS + (1 − p^LoS) L^NLoS, dB, where
    /// L^j = 20 log10(4π f_c d / c) + ξ_j and d = √(r² + (H − z_k)²).
    #[inline]
    pub fn mean_path_loss_db(&self, r_m: F) -> F {
        let d = (r_m * r_m + self.height_diff_m * self.height_diff_m).sqrt();
        let four_pi_over_c = F::from_f64(4.0 * core::f64::consts::PI / SPEED_OF_LIGHT);
        let fspl = F::from_f64(20.0) * (four_pi_over_c * self.carrier_hz * d).log10();
        let p = self.los_probability(r_m);
        fspl + p * self.xi_los_db + (F::from_f64(1.0) - p) * self.xi_nlos_db
    }

    /// Power gain G_{u,k} = 10^(−L̄_{u,k}/10) (linear).
    ///
    /// Evaluated as (c / (4π f_c d))² · 10^(−(p ξ_LoS + (1 − p) ξ_NLoS)/10), the same number
    /// with one `exp10` instead of a `log10` and an `exp10` (this runs U²K times a slot).
    #[inline]
    pub fn gain(&self, r_m: F) -> F {
        let d2 = r_m * r_m + self.height_diff_m * self.height_diff_m;
        let c_over_4pif =
            F::from_f64(SPEED_OF_LIGHT / (4.0 * core::f64::consts::PI)) / self.carrier_hz;
        let p = self.los_probability(r_m);
        let excess_db = p * self.xi_los_db + (F::from_f64(1.0) - p) * self.xi_nlos_db;
        c_over_4pif * c_over_4pif / d2 * (-excess_db / F::from_f64(10.0)).exp10()
    }

    /// Received power P_u G_{u,k}, W, from a UAV at horizontal distance `r_m`.
    #[inline]
    pub fn received_w(&self, r_m: F) -> F {
        self.tx_power_w * self.gain(r_m)
    }

    /// SINR γ_{u,k} = P_u G_{u,k} / (σ² + I_{u,k}) for a signal and interference in watts.
    #[inline]
    pub fn sinr(&self, signal_w: F, interference_w: F) -> F {
        signal_w / (self.noise_w + interference_w)
    }
}

impl Channel<f32> {
    /// [`Channel::received_w`] of every lane, the same bits: the same operations in the same
    /// order, with the two exponentials of each lane through [`expf_each`] and
    /// [`exp10_f32_each`] (libm's bits, vectorizable); the elevation's `atan2f` stays scalar.
    /// The simulator's per-slot power table runs through it.
    #[inline]
    pub fn received_w_each<const N: usize>(&self, r_m: [f32; N]) -> [f32; N] {
        let rad_to_deg = f32::from_f64(180.0 / core::f64::consts::PI);
        let mut t = [0.0f32; N];
        for (t, &r) in t.iter_mut().zip(&r_m) {
            let theta = Real::atan2(self.height_diff_m, r) * rad_to_deg;
            *t = -(self.b_s * (theta - self.a_s));
        }
        let e = expf_each(t);
        let mut u = [0.0f32; N];
        for (u, &e) in u.iter_mut().zip(&e) {
            let p = 1.0 / (1.0 + self.a_s * e);
            let excess_db = p * self.xi_los_db + (1.0 - p) * self.xi_nlos_db;
            *u = -excess_db / 10.0;
        }
        let g = exp10_f32_each(u);
        let c_over_4pif =
            f32::from_f64(SPEED_OF_LIGHT / (4.0 * core::f64::consts::PI)) / self.carrier_hz;
        let mut out = [0.0f32; N];
        for ((o, &r), &g) in out.iter_mut().zip(&r_m).zip(&g) {
            let d2 = r * r + self.height_diff_m * self.height_diff_m;
            *o = self.tx_power_w * (c_over_4pif * c_over_4pif / d2 * g);
        }
        out
    }
}

/// Horizontal distance between two points of the plane, m.
#[inline]
pub fn horizontal_distance<F: Real>(ax: F, ay: F, bx: F, by: F) -> F {
    let dx = ax - bx;
    let dy = ay - by;
    (dx * dx + dy * dy).sqrt()
}

/// Converts decibels to a linear ratio.
#[inline]
pub fn db_to_linear<F: Real>(db: F) -> F {
    (db / F::from_f64(10.0)).exp10()
}

/// Converts a linear ratio to decibels.
#[inline]
pub fn linear_to_db<F: Real>(x: F) -> F {
    F::from_f64(10.0) * x.log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Channel<f64> {
        Channel::paper()
    }

    fn check(got: f64, want: f64, tol: f64) {
        assert!((got - want).abs() <= tol, "got {got}, want {want} ± {tol}");
    }

    #[test]
    fn elevation_is_in_degrees() {
        let ch = paper();
        check(ch.elevation_deg(0.0), 90.0, 1e-12);
        check(ch.elevation_deg(50.0), 45.0, 1e-12);
    }

    /// The lane version is the scalar one bit for bit, from 0 m (straight below) past the
    /// diagonal of the largest area, and on odd values (negative, infinite, NaN).
    #[test]
    fn received_w_each_is_received_w() {
        let c = Channel::<f32>::paper();
        let mut r = 0.0f32;
        while r < 3000.0 {
            let lanes: [f32; 8] = core::array::from_fn(|i| r + i as f32 * 0.37);
            for (got, &x) in c.received_w_each(lanes).iter().zip(&lanes) {
                assert_eq!(got.to_bits(), c.received_w(x).to_bits(), "{x}");
            }
            r += 2.96;
        }
        let odd = [-1.0f32, f32::INFINITY, f32::NAN, 1e-30];
        for (got, &x) in c.received_w_each(odd).iter().zip(&odd) {
            let want = c.received_w(x);
            assert!(got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()));
        }
    }

    #[test]
    fn los_probability_hand_values() {
        let ch = paper();
        // θ = 45°: 1/(1 + 11.95·e^{−0.14·33.05}) = 1/(1 + 11.95·0.0097898) = 0.895320
        check(
            ch.los_probability(50.0),
            1.0 / (1.0 + 11.95 * (-0.14f64 * 33.05).exp()),
            1e-12,
        );
        check(ch.los_probability(50.0), 0.895_320, 1e-6);
    }

    #[test]
    fn path_loss_hand_value_directly_below() {
        let ch = paper();
        // r = 0: d = 50 m, FSPL = 20 log10(4π·2e9·50/c) = 72.4478 dB; p_LoS = 0.99979...
        let fspl = 20.0 * (4.0 * core::f64::consts::PI * 2e9 * 50.0 / SPEED_OF_LIGHT).log10();
        check(fspl, 72.4478, 1e-3);
        let p = 1.0 / (1.0 + 11.95 * (-0.14f64 * (90.0 - 11.95)).exp());
        check(
            ch.mean_path_loss_db(0.0),
            fspl + 3.0 * p + 23.0 * (1.0 - p),
            1e-9,
        );
    }

    #[test]
    fn gain_is_the_mean_path_loss() {
        let ch = paper();
        for r in [0.0, 3.0, 70.0, 400.0, 1000.0, 2500.0] {
            let want = 10f64.powf(-ch.mean_path_loss_db(r) / 10.0);
            check(ch.gain(r) / want, 1.0, 1e-12);
        }
    }

    #[test]
    fn f32_and_f64_agree() {
        let d = paper();
        let s = Channel::<f32>::paper();
        for r in [0.0, 1.0, 10.0, 100.0, 500.0, 1000.0, 2828.0] {
            check(
                s.mean_path_loss_db(r as f32) as f64,
                d.mean_path_loss_db(r),
                1e-3,
            );
        }
    }
}
