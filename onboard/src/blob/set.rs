//! Blob format version 4: the GT-set actor (issue 42; the f32 reference is
//! [`crate::setnet::F32SetActor`]) with int8 weights and int16 activations, and its quantized
//! inference.
//!
//! **API Boundary** — the prefix, the CRC and the payload framing are version 3's (the table in
//! the parent module), with version = 4 and a [`SetHeader`] (postcard) in place of the
//! [`Header`]. `net_kind` names the network (1 = the GT-set network; every other value is
//! refused by value, [`BlobError::UnknownNetKind`]), `k_max` the most GTs it serves
//! (≤ [`MAX_GT`], else [`BlobError::KMaxTooLarge`]), `gt_inputs` the per-GT row (8).
//!
//! Actor section (H₁ encoder width, E embedding, C context, G = 3 + 4(U − 1) global inputs,
//! O_h = 1 + 9 + |𝓛^int| + 3 head outputs):
//!
//! | field | type | count |
//! | --- | --- | --- |
//! | s_in (GT rows), κ_sch, κ_tra, κ_int, s_ctx, deq_sch | f32 | 6 |
//! | encoder 1: W, b, M, shift | i8, i32, i32, i32 | H₁·8, H₁, H₁, H₁ |
//! | encoder 2: W, b, M, shift | i8, i32, i32, i32 | E·H₁, E, E, E |
//! | context: W, b, M, shift | i8, i32, i32, i32 | C·(2E + G), C, C, C |
//! | query: W, b, M, shift | i8, i32, i32, i32 | E·C, E, E, E |
//! | head: W, b, deq | i8, i32, f32 | O_h·C, O_h, O_h |
//!
//! Integer semantics (version 3's layers, plus pooling and the dot product):
//! - x_k = quantize([`gt_inputs`], 1/s_in); h_k and e_k requantized with ReLU, e_k at scale
//!   s_ctx;
//! - mean_i = (Σ_k e_k,i + ⌊n/2⌋) / n (u32, rounding half up; e ≥ 0), max_i = max_k e_k,i
//!   (both 0 with no GT); g = quantize(global entries, 1/s_ctx): the context input
//!   [mean; max; g] has one scale, s_ctx, so it needs no requantization;
//! - c requantized with ReLU; q = clamp(MBQM(b + W c), −32768, 32767), no ReLU;
//! - scheduling logit of GT k: (Σ_i e_k,i q_i, in i64) as f32 · deq_sch (deq_sch = s_ctx s_q);
//! - head: (b + W c) · deq per output, as version 3's head.
//!
//! Pooling and the dot product are integer operations, so the logits are exactly
//! permutation-equivariant in the GTs and equal on every target. The validator applies version
//! 3's rules to every layer (shifts, multipliers, finite scales, sums inside i32).

use super::encoder::{dot_lanes, lane_words, pack_lanes, EmbedLanes, Encoder, Scratch};
use super::view::{le_i32, rd_f32, rd_i32, sums_fit};
use super::*;
use crate::config::{GT_FEATURES, MAX_GT};
use crate::setnet::{
    check_set_dims, gt_inputs, gts_in, SetDims, MAX_CONTEXT_IN, MAX_EMBED, MAX_SET_HIDDEN,
    SET_GT_INPUTS,
};
use core::num::NonZeroU32;

/// Blob format version of the GT-set network.
pub const SET_FORMAT_VERSION: u16 = 4;
/// `net_kind` of the GT-set network.
pub const NET_KIND_SET: u8 = 1;

/// The version-4 header (postcard-encoded).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SetHeader {
    /// Observation layout version (3: the only one the set network reads).
    pub obs_layout: u16,
    /// Method.
    pub method: Method,
    /// Network kind ([`NET_KIND_SET`]).
    pub net_kind: u8,
    /// UAVs the observation is laid out for.
    pub n_uav: u8,
    /// The most GTs the network serves (any K in 1..=k_max).
    pub k_max: u16,
    /// Context width C.
    pub context: u16,
    /// Encoder hidden width H₁.
    pub h1: u16,
    /// Embedding width E.
    pub embed: u16,
    /// Inputs per GT row ([`SET_GT_INPUTS`]).
    pub gt_inputs: u8,
    /// Number of entries of `intervals` in use.
    pub n_int: u8,
    /// 𝓛^int in mini-slots (first `n_int` entries).
    pub intervals: [u16; MAX_INTERVALS],
    /// Number of actor sections (1 = shared by every UAV, else one per UAV).
    pub n_actors: u8,
}

