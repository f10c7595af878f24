//! The float abstraction that lets one formula serve two precisions.
//!
//! The flight controller computes in `f32` (the Cortex-M4F FPU is single precision); the
//! simulator computes the realized physics in `f64`. [`Real`] names the handful of operations
//! the channel model needs, implemented with `libm` for both, so each paper equation is written
//! once (in [`crate::channel`]) and instantiated twice. `libm` is used rather than `micromath`
//! because the channel model needs `atan2`, `exp` and `log10` to full precision (the mask
//! decision compares an SINR with a 5 dB threshold); `libm` is a port of musl's correctly
//! rounded-or-nearly routines (≤ 1 ulp), `micromath` trades accuracy (~1e-3) for speed.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// A real number type with the operations the paper's equations use.
pub trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Converts from `f64` (rounding for `f32`).
    fn from_f64(v: f64) -> Self;
    /// Converts to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// e^self.
    fn exp(self) -> Self;
    /// log10(self).
    fn log10(self) -> Self;
    /// 10^self.
    fn exp10(self) -> Self;
    /// Four-quadrant arctangent of self / x, in radians.
    fn atan2(self, x: Self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Whether the value is neither NaN nor infinite.
    fn is_finite(self) -> bool;
}

macro_rules! impl_real {
    ($t:ty, $sqrt:path, $exp:path, $log10:path, $exp10:path, $atan2:path, $fabs:path) => {
        impl Real for $t {
            #[inline]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline]
            fn log10(self) -> Self {
                $log10(self)
            }
            #[inline]
            fn exp10(self) -> Self {
                $exp10(self)
            }
            #[inline]
            fn atan2(self, x: Self) -> Self {
                $atan2(self, x)
            }
            #[inline]
            fn abs(self) -> Self {
                $fabs(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
        }
    };
}

/// √x in f32 by Newton–Raphson from a bit-level first guess (three steps, relative error
/// below 2e-7), with IEEE special cases. `libm::sqrtf` is a bit-by-bit software routine on
/// targets without a stable hardware-sqrt path (Cortex-M4F among them); this uses only basic
/// FPU operations, so it is fast there and gives the same bits on every IEEE platform.
#[inline]
pub fn sqrt_f32(x: f32) -> f32 {
    // Positive, normal and finite (nearly every call): straight to the iteration, with none of
    // the special cases' tests and no scale (× 1 is exact, so the bits are those the special
    // path would give).
    if is_positive_normal(x) {
        return newton_sqrt(x);
    }
    sqrt_special(x)
}

/// `(f32::MIN_POSITIVE..f32::INFINITY).contains(&x)` on the bits: sign clear and an exponent
/// field in 1..=254 (one integer compare; two float compares on Cortex-M4F take six
/// instructions).
#[inline]
fn is_positive_normal(x: f32) -> bool {
    x.to_bits().wrapping_sub(0x0080_0000) < 0x7f00_0000
}

/// [`sqrt_f32`] of every lane, the same bits, written so that the compiler can vectorize the
/// iteration over the lanes (the lanes outside the fast path are redone after, one by one).
#[inline]
pub fn sqrt_f32_each<const N: usize>(x: [f32; N]) -> [f32; N] {
    let mut y = [0.0f32; N];
    for (y, &x) in y.iter_mut().zip(&x) {
        *y = newton_sqrt(x);
    }
    for (y, &x) in y.iter_mut().zip(&x) {
        if !is_positive_normal(x) {
            *y = sqrt_special(x);
        }
    }
    y
}

/// [`sqrt_f32`] for zero, subnormals, infinities, negative numbers and NaN (out of line: rare,
/// and inlined it would copy the iteration into every caller).
#[cold]
#[inline(never)]
fn sqrt_special(x: f32) -> f32 {
    if !(x > 0.0) || x == f32::INFINITY {
        // 0 → 0, −0 → −0, ∞ → ∞, negative and NaN → NaN.
        return if x == 0.0 || x == f32::INFINITY {
            x
        } else {
            f32::NAN
        };
    }
    // Subnormals: scale into the normal range first.
    let (x, scale) = if x < f32::MIN_POSITIVE {
        (x * 16_777_216.0, 1.0 / 4096.0)
    } else {
        (x, 1.0)
    };
    newton_sqrt(x) * scale
}

/// Three Newton–Raphson steps from the bit-level first guess, for a positive normal x.
#[inline]
fn newton_sqrt(x: f32) -> f32 {
    let mut y = f32::from_bits(0x1FBD_1DF5 + (x.to_bits() >> 1));
    y = 0.5 * (y + x / y);
    y = 0.5 * (y + x / y);
    0.5 * (y + x / y)
}

/// 10^x in f32 as e^(x ln 10). `libm::exp10f` computes in f64, which the Cortex-M4F FPU
/// cannot do in hardware; the relative error here is about |x ln 10| · 2⁻²⁴ (≤ 4e-6 for the
/// path-loss exponents of the channel model).
#[inline]
pub fn exp10_f32(x: f32) -> f32 {
    expf_f32(x * core::f32::consts::LN_10)
}

/// `libm::expf`, the same bits: for 2⁻¹⁴ < |x| < 80 libm's algorithm inline (`expf_fast`,
/// with its `scalbnf` as one exact multiply), any other input through `libm::expf` itself. On
/// Cortex-M4F this saves libm's range tests and the call to `scalbnf` (tested against libm).
#[inline]
pub fn expf_f32(x: f32) -> f32 {
    if in_expf_fast_range(x) {
        expf_fast(x)
    } else {
        libm::expf(x)
    }
}

/// Whether [`expf_fast`] gives libm's bits for `x`: 2⁻¹⁴ < |x| < 80 (NaN is outside).
#[inline]
fn in_expf_fast_range(x: f32) -> bool {
    let hx = x.to_bits() & 0x7fff_ffff;
    hx > 0x3900_0000 && hx < 0x42a0_0000
}

/// libm's `expf` (FreeBSD's `e_expf.c`: k = round(x/ln 2), x − k ln 2 in two parts, a
/// degree-2 rational correction, y · 2^k) for 2⁻¹⁴ < |x| < 80, where its three
/// argument-reduction branches are the one formula with k = 0, k = ±1 and k = ⌊x/ln 2 ± ½⌉
/// and y · 2^k is a normal number, so libm's `scalbnf` is one exact multiply. Outside that
/// range the result is meaningless, for the callers to replace.
#[inline]
fn expf_fast(x: f32) -> f32 {
    // libm's constants, by their bit patterns: ln 2 in two parts, 1/ln 2, the polynomial.
    const LN2_HI: f32 = f32::from_bits(0x3f31_7200);
    const LN2_LO: f32 = f32::from_bits(0x35bf_be8e);
    const INV_LN2: f32 = f32::from_bits(0x3fb8_aa3b);
    const P1: f32 = f32::from_bits(0x3e2a_aa8f);
    const P2: f32 = f32::from_bits(0xbb35_5215);
    let hx = x.to_bits() & 0x7fff_ffff;
    let negative = x.to_bits() >> 31 != 0;
    let half = if negative { -0.5f32 } else { 0.5 };
    let k = if hx > 0x3f85_1592 {
        (INV_LN2 * x + half) as i32
    } else if hx > 0x3eb1_7218 {
        if negative {
            -1
        } else {
            1
        }
    } else {
        0
    };
    let kf = k as f32;
    let hi = x - kf * LN2_HI;
    let lo = kf * LN2_LO;
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * P2);
    let e = 1.0 + (r * c / (2.0 - c) - lo + hi);
    // Wrapping: outside the fast range k can leave the exponent field (garbage, replaced).
    e * f32::from_bits((0x7f_i32.wrapping_add(k) as u32) << 23)
}

/// `libm::atan2f(y, x)`, the same bits: for x and y both positive and finite (normal or
/// subnormal) with y/x below libm's 2²⁶ cut-off, libm's own answer is `atanf(y / x)` (its
/// special cases and the quadrant corrections do not apply), which this calls directly; any
/// other pair goes through `libm::atan2f`. The channel's elevation angle, atan2(H − z, r), is
/// nearly always such a pair (tested against libm).
#[inline]
pub fn atan2_f32(y: f32, x: f32) -> f32 {
    let (ix, iy) = (x.to_bits(), y.to_bits());
    // Sign bits clear, not zero, below the infinity/NaN patterns; ix + 26·2²³ cannot
    // overflow for ix < 0x7f80_0000.
    if ix.wrapping_sub(1) < 0x7f7f_ffff && iy.wrapping_sub(1) < 0x7f7f_ffff && iy <= ix + (26 << 23)
    {
        libm::atanf(y / x)
    } else {
        libm::atan2f(y, x)
    }
}

/// `libm::expf` of every lane, the same bits ([`expf_f32`] lane by lane), written so that the
/// compiler can vectorize it: every lane through `expf_fast`, whose three argument-reduction
/// branches become selects, then the lanes outside its range (tiny, large, infinite or NaN)
/// redone by `libm::expf` itself (tested against libm).
#[inline]
pub fn expf_each<const N: usize>(x: [f32; N]) -> [f32; N] {
    let mut y = [0.0f32; N];
    for (y, &x) in y.iter_mut().zip(&x) {
        *y = expf_fast(x);
    }
    for (y, &x) in y.iter_mut().zip(&x) {
        if !in_expf_fast_range(x) {
            *y = libm::expf(x);
        }
    }
    y
}

/// [`exp10_f32`] of every lane, the same bits ([`expf_each`] of x ln 10).
#[inline]
pub fn exp10_f32_each<const N: usize>(x: [f32; N]) -> [f32; N] {
    expf_each(x.map(|v| v * core::f32::consts::LN_10))
}

impl_real!(
    f32,
    sqrt_f32,
    expf_f32,
    libm::log10f,
    exp10_f32,
    atan2_f32,
    libm::fabsf
);
impl_real!(
    f64,
    libm::sqrt,
    libm::exp,
    libm::log10,
    libm::exp10,
    libm::atan2,
    libm::fabs
);

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::test_rng::xorshift;

    /// Equal bits, or both NaN (libm and these routines may return NaNs of other payloads).
    fn same_bits(a: f32, b: f32) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Every class boundary of f32 (both zeros, both sides of the subnormal/normal edge, the
    /// smallest subnormal, the largest finite, both infinities, NaNs of both signs, negative
    /// numbers), then `n` bit patterns of every sign, exponent and payload from `seed`.
    fn class_edges_and_patterns(seed: u32, n: usize) -> std::vec::Vec<f32> {
        let mut xs = std::vec![
            0.0f32,
            -0.0,
            f32::MIN_POSITIVE,
            f32::from_bits(f32::MIN_POSITIVE.to_bits() - 1),
            f32::from_bits(f32::MIN_POSITIVE.to_bits() + 1),
            f32::from_bits(1),
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            -1.0,
            -f32::MIN_POSITIVE,
        ];
        let mut next = xorshift(seed);
        xs.extend((0..n).map(|_| f32::from_bits(next())));
        xs
    }

    #[test]
    fn sqrt_f32_is_accurate_and_handles_special_values() {
        let mut x = 1e-38f32;
        while x < 1e38 {
            let got = f64::from(sqrt_f32(x));
            let want = f64::from(x).sqrt();
            assert!(
                (got / want - 1.0).abs() < 2e-7,
                "sqrt({x}) = {got}, want {want}"
            );
            x *= 1.37;
        }
        assert_eq!(sqrt_f32(4.0), 2.0);
        assert_eq!(sqrt_f32(0.0), 0.0);
        assert_eq!(sqrt_f32(f32::INFINITY), f32::INFINITY);
        assert!(sqrt_f32(-1.0).is_nan() && sqrt_f32(f32::NAN).is_nan());
        let tiny = f32::from_bits(1);
        assert!((f64::from(sqrt_f32(tiny)) / f64::from(tiny).sqrt() - 1.0).abs() < 2e-7);
    }

    /// The bit test is the range test on the class boundaries and on random patterns.
    #[test]
    fn is_positive_normal_is_the_range_test() {
        for x in class_edges_and_patterns(0x2545_F491, 1_000_000) {
            let want = (f32::MIN_POSITIVE..f32::INFINITY).contains(&x);
            assert_eq!(is_positive_normal(x), want, "{x:e} ({:#x})", x.to_bits());
        }
    }

    /// The former formulation: one path with the special cases tested first and the scale
    /// applied to every result.
    fn sqrt_f32_one_path(x: f32) -> f32 {
        if !(x > 0.0) || x == f32::INFINITY {
            return if x == 0.0 || x == f32::INFINITY {
                x
            } else {
                f32::NAN
            };
        }
        let (x, scale) = if x < f32::MIN_POSITIVE {
            (x * 16_777_216.0, 1.0 / 4096.0)
        } else {
            (x, 1.0)
        };
        let mut y = f32::from_bits(0x1FBD_1DF5 + (x.to_bits() >> 1));
        y = 0.5 * (y + x / y);
        y = 0.5 * (y + x / y);
        y = 0.5 * (y + x / y);
        y * scale
    }

    /// The fast path gives the bits of the one-path formulation: on the class boundaries and
    /// on 4 million bit patterns of every sign, exponent and payload.
    #[test]
    fn sqrt_f32_fast_path_is_bit_identical() {
        for x in class_edges_and_patterns(0x9E37_79B9, 4_000_000) {
            let (got, want) = (sqrt_f32(x), sqrt_f32_one_path(x));
            assert!(same_bits(got, want), "sqrt({x:e}): {got:e} vs {want:e}");
        }
    }

    /// The lane version and the scalar one are libm's `expf` bit for bit: on every 61st f32 of
    /// the fast range of both signs (about 35 million values, the boundaries of each branch among them), on
    /// the edges of the fast range and the special values, and on random bit patterns.
    #[test]
    fn expf_each_is_libm_expf() {
        let check = |x: [f32; 8]| {
            for (got, &x) in expf_each(x).iter().zip(&x) {
                let want = libm::expf(x);
                let scalar = expf_f32(x);
                assert!(same_bits(*got, want), "{x:e}: {got:e} vs {want:e}");
                assert!(
                    same_bits(scalar, want),
                    "scalar {x:e}: {scalar:e} vs {want:e}"
                );
            }
        };
        for sign in [0u32, 0x8000_0000] {
            let mut lanes = [0.0f32; 8];
            let mut n = 0;
            let mut bits = 0x3900_0000u32;
            while bits < 0x42a0_0000 {
                lanes[n] = f32::from_bits(bits | sign);
                n += 1;
                if n == 8 {
                    check(lanes);
                    n = 0;
                }
                bits += 61;
            }
        }
        let mut edges = std::vec::Vec::new();
        for b in [
            0x3900_0000u32,
            0x3eb1_7218,
            0x3f85_1592,
            0x42a0_0000,
            0x42ae_ac50,
            0x42b1_7218,
            0x42cf_f1b5,
            0x7f80_0000,
            0x7fc0_0000,
            0,
        ] {
            for d in 0..5u32 {
                for sign in [0u32, 0x8000_0000] {
                    edges.push(f32::from_bits(b.wrapping_add(d).wrapping_sub(2) | sign));
                }
            }
        }
        for c in edges.chunks(8) {
            let mut lanes = [1.0f32; 8];
            lanes[..c.len()].copy_from_slice(c);
            check(lanes);
        }
        let mut next = xorshift(0x9E37_79B9);
        for _ in 0..100_000 {
            check(core::array::from_fn(|_| f32::from_bits(next())));
        }
        let x = [-5.3f32, -0.69, 1.0, 0.0];
        for (got, &x) in exp10_f32_each(x).iter().zip(&x) {
            assert_eq!(got.to_bits(), exp10_f32(x).to_bits());
        }
    }

    /// `atan2_f32` is libm's `atan2f` bit for bit: on every 97th positive finite x against
    /// the channel's y = 50 (the elevation angle), on pairs around the 2²⁶ cut-off, on every
    /// sign, zero, subnormal, infinite and NaN combination, and on 2 million random pairs.
    #[test]
    fn atan2_f32_is_libm_atan2f() {
        let check = |y: f32, x: f32| {
            let (got, want) = (atan2_f32(y, x), libm::atan2f(y, x));
            assert!(
                same_bits(got, want),
                "atan2({y:e}, {x:e}): {got:e} vs {want:e}"
            );
        };
        let mut bits = 0u32;
        while bits < 0x7f80_0000 {
            check(50.0, f32::from_bits(bits));
            bits += 97;
        }
        let odd = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            f32::from_bits(1),
            f32::MIN_POSITIVE,
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            50.0,
            -3.5,
        ];
        for &y in &odd {
            for &x in &odd {
                check(y, x);
            }
        }
        for x in [1.0f32, 3.0e-5, 7.0e12, f32::from_bits(5)] {
            let cut = x.to_bits() + (26 << 23);
            for d in 0..7u32 {
                check(f32::from_bits(cut + d - 3), x);
            }
        }
        let mut next = xorshift(0x9E37_79B9);
        for _ in 0..2_000_000 {
            let (y, x) = (next(), next());
            check(f32::from_bits(y), f32::from_bits(x));
            // Mostly positive finite pairs, where the fast path applies.
            check(
                f32::from_bits(y & 0x4fff_ffff),
                f32::from_bits(x & 0x4fff_ffff),
            );
        }
    }

    /// The lane version is the scalar one, lane by lane, on the same bit patterns.
    #[test]
    fn sqrt_f32_each_is_sqrt_f32() {
        let mut next = xorshift(0x2545_F491);
        for _ in 0..200_000 {
            let x: [f32; 9] = core::array::from_fn(|_| f32::from_bits(next()));
            for (got, &x) in sqrt_f32_each(x).iter().zip(&x) {
                let want = sqrt_f32(x);
                assert!(same_bits(*got, want), "{x:e}");
            }
        }
        let special = [
            0.0f32,
            -0.0,
            1e-45,
            f32::INFINITY,
            -1.0,
            f32::NAN,
            4.0,
            2.0,
            1e30,
        ];
        for (got, &x) in sqrt_f32_each(special).iter().zip(&special) {
            let want = sqrt_f32(x);
            assert!(same_bits(*got, want), "{x}");
        }
    }

    #[test]
    fn exp10_f32_is_accurate() {
        for i in -200..=200 {
            let x = i as f32 * 0.07;
            let got = f64::from(exp10_f32(x));
            let want = 10f64.powf(f64::from(x));
            assert!((got / want - 1.0).abs() < 5e-6, "10^{x}");
        }
    }
}
