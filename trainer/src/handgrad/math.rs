//! The small numerical pieces every pass of the hand-written update shares: a vectorizable
//! e^x, disjoint views of a weight and its bias, and a tensor copied out flat. A leaf: it
//! imports nothing of the engine.

use candle_core::{Result, Tensor};

/// e^x over a slice in place, in a form the compiler vectorizes (libm's `expf` is one call
/// per entry, and was a tenth of the update): Cody–Waite reduction x = n ln 2 + r, Cephes'
/// degree-6 polynomial for e^r (relative error ≈ 1e-7, the f32 rounding), 2ⁿ from the
/// exponent bits. Below −87.3 (a masked entry sits near −10⁹) the result is exactly 0, as the
/// masked probability must be.
pub fn exp_in_place(xs: &mut [f32]) {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    const ROUND: f32 = 12_582_912.0; // 1.5 · 2²³: adding it rounds to an integer.
    for x in xs.iter_mut() {
        let v = x.clamp(-87.336_55, 88.722_83);
        let n = (v * LOG2E + ROUND) - ROUND;
        let r = v - n * LN2_HI - n * LN2_LO;
        let mut p = 1.987_569_1e-4f32;
        p = p * r + 1.398_199_9e-3;
        p = p * r + 8.333_452e-3;
        p = p * r + 4.166_579_6e-2;
        p = p * r + 1.666_666_5e-1;
        p = p * r + 0.5;
        let e = p * r * r + r + 1.0;
        let scale = f32::from_bits(((n as i32 + 127) as u32) << 23);
        *x = if *x < -87.336_55 { 0.0 } else { e * scale };
    }
}

/// Disjoint mutable views of a weight range and its bias range (the bias follows the weights).
pub fn split_wb<'a>(
    g: &'a mut [f32],
    w: &std::ops::Range<usize>,
    b: &std::ops::Range<usize>,
) -> (&'a mut [f32], &'a mut [f32]) {
    debug_assert!(w.end <= b.start);
    let (lo, hi) = g.split_at_mut(b.start);
    (&mut lo[w.clone()], &mut hi[..b.len()])
}

/// A tensor's entries as one flat `f32` vector (row-major).
pub fn flat(t: &Tensor) -> Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

#[cfg(test)]
mod tests {
    use super::exp_in_place;

    #[test]
    fn exp_is_within_two_ulps_of_libm_and_zero_below_the_range() {
        let mut worst = 0.0f64;
        let xs: Vec<f32> = (-87_000..88_000)
            .map(|i| i as f32 * 1e-3 + 0.000_37)
            .collect();
        let mut ys = xs.clone();
        exp_in_place(&mut ys);
        for (&x, &y) in xs.iter().zip(&ys) {
            let want = f64::from(x).exp();
            worst = worst.max(((f64::from(y) - want) / want).abs());
        }
        assert!(worst < 2.5e-7, "worst relative error {worst:e}");
        let mut m = [-1e9f32, -88.0, f32::NEG_INFINITY, 0.0];
        exp_in_place(&mut m);
        assert_eq!(m, [0.0, 0.0, 0.0, 1.0]);
    }
}