impl SetHeader {
    /// The version-3 view of the same fields (`n_gt` = K_max, `hidden` = C), which the
    /// rest of the runtime reads.
    pub fn common(&self) -> Header {
        Header {
            obs_layout: self.obs_layout,
            method: self.method,
            n_uav: self.n_uav,
            n_gt: self.k_max,
            hidden: self.context,
            n_int: self.n_int,
            intervals: self.intervals,
            n_actors: self.n_actors,
        }
    }

    /// The set shape.
    pub fn set_dims(&self) -> SetDims {
        SetDims {
            base: self.common().dims(),
            h1: usize::from(self.h1),
            embed: usize::from(self.embed),
        }
    }
}

/// Byte offsets of the set prelude's fields.
pub mod set_prelude {
    /// Input scale of the GT rows s_in (f32).
    pub const S_IN: usize = super::prelude::S_IN;
    /// κ (3 × f32).
    pub const KAPPA: usize = super::prelude::KAPPA;
    /// Scale of e_k and of the context input s_ctx (f32).
    pub const S_CTX: usize = 16;
    /// Dequantization of the scheduling dot products s_ctx · s_q (f32).
    pub const DEQ_SCH: usize = 20;
    /// Bytes of the prelude.
    pub const LEN: usize = 24;
}

/// Where one layer of a set section lies: W (i8, rows·cols) at `w`, then b, M and shift
/// (i32, rows each); the head has b and deq (f32) instead.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerAt {
    /// Offset of W.
    pub w: usize,
    /// Output rows.
    pub rows: usize,
    /// Input columns.
    pub cols: usize,
}

impl LayerAt {
    /// Offset of b.
    pub const fn b(&self) -> usize {
        self.w + self.rows * self.cols
    }
    /// Offset of M (of deq for the head).
    pub const fn m(&self) -> usize {
        self.b() + 4 * self.rows
    }
    /// Offset of the shifts.
    pub const fn sh(&self) -> usize {
        self.m() + 4 * self.rows
    }
    /// The end of a requantized layer (W, b, M, shift).
    pub const fn end(&self) -> usize {
        self.sh() + 4 * self.rows
    }
    /// The end of the head (W, b, deq).
    pub const fn head_end(&self) -> usize {
        self.m() + 4 * self.rows
    }
}

/// Byte offsets of one set actor section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SetLayout {
    /// Encoder 1, encoder 2, context, query, head.
    pub layers: [LayerAt; 5],
    /// Total bytes of the section.
    pub len: usize,
}

impl SetLayout {
    /// The layout for `d`, `None` on arithmetic overflow (never for shapes within capacity).
    pub fn new(d: &SetDims) -> Option<SetLayout> {
        let (h1, e, c) = (d.h1, d.embed, d.base.hidden);
        let shapes = [
            (h1, SET_GT_INPUTS),
            (e, h1),
            (c, d.context_in()),
            (e, c),
            (d.head_out(), c),
        ];
        let mut at = set_prelude::LEN;
        let mut layers = [LayerAt {
            w: 0,
            rows: 0,
            cols: 0,
        }; 5];
        for (i, (rows, cols)) in shapes.into_iter().enumerate() {
            let l = LayerAt { w: at, rows, cols };
            // The widths are checked by `check_set_dims` first; these bound every product.
            let words = if i == 4 { 2 } else { 3 };
            let size = rows
                .checked_mul(cols)?
                .checked_add(rows.checked_mul(4 * words)?)?;
            at = at.checked_add(size)?;
            layers[i] = l;
        }
        Some(SetLayout { layers, len: at })
    }
}

