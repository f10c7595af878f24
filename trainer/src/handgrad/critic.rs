//! The centralized critic's value loss on a minibatch, forward and backward by hand:
//! V(s) = w₃·ReLU(W₂ ReLU(W₁ s + b₁) + b₂) + b₃, loss = c_v · mean_w (V − target)²
//! (`eq:value_loss`, the weights excluding padding as `Batch::mean` does).

use super::gemm;
use super::layout::CriticAt;
use super::math::split_wb;

/// The critic's activations for up to `cap` rows.
#[derive(Debug, Default)]
pub struct CriticWork {
    s: Vec<f32>,
    a1: Vec<f32>,
    h1: Vec<f32>,
    a2: Vec<f32>,
    h2: Vec<f32>,
    g1: Vec<f32>,
    g2: Vec<f32>,
    gv: Vec<f32>,
}

impl CriticWork {
    /// Buffers for `cap` rows of states of length `sdim` and hidden width `h`.
    pub fn new(cap: usize, sdim: usize, h: usize) -> Self {
        let m = |n: usize| vec![0.0f32; cap * n];
        CriticWork {
            s: m(sdim),
            a1: m(h),
            h1: m(h),
            a2: m(h),
            h2: m(h),
            g1: m(h),
            g2: m(h),
            gv: m(1),
        }
    }
}

/// What the value pass reads of the batch for its rows.
pub struct ValueRows<'a> {
    /// Global states, row-major `[N × S]`.
    pub states: &'a [f32],
    /// Normalized value targets `[N]`.
    pub targets: &'a [f32],
    /// Row weights `[N]` (padding 0), `None`: every row counts.
    pub valid: Option<&'a [f32]>,
    /// The minibatch's rows.
    pub rows: &'a [u32],
}

/// Adds ∂(coef · mean_w (V − t)²)/∂θ of the critic to `grad`.
pub fn value_pass(
    theta: &[f32],
    grad: &mut [f32],
    at: &CriticAt,
    w: &mut CriticWork,
    d: &ValueRows<'_>,
    coef: f32,
) {
    let n = d.rows.len();
    let (sdim, h) = (at.sdim, at.hidden);
    for (r, &i) in d.rows.iter().enumerate() {
        let i = i as usize;
        w.s[r * sdim..(r + 1) * sdim].copy_from_slice(&d.states[i * sdim..(i + 1) * sdim]);
    }
    let p = |r: &std::ops::Range<usize>| &theta[r.clone()];
    gemm::forward(&w.s, p(&at.w[0]), p(&at.b[0]), &mut w.a1, n);
    gemm::relu(&w.a1[..n * h], &mut w.h1[..n * h]);
    gemm::forward(&w.h1, p(&at.w[1]), p(&at.b[1]), &mut w.a2, n);
    gemm::relu(&w.a2[..n * h], &mut w.h2[..n * h]);
    // The output layer has one unit: a dot product per row.
    let (w3, b3) = (p(&at.w[2]), theta[at.b[2].start]);
    let denom = match d.valid {
        None => n as f32,
        Some(v) => d.rows.iter().map(|&i| v[i as usize]).sum::<f32>().max(1.0),
    };
    for (r, &i) in d.rows.iter().enumerate() {
        let h2 = &w.h2[r * h..(r + 1) * h];
        let v = gemm::dot(h2, w3) + b3;
        let weight = d.valid.map_or(1.0, |vw| vw[i as usize]);
        w.gv[r] = coef * weight / denom * 2.0 * (v - d.targets[i as usize]);
    }
    // Output layer: dw₃ = Σ g_v h₂, db₃ = Σ g_v, dh₂ = g_v w₃.
    let (gw3, gb3) = split_wb(grad, &at.w[2], &at.b[2]);
    for ((&g, h2), dh) in w.gv[..n]
        .iter()
        .zip(w.h2.chunks_exact(h))
        .zip(w.g2.chunks_exact_mut(h))
    {
        for (dw, &x) in gw3.iter_mut().zip(h2) {
            *dw += g * x;
        }
        gb3[0] += g;
        for (dh, &wk) in dh.iter_mut().zip(w3) {
            *dh = g * wk;
        }
    }
    gemm::relu_grad(&w.a2[..n * h], &mut w.g2[..n * h]);
    let (gw, gb) = split_wb(grad, &at.w[1], &at.b[1]);
    gemm::weight_grad(&w.g2, &w.h1, gw, gb, n);
    gemm::input_grad(&w.g2, p(&at.w[1]), &mut w.g1, n, h);
    gemm::relu_grad(&w.a1[..n * h], &mut w.g1[..n * h]);
    let (gw, gb) = split_wb(grad, &at.w[0], &at.b[0]);
    gemm::weight_grad(&w.g1, &w.s, gw, gb, n);
}
