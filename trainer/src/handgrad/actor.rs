//! One agent's policy loss on a minibatch, forward and backward by hand: the actor MLP, the
//! gated fusion f = ζ z + (1 − ζ) κ B (`eq:logit_mixing`, `eq:hybrid_logits`), the masked
//! log-softmax of each of the three heads, the joint ratio and the clipped surrogate with the
//! entropy bonus (`eq:actor_loss`).
//!
//! The backward pass, per row r with coefficient c_r (its weight in the mean) and advantage A_r:
//! - ∂L/∂log π = −c_r A_r ρ_r (g_unclipped + g_clipped · ∂clip/∂ρ), with ties of the min and
//!   of the clamp split ½ / ½ as candle's autodiff does, so both paths agree exactly;
//! - per head, with p = softmax(f) and lsm = log p: ∂log π/∂f_j = δ_{j,a} − p_j and
//!   ∂H/∂f_j = −p_j (lsm_j + H), the entropy's coefficient being −c_e c_r / 3;
//! - through the fusion: ∂/∂z_j = ζ ∂/∂f_j, ∂/∂ζ = Σ_j ∂/∂f_j (z_j − κ B_j),
//!   ∂/∂κ = Σ_j ∂/∂f_j (1 − ζ) B_j, and the gate logit ∂/∂g = ζ (1 − ζ) ∂/∂ζ;
//! - then the three dense layers ([`super::gemm`]).

use super::gemm;
use super::layout::ActorAt;
use super::lstm::{self, Chunks, LstmWork};
use super::math::{exp_in_place, split_wb};
use super::set_actor::{self, SetWork};
use crate::hyper::EntropyOn;
use crate::net::GateMode;

/// The head boundaries inside the policy logits: (offset, width) of scheduling, trajectory and
/// interval.
pub type Heads = [(usize, usize); 3];

/// One actor's activations and gradients for up to `cap` rows.
#[derive(Debug, Default)]
pub struct ActorWork {
    x: Vec<f32>,
    a1: Vec<f32>,
    h1: Vec<f32>,
    a2: Vec<f32>,
    h2: Vec<f32>,
    out: Vec<f32>,
    g_out: Vec<f32>,
    g2: Vec<f32>,
    g1: Vec<f32>,
    lsm: Vec<f32>,
    prob: Vec<f32>,
    lsm_learned: Vec<f32>,
    prob_learned: Vec<f32>,
    logp: Vec<f32>,
    ent: Vec<[f32; 3]>,
    ent_learned: Vec<[f32; 3]>,
    zeta: Vec<[f32; 3]>,
    /// The LSTM cell's outputs and the gradient reaching them (LSTM-MAPPO).
    hseq: Vec<f32>,
    g_seq: Vec<f32>,
    cell: Option<LstmWork>,
    /// The GT-set trunk's buffers (a GT-set actor).
    set: Option<SetWork>,
}

impl ActorWork {
    /// Buffers for `cap` rows of actor `at`.
    pub fn new(cap: usize, at: &ActorAt) -> Self {
        let m = |n: usize| vec![0.0f32; cap * n];
        let (h, o) = (at.hidden, at.logits + 3);
        ActorWork {
            x: m(at.obs),
            a1: m(h),
            h1: m(h),
            a2: m(h),
            h2: m(h),
            out: m(o),
            g_out: m(o),
            g2: m(h),
            g1: m(h),
            lsm: m(at.logits),
            prob: m(at.logits),
            lsm_learned: m(at.logits),
            prob_learned: m(at.logits),
            logp: m(1),
            ent: vec![[0.0; 3]; cap],
            ent_learned: vec![[0.0; 3]; cap],
            zeta: vec![[1.0; 3]; cap],
            hseq: if at.lstm.is_some() { m(h) } else { Vec::new() },
            g_seq: if at.lstm.is_some() { m(h) } else { Vec::new() },
            cell: at.lstm.as_ref().map(|_| LstmWork::new(cap, h)),
            set: at.set.as_ref().map(|s| SetWork::new(cap, s, o)),
        }
    }
}

/// One agent's rollout data over all rows of the update (row-major, as the batch lays it out).
pub struct AgentRows<'a> {
    /// Observations `[N × D]`.
    pub obs: &'a [f32],
    /// Unit-strength priors `[N × P]`.
    pub prior: &'a [f32],
    /// Additive masks `[N × P]`.
    pub mask: &'a [f32],
    /// Chosen actions `[N × 3]`.
    pub actions: &'a [u32],
    /// Behaviour log-probabilities `[N]`.
    pub logp_old: &'a [f32],
    /// Row weights of the agent's mean `[N]` (`None`: every row counts 1).
    pub weight: Option<&'a [f32]>,
    /// The recurrent state (h, c) at each unit's start, `[units × H]` each (LSTM actors).
    pub state: Option<(&'a [f32], &'a [f32])>,
    /// Rows per unit (the BPTT chunk; 1 for feed-forward actors).
    pub chunk: usize,
}