/// Decodes and checks a version-4 header: the set shape and its section layout.
pub(super) fn decode(header_bytes: &[u8]) -> Result<(Header, SetDims, SetLayout), BlobError> {
    // The kind and K_max come before the fields a set shape needs, so that an unknown kind is
    // refused by value, not as an undecodable header.
    let (h, rest): (SetHeader, &[u8]) =
        postcard::take_from_bytes(header_bytes).map_err(|_| BlobError::BadHeader)?;
    if !rest.is_empty() || h.method == Method::LstmMappo {
        return Err(BlobError::BadHeader);
    }
    if h.net_kind != NET_KIND_SET {
        return Err(BlobError::UnknownNetKind(h.net_kind));
    }
    if usize::from(h.k_max) > MAX_GT {
        return Err(BlobError::KMaxTooLarge(h.k_max));
    }
    if ObsLayout::from_version(h.obs_layout) != Some(ObsLayout::V3) {
        return Err(BlobError::ObsLayoutMismatch(h.obs_layout));
    }
    let d = h.set_dims();
    if usize::from(h.gt_inputs) != SET_GT_INPUTS
        || check_set_dims(&d).is_err()
        || d.context_in() > MAX_CONTEXT_IN
    {
        return Err(BlobError::BadDims);
    }
    let layout = SetLayout::new(&d).ok_or(BlobError::BadDims)?;
    Ok((h.common(), d, layout))
}

/// The quantization parameters of one set section: scales (s_in, s_ctx, deq_sch) finite and
/// positive, κ finite, multipliers ≥ 0 and shifts in [−31, 30] for the four requantized
/// layers, every row's sums inside i32 ([`sums_fit`]), the head's dequantization finite.
pub(super) fn check_section(l: &SetLayout, s: &[u8]) -> Result<(), BlobError> {
    let positive = |v: f32| v.is_finite() && v > 0.0 && (1.0 / v).is_finite();
    // deq_sch = s_ctx s_q > 0: zero would tie every GT's logit, a negative value invert them.
    let ok = positive(rd_f32(s, set_prelude::S_IN))
        && positive(rd_f32(s, set_prelude::S_CTX))
        && positive(rd_f32(s, set_prelude::DEQ_SCH))
        && (0..3).all(|i| rd_f32(s, set_prelude::KAPPA + 4 * i).is_finite());
    if !ok {
        return Err(BlobError::BadQuantParams);
    }
    for (i, at) in l.layers.iter().enumerate() {
        let w = s.get(at.w..).unwrap_or(&[]);
        let b = s.get(at.b()..).unwrap_or(&[]);
        if !sums_fit(w, b, at.cols, at.rows) {
            return Err(BlobError::BadQuantParams);
        }
        for r in 0..at.rows {
            let v = rd_i32(s, at.m() + 4 * r);
            let valid = if i == 4 {
                f32::from_bits(v as u32).is_finite()
            } else {
                v >= 0 && (-31..=30).contains(&rd_i32(s, at.sh() + 4 * r))
            };
            if !valid {
                return Err(BlobError::BadQuantParams);
            }
        }
    }
    Ok(())
}

/// Where the integer intermediates of a set forward pass go: nowhere for inference
/// ([`NoProbe`]), into a CRC for the golden digest ([`CrcProbe`]), so that no trace of K rows
/// need be stored.
pub trait Probe {
    /// A run of int16 values.
    fn i16s(&mut self, v: &[i16]);
    /// A run of i32 values.
    fn i32s(&mut self, v: &[i32]);
    /// One i64 value.
    fn i64(&mut self, v: i64);
}

/// The probe of inference: records nothing (every call compiles away).
pub struct NoProbe;

impl Probe for NoProbe {
    #[inline(always)]
    fn i16s(&mut self, _: &[i16]) {}
    #[inline(always)]
    fn i32s(&mut self, _: &[i32]) {}
    #[inline(always)]
    fn i64(&mut self, _: i64) {}
}

/// A CRC-32 over every value fed, little-endian, in order (finish with [`CrcProbe::digest`]).
pub struct CrcProbe(u32);

impl Default for CrcProbe {
    fn default() -> Self {
        CrcProbe(!0)
    }
}

impl CrcProbe {
    /// The CRC-32 of everything fed so far.
    pub fn digest(&self) -> u32 {
        !self.0
    }
}

