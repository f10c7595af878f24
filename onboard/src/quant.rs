//! Fixed-point primitives of the int8 path, with the integer semantics of TFLite Micro and
//! CMSIS-NN (gemmlowp's `SaturatingRoundingDoublingHighMul` and `RoundingDivideByPOT`).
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
    let ab = i64::from(a) * i64::from(b);
    let nudge: i64 = if ab >= 0 { 1 << 30 } else { 1 - (1 << 30) };
    // |ab + nudge| < 2^62 here, and the quotient fits i32 (|a·b| ≤ 2^62 − 2^31 + …).
    ((ab + nudge) / (1i64 << 31)) as i32
}

/// Rounding arithmetic right shift by `exponent` ∈ [0, 31], round half away from zero.
#[inline]
pub fn rounding_divide_by_pot(x: i32, exponent: i32) -> i32 {
    let e = exponent.clamp(0, 31) as u32;
    let mask: i32 = ((1i64 << e) - 1) as i32;
    let remainder = x & mask;
    let threshold = (mask >> 1) + i32::from(x < 0);
    (x >> e) + i32::from(remainder > threshold)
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

/// Quantizes one input value: q = clamp(round(x / s) + z, −128, 127), round half away from
/// zero, NaN → z. `inv_scale` is 1/s computed once.
#[inline]
pub fn quantize(x: f32, inv_scale: f32, zero_point: i32) -> i8 {
    let v = libm::roundf(x * inv_scale);
    let q = if v.is_nan() {
        zero_point
    } else if v >= 255.0 {
        255 + zero_point
    } else if v <= -255.0 {
        -255 + zero_point
    } else {
        v as i32 + zero_point
    };
    q.clamp(-128, 127) as i8
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn quantize_rounds_and_saturates() {
        assert_eq!(quantize(0.5, 2.0, 0), 1);
        assert_eq!(quantize(0.25, 2.0, 0), 1); // 0.5 → 1, half away from zero
        assert_eq!(quantize(-0.25, 2.0, 0), -1);
        assert_eq!(quantize(1e30, 2.0, 3), 127);
        assert_eq!(quantize(f32::NEG_INFINITY, 2.0, 3), -128);
        assert_eq!(quantize(f32::NAN, 2.0, -7), -7);
    }
}