/// The rows of one pass: its units (BPTT chunks) and their rows, unit-major.
#[derive(Clone, Copy)]
pub struct Rows<'a> {
    /// Units, in row order.
    pub units: &'a [u32],
    /// Rows (`units` expanded by the chunk length).
    pub rows: &'a [u32],
}

impl Rows<'_> {
    fn chunks<'b>(&'b self, d: &'b AgentRows<'b>) -> Option<Chunks<'b>> {
        d.state.map(|(h0, c0)| Chunks {
            units: self.units,
            chunk: d.chunk,
            h0,
            c0,
        })
    }
}

/// The loss's settings.
#[derive(Debug, Clone, Copy)]
pub struct LossCfg {
    /// Gates learned (ζ = σ(g)) or absent (ζ ≡ 1, no priors).
    pub gates: GateMode,
    /// Which distribution the entropy bonus is taken on.
    pub entropy_on: EntropyOn,
    /// Entropy coefficient c_e.
    pub entropy: f32,
    /// The gate prior's coefficient c_g (0 without trained gates).
    pub gate_prior: f32,
    /// The gate logits' gradient stops at the gate weights (detached gate input).
    pub detach_gate: bool,
    /// The clip range [1 − ε, 1 + ε] (computed in f64 and rounded, as the autodiff path does).
    pub clip: (f32, f32),
    /// κ = exp(s) (s trained) or κ itself.
    pub log_kappa: bool,
    /// The heads' places in the logits.
    pub heads: Heads,
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// `lsm = log_softmax(x)` and `prob = exp(lsm)` over one head's entries; returns its entropy
/// −Σ p lsm.
fn log_softmax(x: &[f32], lsm: &mut [f32], prob: &mut [f32]) -> f32 {
    let max = x.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    for (p, v) in prob.iter_mut().zip(x) {
        *p = v - max;
    }
    exp_in_place(prob);
    let sum: f32 = prob.iter().sum();
    let (ln, inv) = (sum.ln(), 1.0 / sum);
    let mut h = 0.0f32;
    for ((l, p), v) in lsm.iter_mut().zip(prob.iter_mut()).zip(x) {
        *l = (v - max) - ln;
        *p *= inv;
        h -= *p * *l;
    }
    h
}

/// The forward pass over `rows` (gathered into the buffers): logits, gates, each head's
/// log-softmax and entropies, and log π of the chosen joint action per row.
fn forward(
    theta: &[f32],
    at: &ActorAt,
    w: &mut ActorWork,
    d: &AgentRows<'_>,
    mb: &Rows<'_>,
    cfg: &LossCfg,
) {
    let rows = mb.rows;
    let n = rows.len();
    let (dim, h, p, o) = (at.obs, at.hidden, at.logits, at.logits + 3);
    for (r, &i) in rows.iter().enumerate() {
        let i = i as usize;
        w.x[r * dim..(r + 1) * dim].copy_from_slice(&d.obs[i * dim..(i + 1) * dim]);
    }
    let t = |r: &std::ops::Range<usize>| &theta[r.clone()];
    if let (Some(s), Some(sw)) = (&at.set, &mut w.set) {
        set_actor::forward(theta, at, s, sw, &w.x, n, &mut w.out);
    } else {
        gemm::forward(&w.x, t(&at.w1), t(&at.b1), &mut w.a1, n);
        gemm::relu(&w.a1[..n * h], &mut w.h1[..n * h]);
        let x2 = match (&at.lstm, &mut w.cell, mb.chunks(d)) {
            (Some(la), Some(cell), Some(ch)) => {
                lstm::forward(theta, la, cell, &w.h1, &ch, &mut w.hseq);
                &w.hseq
            }
            _ => &w.h1,
        };
        gemm::forward(x2, t(&at.w2), t(&at.b2), &mut w.a2, n);
        gemm::relu(&w.a2[..n * h], &mut w.h2[..n * h]);
        gemm::forward(&w.h2, t(&at.w3), t(&at.b3), &mut w.out, n);
    }
    let kappa = kappa_of(theta, at, cfg.log_kappa);
    let mut f = [0.0f32; onboard::config::MAX_OUT];
    for (r, &i) in rows.iter().enumerate() {
        let i = i as usize;
        let z = &w.out[r * o..r * o + p];
        let prior = &d.prior[i * p..(i + 1) * p];
        let mask = &d.mask[i * p..(i + 1) * p];
        let mut lp = 0.0f32;
        for (k, &(off, len)) in cfg.heads.iter().enumerate() {
            let zeta = match cfg.gates {
                GateMode::Learned => sigmoid(w.out[r * o + p + k]),
                GateMode::NoPriors => 1.0,
            };
            w.zeta[r][k] = zeta;
            let head = off..off + len;
            match cfg.gates {
                GateMode::Learned => {
                    let rule = kappa[k] * (1.0 - zeta);
                    for (((f, z), b), m) in f[head.clone()]
                        .iter_mut()
                        .zip(&z[head.clone()])
                        .zip(&prior[head.clone()])
                        .zip(&mask[head])
                    {
                        *f = z * zeta + b * rule + m;
                    }
                }
                GateMode::NoPriors => {
                    for ((f, z), m) in f[head.clone()]
                        .iter_mut()
                        .zip(&z[head.clone()])
                        .zip(&mask[head])
                    {
                        *f = z + m;
                    }
                }
            }
            let at_row = r * p + off..r * p + off + len;
            let lsm = &mut w.lsm[at_row.clone()];
            w.ent[r][k] = log_softmax(&f[off..off + len], lsm, &mut w.prob[at_row.clone()]);
            lp += lsm[d.actions[i * 3 + k] as usize];
            if cfg.gates == GateMode::Learned && cfg.entropy_on == EntropyOn::Learned {
                for j in off..off + len {
                    f[j] = z[j] + mask[j];
                }
                let lsm = &mut w.lsm_learned[at_row.clone()];
                w.ent_learned[r][k] =
                    log_softmax(&f[off..off + len], lsm, &mut w.prob_learned[at_row]);
            }
        }
        w.logp[r] = lp;
    }
}

fn kappa_of(theta: &[f32], at: &ActorAt, log: bool) -> [f32; 3] {
    let s = &theta[at.kappa.clone()];
    let k = |v: f32| if log { v.exp() } else { v };
    [k(s[0]), k(s[1]), k(s[2])]
}

/// log π(a | o) of the chosen joint action on `rows`, into `out` (no gradient).
pub fn logp(
    theta: &[f32],
    at: &ActorAt,
    w: &mut ActorWork,
    d: &AgentRows<'_>,
    mb: &Rows<'_>,
    cfg: &LossCfg,
    out: &mut [f32],
) {
    forward(theta, at, w, d, mb, cfg);
    let n = mb.rows.len();
    out[..n].copy_from_slice(&w.logp[..n]);
}

/// Adds ∂L/∂θ of this agent's policy loss
/// L = −mean_w min(ρ A, clip(ρ) A) − c_e mean_w H on `rows` to `grad`; `adv` is the
/// advantage per row of the whole update (HAPPO's factor already applied).
#[allow(clippy::too_many_arguments)]
pub fn policy_pass(
    theta: &[f32],
    grad: &mut [f32],
    at: &ActorAt,
    w: &mut ActorWork,
    d: &AgentRows<'_>,
    adv: &[f32],
    mb: &Rows<'_>,
    cfg: &LossCfg,
) {
    forward(theta, at, w, d, mb, cfg);
    let rows = mb.rows;
    let n = rows.len();
    let (h, p, o) = (at.hidden, at.logits, at.logits + 3);
    let denom = match d.weight {
        None => n as f32,
        Some(v) => rows.iter().map(|&i| v[i as usize]).sum::<f32>().max(1.0),
    };
    let kappa = kappa_of(theta, at, cfg.log_kappa);
    let (lo, hi) = cfg.clip;
    let mut g_kappa = [0.0f32; 3];
    for (r, &i) in rows.iter().enumerate() {
        let i = i as usize;
        let c = d.weight.map_or(1.0, |v| v[i]) / denom;
        let a = adv[i];
        let ratio = (w.logp[r] - d.logp_old[i]).exp();
        // clip(ρ) = min(max(ρ, lo), hi) and min(ρA, clip(ρ)A), each tie split in halves.
        let half = |lhs: bool, tie: bool| {
            if tie {
                0.5
            } else if lhs {
                1.0
            } else {
                0.0
            }
        };
        let m = ratio.max(lo);
        let d_clip = half(ratio > lo, ratio == lo) * half(m < hi, m == hi);
        let clipped = m.min(hi);
        let (s1, s2) = (ratio * a, clipped * a);
        let g_lhs = half(s1 < s2, s1 == s2);
        let g_rhs = half(s2 < s1, s1 == s2);
        let g_logp = -c * (g_lhs * a + g_rhs * a * d_clip) * ratio;
        let g_ent = -cfg.entropy * c / 3.0;
        let z = &w.out[r * o..r * o + p];
        let prior = &d.prior[i * p..(i + 1) * p];
        let g = &mut w.g_out[r * o..(r + 1) * o];
        for (k, &(off, len)) in cfg.heads.iter().enumerate() {
            let act = off + d.actions[i * 3 + k] as usize;
            let lsm = &w.lsm[r * p..(r + 1) * p];
            let prob = &w.prob[r * p..(r + 1) * p];
            let fused_ent = cfg.gates == GateMode::NoPriors || cfg.entropy_on == EntropyOn::Fused;
            let hk = w.ent[r][k];
            let zeta = w.zeta[r][k];
            let mut g_zeta = 0.0f32;
            for j in off..off + len {
                let pj = prob[j];
                let mut gf = g_logp * (f32::from(u8::from(j == act)) - pj);
                if fused_ent {
                    gf += g_ent * (-pj * (lsm[j] + hk));
                }
                match cfg.gates {
                    GateMode::NoPriors => g[j] = gf,
                    GateMode::Learned => {
                        g[j] = gf * zeta;
                        g_zeta += gf * (z[j] - prior[j] * kappa[k]);
                        g_kappa[k] += gf * prior[j] * (1.0 - zeta);
                    }
                }
            }
            if cfg.gates == GateMode::Learned && !fused_ent {
                let lsm = &w.lsm_learned[r * p..(r + 1) * p];
                let prob = &w.prob_learned[r * p..(r + 1) * p];
                let hk = w.ent_learned[r][k];
                for j in off..off + len {
                    let qj = prob[j];
                    g[j] += g_ent * (-qj * (lsm[j] + hk));
                }
            }
            // The gate prior c_g mean_w Σ_k g_k² adds 2 c_g g_k per row (times its weight).
            g[p + k] = match cfg.gates {
                GateMode::Learned => {
                    g_zeta * zeta * (1.0 - zeta) + 2.0 * cfg.gate_prior * c * w.out[r * o + p + k]
                }
                GateMode::NoPriors => 0.0,
            };
        }
    }
    if cfg.gates == GateMode::Learned {
        for (k, gk) in g_kappa.iter().enumerate() {
            let s = at.kappa.start + k;
            grad[s] += if cfg.log_kappa { gk * kappa[k] } else { *gk };
        }
    }
    if let (Some(s), Some(sw)) = (&at.set, &mut w.set) {
        set_actor::backward(theta, grad, at, s, sw, &w.g_out, n, cfg.detach_gate);
        return;
    }
    let t = |r: &std::ops::Range<usize>| &theta[r.clone()];
    let (gw, gb) = split_wb(grad, &at.w3, &at.b3);
    gemm::weight_grad(&w.g_out, &w.h2, gw, gb, n);
    if cfg.detach_gate {
        // h2 → gate logits is cut: the gate rows add nothing to ∂L/∂h2.
        for r in 0..n {
            w.g_out[r * o + p..(r + 1) * o].fill(0.0);
        }
    }
    gemm::input_grad(&w.g_out, t(&at.w3), &mut w.g2, n, o);
    gemm::relu_grad(&w.a2[..n * h], &mut w.g2[..n * h]);
    let (gw, gb) = split_wb(grad, &at.w2, &at.b2);
    match (&at.lstm, &mut w.cell, mb.chunks(d)) {
        (Some(la), Some(cell), Some(ch)) => {
            gemm::weight_grad(&w.g2, &w.hseq, gw, gb, n);
            gemm::input_grad(&w.g2, t(&at.w2), &mut w.g_seq, n, h);
            lstm::backward(theta, grad, la, cell, &w.h1, &ch, &w.g_seq, &mut w.g1);
        }
        _ => {
            gemm::weight_grad(&w.g2, &w.h1, gw, gb, n);
            gemm::input_grad(&w.g2, t(&at.w2), &mut w.g1, n, h);
        }
    }
    gemm::relu_grad(&w.a1[..n * h], &mut w.g1[..n * h]);
    let (gw, gb) = split_wb(grad, &at.w1, &at.b1);
    gemm::weight_grad(&w.g1, &w.x, gw, gb, n);
}
