//! Post-training quantization of a float policy into the onboard blob (format 3 in
//! `onboard::blob`): int8 weights, int16 activations (TFLite's 16x8 scheme).
//!
//! - Activations, int16 per tensor, symmetric (zero point 0): the scales are calibrated on
//!   observations from host-sim rollouts of the float policy itself, s = max|x|/32767 for the
//!   input and max/32767 for each hidden ReLU output. Measured on the shipped K=40, d=1000
//!   model (each stage alone, in f32, 10 000 greedy decisions): int8 activations moved about
//!   as many scheduling decisions as the int8 weights (input 30, first hidden layer 21, second
//!   25, weights 30); with int16 activations the whole path moves what the weights alone do.
//! - Weights, per output channel, symmetric: s_w = max|w|/127, rounded by GPTQ on the
//!   layer's calibration inputs ([`gptq`]: each column's rounding error compensated on the
//!   later columns), not to nearest.
//! - Biases: first corrected for the weights' remaining error on the calibration states (the
//!   mean of (W − Ŵ)x, Nagel et al. 2019), then round(b/(s_x s_w)), within the headroom that
//!   keeps the row's sums inside i32 (what `onboard`'s validator requires).
//! - Requantization: M = s_x s_w / s_y as a Q31 multiplier and a power-of-two shift.
//!
//! This file quantizes one actor and writes the blob; `calibrate` gathers the observations and
//! ranges and quantizes a whole policy.

use host_sim::model::FloatPolicy;
use onboard::blob::{crc32, prelude, ActorLayout, Header, Method, FORMAT_VERSION, MAGIC};
use onboard::mlp::{dense_f32, Dims};

mod calibrate;
pub mod gptq;
pub mod set;
pub use calibrate::{quantize_policy, quantized_blob, ranges, rollout_observations};
pub use set::{QuantSetActor, QuantSetPolicy};

/// Observed value ranges of one actor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranges {
    /// Input min and max.
    pub input: (f32, f32),
    /// Max of the first hidden layer.
    pub h1_max: f32,
    /// Max of the second hidden layer.
    pub h2_max: f32,
}

/// One quantized actor (plain vectors; the blob serializes them).
#[derive(Debug, Clone, PartialEq)]
pub struct QuantActor {
    /// Input scale s_in.
    pub s_in: f32,
    /// κ.
    pub kappa: [f32; 3],
    /// Layer 1: weights, folded biases, Q31 multipliers, shifts.
    pub l1: QuantLayer,
    /// Layer 2.
    pub l2: QuantLayer,
    /// Head weights (O·H).
    pub w3: Vec<i8>,
    /// Head folded biases.
    pub b3: Vec<i32>,
    /// Head dequantization scales s_h2 · s_w3.
    pub deq3: Vec<f32>,
}

/// A requantized layer.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantLayer {
    /// Weights `[out·in]`.
    pub w: Vec<i8>,
    /// Folded biases.
    pub b: Vec<i32>,
    /// Q31 multipliers.
    pub m: Vec<i32>,
    /// Shifts.
    pub shift: Vec<i32>,
}

/// A quantized policy: header plus actors.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantPolicy {
    /// Shape.
    pub dims: Dims,
    /// Method.
    pub method: Method,
    /// 𝓛^int.
    pub intervals: Vec<u16>,
    /// Actors.
    pub actors: Vec<QuantActor>,
}

