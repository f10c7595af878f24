//! Fixed-point primitives of the quantized path (int8 weights, int16 activations), with the
//! integer semantics of TFLite Micro and CMSIS-NN (gemmlowp's
//! `SaturatingRoundingDoublingHighMul` and `RoundingDivideByPOT`).
//!
//! Written by hand: no `no_std` crate offers these exact semantics, and bit-exactness with the
//! std golden model depends on them. Every operation is total (saturating or wrapping), so no
//! input can panic.

/// Saturating rounding doubling high multiply: round(a·b / 2³¹), saturated for
/// a = b = i32::MIN (gemmlowp semantics: the nudge and the truncating division round halves
/// up, 1.5 → 2 and −1.5 → −1).
#[inline]
pub fn srdhm(a: i32, b: i32) -> i32 {
    if a == i32::MIN && b == i32::MIN {
        return i32::MAX;
    }
    doubling_high_mul(a, b)
}

/// round(a·b / 2³¹), halves up, for every pair but a = b = i32::MIN (whose quotient, 2³¹,
/// does not fit): [`srdhm`] without its saturating case.
#[inline]
fn doubling_high_mul(a: i32, b: i32) -> i32 {
    let ab = i64::from(a) * i64::from(b);
    // gemmlowp's (ab + nudge) / 2³¹ with the truncating division, nudge = 2³⁰ for ab ≥ 0 and
    // 1 − 2³⁰ below, is floor((ab + 2³⁰) / 2³¹) in both cases: for ab ≥ 0 the dividend is
    // non-negative; for ab < 0 it is negative and truncation adds 2³¹ − 1 before flooring.
    // One arithmetic shift instead of a signed division (tested against the division).
    // |ab| ≤ 2⁶², so no overflow; the quotient fits i32 unless a = b = i32::MIN.
    ((ab + (1 << 30)) >> 31) as i32
}

/// Rounding arithmetic right shift by `exponent` ∈ [0, 31], round half away from zero.
#[inline]
pub fn rounding_divide_by_pot(x: i32, exponent: i32) -> i32 {
    rounding_shift_right(x, exponent.clamp(0, 31) as u32)
}

/// x · M · 2^shift for a Q31 multiplier M ∈ [2³⁰, 2³¹) (or 0) and `shift` ∈ [−31, 30]:
/// TFLite's `MultiplyByQuantizedMultiplier`.
#[inline]
pub fn multiply_by_quantized_multiplier(x: i32, multiplier: i32, shift: i32) -> i32 {
    let left = if shift > 0 { shift.min(30) } else { 0 };
    let right = if shift > 0 { 0 } else { -shift };
    let shifted = x.saturating_mul(1i32 << left);
    rounding_divide_by_pot(srdhm(shifted, multiplier), right)
}

/// [`multiply_by_quantized_multiplier`] for the parameters a validated blob holds
/// (`multiplier ≥ 0`, `shift` ∈ [−31, 30]): the same value, without the one saturating case
/// of [`srdhm`] (both factors `i32::MIN`), which a non-negative multiplier cannot reach, and
/// with the left shift only where there is one. The quantized layers' requantization.
#[inline]
pub fn requantize_validated(x: i32, multiplier: i32, shift: i32) -> i32 {
    if shift > 0 {
        // A left shift: the rounding right shift by 0 that follows is the identity.
        doubling_high_mul(x.saturating_mul(1i32 << shift.min(30)), multiplier)
    } else {
        // −shift ∈ [0, 31] for a validated shift, where the clamp of
        // [`rounding_divide_by_pot`] is the identity.
        rounding_shift_right(
            doubling_high_mul(x, multiplier),
            shift.wrapping_neg() as u32,
        )
    }
}

