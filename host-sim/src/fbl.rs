//! Finite-blocklength (FBL) transmission: the rate `eq:rate`, the bits of an LP segment, and the
//! SP transmission time `eq:tau_required` (paper Sections II-A, III-B, III-C).
//!
//! Units: bandwidth W in Hz, times in seconds, blocklength n in channel uses, sizes in bits,
//! SINR γ linear.

use std::f64::consts::LOG2_E;

/// Q⁻¹(ε), the inverse of the Gaussian tail Q(x) = ½ erfc(x/√2), for ε ∈ (0, 1).
///
/// Acklam's rational approximation of the normal quantile (relative error < 1.2e-9), refined
/// by one Halley step on Q(x) − ε with `libm::erfc`, which brings it to full double precision.
/// Computed, not hard-coded (SPEC §2): Q⁻¹(1e-5) ≈ 4.264891.
pub fn q_inv(eps: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    if !(eps > 0.0 && eps < 1.0) {
        return f64::NAN;
    }
    // Φ⁻¹(p) for p = 1 − ε, computed from the tail that is numerically accurate.
    let p = 1.0 - eps;
    let p_low = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    let mut x = if eps < p_low {
        -tail((-2.0 * eps.ln()).sqrt())
    } else if p < p_low {
        tail((-2.0 * p.ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    };
    // Halley step on f(x) = Q(x) − ε, with Q'(x) = −φ(x).
    let e = 0.5 * libm::erfc(x / std::f64::consts::SQRT_2) - eps;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (x * x / 2.0).exp();
    x += u / (1.0 + x * u / 2.0);
    x
}

/// Channel dispersion V = 1 − (1 + γ)⁻².
#[inline]
pub fn dispersion(gamma: f64) -> f64 {
    1.0 - 1.0 / ((1.0 + gamma) * (1.0 + gamma))
}

/// FBL rate `eq:rate`: R = W (log₂(1+γ) − √(V/n) Q⁻¹(ε) log₂e), bit/s, for blocklength `n`.
/// `q_inv_eps` is Q⁻¹(ε^tar). Negative values are returned as they are.
#[inline]
pub fn rate_bps(gamma: f64, n: f64, bandwidth_hz: f64, q_inv_eps: f64) -> f64 {
    bandwidth_hz * ((1.0 + gamma).log2() - (dispersion(gamma) / n).sqrt() * q_inv_eps * LOG2_E)
}

/// The two terms of the FBL rate that depend on γ alone: C = log₂(1+γ) and V(γ)
/// ([`dispersion`]). A link whose SINR stays the same over a slot computes them once
/// ([`Capacity::memo`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capacity {
    /// The SINR they are for.
    pub gamma: f64,
    /// log₂(1+γ).
    pub c: f64,
    /// V(γ).
    pub v: f64,
}

impl Capacity {
    /// The terms for `gamma`.
    #[inline]
    pub fn of(gamma: f64) -> Self {
        Capacity {
            gamma,
            c: (1.0 + gamma).log2(),
            v: dispersion(gamma),
        }
    }

    /// The terms for `gamma`, reusing `self` when it is for the same γ (bit for bit: the
    /// terms are a function of γ alone, so the result is [`Capacity::of`]`(gamma)`).
    #[inline]
    pub fn memo(&mut self, gamma: f64) -> Self {
        if self.gamma.to_bits() != gamma.to_bits() {
            *self = Capacity::of(gamma);
        }
        *self
    }
}

/// Bits an LP segment of duration `tau_seg_s` carries (`eq:SentBits` term R·τ_seg):
/// n = W τ_seg, bits = n log₂(1+γ) − √(nV) Q⁻¹(ε) log₂e, and 0 where that is negative.
#[inline]
pub fn segment_bits(gamma: f64, tau_seg_s: f64, bandwidth_hz: f64, q_inv_eps: f64) -> f64 {
    segment_bits_at(&Capacity::of(gamma), tau_seg_s, bandwidth_hz, q_inv_eps)
}

/// [`segment_bits`] with the γ terms given.
#[inline]
pub fn segment_bits_at(cap: &Capacity, tau_seg_s: f64, bandwidth_hz: f64, q_inv_eps: f64) -> f64 {
    let n = bandwidth_hz * tau_seg_s;
    if !(n > 0.0 && cap.gamma > 0.0) {
        return 0.0;
    }
    let bits = n * cap.c - (n * cap.v).sqrt() * q_inv_eps * LOG2_E;
    bits.max(0.0)
}

/// Time an SP of `bits` needs at SINR γ (`eq:tau_required`), s: the root τ of
/// W τ log₂(1+γ) − √(W τ V) Q⁻¹ log₂e = D, i.e.
/// τ = ((√(WV) Q⁻¹ log₂e + √(WV (Q⁻¹ log₂e)² + 4 W log₂(1+γ) D)) / (2 W log₂(1+γ)))².
/// Infinite where γ ≤ 0.
pub fn sp_time_s(gamma: f64, bits: f64, bandwidth_hz: f64, q_inv_eps: f64) -> f64 {
    sp_time_at(&Capacity::of(gamma), bits, bandwidth_hz, q_inv_eps)
}

/// [`sp_time_s`] with the γ terms given.
pub fn sp_time_at(cap: &Capacity, bits: f64, bandwidth_hz: f64, q_inv_eps: f64) -> f64 {
    let c = cap.c;
    if !(c > 0.0) {
        return f64::INFINITY;
    }
    let w = bandwidth_hz;
    let v = cap.v;
    let qe = q_inv_eps * LOG2_E;
    let num = (w * v).sqrt() * qe + (w * v * qe * qe + 4.0 * w * c * bits).sqrt();
    let x = num / (2.0 * w * c);
    x * x
}

/// Mini-slots an SP occupies, L^req = ⌈τ^req / τ_mini⌉ (paper Section III-B), saturating at
/// `u32::MAX` for an SP that can never be sent.
pub fn sp_minislots(tau_req_s: f64, tau_mini_s: f64) -> u32 {
    let l = (tau_req_s / tau_mini_s).ceil();
    if l.is_finite() && l < f64::from(u32::MAX) {
        (l as u32).max(1)
    } else {
        u32::MAX
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(got: f64, want: f64, tol: f64) {
        assert!((got - want).abs() <= tol, "got {got}, want {want} ± {tol}");
    }

    #[test]
    fn q_inverse_hand_values() {
        check(q_inv(1e-5), 4.264_890_793_9, 1e-9);
        check(q_inv(0.5), 0.0, 1e-15);
        check(q_inv(0.158_655_253_931_457), 1.0, 1e-12);
        check(q_inv(1e-9), 5.997_807_019_6, 1e-8);
        check(q_inv(0.9), -1.281_551_565_5, 1e-9);
        for eps in [1e-12, 1e-7, 1e-3, 0.03, 0.2] {
            let x = q_inv(eps);
            check(
                0.5 * libm::erfc(x / std::f64::consts::SQRT_2) / eps,
                1.0,
                1e-12,
            );
        }
        assert!(q_inv(0.0).is_nan());
    }

    #[test]
    fn sp_of_500_bits_at_10_db() {
        // Issue #2: ≈ 0.1675 ms at W = 1 MHz, ε = 1e-5.
        let t = sp_time_s(10.0, 500.0, 1e6, q_inv(1e-5));
        check(t * 1e3, 0.1675, 5e-5);
        assert_eq!(sp_minislots(t, 0.005), 1);
        // The root satisfies the FBL equation it solves.
        check(segment_bits(10.0, t, 1e6, q_inv(1e-5)), 500.0, 1e-6);
    }

    #[test]
    fn rate_and_segment_bits_agree() {
        let q = q_inv(1e-5);
        let (g, tau) = (3.162_277_66, 0.05);
        let n = 1e6 * tau;
        check(
            segment_bits(g, tau, 1e6, q),
            rate_bps(g, n, 1e6, q) * tau,
            1e-6,
        );
        // Hand value: n = 5e4, C = log2(4.16228) = 2.057373, V = 1 − 1/17.3246 = 0.942278,
        // bits = 5e4·2.057370 − √(5e4·0.942279)·4.264891·1.442695 = 102868.7 − 1335.5 = 101533.1.
        check(segment_bits(g, tau, 1e6, q), 101_533.12, 0.05);
        assert_eq!(segment_bits(0.01, 1e-6, 1e6, q), 0.0);
    }
}