/// Splits a positive real multiplier into a Q31 multiplier in [2³⁰, 2³¹) and a shift, so
/// that M ≈ m · 2^shift / 2³¹ (TFLite `QuantizeMultiplier`). Returns (0, 0) for M ≤ 0 or
/// M below 2⁻³².
pub fn quantize_multiplier(real: f64) -> (i32, i32) {
    if !(real > 0.0) || !real.is_finite() {
        return (0, 0);
    }
    let mut e = real.log2().floor() as i32 + 1;
    let mut q = real / 2f64.powi(e);
    // q ∈ [0.5, 1); guard the floor against rounding.
    while q >= 1.0 {
        q /= 2.0;
        e += 1;
    }
    while q < 0.5 {
        q *= 2.0;
        e -= 1;
    }
    let mut m = (q * (1u64 << 31) as f64).round() as i64;
    if m == 1i64 << 31 {
        m /= 2;
        e += 1;
    }
    if e < -31 {
        return (0, 0);
    }
    (m as i32, e.min(30))
}

/// round(b/(s_x s_w)) per row, clamped to the headroom i32::MAX − 32768 Σ_i |w_q| that keeps
/// every sum of the row inside i32 for any int16 input (`onboard`'s validator admits no more).
fn fold_bias(b: &[f32], wq: &[i8], cols: usize, s_x: f64, s_w: &[f64]) -> Vec<i32> {
    b.iter()
        .enumerate()
        .map(|(r, &bf)| {
            let l1: i64 = wq[r * cols..(r + 1) * cols]
                .iter()
                .map(|&w| i64::from(w.unsigned_abs()))
                .sum();
            let room = (i64::from(i32::MAX) - 32768 * l1).max(0);
            ((f64::from(bf) / (s_x * s_w[r])).round() as i64).clamp(-room, room) as i32
        })
        .collect()
}

/// The int16 scale of values in [−max_abs, max_abs] (symmetric, zero point 0).
fn symmetric(max_abs: f32) -> f32 {
    let m = f64::from(max_abs.abs());
    (if m > 0.0 { m / 32767.0 } else { 1.0 / 32767.0 }) as f32
}

fn layer((wq, sw): (Vec<i8>, Vec<f64>), b: &[f32], cols: usize, s_x: f32, s_y: f32) -> QuantLayer {
    let bq = fold_bias(b, &wq, cols, f64::from(s_x), &sw);
    let (m, shift): (Vec<i32>, Vec<i32>) = sw
        .iter()
        .map(|&s| quantize_multiplier(f64::from(s_x) * s / f64::from(s_y)))
        .unzip();
    QuantLayer {
        w: wq,
        b: bq,
        m,
        shift,
    }
}

/// Bias correction of a layer's weight rounding (as in Nagel et al., 2019, "Data-Free
/// Quantization", here with calibration data): b_o + mean over the calibration inputs x of Σ_i (W − Ŵ)_oi x_i, Ŵ the
/// dequantized per-channel int8 weights `(wq, s)`, so that the layer's output is unbiased on
/// the states the policy meets. Measured on the shipped models, the weights' rounding is what
/// moves greedy decisions (far more than the activations').
fn corrected_bias(
    w: &[f32],
    (wq, s): &(Vec<i8>, Vec<f64>),
    b: &[f32],
    cols: usize,
    xs: &[Vec<f32>],
) -> Vec<f32> {
    if xs.is_empty() {
        return b.to_vec();
    }
    let mut mean = vec![0.0f64; cols];
    for x in xs {
        for (m, &v) in mean.iter_mut().zip(x) {
            *m += f64::from(v);
        }
    }
    let n = xs.len() as f64;
    b.iter()
        .enumerate()
        .map(|(o, &bo)| {
            let err: f64 = (0..cols)
                .map(|c| {
                    let k = o * cols + c;
                    (f64::from(w[k]) - f64::from(wq[k]) * s[o]) * mean[c] / n
                })
                .sum();
            (f64::from(bo) + err) as f32
        })
        .collect()
}