/// `requantize_validated(x, multiplier, shift).clamp(0, 32767)`, the hidden layers'
/// requantization with ReLU, for validated parameters (`multiplier ≥ 0`, `shift` ∈ [−31, 30]):
/// the same value in fewer steps where the shift is a right shift (every channel of the
/// shipped models):
/// - a negative product x·M gives a rounded quotient ≤ 0, which the ReLU makes 0;
/// - otherwise the two roundings, ⌊(x M + 2³⁰) / 2³¹⌋ and then the shift by e = −shift with
///   round half up, ⌊(q + 2^(e−1)) / 2^e⌋, are one: ⌊(x M + 2³⁰ + 2^(30+e)) / 2^(31+e)⌋
///   for e ≥ 1 (⌊⌊v⌋/n⌋ = ⌊v/n⌋ for a positive integer n, and 2^(e−1) is an integer); e = 0
///   is the first rounding alone. Below 2⁶³: x M ≤ 2⁶², the nudges ≤ 2⁶¹ + 2³⁰.
///
/// Tested against the two-step form on every shift, the rounding boundaries and random
/// inputs.
#[inline]
pub fn requantize_relu(x: i32, multiplier: i32, shift: i32) -> i16 {
    const MAX: u32 = i16::MAX as u32;
    if shift > 0 {
        return requantize_validated(x, multiplier, shift).clamp(0, MAX as i32) as i16;
    }
    let ab = i64::from(x) * i64::from(multiplier);
    if ab < 0 {
        return 0;
    }
    // e = −shift ∈ [0, 31] for a validated shift (masked so that any input stays total).
    let e = shift.wrapping_neg() as u32 & 31;
    let v = ab as u64 + (1 << 30);
    let y = match e {
        0 => (v >> 31).min(u64::from(MAX)) as u32,
        // 2^(30+e) = 2³¹: the high word of v + 2³¹.
        1 => ((v + (1 << 31)) >> 32) as u32,
        // 2^(30+e) = 2^(e−2) · 2³²: only the high word takes the nudge (⌊⌊v/2³²⌋ + 2^(e−2)⌋
        // / 2^(e−1) by the same rule); below 2³¹ + 2²⁹.
        _ => (((v >> 32) as u32) + (1 << (e - 2))) >> (e - 1),
    };
    y.min(MAX) as i16
}

/// [`requantize_relu`] of one output channel with its constants worked out once, for a layer
/// that runs many times per decision (the GT-set network's encoder runs once per GT). For a
/// right shift e = −shift ≥ 2 (every encoder channel of the shipped models) it is
/// clamp(⌊(⌊(x M + 2³⁰) / 2³²⌋ + 2^(e−2)) / 2^(e−1)⌋, 0, 32767) in i32 after one 64-bit
/// product: [`requantize_relu`]'s formula for x M ≥ 0, and for x M < 0 the quotient is ≤ 0
/// (⌊(x M + 2³⁰) / 2³²⌋ ≤ 0 and the nudge 2^(e−2) < 2^(e−1)), which the clamp makes 0, as the
/// ReLU does. Other shifts go through [`requantize_relu`]. Tested against it on every shift.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReluRequant {
    multiplier: i32,
    shift: i32,
    /// 2^(e−2) for e ≥ 2.
    nudge: i32,
    /// e − 1 for e ≥ 2; `u32::MAX` for the other shifts.
    shr: u32,
}

impl ReluRequant {
    /// The constants of a validated channel (`multiplier ≥ 0`, `shift` ∈ [−31, 30]).
    pub const fn new(multiplier: i32, shift: i32) -> Self {
        let fast = shift <= -2 && shift >= -31;
        let e = if fast { shift.wrapping_neg() as u32 } else { 2 };
        ReluRequant {
            multiplier,
            shift,
            nudge: 1 << (e - 2),
            shr: if fast { e - 1 } else { u32::MAX },
        }
    }

    /// `requantize_relu(x, multiplier, shift)`.
    #[inline]
    pub fn apply(&self, x: i32) -> i16 {
        match self.right_shift() {
            Some((nudge, shr)) => Self::right(x, self.multiplier, nudge, shr),
            None => requantize_relu(x, self.multiplier, self.shift),
        }
    }

    /// The nudge 2^(e−2) and the shift e − 1 of a right shift e ≥ 2, `None` for the other
    /// shifts.
    pub const fn right_shift(&self) -> Option<(i32, u32)> {
        if self.shr == u32::MAX {
            None
        } else {
            Some((self.nudge, self.shr))
        }
    }