impl Probe for CrcProbe {
    fn i16s(&mut self, v: &[i16]) {
        for x in v {
            self.0 = crc32_update(self.0, &x.to_le_bytes());
        }
    }
    fn i32s(&mut self, v: &[i32]) {
        for x in v {
            self.0 = crc32_update(self.0, &x.to_le_bytes());
        }
    }
    fn i64(&mut self, v: i64) {
        self.0 = crc32_update(self.0, &v.to_le_bytes());
    }
}

/// A set actor section, validated.
#[derive(Debug, Clone, Copy)]
pub(super) struct SetSection<'a> {
    pub dims: SetDims,
    pub layout: SetLayout,
    pub s: &'a [u8],
}

impl SetSection<'_> {
    fn part(&self, a: usize, b: usize) -> &[u8] {
        self.s.get(a..b).unwrap_or(&[])
    }

    /// One requantized layer: `x` in, `out[..rows]` out (ReLU, or a clamp to int16).
    #[inline]
    fn layer(&self, i: usize, x: &[i16], out: &mut [i16], relu: bool, acc: &mut [i32]) {
        let Some(&at) = self.layout.layers.get(i) else {
            return;
        };
        let rows = at.rows.min(out.len()).min(acc.len());
        let Some(acc) = acc.get_mut(..rows) else {
            return;
        };
        crate::kernel::matvec_i8(self.part(at.w, at.b()), x, acc);
        let (b, m, sh) = (
            self.part(at.b(), at.m()),
            self.part(at.m(), at.sh()),
            self.part(at.sh(), at.end()),
        );
        for ((((o, &a), b), m), sh) in out
            .iter_mut()
            .zip(acc.iter())
            .zip(b.chunks_exact(4))
            .zip(m.chunks_exact(4))
            .zip(sh.chunks_exact(4))
        {
            let a = le_i32(b).wrapping_add(a);
            *o = if relu {
                requantize_relu(a, le_i32(m), le_i32(sh))
            } else {
                crate::quant::requantize_validated(a, le_i32(m), le_i32(sh))
                    .clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16
            };
        }
    }

    /// The quantized forward pass on an observation of layout 3 (its length gives K), every
    /// integer intermediate fed to `probe` in the order of the GLD1 set digest: for each GT
    /// x_k, h_k, e_k; then the context input [mean; max; g], c, q, the K dot products (i64)
    /// and the head accumulators (i32).
    #[inline(never)]
    pub fn forward(&self, obs: &[f32], probe: &mut impl Probe, out: &mut [f32; MAX_OUT]) {
        let d = &self.dims;
        let n = gts_in(d, obs.len())
            .unwrap_or(0)
            .min(d.base.n_gt)
            .min(MAX_GT);
        let (h1, e_w, c_w) = (
            d.h1.min(MAX_SET_HIDDEN),
            d.embed.min(MAX_EMBED),
            d.base.hidden.min(MAX_HIDDEN),
        );
        let s = self.s;
        let inv_in = 1.0 / rd_f32(s, set_prelude::S_IN);
        let inv_ctx = 1.0 / rd_f32(s, set_prelude::S_CTX);
        // One accumulator buffer for every layer (the kernel overwrites it, never adds).
        let mut acc = [0i32; MAX_HIDDEN];
        // The encoder's requantization parameters, read out of the blob once, not per GT.
        let [w0, w1, ..] = self.layout.layers;
        let enc = Encoder::new(self.s, &w0, &w1);
        let mut scratch = Scratch::default();
        // Every GT's embedding in lane pairs, kept for the dot products (8 KiB at most), in a
        // `heapless::Vec`: its storage is not cleared (clearing 8 KiB cost more than the
        // encoder of a GT), and each GT's row is pushed whole (aligned word moves).
        let mut emb: heapless::Vec<EmbedLanes, MAX_GT> = heapless::Vec::new();
        let mut sum = [0u32; MAX_EMBED];
        let mut ctx_in = [0i16; MAX_CONTEXT_IN];
        let mut h = [0i16; MAX_SET_HIDDEN];
        let mut e_k = [0i16; MAX_EMBED];
        let mut el: EmbedLanes = [0; MAX_EMBED / 2];
        for k in 0..n {
            let e = &mut e_k[..e_w];
            let mut xf = [0.0f32; SET_GT_INPUTS];
            gt_inputs(obs, d.base.n_uav, k, &mut xf);
            let mut x = [0i16; SET_GT_INPUTS];
            for (q, &v) in x.iter_mut().zip(&xf) {
                *q = quantize(v, inv_in);
            }
            enc.run(&x, &mut h[..h1], e, &mut el, &mut scratch);
            probe.i16s(&x);
            probe.i16s(&h[..h1]);
            probe.i16s(e);
            // e ≥ 0 (ReLU), so `as u32` is the value and 0 the max of no GT.
            let (_, max) = ctx_in.split_at_mut(e_w);
            for ((s, m), &v) in sum.iter_mut().zip(max.iter_mut()).zip(e.iter()) {
                *s = s.wrapping_add(v as u32);
                *m = (*m).max(v);
            }
            // n ≤ K_max ≤ MAX_GT GTs: never full.
            let _ = emb.push(el);
        }
        if let Some(nz) = NonZeroU32::new(n as u32) {
            let half = n as u32 / 2;
            for (m, &s) in ctx_in.iter_mut().zip(&sum).take(e_w) {
                // ≤ 128 · 32767 + 64 < 2³², and the mean of values ≤ 32767 is ≤ 32767.
                *m = (s.wrapping_add(half) / nz) as i16;
            }
        }
        let g = d.global().min(MAX_CONTEXT_IN.saturating_sub(2 * e_w));
        for (q, &v) in ctx_in.iter_mut().skip(2 * e_w).take(g).zip(obs) {
            *q = quantize(v, inv_ctx);
        }
        let ci = (2 * e_w + g).min(MAX_CONTEXT_IN);
        probe.i16s(&ctx_in[..ci]);
        let mut c = [0i16; MAX_HIDDEN];
        self.layer(2, &ctx_in[..ci], &mut c[..c_w], true, &mut acc);
        probe.i16s(&c[..c_w]);
        let mut q = [0i16; MAX_EMBED];
        self.layer(3, &c[..c_w], &mut q[..e_w], false, &mut acc);
        probe.i16s(&q[..e_w]);
        let deq_sch = rd_f32(s, set_prelude::DEQ_SCH);
        let mut ql: EmbedLanes = [0; MAX_EMBED / 2];
        pack_lanes(&q[..e_w], &mut ql);
        for (logit, e) in out.iter_mut().zip(&emb) {
            let acc = dot_lanes(e, &ql, lane_words(e_w));
            probe.i64(acc);
            // An i64 to f32 conversion is a library call on Cortex-M4F; a sum that fits i32
            // (nearly all) converts in one instruction to the same value (both round to
            // nearest, ties to even). `black_box` keeps the compiler from merging the two
            // conversions back into the library call (it knows they agree).
            let v = match i32::try_from(acc) {
                Ok(a) => core::hint::black_box(a) as f32,
                Err(_) => acc as f32,
            };
            *logit = v * deq_sch;
        }
        // "No GT", trajectory, interval and gates from the context, after the K GT logits.
        let head = self.layout.layers[4];
        let o = head.rows.min(MAX_OUT.saturating_sub(n));
        let mut head_acc = [0i32; MAX_OUT];
        let acc = &mut head_acc[..o];
        crate::kernel::matvec_i8(self.part(head.w, head.b()), &c[..c_w], acc);
        let (b, deq) = (
            self.part(head.b(), head.m()),
            self.part(head.m(), head.head_end()),
        );
        for (((logit, a), b), dq) in out
            .iter_mut()
            .skip(n)
            .zip(acc.iter_mut())
            .zip(b.chunks_exact(4))
            .zip(deq.chunks_exact(4))
        {
            *a = le_i32(b).wrapping_add(*a);
            *logit = *a as f32 * f32::from_le_bytes([dq[0], dq[1], dq[2], dq[3]]);
        }
        probe.i32s(acc);
    }
}

// A GT row reads the observation's GT entries in the order `gt_inputs` documents.
const _: () = assert!(SET_GT_INPUTS == GT_FEATURES + 2);
