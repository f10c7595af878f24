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

use crate::quantize::{QuantActor, QuantSetActor};
use onboard::blob::QActor;
use onboard::mlp::Dims;
use onboard::setnet::{gt_inputs, gts_in, SetDims, SET_GT_INPUTS};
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

/// b + Σ w x per row (`x.len()` columns), summed in i64.
fn sums(w: &[i8], b: &[i32], x: &[i16]) -> Vec<i32> {
    let n = x.len();
    (0..b.len())
        .map(|o| {
            let mut acc = i64::from(b[o]);
            for i in 0..n {
                acc += i64::from(w[o * n + i]) * i64::from(x[i]);
            }
            i32::try_from(acc).expect("a validated blob keeps every sum inside i32")
        })
        .collect()
}

/// A requantized layer: clamp(requantize(b + Σ w x), lo, 32767); `lo` = 0 is the ReLU.
fn requantized(w: &[i8], b: &[i32], m: &[i32], sh: &[i32], x: &[i16], lo: i32) -> Vec<i16> {
    sums(w, b, x)
        .into_iter()
        .enumerate()
        .map(|(o, acc)| requantize(acc, m[o], sh[o]).clamp(lo, 32767) as i16)
        .collect()
}

/// A hidden layer with ReLU: clamp(requantize(b + Σ w x), 0, 32767), the sum in i64.
fn dense(w: &[i8], b: &[i32], m: &[i32], sh: &[i32], x: &[i16]) -> Vec<i16> {
    requantized(w, b, m, sh, x, 0)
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
    let acc3 = sums(&q.w3, &q.b3, &h2[..dims.hidden]);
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

/// The digest of `onboard`'s own quantized pass (either network).
pub fn onboard_digest(actor: &QActor<'_>, obs: &[f32]) -> u32 {
    let mut out = [0.0f32; onboard::MAX_OUT];
    actor.forward_digest(obs, &mut out)
}

/// The golden digest and dequantized logits of a GT-set actor's quantized pass.
#[derive(Debug, Clone, PartialEq)]
pub struct SetGoldenOut {
    /// The CRC-32 of the intermediates, in `onboard::blob::Probe`'s order.
    pub digest: u32,
    /// The K scheduling logits, then the head's outputs.
    pub logits: Vec<f32>,
}

/// A layer without ReLU: clamp(requantize(b + Σ w x), −32768, 32767).
fn dense_linear(w: &[i8], b: &[i32], m: &[i32], sh: &[i32], x: &[i16]) -> Vec<i16> {
    requantized(w, b, m, sh, x, -32768)
}

fn quantize_golden(v: f32, inv: f32) -> i16 {
    let r = (v * inv).round();
    if r.is_nan() {
        0
    } else {
        r.clamp(-32768.0, 32767.0) as i16
    }
}

/// The golden quantized pass of GT-set actor `q` of shape `d` on an observation of layout 3
/// (blob format 4's semantics, `onboard::blob`), recomputed from the plain vectors with i64
/// sums, 128-bit products and its own rounding; the digest over the same values in the same
/// order as `onboard`'s probe.
pub fn set_forward(q: &QuantSetActor, d: &SetDims, obs: &[f32]) -> SetGoldenOut {
    let n = gts_in(d, obs.len()).unwrap_or(0).min(d.base.n_gt);
    let e_w = d.embed;
    let mut bytes: Vec<u8> = Vec::new();
    let put16 = |bytes: &mut Vec<u8>, v: &[i16]| {
        for x in v {
            bytes.extend(x.to_le_bytes());
        }
    };
    let inv_in = 1.0f32 / q.s_in;
    let [l1, l2, lc, lq] = &q.layers;
    let mut emb: Vec<Vec<i16>> = Vec::with_capacity(n);
    for k in 0..n {
        let mut xf = [0.0f32; SET_GT_INPUTS];
        gt_inputs(obs, d.base.n_uav, k, &mut xf);
        let x: Vec<i16> = xf.iter().map(|&v| quantize_golden(v, inv_in)).collect();
        let h = dense(&l1.w, &l1.b, &l1.m, &l1.shift, &x);
        let e = dense(&l2.w, &l2.b, &l2.m, &l2.shift, &h);
        put16(&mut bytes, &x);
        put16(&mut bytes, &h);
        put16(&mut bytes, &e);
        emb.push(e);
    }
    let mut ctx: Vec<i16> = (0..e_w)
        .map(|i| {
            if n == 0 {
                return 0;
            }
            let total: i64 = emb.iter().map(|e| i64::from(e[i])).sum();
            // Round half up: ⌊(Σ + ⌊n/2⌋) / n⌋.
            ((total + n as i64 / 2) / n as i64) as i16
        })
        .collect();
    ctx.extend((0..e_w).map(|i| emb.iter().map(|e| e[i]).max().unwrap_or(0).max(0)));
    let inv_ctx = 1.0f32 / q.s_ctx;
    // Entries past a short observation read as 0, as onboard reads them.
    ctx.extend(
        (0..d.global()).map(|i| quantize_golden(obs.get(i).copied().unwrap_or(0.0), inv_ctx)),
    );
    put16(&mut bytes, &ctx);
    let c = dense(&lc.w, &lc.b, &lc.m, &lc.shift, &ctx);
    put16(&mut bytes, &c);
    let qv = dense_linear(&lq.w, &lq.b, &lq.m, &lq.shift, &c);
    put16(&mut bytes, &qv);
    let mut logits = Vec::new();
    for e in &emb {
        let acc: i64 = e
            .iter()
            .zip(&qv)
            .map(|(&a, &b)| i64::from(a) * i64::from(b))
            .sum();
        bytes.extend(acc.to_le_bytes());
        logits.push(acc as f32 * q.deq_sch);
    }
    for (o, acc) in sums(&q.head_w, &q.head_b, &c).into_iter().enumerate() {
        bytes.extend(acc.to_le_bytes());
        logits.push(acc as f32 * q.head_deq[o]);
    }
    SetGoldenOut {
        digest: onboard::blob::crc32(&bytes),
        logits,
    }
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
