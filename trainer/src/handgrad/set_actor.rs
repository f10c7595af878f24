//! The GT-set actor's trunk by hand (issue 42; the network of `onboard::setnet` and
//! [`crate::set_net::SetActorVars`]): forward to the policy and gate logits in the MLP's
//! layout, and backward from their gradient. The fusion, masked log-softmax and surrogate
//! around it are [`super::actor`]'s, shared with the MLP.
//!
//! Forward, per row r with K GT rows x_k (`onboard::setnet::gt_inputs`, computed from the
//! recorded observation: inputs carry no gradient), presence m_k and global entries g:
//! h_k = ReLU(W₁ x_k + b₁), e_k = m_k ReLU(W₂ h_k + b₂) (every GT of every row in one
//! product), mean = Σ_k e_k / max(Σ_k m_k, 1), max = max_k e_k,
//! c = ReLU(W_c [mean; max; g] + b_c), q = W_q c + b_q, sch_k = ⟨e_k, q⟩ and
//! ["no GT" | moves | intervals | gates] = W_h c + b_h.
//!
//! Backward, from ∂sch_k and ∂head:
//! - ∂c = W_hᵀ ∂head (the gate rows' part left out when the gate input is detached) + W_qᵀ ∂q,
//!   with ∂q = Σ_k ∂sch_k e_k;
//! - ∂[mean; max; g] = W_cᵀ (∂c · [a_c ≥ 0]);
//! - ∂e_k = ∂sch_k q + ∂mean / max(Σm, 1) + ∂max · [e_k = max] (the whole gradient to every
//!   tied maximum, as candle's `max` backward does; ties at 0 are common after the ReLU), then
//!   times m_k and through the encoder's two ReLU layers.

use super::gemm;
use super::layout::{ActorAt, SetAt};
use super::math::split_wb;
use onboard::setnet::SET_GT_INPUTS;

/// The trunk's activations and gradients for up to `cap` rows of K GTs.
#[derive(Debug, Default)]
pub struct SetWork {
    x: Vec<f32>,
    present: Vec<f32>,
    a1: Vec<f32>,
    h1: Vec<f32>,
    a2: Vec<f32>,
    e: Vec<f32>,
    ctx_in: Vec<f32>,
    a_c: Vec<f32>,
    c: Vec<f32>,
    q: Vec<f32>,
    head: Vec<f32>,
    g_head: Vec<f32>,
    g_c: Vec<f32>,
    g_cq: Vec<f32>,
    g_q: Vec<f32>,
    g_in: Vec<f32>,
    g_e: Vec<f32>,
    g_h1: Vec<f32>,
    /// The number of present GTs per row, at least 1.
    count: Vec<f32>,
}

impl SetWork {
    /// Buffers for `cap` rows of the set actor `s` with `o` outputs per row.
    pub fn new(cap: usize, s: &SetAt, o: usize) -> Self {
        let d = &s.dims;
        let k = d.base.n_gt;
        let (h1, e, c) = (d.h1, d.embed, d.base.hidden);
        let m = |n: usize| vec![0.0f32; cap * n];
        let n_head = o - k;
        SetWork {
            x: m(k * SET_GT_INPUTS),
            present: m(k),
            a1: m(k * h1),
            h1: m(k * h1),
            a2: m(k * e),
            e: m(k * e),
            ctx_in: m(d.context_in()),
            a_c: m(c),
            c: m(c),
            q: m(e),
            head: m(n_head),
            g_head: m(n_head),
            g_c: m(c),
            g_cq: m(c),
            g_q: m(e),
            g_in: m(d.context_in()),
            g_e: m(k * e),
            g_h1: m(k * h1),
            count: m(1),
        }
    }
}

