//! Post-training quantization of a GT-set policy into blob format 4 (`onboard::blob`'s set
//! section): the MLP's scheme (int8 weights per output channel rounded by GPTQ on each layer's
//! calibration inputs, bias correction, int16 activations per tensor) applied layer by layer
//! to the encoder, context, query and head.
//!
//! Scales, from the float policy's own rollouts:
//! - s_in: max |x| over every GT row x_k (`onboard::setnet::gt_inputs`);
//! - s_h: max of the encoder's hidden layer;
//! - s_ctx: max of the embeddings e_k and of |g|, the global entries: the context input
//!   [mean e; max e; g] shares it, so the onboard concatenation needs no requantization;
//! - s_c: max of the context; s_q: max |q|; the dot products dequantize with s_ctx s_q.
//!
//! The encoder's calibration inputs are the GT rows of the calibration observations,
//! subsampled evenly to at most [`MAX_ROWS`] for GPTQ and the bias correction.

use super::{corrected_bias, fold_bias, gptq, layer, symmetric, QuantLayer};
use host_sim::model::{FloatPolicy, FloatSetActor};
use onboard::blob::{
    crc32, set_prelude, Method, SetHeader, SetLayout, MAGIC, NET_KIND_SET, SET_FORMAT_VERSION,
};
use onboard::mlp::dense_f32;
use onboard::setnet::{gt_inputs, gts_in, SetDims, SET_GT_INPUTS};

/// The most per-GT rows the encoder's GPTQ and bias correction use.
pub const MAX_ROWS: usize = 8192;

/// One quantized GT-set actor (plain vectors; the blob serializes them).
#[derive(Debug, Clone, PartialEq)]
pub struct QuantSetActor {
    /// Scale of the GT rows s_in.
    pub s_in: f32,
    /// κ.
    pub kappa: [f32; 3],
    /// Scale of the embeddings and of the context input s_ctx.
    pub s_ctx: f32,
    /// Dequantization of the scheduling dot products, s_ctx s_q.
    pub deq_sch: f32,
    /// Encoder 1, encoder 2, context, query.
    pub layers: [QuantLayer; 4],
    /// Head weights (O_h·C).
    pub head_w: Vec<i8>,
    /// Head folded biases.
    pub head_b: Vec<i32>,
    /// Head dequantization scales s_c · s_w.
    pub head_deq: Vec<f32>,
}

/// A quantized GT-set policy: header plus actors.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantSetPolicy {
    /// Shape (K_max, widths).
    pub dims: SetDims,
    /// Method.
    pub method: Method,
    /// 𝓛^int.
    pub intervals: Vec<u16>,
    /// Actors.
    pub actors: Vec<QuantSetActor>,
}

/// The f32 intermediates of one observation: its GT rows, their hidden layers and
/// embeddings, the context input, the context and the query.
struct Pass {
    rows: Vec<[f32; SET_GT_INPUTS]>,
    hidden: Vec<Vec<f32>>,
    emb: Vec<Vec<f32>>,
    ctx_in: Vec<f32>,
    c: Vec<f32>,
    q: Vec<f32>,
}

/// The f32 forward pass of `a` on `obs`, as `onboard::setnet::F32SetActor` computes it.
fn pass(a: &FloatSetActor, d: &SetDims, obs: &[f32]) -> Pass {
    let n = gts_in(d, obs.len()).unwrap_or(0).min(d.base.n_gt);
    let e_w = d.embed;
    let [(w1, b1), (w2, b2), (wc, bc), (wq, bq), _] = &a.layers;
    let mut p = Pass {
        rows: Vec::with_capacity(n),
        hidden: Vec::with_capacity(n),
        emb: Vec::with_capacity(n),
        ctx_in: vec![0.0; d.context_in()],
        c: vec![0.0; d.base.hidden],
        q: vec![0.0; e_w],
    };
    for k in 0..n {
        let mut x = [0.0f32; SET_GT_INPUTS];
        gt_inputs(obs, d.base.n_uav, k, &mut x);
        let mut h = vec![0.0f32; d.h1];
        dense_f32(w1, b1, &x, &mut h, true);
        let mut e = vec![0.0f32; e_w];
        dense_f32(w2, b2, &h, &mut e, true);
        for i in 0..e_w {
            p.ctx_in[i] += e[i];
            p.ctx_in[e_w + i] = p.ctx_in[e_w + i].max(e[i]);
        }
        p.rows.push(x);
        p.hidden.push(h);
        p.emb.push(e);
    }
    if n > 0 {
        let inv = 1.0 / n as f32;
        for v in &mut p.ctx_in[..e_w] {
            *v *= inv;
        }
    }
    let g = d.global();
    p.ctx_in[2 * e_w..2 * e_w + g].copy_from_slice(&obs[..g]);
    dense_f32(wc, bc, &p.ctx_in, &mut p.c, true);
    dense_f32(wq, bq, &p.c, &mut p.q, false);
    p
}