/// Quantizes one float actor with the given ranges; `data` (the calibration observations)
/// gives the layer inputs for the bias correction.
pub fn quantize_actor(p: &FloatPolicy, a: usize, r: &Ranges, data: &[Vec<f32>]) -> QuantActor {
    let d = p.dims;
    let act = &p.actors[a];
    let (h, n_in, o) = (d.hidden, d.obs(), d.out());
    let s_in = symmetric(r.input.0.abs().max(r.input.1.abs()));
    let (s1, s2) = (symmetric(r.h1_max), symmetric(r.h2_max));
    // The f32 inputs of each layer on the calibration states.
    let run = |w: &[f32], b: &[f32], xs: &[Vec<f32>]| -> Vec<Vec<f32>> {
        xs.iter()
            .map(|x| {
                let mut y = vec![0.0f32; h];
                dense_f32(w, b, x, &mut y, true);
                y
            })
            .collect()
    };
    let h1s = run(&act.w1, &act.b1, data);
    let h2s = run(&act.w2, &act.b2, &h1s);
    let q1 = gptq::quantize_weights(&act.w1, h, n_in, data);
    let q2 = gptq::quantize_weights(&act.w2, h, h, &h1s);
    let q3 = gptq::quantize_weights(&act.w3, o, h, &h2s);
    let b1 = corrected_bias(&act.w1, &q1, &act.b1, n_in, data);
    let b2 = corrected_bias(&act.w2, &q2, &act.b2, h, &h1s);
    let b3f = corrected_bias(&act.w3, &q3, &act.b3, h, &h2s);
    let l1 = layer(q1, &b1, n_in, s_in, s1);
    let l2 = layer(q2, &b2, h, s1, s2);
    let (w3, sw3) = q3;
    let b3 = fold_bias(&b3f, &w3, h, f64::from(s2), &sw3);
    let deq3 = sw3.iter().map(|&s| (f64::from(s2) * s) as f32).collect();
    QuantActor {
        s_in,
        kappa: act.kappa,
        l1,
        l2,
        w3,
        b3,
        deq3,
    }
}

impl QuantPolicy {
    /// The blob header.
    pub fn header(&self) -> Header {
        let mut intervals = [0u16; onboard::MAX_INTERVALS];
        for (slot, &v) in intervals.iter_mut().zip(&self.intervals) {
            *slot = v;
        }
        Header {
            obs_layout: self.dims.layout.version(),
            method: self.method,
            n_uav: self.dims.n_uav as u8,
            n_gt: self.dims.n_gt as u16,
            hidden: self.dims.hidden as u16,
            n_int: self.dims.n_int as u8,
            intervals,
            n_actors: self.actors.len() as u8,
        }
    }