/// The forward pass on the observations `obs` (`n` rows of `dim` entries, gathered by the
/// caller): writes each row's logits and gate logits into `out` (`n × o`).
pub fn forward(
    theta: &[f32],
    at: &ActorAt,
    s: &SetAt,
    w: &mut SetWork,
    obs: &[f32],
    n: usize,
    out: &mut [f32],
) {
    let d = &s.dims;
    let (k, g) = (d.base.n_gt, d.global());
    let (h1, e, c) = (d.h1, d.embed, d.base.hidden);
    let (dim, o) = (at.obs, at.logits + 3);
    let t = |r: &std::ops::Range<usize>| &theta[r.clone()];
    // Every row has the batch's observation length, so the same GT count.
    let gts = onboard::setnet::gts_in(d, dim).unwrap_or(0).min(k);
    for r in 0..n {
        let row = &obs[r * dim..(r + 1) * dim];
        for j in 0..k {
            let x: &mut [f32; SET_GT_INPUTS] = (&mut w.x
                [(r * k + j) * SET_GT_INPUTS..(r * k + j + 1) * SET_GT_INPUTS])
                .try_into()
                .expect("one GT row");
            if j < gts {
                onboard::setnet::gt_inputs(row, d.base.n_uav, j, x);
                w.present[r * k + j] = 1.0;
            } else {
                x.fill(0.0);
                w.present[r * k + j] = 0.0;
            }
        }
        w.count[r] = (gts as f32).max(1.0);
        w.ctx_in[r * d.context_in() + 2 * e..(r + 1) * d.context_in()].copy_from_slice(&row[..g]);
    }
    let rows = n * k;
    let [(w1, b1), (w2, b2), (wc, bc), (wq, bq)] = &s.layers;
    gemm::forward(&w.x, t(w1), t(b1), &mut w.a1, rows);
    gemm::relu(&w.a1[..rows * h1], &mut w.h1[..rows * h1]);
    gemm::forward(&w.h1, t(w2), t(b2), &mut w.a2, rows);
    for (i, (ev, &av)) in w.e[..rows * e].iter_mut().zip(&w.a2).enumerate() {
        *ev = av.max(0.0) * w.present[i / e];
    }
    let ci = d.context_in();
    for r in 0..n {
        let (mean, rest) = w.ctx_in[r * ci..(r + 1) * ci].split_at_mut(e);
        let max = &mut rest[..e];
        mean.fill(0.0);
        max.fill(0.0);
        for j in 0..k {
            let ej = &w.e[(r * k + j) * e..(r * k + j + 1) * e];
            for i in 0..e {
                mean[i] += ej[i];
                max[i] = max[i].max(ej[i]);
            }
        }
        let inv = w.count[r];
        mean.iter_mut().for_each(|v| *v /= inv);
    }
    gemm::forward(&w.ctx_in, t(wc), t(bc), &mut w.a_c, n);
    gemm::relu(&w.a_c[..n * c], &mut w.c[..n * c]);
    gemm::forward(&w.c, t(wq), t(bq), &mut w.q, n);
    gemm::forward(&w.c, t(&at.w3), t(&at.b3), &mut w.head, n);
    let n_head = o - k;
    for r in 0..n {
        let q = &w.q[r * e..(r + 1) * e];
        let dst = &mut out[r * o..(r + 1) * o];
        for j in 0..k {
            dst[j] = gemm::dot(&w.e[(r * k + j) * e..(r * k + j + 1) * e], q);
        }
        dst[k..].copy_from_slice(&w.head[r * n_head..(r + 1) * n_head]);
    }
}