fn max_abs(v: &[f32], m: f32) -> f32 {
    v.iter().fold(m, |m, &x| m.max(x.abs()))
}

/// Every `step`-th element, so that at most `max` are kept.
fn subsample<T: Clone>(v: Vec<T>, max: usize) -> Vec<T> {
    let step = v.len().div_ceil(max.max(1)).max(1);
    v.into_iter().step_by(step).collect()
}

/// Quantizes one float set actor of shape `d`, calibrated on the observations `data`.
pub fn quantize_set_actor(a: &FloatSetActor, d: &SetDims, data: &[Vec<f32>]) -> QuantSetActor {
    let passes: Vec<Pass> = data.iter().map(|o| pass(a, d, o)).collect();
    let (mut m_in, mut m_h, mut m_ctx, mut m_c, mut m_q) = (0.0f32, 0.0f32, 0.0f32, 0.0, 0.0);
    for p in &passes {
        for x in &p.rows {
            m_in = max_abs(x, m_in);
        }
        for h in &p.hidden {
            m_h = max_abs(h, m_h);
        }
        // The context input holds the pooled embeddings and g: its max covers both.
        m_ctx = max_abs(&p.ctx_in, m_ctx);
        m_c = max_abs(&p.c, m_c);
        m_q = max_abs(&p.q, m_q);
    }
    let (s_in, s_h, s_ctx, s_c, s_q) = (
        symmetric(m_in),
        symmetric(m_h),
        symmetric(m_ctx),
        symmetric(m_c),
        symmetric(m_q),
    );
    let rows: Vec<Vec<f32>> = subsample(
        passes
            .iter()
            .flat_map(|p| p.rows.iter().map(|x| x.to_vec()))
            .collect(),
        MAX_ROWS,
    );
    let hidden: Vec<Vec<f32>> = subsample(
        passes
            .iter()
            .flat_map(|p| p.hidden.iter().cloned())
            .collect(),
        MAX_ROWS,
    );
    let ctx_in: Vec<Vec<f32>> = passes.iter().map(|p| p.ctx_in.clone()).collect();
    let cs: Vec<Vec<f32>> = passes.iter().map(|p| p.c.clone()).collect();
    let (h1, e, c) = (d.h1, d.embed, d.base.hidden);
    let shapes = [
        (h1, SET_GT_INPUTS, &rows, s_in, s_h),
        (e, h1, &hidden, s_h, s_ctx),
        (c, d.context_in(), &ctx_in, s_ctx, s_c),
        (e, c, &cs, s_c, s_q),
    ];
    let layers = core::array::from_fn(|i| {
        let (out, cols, xs, s_x, s_y) = shapes[i];
        let (w, b) = &a.layers[i];
        let wq = gptq::quantize_weights(w, out, cols, xs);
        let bf = corrected_bias(w, &wq, b, cols, xs);
        layer(wq, &bf, cols, s_x, s_y)
    });
    let (wh, bh) = &a.layers[4];
    let qh = gptq::quantize_weights(wh, d.head_out(), c, &cs);
    let bhf = corrected_bias(wh, &qh, bh, c, &cs);
    let (head_w, sw) = qh;
    let head_b = fold_bias(&bhf, &head_w, c, f64::from(s_c), &sw);
    let head_deq = sw.iter().map(|&s| (f64::from(s_c) * s) as f32).collect();
    QuantSetActor {
        s_in,
        kappa: a.kappa,
        s_ctx,
        deq_sch: (f64::from(s_ctx) * f64::from(s_q)) as f32,
        layers,
        head_w,
        head_b,
        head_deq,
    }
}