    /// Serializes to the blob format of `onboard::blob`.
    pub fn to_blob(&self) -> Vec<u8> {
        let header = postcard::to_allocvec(&self.header()).expect("header serializes");
        // Every field goes where the reader's names say: `blob::prelude` and `ActorLayout`.
        let layout = ActorLayout::new(&self.dims).expect("dimensions fit the layout");
        let mut payload = Vec::with_capacity(layout.len * self.actors.len());
        for a in &self.actors {
            let mut sec = vec![0u8; layout.len];
            let mut put =
                |at: usize, bytes: Vec<u8>| sec[at..at + bytes.len()].copy_from_slice(&bytes);
            let i32s = |v: &[i32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
            let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
            let i8s = |v: &[i8]| v.iter().map(|&x| x as u8).collect::<Vec<u8>>();
            put(prelude::S_IN, f32s(&[a.s_in]));
            put(prelude::KAPPA, f32s(&a.kappa));
            put(layout.w1, i8s(&a.l1.w));
            put(layout.b1, i32s(&a.l1.b));
            put(layout.m1, i32s(&a.l1.m));
            put(layout.sh1, i32s(&a.l1.shift));
            put(layout.w2, i8s(&a.l2.w));
            put(layout.b2, i32s(&a.l2.b));
            put(layout.m2, i32s(&a.l2.m));
            put(layout.sh2, i32s(&a.l2.shift));
            put(layout.w3, i8s(&a.w3));
            put(layout.b3, i32s(&a.b3));
            put(layout.deq3, f32s(&a.deq3));
            payload.extend(sec);
        }
        let mut out = Vec::with_capacity(16 + header.len() + payload.len());
        out.extend(MAGIC);
        out.extend(FORMAT_VERSION.to_le_bytes());
        out.extend((header.len() as u16).to_le_bytes());
        out.extend(&header);
        out.extend((payload.len() as u32).to_le_bytes());
        out.extend(payload);
        let crc = crc32(&out);
        out.extend(crc.to_le_bytes());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_correction_by_hand() {
        // One row (1, 0.3) rounded to nearest: scale 1/127, 0.3 rounds to 38/127, an error of
        // 0.3 − 38/127. The inputs (0, 1) and (0, 3) have mean (0, 2), so the bias 0.5 gains
        // 2 (0.3 − 38/127).
        let rtn = |w: &[f32]| gptq::quantize_weights(w, 1, 2, &[]);
        let w = [1.0, 0.3];
        let b = corrected_bias(&w, &rtn(&w), &[0.5], 2, &[vec![0.0, 1.0], vec![0.0, 3.0]]);
        let want = 0.5 + 2.0 * (0.3f64 - 38.0 / 127.0);
        assert!((f64::from(b[0]) - want).abs() < 1e-7, "{} vs {want}", b[0]);
        // Without data nothing moves; weights that quantize exactly need no correction.
        assert_eq!(corrected_bias(&w, &rtn(&w), &[0.5], 2, &[]), vec![0.5]);
        let exact = [1.0, -1.0];
        assert_eq!(
            corrected_bias(&exact, &rtn(&exact), &[0.5], 2, &[vec![4.0, 9.0]]),
            vec![0.5]
        );
    }

    #[test]
    fn multiplier_hand_values() {
        // 0.75 = 0.75·2^0 → m = 0.75·2^31, shift 0.
        assert_eq!(
            quantize_multiplier(0.75),
            ((0.75 * 2f64.powi(31)) as i32, 0)
        );
        // 0.0375 = 0.6·2^−4.
        assert_eq!(
            quantize_multiplier(0.0375),
            ((0.6 * 2f64.powi(31)).round() as i32, -4)
        );
        // 3.0 = 0.75·2^2.
        assert_eq!(quantize_multiplier(3.0), ((0.75 * 2f64.powi(31)) as i32, 2));
        assert_eq!(quantize_multiplier(0.0), (0, 0));
        assert_eq!(quantize_multiplier(1e-12), (0, 0));
        for real in [1e-6, 0.001, 0.3, 0.5, 0.999_999_999_9, 1.0, 7.7] {
            let (m, s) = quantize_multiplier(real);
            assert!(m >= 1 << 30, "{real}");
            let back = f64::from(m) / 2f64.powi(31) * 2f64.powi(s);
            assert!((back / real - 1.0).abs() < 1e-9, "{real} → {back}");
        }
    }

    #[test]
    fn symmetric_scales_and_bias_headroom() {
        // The observation's range [−1, 10]: 10 maps to 32767.
        assert_eq!(symmetric(10.0), (10.0f64 / 32767.0) as f32);
        assert_eq!(symmetric(-4.0), symmetric(4.0));
        assert_eq!(symmetric(0.0), (1.0f64 / 32767.0) as f32);
        // b/(s_x s_w) = 0.5/(0.01 · 0.1) = 500; a row of two weights ±127 leaves
        // i32::MAX − 32768 · 254 for the bias, which a huge bias meets saturated, both signs.
        let wq = [127i8, -127];
        assert_eq!(fold_bias(&[0.5], &wq, 2, 0.01, &[0.1]), vec![500]);
        let room = i32::MAX - 32768 * 254;
        assert_eq!(fold_bias(&[1e9], &wq, 2, 0.01, &[0.1]), vec![room]);
        assert_eq!(fold_bias(&[-1e9], &wq, 2, 0.01, &[0.1]), vec![-room]);
    }
}
