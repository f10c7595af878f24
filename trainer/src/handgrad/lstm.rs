//! LSTM-MAPPO's recurrent cell between the actor's two hidden layers, forward and backward
//! through each BPTT chunk by hand, every chunk of a minibatch in one matrix product per step.
//!
//! Rows are unit-major (row k·T + t is step t of the minibatch's k-th chunk, T the chunk
//! length), each chunk starting from the recurrent state the rollout stored (a constant, as on
//! the autodiff path). Per step, with gates in the order (i, f, g, o) as
//! [`crate::net::LstmWeights`]: G = (W_ih x + b) + W_hh h, i, f, o = σ(·), g = tanh(·),
//! c ← f c + i g, h ← o tanh(c). Backward from the last step: with dh the gradient reaching
//! h_t (from the layer above and from step t + 1), dc = dh·o·(1 − tanh²c) + dc_{t+1},
//! do = dh·tanh c, di = dc·g, df = dc·c_{t−1}, dg = dc·i, dc_{t} ← dc·f; the pre-activation
//! gradients are those times σ' = s(1 − s) or tanh' = 1 − g²; dh_{t−1} = dG·W_hh.

use super::gemm;
use super::layout::LstmAt;
use super::math::{exp_in_place, split_wb};

/// The chunks of one minibatch: their indices among the batch's units, the chunk length, and
/// every unit's stored state (h, c), `[units × H]` each.
#[derive(Clone, Copy)]
pub struct Chunks<'a> {
    /// The minibatch's units, in row order.
    pub units: &'a [u32],
    /// Rows per unit T.
    pub chunk: usize,
    /// h at each unit's start.
    pub h0: &'a [f32],
    /// c at each unit's start.
    pub c0: &'a [f32],
}

/// The cell's activations and gradients for up to `cap` rows.
#[derive(Debug)]
pub struct LstmWork {
    xg: Vec<f32>,
    gates: Vec<f32>,
    c: Vec<f32>,
    tc: Vec<f32>,
    h_prev: Vec<f32>,
    c_prev: Vec<f32>,
    dxg: Vec<f32>,
    step_h: Vec<f32>,
    step_r: Vec<f32>,
    step_dg: Vec<f32>,
    dh_next: Vec<f32>,
    dc_next: Vec<f32>,
    zero_bias: Vec<f32>,
}

impl LstmWork {
    /// Buffers for `cap` rows of a cell of width `h`.
    pub fn new(cap: usize, h: usize) -> Self {
        let m = |n: usize| vec![0.0f32; cap * n];
        LstmWork {
            xg: m(4 * h),
            gates: m(4 * h),
            c: m(h),
            tc: m(h),
            h_prev: m(h),
            c_prev: m(h),
            dxg: m(4 * h),
            step_h: m(h),
            step_r: m(4 * h),
            step_dg: m(4 * h),
            dh_next: m(h),
            dc_next: m(h),
            zero_bias: vec![0.0; 4 * h],
        }
    }
}

/// σ(x) = 1 / (1 + e^−x) in place, through the vectorizable exp ([`exp_in_place`]; libm's
/// `expm1f`, `tanhf` and `expf` were a sixth of LSTM-MAPPO's update).
fn sigmoid_in_place(xs: &mut [f32]) {
    for x in xs.iter_mut() {
        *x = -*x;
    }
    exp_in_place(xs);
    for x in xs.iter_mut() {
        *x = 1.0 / (1.0 + *x);
    }
}

/// tanh x = 2 σ(2x) − 1 in place (exactly ±1 at the extremes; absolute error about 1e-7).
fn tanh_in_place(xs: &mut [f32]) {
    for x in xs.iter_mut() {
        *x *= 2.0;
    }
    sigmoid_in_place(xs);
    for x in xs.iter_mut() {
        *x = 2.0 * *x - 1.0;
    }
}

