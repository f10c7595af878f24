//! The integer golden model of the int8 path, and golden vectors for firmware.
//!
//! [`forward`] recomputes the int8 forward pass from the plain vectors of a [`QuantActor`] —
//! not from the blob bytes and not with `onboard`'s fixed-point helpers — using 128-bit
//! products and explicit rounding, so that agreement with `onboard::blob::QActor` bit for bit
//! is evidence for both.
//!
//! Golden vector file (`GLD1`, little-endian), read by the firmware test program:
//!
//! ```text
//! magic "GLD1" | version u16 = 1 | count u16
//! params: 17 × f32 (area, v_max, tau, d_safe, neighbor_radius, a_s, b_s, xi_los, xi_nlos,
//!         carrier, height_diff, tx_power_w, noise_w, gamma_th, aoi_th_lp, aoi_th_sp, e_init)
//!         q_max_lp u16, q_max_sp u16, minislots u16, n_int u16, intervals 8 × u16
//! count × vector:
//!   id u8, n_neighbors u8, n_gt u16, x f32, y f32, energy f32,
//!   n_neighbors × (id u32, x f32, y f32),
//!   n_gt × (x f32, y f32, aoi_lp f32, aoi_sp f32, q_lp u16, q_sp u16),
//!   expected: gt u16, mv u16, interval u16, reserved u16, digest u32
//! ```
//!
//! The digest is the CRC-32 of the quantized input, both hidden layers (as bytes) and the head
//! accumulators (i32 LE) of the int8 forward pass.

use crate::quantize::QuantActor;
use onboard::blob::{crc32, QActor, QTrace};
use onboard::mlp::Dims;
use onboard::{LocalView, Params};

/// Integer intermediates and dequantized logits of the golden model.
#[derive(Debug, Clone, PartialEq)]
pub struct GoldenOut {
    /// Quantized input.
    pub x: Vec<i8>,
    /// First hidden layer.
    pub h1: Vec<i8>,
    /// Second hidden layer.
    pub h2: Vec<i8>,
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

fn dense(w: &[i8], b: &[i32], m: &[i32], sh: &[i32], x: &[i8], z: i32) -> Vec<i8> {
    let n = x.len();
    (0..b.len())
        .map(|o| {
            let mut acc = i64::from(b[o]);
            for i in 0..n {
                acc += i64::from(w[o * n + i]) * i64::from(x[i]);
            }
            let acc = acc as i32;
            (z + requantize(acc, m[o], sh[o])).clamp(z, 127) as i8
        })
        .collect()
}

/// The golden int8 forward pass of actor `q` with shape `dims` on `obs`.
pub fn forward(q: &QuantActor, dims: &Dims, obs: &[f32]) -> GoldenOut {
    let inv = 1.0f32 / q.s_in;
    let x: Vec<i8> = obs[..dims.obs()]
        .iter()
        .map(|&v| {
            let r = (v * inv).round();
            if r.is_nan() {
                q.z_in.clamp(-128, 127) as i8
            } else {
                (r.clamp(-1000.0, 1000.0) as i32 + q.z_in).clamp(-128, 127) as i8
            }
        })
        .collect();
    let h1 = dense(&q.l1.w, &q.l1.b, &q.l1.m, &q.l1.shift, &x, q.z1);
    let h2 = dense(&q.l2.w, &q.l2.b, &q.l2.m, &q.l2.shift, &h1, q.z2);
    let h = dims.hidden;
    let acc3: Vec<i32> = (0..q.b3.len())
        .map(|o| {
            let mut acc = i64::from(q.b3[o]);
            for i in 0..h {
                acc += i64::from(q.w3[o * h + i]) * i64::from(h2[i]);
            }
            acc as i32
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

/// The digest of an int8 forward pass (see the module docs).
pub fn digest(x: &[i8], h1: &[i8], h2: &[i8], acc3: &[i32]) -> u32 {
    let mut bytes: Vec<u8> = Vec::new();
    bytes.extend(x.iter().map(|&v| v as u8));
    bytes.extend(h1.iter().map(|&v| v as u8));
    bytes.extend(h2.iter().map(|&v| v as u8));
    acc3.iter().for_each(|a| bytes.extend(a.to_le_bytes()));
    crc32(&bytes)
}

/// The digest of `onboard`'s own int8 pass.
pub fn onboard_digest(actor: &QActor<'_>, dims: &Dims, obs: &[f32]) -> u32 {
    let mut t = QTrace::default();
    let mut out = [0.0f32; onboard::MAX_OUT];
    actor.forward_traced(obs, &mut t, &mut out);
    digest(
        &t.x[..dims.obs()],
        &t.h1[..dims.hidden],
        &t.h2[..dims.hidden],
        &t.acc3[..dims.out()],
    )
}

fn put_f32(out: &mut Vec<u8>, v: f32) {
    out.extend(v.to_le_bytes());
}

fn put_u16(out: &mut Vec<u8>, v: u16) {
    out.extend(v.to_le_bytes());
}

/// Serializes params and vectors with their expected decision and digest into a `GLD1` file.
pub fn write_vectors(p: &Params, vectors: &[(LocalView, onboard::Decision, u32)]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend(b"GLD1");
    put_u16(&mut out, 1);
    put_u16(&mut out, vectors.len() as u16);
    let c = &p.channel;
    for v in [
        p.area_m,
        p.v_max_mps,
        p.tau_s,
        p.d_safe_m,
        p.neighbor_radius_m,
        c.a_s,
        c.b_s,
        c.xi_los_db,
        c.xi_nlos_db,
        c.carrier_hz,
        c.height_diff_m,
        c.tx_power_w,
        c.noise_w,
        p.gamma_th,
        p.aoi_th_lp_s,
        p.aoi_th_sp_s,
        p.e_init_j,
    ] {
        put_f32(&mut out, v);
    }
    put_u16(&mut out, p.q_max_lp);
    put_u16(&mut out, p.q_max_sp);
    put_u16(&mut out, p.minislots);
    put_u16(&mut out, p.intervals.len() as u16);
    for i in 0..onboard::MAX_INTERVALS {
        put_u16(&mut out, p.intervals.get(i).copied().unwrap_or(0));
    }
    for (view, d, dig) in vectors {
        out.push(view.id);
        out.push(view.neighbors.len() as u8);
        put_u16(&mut out, view.gts.len() as u16);
        put_f32(&mut out, view.x);
        put_f32(&mut out, view.y);
        put_f32(&mut out, view.energy_j);
        for n in &view.neighbors {
            out.extend(u32::from(n.id).to_le_bytes());
            put_f32(&mut out, n.x);
            put_f32(&mut out, n.y);
        }
        for g in &view.gts {
            put_f32(&mut out, g.x);
            put_f32(&mut out, g.y);
            put_f32(&mut out, g.aoi_lp_s);
            put_f32(&mut out, g.aoi_sp_s);
            put_u16(&mut out, g.q_lp);
            put_u16(&mut out, g.q_sp);
        }
        put_u16(&mut out, d.gt as u16);
        put_u16(&mut out, d.mv as u16);
        put_u16(&mut out, d.interval as u16);
        put_u16(&mut out, 0);
        out.extend(dig.to_le_bytes());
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