/// Quantizes every actor of a GT-set policy; actor a is calibrated on the observations of the
/// UAVs it flies (`obs[u]`: UAV u's, as [`super::rollout_observations`] gives them).
pub fn quantize_set_actors(p: &FloatPolicy, obs: &[Vec<Vec<f32>>]) -> Option<QuantSetPolicy> {
    let set = p.set.as_ref()?;
    let d = p.set_dims()?;
    let actors = set
        .actors
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let data = if set.actors.len() == 1 {
                obs.concat()
            } else {
                obs.get(i).cloned().unwrap_or_default()
            };
            quantize_set_actor(a, &d, &data)
        })
        .collect();
    Some(QuantSetPolicy {
        dims: d,
        method: p.method,
        intervals: p.intervals.clone(),
        actors,
    })
}

impl QuantSetPolicy {
    /// The version-4 header.
    pub fn header(&self) -> SetHeader {
        let mut intervals = [0u16; onboard::MAX_INTERVALS];
        for (slot, &v) in intervals.iter_mut().zip(&self.intervals) {
            *slot = v;
        }
        let b = &self.dims.base;
        SetHeader {
            obs_layout: b.layout.version(),
            method: self.method,
            net_kind: NET_KIND_SET,
            n_uav: b.n_uav as u8,
            k_max: b.n_gt as u16,
            context: b.hidden as u16,
            h1: self.dims.h1 as u16,
            embed: self.dims.embed as u16,
            gt_inputs: SET_GT_INPUTS as u8,
            n_int: b.n_int as u8,
            intervals,
            n_actors: self.actors.len() as u8,
        }
    }

    /// Serializes to blob format 4 (`onboard::blob`'s set section).
    pub fn to_blob(&self) -> Vec<u8> {
        self.to_blob_with(&self.header())
    }

    /// [`QuantSetPolicy::to_blob`] with a given header (tests write inconsistent ones).
    pub fn to_blob_with(&self, h: &SetHeader) -> Vec<u8> {
        let header = postcard::to_allocvec(h).expect("header serializes");
        let layout = SetLayout::new(&self.dims).expect("dimensions fit the layout");
        let mut payload = Vec::with_capacity(layout.len * self.actors.len());
        let i32s = |v: &[i32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let i8s = |v: &[i8]| v.iter().map(|&x| x as u8).collect::<Vec<u8>>();
        for a in &self.actors {
            let mut sec = vec![0u8; layout.len];
            let mut put =
                |at: usize, bytes: Vec<u8>| sec[at..at + bytes.len()].copy_from_slice(&bytes);
            put(set_prelude::S_IN, f32s(&[a.s_in]));
            put(set_prelude::KAPPA, f32s(&a.kappa));
            put(set_prelude::S_CTX, f32s(&[a.s_ctx]));
            put(set_prelude::DEQ_SCH, f32s(&[a.deq_sch]));
            for (l, at) in a.layers.iter().zip(&layout.layers) {
                put(at.w, i8s(&l.w));
                put(at.b(), i32s(&l.b));
                put(at.m(), i32s(&l.m));
                put(at.sh(), i32s(&l.shift));
            }
            let head = layout.layers[4];
            put(head.w, i8s(&a.head_w));
            put(head.b(), i32s(&a.head_b));
            put(head.m(), f32s(&a.head_deq));
            payload.extend(sec);
        }
        let mut out = Vec::with_capacity(16 + header.len() + payload.len());
        out.extend(MAGIC);
        out.extend(SET_FORMAT_VERSION.to_le_bytes());
        out.extend((header.len() as u16).to_le_bytes());
        out.extend(&header);
        out.extend((payload.len() as u32).to_le_bytes());
        out.extend(payload);
        let crc = crc32(&out);
        out.extend(crc.to_le_bytes());
        out
    }
}
