//! The integer golden model of the quantized path (int8 weights, int16 activations), and
//! golden vectors for firmware.
//!
//! [`forward`] recomputes the quantized forward pass from the plain vectors of a [`QuantActor`] —
//! not from the blob bytes and not with `onboard`'s fixed-point helpers — using 128-bit
//! products and explicit rounding, so that agreement with `onboard::blob::QActor` bit for bit
//! is evidence for both.
//!
//! Golden vector files (`GLD1`, read by the firmware test program) are written with
//! `onboard::golden`, the one codec both sides use; its module docs give the format.

use crate::quantize::QuantActor;
use onboard::blob::{QActor, QTrace};
use onboard::mlp::Dims;
use onboard::{LocalView, Params};

/// Integer intermediates and dequantized logits of the golden model.
#[derive(Debug, Clone, PartialEq)]
pub struct GoldenOut {
    /// Quantized input.
    pub x: Vec<i16>,
    /// First hidden layer.
    pub h1: Vec<i16>,
    /// Second hidden layer.
    pub h2: Vec<i16>,
    /// Head accumulators.
    pub acc3: Vec<i32>,
    /// acc3 · deq3.
    pub logits: Vec<f32>,
}

/// round(a·b/2³¹) with ties rounded up (gemmlowp), saturating the single overflow case.
fn high_mul(a: i32, b: i32) -> i32 {
    if a == i32::MIN && b == i32::MIN {
        return i32::MAX;
    }
    let p = i128::from(a) * i128::from(b);
    let half = 1i128 << 30;
    let q = if p >= 0 {
        (p + half) >> 31
    } else {
        -((-p + half - 1) >> 31)
    };
    q as i32
}

/// x / 2^e rounded half away from zero.
fn shift_round(x: i32, e: i32) -> i32 {
    if e <= 0 {
        return x;
    }
    let a = i64::from(x).abs();
    let q = (a + (1i64 << (e - 1))) >> e;
    (if x < 0 { -q } else { q }) as i32
}

fn requantize(acc: i32, m: i32, shift: i32) -> i32 {
    let left = if shift > 0 { shift } else { 0 };
    let right = if shift > 0 { 0 } else { -shift };
    let x = (i64::from(acc) << left).clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32;
    shift_round(high_mul(x, m), right)
}

/// A hidden layer with ReLU: clamp(requantize(b + Σ w x), 0, 32767), the sum in i64.
fn dense(w: &[i8], b: &[i32], m: &[i32], sh: &[i32], x: &[i16]) -> Vec<i16> {
    let n = x.len();
    (0..b.len())
        .map(|o| {
            let mut acc = i64::from(b[o]);
            for i in 0..n {
                acc += i64::from(w[o * n + i]) * i64::from(x[i]);
            }
            let acc = i32::try_from(acc).expect("a validated blob keeps every sum inside i32");
            requantize(acc, m[o], sh[o]).clamp(0, 32767) as i16
        })
        .collect()
}

/// The golden quantized forward pass of actor `q` with shape `dims` on `obs`.
pub fn forward(q: &QuantActor, dims: &Dims, obs: &[f32]) -> GoldenOut {
    let inv = 1.0f32 / q.s_in;
    let x: Vec<i16> = obs[..dims.obs()]
        .iter()
        .map(|&v| {
            let r = (v * inv).round();
            if r.is_nan() {
                0
            } else {
                r.clamp(-32768.0, 32767.0) as i16
            }
        })
        .collect();
    let h1 = dense(&q.l1.w, &q.l1.b, &q.l1.m, &q.l1.shift, &x);
    let h2 = dense(&q.l2.w, &q.l2.b, &q.l2.m, &q.l2.shift, &h1);
    let h = dims.hidden;
    let acc3: Vec<i32> = (0..q.b3.len())
        .map(|o| {
            let mut acc = i64::from(q.b3[o]);
            for i in 0..h {
                acc += i64::from(q.w3[o * h + i]) * i64::from(h2[i]);
            }
            i32::try_from(acc).expect("a validated blob keeps every sum inside i32")
        })
        .collect();
    let logits = acc3
        .iter()
        .zip(&q.deq3)
        .map(|(&a, &d)| a as f32 * d)
        .collect();
    GoldenOut {
        x,
        h1,
        h2,
        acc3,
        logits,
    }
}

/// The digest of a quantized forward pass (see the module docs).
pub fn digest(x: &[i16], h1: &[i16], h2: &[i16], acc3: &[i32]) -> u32 {
    onboard::golden::digest(x, h1, h2, acc3)
}

/// The digest of `onboard`'s own quantized pass.
pub fn onboard_digest(actor: &QActor<'_>, dims: &Dims, obs: &[f32]) -> u32 {
    let mut t = QTrace::default();
    let mut out = [0.0f32; onboard::MAX_OUT];
    actor.forward_traced(obs, &mut t, &mut out);
    onboard::golden::trace_digest(&t, dims)
}

/// Serializes params and vectors with their expected decision and digest into a `GLD1` file.
pub fn write_vectors(p: &Params, vectors: &[(LocalView, onboard::Decision, u32)]) -> Vec<u8> {
    use onboard::golden::{write_header, write_params, write_vector};
    let mut out = Vec::new();
    let mut sink = |b: &[u8]| out.extend_from_slice(b);
    write_header(vectors.len() as u16, &mut sink);
    write_params(p, &mut sink);
    for (view, d, dig) in vectors {
        write_vector(view, d, *dig, &mut sink);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_fixed_point_agrees_with_onboard() {
        let mut state = 0x9E37_79B9u32;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as i32
        };
        for _ in 0..20_000 {
            let (a, b) = (next(), next().wrapping_abs().max(1 << 30));
            assert_eq!(high_mul(a, b), onboard::quant::srdhm(a, b), "{a} {b}");
            let e = (next() & 31).abs();
            assert_eq!(
                shift_round(a, e),
                onboard::quant::rounding_divide_by_pot(a, e),
                "{a} {e}"
            );
            let sh = (next() % 12) - 10;
            assert_eq!(
                requantize(a >> 8, b, sh),
                onboard::quant::multiply_by_quantized_multiplier(a >> 8, b, sh)
            );
        }
        assert_eq!(high_mul(i32::MIN, i32::MIN), i32::MAX);
    }
}