    /// The one-product form for a channel whose [`ReluRequant::right_shift`] is
    /// `Some((nudge, shr))`.
    #[inline]
    pub fn right(x: i32, multiplier: i32, nudge: i32, shr: u32) -> i16 {
        // |x M| ≤ 2⁶², so the high word is in [−2³⁰, 2³⁰] and the nudge (≤ 2²⁹) cannot
        // overflow it.
        let hi = ((i64::from(x) * i64::from(multiplier) + (1 << 30)) >> 32) as i32;
        (hi.wrapping_add(nudge) >> (shr & 31)).clamp(0, i32::from(i16::MAX)) as i16
    }
}

/// [`rounding_divide_by_pot`] for an exponent in [0, 31] (taken modulo 32, so that any input
/// stays total).
#[inline]
fn rounding_shift_right(x: i32, e: u32) -> i32 {
    // 2^e − 1 in 32 bits (e ≤ 31): the same value as through i64, without a 64-bit shift.
    let mask = (1u32 << (e & 31)).wrapping_sub(1) as i32;
    let remainder = x & mask;
    let threshold = (mask >> 1) + i32::from(x < 0);
    (x >> (e & 31)) + i32::from(remainder > threshold)
}

/// Quantizes one input value to int16, symmetric: q = clamp(round(x / s), −32768, 32767),
/// round half away from zero, NaN → 0. `inv_scale` is 1/s computed once.
///
/// Computed as truncation plus a correction on the fraction, which Cortex-M4F does in a few
/// instructions; `libm::roundf` there is a bit-manipulation routine. `v as i32` truncates,
/// saturates and maps NaN to 0, as `VCVT` does, so no test on the float is needed:
/// - |v| < 2²³: `v − trunc(v)` has no rounding error, and the fraction test rounds;
/// - 2²³ ≤ |v| < 2³¹: v is an integer, the fraction is 0;
/// - beyond, and ±∞: the truncation saturates, the correction saturates the same way, and the
///   clamp gives what `roundf` would;
/// - NaN: 0, and the fraction (NaN) passes neither test.
///
/// Equal to `clamp(roundf(v), −32768, 32767)` for every input (tested against it).
#[inline]
pub fn quantize(x: f32, inv_scale: f32) -> i16 {
    let v = x * inv_scale;
    let t = v as i32;
    let frac = v - t as f32;
    let r = if frac >= 0.5 {
        t.saturating_add(1)
    } else if frac <= -0.5 {
        t.saturating_sub(1)
    } else {
        t
    };
    r.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::test_rng::xorshift;

    #[test]
    fn srdhm_hand_values() {
        // 2^30 · 2^30 / 2^31 = 2^29.
        assert_eq!(srdhm(1 << 30, 1 << 30), 1 << 29);
        // Rounding: 3 · 2^30 / 2^31 = 1.5 → 2; −1.5 → −1 (halves round up, as gemmlowp);
        // −1.75 → −2.
        assert_eq!(srdhm(3, 1 << 30), 2);
        assert_eq!(srdhm(-3, 1 << 30), -1);
        assert_eq!(srdhm(-7, 1 << 29), -2);
        assert_eq!(srdhm(i32::MIN, i32::MIN), i32::MAX);
        assert_eq!(srdhm(i32::MIN, i32::MAX), -i32::MAX);
    }

    /// gemmlowp's formulation, with the nudge and the truncating division.
    fn srdhm_division(a: i32, b: i32) -> i32 {
        if a == i32::MIN && b == i32::MIN {
            return i32::MAX;
        }
        let ab = i64::from(a) * i64::from(b);
        let nudge: i64 = if ab >= 0 { 1 << 30 } else { 1 - (1 << 30) };
        ((ab + nudge) / (1i64 << 31)) as i32
    }

    #[test]
    fn srdhm_equals_the_division_formulation() {
        let edges = [
            i32::MIN,
            i32::MIN + 1,
            -(1 << 30) - 1,
            -(1 << 30),
            -3,
            -2,
            -1,
            0,
            1,
            2,
            3,
            1 << 29,
            (1 << 30) - 1,
            1 << 30,
            (1 << 30) + 1,
            i32::MAX - 1,
            i32::MAX,
        ];
        let mut v = std::vec::Vec::from(edges);
        let mut next = xorshift(0x9E37_79B9);
        for _ in 0..3000 {
            let x = next();
            v.push(x as i32);
            v.push((x >> (x % 31)) as i32 * if x & 1 == 0 { 1 } else { -1 });
        }
        for &a in &v {
            for &b in v.iter().step_by(7).chain(&edges) {
                assert_eq!(srdhm(a, b), srdhm_division(a, b), "{a} {b}");
            }
        }
    }

    /// Calls `check(x, M, shift)` for every shift in [−31, 30] with `n` random pairs (x of
    /// every magnitude, M ≥ 0 as a validated blob holds) and the extreme pairs.
    fn requantization_cases(seed: u32, n: usize, mut check: impl FnMut(i32, i32, i32)) {
        let mut next = xorshift(seed);
        let xs = [
            i32::MIN,
            i32::MIN + 1,
            -1,
            0,
            1,
            2,
            3,
            i32::MAX - 1,
            i32::MAX,
        ];
        let ms = [0, 1, 1 << 30, (1 << 30) + 1, i32::MAX - 1, i32::MAX];
        for shift in -31..=30 {
            for _ in 0..n {
                let x = next() as i32 >> (next() % 32);
                let m = (next() >> 1) as i32;
                check(x, m, shift);
            }
            for &x in &xs {
                for &m in &ms {
                    check(x, m, shift);
                }
            }
        }
    }

    #[test]
    fn validated_requantization_equals_the_general_one() {
        requantization_cases(0x1357_9BDF, 400, |x, m, shift| {
            assert_eq!(
                requantize_validated(x, m, shift),
                multiply_by_quantized_multiplier(x, m, shift),
                "{x} {m} {shift}"
            );
        });
    }

    /// The one-step ReLU requantization is the two-step one clamped, on every shift: random
    /// inputs, the inputs around each rounding boundary of the quotient and of the clamp, and
    /// the extremes.
    #[test]
    fn relu_requantization_equals_the_two_step_one() {
        let two_step = |x: i32, m: i32, sh: i32| {
            requantize_validated(x, m, sh).clamp(0, i32::from(i16::MAX)) as i16
        };
        requantization_cases(0x2468_ACE1, 2000, |x, m, shift| {
            assert_eq!(
                requantize_relu(x, m, shift),
                two_step(x, m, shift),
                "{x} {m} {shift}"
            );
        });
        // With M = 2³⁰ (one half), x/2^(1+e) lands on every half and on the clamp: the x
        // around k·2^(1+e) ± 2^e for small k and for k near 32767, for every right shift e.
        for e in 0..=31 {
            for k in (0i64..40).chain(32_760..32_775) {
                for d in -2i64..=2 {
                    for base in [k << (1 + e), (k << (1 + e)) + (1 << e)] {
                        let Ok(x) = i32::try_from(base + d) else {
                            continue;
                        };
                        for m in [1 << 30, (1 << 30) + 1, (1 << 30) - 1] {
                            assert_eq!(
                                requantize_relu(x, m, -e),
                                two_step(x, m, -e),
                                "{x} {m} {}",
                                -e
                            );
                        }
                    }
                }
            }
        }
    }

    /// The precomputed channel is [`requantize_relu`] on every shift, at the same inputs as
    /// its own test (random, every rounding boundary, the clamp, the extremes).
    #[test]
    fn precomputed_relu_requantization_is_requantize_relu() {
        requantization_cases(0x0BAD_F00D, 2000, |x, m, shift| {
            assert_eq!(
                ReluRequant::new(m, shift).apply(x),
                requantize_relu(x, m, shift),
                "{x} {m} {shift}"
            );
        });
        for e in 0..=31 {
            for k in (0i64..40).chain(32_760..32_775) {
                for d in -2i64..=2 {
                    for base in [k << (1 + e), (k << (1 + e)) + (1 << e), -(k << (1 + e))] {
                        let Ok(x) = i32::try_from(base + d) else {
                            continue;
                        };
                        for m in [1 << 30, (1 << 30) + 1, (1 << 30) - 1, i32::MAX, 0] {
                            assert_eq!(
                                ReluRequant::new(m, -e).apply(x),
                                requantize_relu(x, m, -e),
                                "{x} {m} {}",
                                -e
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn rounding_shift_hand_values() {
        assert_eq!(rounding_divide_by_pot(5, 1), 3); // 2.5 → 3
        assert_eq!(rounding_divide_by_pot(-5, 1), -3); // −2.5 → −3
        assert_eq!(rounding_divide_by_pot(7, 2), 2); // 1.75 → 2
        assert_eq!(rounding_divide_by_pot(-6, 2), -2); // −1.5 → −2
        assert_eq!(rounding_divide_by_pot(100, 0), 100);
    }

    #[test]
    fn requantization_matches_real_arithmetic() {
        // M = 0.75 = 2^30·1.5/2^31 → (3·2^29, shift 0); 0.0375 = 0.6·2^−4.
        let q31 = |m: f64| (m * (1u64 << 31) as f64).round() as i32;
        assert_eq!(multiply_by_quantized_multiplier(1000, q31(0.75), 0), 750);
        assert_eq!(multiply_by_quantized_multiplier(1000, q31(0.6), -4), 38); // 37.5 → 38
        assert_eq!(multiply_by_quantized_multiplier(-1000, q31(0.6), -4), -38);
        assert_eq!(multiply_by_quantized_multiplier(3, q31(0.75), 2), 9);
    }

    /// The plain formulation: libm's roundf, then the clamp to int16.
    fn quantize_roundf(x: f32, inv_scale: f32) -> i16 {
        let v = libm::roundf(x * inv_scale);
        if v.is_nan() {
            0
        } else {
            v.clamp(-32768.0, 32767.0) as i16
        }
    }

    /// Every f32 whose product with the scale lands near a rounding boundary or a clamp, and
    /// a sweep of bit patterns, against the roundf formulation.
    #[test]
    fn quantize_equals_roundf_everywhere() {
        let mut inputs = std::vec::Vec::new();
        for k in (-600i32..=600)
            .chain(65_000..=66_000)
            .chain(-66_000..=-65_000)
        {
            let half = k as f32 * 0.5;
            for d in [-2i32, -1, 0, 1, 2] {
                inputs.push(f32::from_bits((half.to_bits() as i32 + d) as u32));
            }
        }
        inputs.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN,
            f32::MAX,
            0.0,
            -0.0,
        ]);
        inputs.extend([
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            1e-45,
            -1e-45,
            0.49999997,
            -0.49999997,
        ]);
        // Where the fraction stops existing (2²³, 2²⁴) and where the truncation saturates
        // (2³¹, 2³²), a few ulps either side, both signs.
        for e in [22, 23, 24, 31, 32] {
            let p = (1u64 << e) as f32;
            for d in -3i32..=3 {
                let x = f32::from_bits((p.to_bits() as i32 + d) as u32);
                inputs.extend([x, -x, x + 0.5, -x - 0.5]);
            }
        }
        let mut next = xorshift(0x1234_5679);
        for _ in 0..200_000 {
            inputs.push(f32::from_bits(next()));
        }
        for &x in &inputs {
            for inv in [1.0f32, 0.37, 13.0, 0.5, 3276.7] {
                assert_eq!(quantize(x, inv), quantize_roundf(x, inv), "{x:e} {inv}");
            }
        }
    }

    #[test]
    fn quantize_rounds_and_saturates() {
        assert_eq!(quantize(0.5, 2.0), 1);
        assert_eq!(quantize(0.25, 2.0), 1); // 0.5 → 1, half away from zero
        assert_eq!(quantize(-0.25, 2.0), -1);
        assert_eq!(quantize(16383.75, 2.0), 32767); // 32767.5 → 32768, saturated
        assert_eq!(quantize(-16384.0, 2.0), -32768);
        assert_eq!(quantize(1e30, 2.0), 32767);
        assert_eq!(quantize(f32::NEG_INFINITY, 2.0), -32768);
        assert_eq!(quantize(f32::NAN, 2.0), 0);
    }
}