/// Adds the trunk's parameter gradients to `grad` from the gradient of the `n` rows' outputs
/// `g_out` (`n × o`, as [`forward`] wrote them); with `detach_gate` the gate rows' gradient
/// stops at their weights.
#[allow(clippy::too_many_arguments)]
pub fn backward(
    theta: &[f32],
    grad: &mut [f32],
    at: &ActorAt,
    s: &SetAt,
    w: &mut SetWork,
    g_out: &[f32],
    n: usize,
    detach_gate: bool,
) {
    let d = &s.dims;
    let k = d.base.n_gt;
    let (h1, e, c) = (d.h1, d.embed, d.base.hidden);
    let o = at.logits + 3;
    let n_head = o - k;
    let ci = d.context_in();
    let t = |r: &std::ops::Range<usize>| &theta[r.clone()];
    let [(w1, b1), (w2, b2), (wc, bc), (wq, bq)] = &s.layers;
    for r in 0..n {
        w.g_head[r * n_head..(r + 1) * n_head].copy_from_slice(&g_out[r * o + k..(r + 1) * o]);
    }
    let (gw, gb) = split_wb(grad, &at.w3, &at.b3);
    gemm::weight_grad(&w.g_head, &w.c, gw, gb, n);
    if detach_gate {
        for r in 0..n {
            w.g_head[(r + 1) * n_head - 3..(r + 1) * n_head].fill(0.0);
        }
    }
    gemm::input_grad(&w.g_head, t(&at.w3), &mut w.g_c, n, n_head);
    // ∂q = Σ_k ∂sch_k e_k; ∂e_k = ∂sch_k q (the pooling's part added below).
    for r in 0..n {
        let gs = &g_out[r * o..r * o + k];
        let gq = &mut w.g_q[r * e..(r + 1) * e];
        gq.fill(0.0);
        let q = &w.q[r * e..(r + 1) * e];
        for (j, &g) in gs.iter().enumerate() {
            let at_j = (r * k + j) * e..(r * k + j + 1) * e;
            for ((gqi, &ei), (gei, &qi)) in gq
                .iter_mut()
                .zip(&w.e[at_j.clone()])
                .zip(w.g_e[at_j].iter_mut().zip(q))
            {
                *gqi += g * ei;
                *gei = g * qi;
            }
        }
    }
    let (gw, gb) = split_wb(grad, wq, bq);
    gemm::weight_grad(&w.g_q, &w.c, gw, gb, n);
    gemm::input_grad(&w.g_q, t(wq), &mut w.g_cq, n, e);
    for (a, b) in w.g_c[..n * c].iter_mut().zip(&w.g_cq[..n * c]) {
        *a += b;
    }
    gemm::relu_grad(&w.a_c[..n * c], &mut w.g_c[..n * c]);
    let (gw, gb) = split_wb(grad, wc, bc);
    gemm::weight_grad(&w.g_c, &w.ctx_in, gw, gb, n);
    gemm::input_grad(&w.g_c, t(wc), &mut w.g_in, n, c);
    // The pooling: the mean's gradient to every GT, the max's to every tied maximum.
    for r in 0..n {
        let gin = &w.g_in[r * ci..(r + 1) * ci];
        let max = &w.ctx_in[r * ci + e..r * ci + 2 * e];
        let inv = w.count[r];
        for j in 0..k {
            let at_j = (r * k + j) * e..(r * k + j + 1) * e;
            let m = w.present[r * k + j];
            for (i, (ge, &ev)) in w.g_e[at_j.clone()].iter_mut().zip(&w.e[at_j]).enumerate() {
                let tie = if ev == max[i] { gin[e + i] } else { 0.0 };
                *ge = (*ge + gin[i] / inv + tie) * m;
            }
        }
    }
    let rows = n * k;
    gemm::relu_grad(&w.a2[..rows * e], &mut w.g_e[..rows * e]);
    let (gw, gb) = split_wb(grad, w2, b2);
    gemm::weight_grad(&w.g_e, &w.h1, gw, gb, rows);
    gemm::input_grad(&w.g_e, t(w2), &mut w.g_h1, rows, e);
    gemm::relu_grad(&w.a1[..rows * h1], &mut w.g_h1[..rows * h1]);
    let (gw, gb) = split_wb(grad, w1, b1);
    gemm::weight_grad(&w.g_h1, &w.x, gw, gb, rows);
}