/// `out[k·T + t]` = h_t of chunk k, for the rows' cell inputs `x` `[n × H]`.
pub fn forward(
    theta: &[f32],
    at: &LstmAt,
    w: &mut LstmWork,
    x: &[f32],
    ch: &Chunks<'_>,
    out: &mut [f32],
) {
    let (h, t_len, nu) = (at.hidden, ch.chunk, ch.units.len());
    let n = nu * t_len;
    let p = |r: &std::ops::Range<usize>| &theta[r.clone()];
    gemm::forward(x, p(&at.w_ih), p(&at.b), &mut w.xg, n);
    for t in 0..t_len {
        let LstmWork {
            c,
            c_prev,
            h_prev,
            step_h,
            ..
        } = &mut *w;
        for (k, &u) in ch.units.iter().enumerate() {
            let (row, u) = (k * t_len + t, u as usize);
            let (hp, cp) = if t == 0 {
                (&ch.h0[u * h..(u + 1) * h], &ch.c0[u * h..(u + 1) * h])
            } else {
                (&out[(row - 1) * h..row * h], &c[(row - 1) * h..row * h])
            };
            h_prev[row * h..(row + 1) * h].copy_from_slice(hp);
            step_h[k * h..(k + 1) * h].copy_from_slice(hp);
            c_prev[row * h..(row + 1) * h].copy_from_slice(cp);
        }
        gemm::forward(&w.step_h, p(&at.w_hh), &w.zero_bias, &mut w.step_r, nu);
        for k in 0..nu {
            let row = k * t_len + t;
            let xg = &w.xg[row * 4 * h..(row + 1) * 4 * h];
            let r = &w.step_r[k * 4 * h..(k + 1) * 4 * h];
            let gates = &mut w.gates[row * 4 * h..(row + 1) * 4 * h];
            for ((g, &a), &b) in gates.iter_mut().zip(xg).zip(r) {
                *g = a + b;
            }
            sigmoid_in_place(&mut gates[..2 * h]);
            tanh_in_place(&mut gates[2 * h..3 * h]);
            sigmoid_in_place(&mut gates[3 * h..]);
            let c = &mut w.c[row * h..(row + 1) * h];
            let cp = &w.c_prev[row * h..(row + 1) * h];
            for j in 0..h {
                c[j] = gates[h + j] * cp[j] + gates[j] * gates[2 * h + j];
            }
            let tc = &mut w.tc[row * h..(row + 1) * h];
            tc.copy_from_slice(c);
            tanh_in_place(tc);
            for j in 0..h {
                out[row * h + j] = gates[3 * h + j] * tc[j];
            }
        }
    }
}

/// Adds the cell's weight gradients to `grad` and writes the gradient reaching its inputs into
/// `g_in` `[n × H]`, from `g_out` (the gradient reaching every h_t, `[n × H]`); `x` is the
/// forward pass's input.
#[allow(clippy::too_many_arguments)]
pub fn backward(
    theta: &[f32],
    grad: &mut [f32],
    at: &LstmAt,
    w: &mut LstmWork,
    x: &[f32],
    ch: &Chunks<'_>,
    g_out: &[f32],
    g_in: &mut [f32],
) {
    let (h, t_len, nu) = (at.hidden, ch.chunk, ch.units.len());
    let n = nu * t_len;
    w.dh_next[..nu * h].fill(0.0);
    w.dc_next[..nu * h].fill(0.0);
    for t in (0..t_len).rev() {
        for k in 0..nu {
            let row = k * t_len + t;
            let gates = &w.gates[row * 4 * h..(row + 1) * 4 * h];
            let dg = &mut w.dxg[row * 4 * h..(row + 1) * 4 * h];
            for j in 0..h {
                let (i, f, g, o) = (gates[j], gates[h + j], gates[2 * h + j], gates[3 * h + j]);
                let tc = w.tc[row * h + j];
                let dh = g_out[row * h + j] + w.dh_next[k * h + j];
                let d_o = dh * tc;
                let dc = dh * o * (1.0 - tc * tc) + w.dc_next[k * h + j];
                let (di, df, dgg) = (dc * g, dc * w.c_prev[row * h + j], dc * i);
                w.dc_next[k * h + j] = dc * f;
                dg[j] = di * i * (1.0 - i);
                dg[h + j] = df * f * (1.0 - f);
                dg[2 * h + j] = dgg * (1.0 - g * g);
                dg[3 * h + j] = d_o * o * (1.0 - o);
            }
            w.step_dg[k * 4 * h..(k + 1) * 4 * h].copy_from_slice(dg);
            w.step_h[k * h..(k + 1) * h].copy_from_slice(&w.h_prev[row * h..(row + 1) * h]);
        }
        // dW_hh += dGᵀ h_{t−1}; dh_{t−1} = dG W_hh (no bias on this product).
        gemm::weight_grad_only(&w.step_dg, &w.step_h, &mut grad[at.w_hh.clone()], nu, 4 * h);
        gemm::input_grad(
            &w.step_dg,
            &theta[at.w_hh.clone()],
            &mut w.dh_next,
            nu,
            4 * h,
        );
    }
    let (gw, gb) = split_wb(grad, &at.w_ih, &at.b);
    gemm::weight_grad(&w.dxg, x, gw, gb, n);
    gemm::input_grad(&w.dxg, &theta[at.w_ih.clone()], g_in, n, 4 * h);
}
