//! The rollout side's f32 networks, laid out for the host's vector unit and bit-identical to
//! `onboard`'s reference path.
//!
//! `onboard::mlp::dense_f32` keeps weights row-major `[out][in]` and sums each row in one
//! dependency chain: the reference the int8 path and the firmware are checked against, and
//! slow on a host (one addition's latency per weight). Here the same weights are stored
//! input-major `[in][out]` and every output advances together: `acc[o] += w[o][j]·x[j]` for
//! `j = 0, 1, …` — for each output the same additions in the same order, starting from the
//! bias, so every result is the reference's bit for bit (Rust never fuses a multiply and an
//! add), while the loop over `o` runs in vector lanes. Built once per update from the
//! snapshot the learner hands the rollouts.

use crate::net::LstmWeights;
use host_sim::model::{FloatPolicy, FloatSetActor};
use onboard::mlp::{Dims, Network};
use onboard::setnet::{SetDims, SET_GT_INPUTS};
use onboard::{MAX_HIDDEN, MAX_OUT};

/// The weights rollouts act with: the float policy, plus one LSTM cell per actor for
/// LSTM-MAPPO.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Float actors.
    pub policy: FloatPolicy,
    /// LSTM cells, one per actor (LSTM-MAPPO only).
    pub lstm: Option<Vec<crate::net::LstmWeights>>,
}

impl Snapshot {
    /// A feed-forward policy.
    pub fn mlp(policy: FloatPolicy) -> Self {
        Snapshot { policy, lstm: None }
    }
}

/// Outputs per register block of [`Dense::apply`].
const BLOCK: usize = 32;

/// A dense layer `out = b + W·x`, W stored input-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// `W^T`, `[in][out]`.
    cols: Vec<f32>,
    /// The same weights for the full blocks of [`BLOCK`] outputs, each block's `[in][BLOCK]`
    /// contiguous (one sequential stream per block).
    blocks: Vec<f32>,
    /// Bias `[out]`.
    bias: Vec<f32>,
}

impl Dense {
    /// From row-major `w` `[out][in]` (as onboard and the safetensors files keep it) and `b`.
    pub fn from_rows(w: &[f32], b: &[f32]) -> Self {
        let n_out = b.len();
        let n_in = w.len().checked_div(n_out).unwrap_or(0);
        let mut cols = vec![0.0; n_in * n_out];
        for (o, row) in w.chunks_exact(n_in.max(1)).take(n_out).enumerate() {
            for (j, &v) in row.iter().enumerate() {
                cols[j * n_out + o] = v;
            }
        }
        let full = n_out - n_out % BLOCK;
        let mut blocks = Vec::with_capacity(full * n_in);
        for o0 in (0..full).step_by(BLOCK) {
            for j in 0..n_in {
                blocks.extend_from_slice(&cols[j * n_out + o0..j * n_out + o0 + BLOCK]);
            }
        }
        Dense {
            cols,
            blocks,
            bias: b.to_vec(),
        }
    }

    /// `out[..n_out] = b + W·x` (ReLU if asked, NaN → 0 as in onboard); bit-identical to
    /// `onboard::mlp::dense_f32` on the row-major weights for an input of the layer's width
    /// (the only input the actors give it). An `out` shorter than the layer computes nothing.
    pub fn apply(&self, x: &[f32], out: &mut [f32], relu: bool) {
        let n = self.bias.len();
        let Some(out) = out.get_mut(..n) else {
            return;
        };
        // Outputs in blocks of BLOCK whose sums stay in registers over the whole input (eight
        // 4-lane registers on the baseline x86-64 target, four 8-lane ones with AVX), the rest
        // one by one: for every output the same additions in the same order as before, so
        // still the reference's bits, with one load per weight instead of a load and a store
        // of the sum as well.
        let full = n - n % BLOCK;
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX (checked just above), the one requirement of a
            // `#[target_feature(enable = "avx")]` function; the body is safe code.
            #[allow(unsafe_code)]
            unsafe {
                self.blocks_avx(x, &mut out[..full]);
            }
        } else {
            self.blocks(x, &mut out[..full]);
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.blocks(x, &mut out[..full]);
        let tail = &mut out[full..];
        tail.copy_from_slice(&self.bias[full..]);
        for (col, &xj) in self.cols.chunks_exact(n.max(1)).zip(x) {
            for (o, &w) in tail.iter_mut().zip(&col[full..]) {
                *o += w * xj;
            }
        }
        if relu {
            for o in out {
                if !(*o > 0.0) {
                    *o = 0.0;
                }
            }
        }
    }
}

impl Dense {
    /// The full blocks of outputs, `out` = their `full` outputs.
    #[inline(always)]
    fn blocks(&self, x: &[f32], out: &mut [f32]) {
        let n_in = self.cols.len() / self.bias.len().max(1);
        for (k, o0) in (0..out.len()).step_by(BLOCK).enumerate() {
            let mut acc = [0.0f32; BLOCK];
            acc.copy_from_slice(&self.bias[o0..o0 + BLOCK]);
            let block = &self.blocks[k * n_in * BLOCK..(k + 1) * n_in * BLOCK];
            for (w, &xj) in block.chunks_exact(BLOCK).zip(x) {
                for (a, &w) in acc.iter_mut().zip(w) {
                    *a += w * xj;
                }
            }
            out[o0..o0 + BLOCK].copy_from_slice(&acc);
        }
    }

    /// [`Dense::blocks`] compiled for AVX: 8-lane multiplies and adds, still one multiply and
    /// one add per weight (AVX alone has no fused multiply-add, and Rust never fuses), so
    /// the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn blocks_avx(&self, x: &[f32], out: &mut [f32]) {
        self.blocks(x, out);
    }
}

/// One actor of a [`Snapshot`] (trunk and head layer), an `onboard` [`Network`] that computes
/// what `onboard::mlp::F32Actor` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct Actor {
    dims: Dims,
    /// Layers 1, 2 and the head layer.
    pub layers: [Dense; 3],
    kappa: [f32; 3],
    uses_priors: bool,
}

impl Network for Actor {
    fn dims(&self) -> Dims {
        self.dims
    }
    fn kappa(&self) -> [f32; 3] {
        self.kappa
    }
    fn uses_priors(&self) -> bool {
        self.uses_priors
    }
    fn forward(&self, obs: &[f32], out: &mut [f32; MAX_OUT]) {
        // As onboard::mlp::F32Actor::forward, widths capped as there.
        let h = self.dims.hidden.min(MAX_HIDDEN);
        let d = self.dims.obs().min(obs.len());
        let (mut h1, mut h2) = ([0.0f32; MAX_HIDDEN], [0.0f32; MAX_HIDDEN]);
        self.layers[0].apply(&obs[..d], &mut h1[..h], true);
        self.layers[1].apply(&h1[..h], &mut h2[..h], true);
        self.layers[2].apply(&h2[..h], out, false);
    }
}

/// An LSTM cell, as [`LstmWeights::step`] computes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Lstm {
    ih: Dense,
    hh: Dense,
}

impl Lstm {
    /// From the rollout weights.
    pub fn new(w: &LstmWeights) -> Self {
        Lstm {
            ih: Dense::from_rows(&w.w_ih, &w.b),
            hh: Dense::from_rows(&w.w_hh, &vec![0.0; w.b.len()]),
        }
    }

    /// One step: updates `h` and `c` in place from input `x` (bit-identical to
    /// [`LstmWeights::step`]).
    pub fn step(&self, x: &[f32], h: &mut [f32], c: &mut [f32]) {
        let n = h.len();
        let mut g = vec![0.0f32; 4 * n];
        self.ih.apply(x, &mut g, false);
        let mut r = vec![0.0f32; 4 * n];
        self.hh.apply(h, &mut r, false);
        crate::net::lstm_gates(&g, &r, h, c);
    }
}

/// The networks a rollout acts with, built from a [`Snapshot`].
#[derive(Debug, Clone, PartialEq)]
pub struct Acting {
    /// One per trained actor (one shared actor under parameter sharing); empty for a GT-set
    /// policy.
    pub actors: Vec<Actor>,
    /// LSTM cells, one per actor (LSTM-MAPPO only).
    pub lstm: Option<Vec<Lstm>>,
    /// A GT-set policy's actors, input-major ([`SetActor`]).
    pub set: Option<Vec<SetActor>>,
}

/// A GT-set actor laid out as [`Actor`] is: each layer input-major, every GT embedded once per
/// decision; bit-identical to `onboard::setnet::F32SetActor` (the same layers in the same
/// order, each sum from its bias in the reference's order; pooling in GT index order).
#[derive(Debug, Clone, PartialEq)]
pub struct SetActor {
    dims: SetDims,
    /// Encoder 1, encoder 2, context, query, head.
    layers: [Dense; 5],
    kappa: [f32; 3],
    uses_priors: bool,
}

impl SetActor {
    /// From float weights.
    pub fn new(dims: SetDims, a: &FloatSetActor, uses_priors: bool) -> Self {
        SetActor {
            dims,
            layers: core::array::from_fn(|i| Dense::from_rows(&a.layers[i].0, &a.layers[i].1)),
            kappa: a.kappa,
            uses_priors,
        }
    }
}

impl Network for SetActor {
    fn dims(&self) -> Dims {
        self.dims.base
    }
    fn dims_for(&self, n_gt: usize) -> Option<Dims> {
        self.dims.for_gts(n_gt)
    }
    fn kappa(&self) -> [f32; 3] {
        self.kappa
    }
    fn uses_priors(&self) -> bool {
        self.uses_priors
    }
    fn forward(&self, obs: &[f32], out: &mut [f32; MAX_OUT]) {
        // As `F32SetActor::forward`, step for step.
        let d = &self.dims;
        let n = onboard::setnet::gts_in(d, obs.len())
            .unwrap_or(0)
            .min(d.base.n_gt);
        let (e_w, c_w) = (d.embed, d.base.hidden.min(MAX_HIDDEN));
        let mut emb = [0.0f32; onboard::config::MAX_GT * onboard::setnet::MAX_EMBED];
        let mut input = [0.0f32; onboard::setnet::MAX_CONTEXT_IN];
        let mut x = [0.0f32; SET_GT_INPUTS];
        let mut h = [0.0f32; onboard::setnet::MAX_SET_HIDDEN];
        for k in 0..n {
            onboard::setnet::gt_inputs(obs, d.base.n_uav, k, &mut x);
            self.layers[0].apply(&x, &mut h[..d.h1], true);
            let e = &mut emb[k * e_w..(k + 1) * e_w];
            self.layers[1].apply(&h[..d.h1], e, true);
            for i in 0..e_w {
                input[i] += e[i];
                input[e_w + i] = input[e_w + i].max(e[i]);
            }
        }
        if n > 0 {
            let inv = 1.0 / n as f32;
            for v in &mut input[..e_w] {
                *v *= inv;
            }
        }
        let g = d.global();
        for (dst, src) in input[2 * e_w..2 * e_w + g].iter_mut().zip(obs) {
            *dst = *src;
        }
        let mut c = [0.0f32; MAX_HIDDEN];
        self.layers[2].apply(&input[..d.context_in()], &mut c[..c_w], true);
        let mut q = [0.0f32; onboard::setnet::MAX_EMBED];
        self.layers[3].apply(&c[..c_w], &mut q[..e_w], false);
        for k in 0..n {
            let e = &emb[k * e_w..(k + 1) * e_w];
            let mut acc = 0.0f32;
            for i in 0..e_w {
                acc += e[i] * q[i];
            }
            out[k] = acc;
        }
        let mut head = [0.0f32; MAX_OUT];
        let hn = d.head_out().min(MAX_OUT);
        self.layers[4].apply(&c[..c_w], &mut head[..hn], false);
        for (dst, src) in out.iter_mut().skip(n).zip(&head[..hn]) {
            *dst = *src;
        }
    }
}

/// The network of one UAV in a rollout: the fast MLP or a GT-set actor.
#[derive(Debug, Clone, Copy)]
pub enum ActingNet<'a> {
    /// The MLP, input-major.
    Mlp(&'a Actor),
    /// The GT-set actor.
    Set(&'a SetActor),
}

impl Network for ActingNet<'_> {
    fn dims(&self) -> Dims {
        match self {
            ActingNet::Mlp(a) => a.dims(),
            ActingNet::Set(a) => a.dims(),
        }
    }
    fn dims_for(&self, n_gt: usize) -> Option<Dims> {
        match self {
            ActingNet::Mlp(a) => a.dims_for(n_gt),
            ActingNet::Set(a) => a.dims_for(n_gt),
        }
    }
    fn kappa(&self) -> [f32; 3] {
        match self {
            ActingNet::Mlp(a) => a.kappa(),
            ActingNet::Set(a) => a.kappa(),
        }
    }
    fn uses_priors(&self) -> bool {
        match self {
            ActingNet::Mlp(a) => a.uses_priors(),
            ActingNet::Set(a) => a.uses_priors(),
        }
    }
    fn forward(&self, obs: &[f32], out: &mut [f32; MAX_OUT]) {
        match self {
            ActingNet::Mlp(a) => a.forward(obs, out),
            ActingNet::Set(a) => a.forward(obs, out),
        }
    }
}

impl Acting {
    /// The snapshot's actors, input-major.
    pub fn new(snap: &Snapshot) -> Self {
        let p = &snap.policy;
        let actors = p
            .actors
            .iter()
            .map(|a| Actor {
                dims: p.dims,
                layers: [
                    Dense::from_rows(&a.w1, &a.b1),
                    Dense::from_rows(&a.w2, &a.b2),
                    Dense::from_rows(&a.w3, &a.b3),
                ],
                kappa: a.kappa,
                uses_priors: p.method.uses_priors(),
            })
            .collect();
        let lstm = snap
            .lstm
            .as_ref()
            .map(|cells| cells.iter().map(Lstm::new).collect());
        let set = p.set_dims().zip(p.set.as_ref()).map(|(d, s)| {
            s.actors
                .iter()
                .map(|a| SetActor::new(d, a, p.method.uses_priors()))
                .collect()
        });
        Acting { actors, lstm, set }
    }

    /// The actor UAV `uav` flies (the shared one if there is only one).
    pub fn actor(&self, uav: usize) -> ActingNet<'_> {
        let pick = |n: usize| if n > uav { uav } else { 0 };
        if let Some(actors) = &self.set {
            return ActingNet::Set(&actors[pick(actors.len())]);
        }
        ActingNet::Mlp(&self.actors[pick(self.actors.len())])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use host_sim::rng::Rng;
    use rand_core::RngCore;

    fn values(rng: &mut Rng, n: usize) -> Vec<f32> {
        // Wide exponents and signs, so that any change of summation order shows.
        (0..n)
            .map(|_| {
                let u = rng.next_u32();
                let m = (u >> 8) as f32 / (1u32 << 24) as f32 - 0.5;
                m * 2f32.powi((u & 31) as i32 - 16)
            })
            .collect()
    }

    #[test]
    fn dense_is_the_reference_bit_for_bit() {
        let mut rng = host_sim::rng::stream(7, 0, host_sim::rng::Purpose::Policy);
        for &(n_out, n_in) in &[
            (1, 1),
            (3, 7),
            (32, 5),
            (128, 150),
            (41, 128),
            (61, 128),
            (512, 128),
        ] {
            let w = values(&mut rng, n_out * n_in);
            let b = values(&mut rng, n_out);
            let x = values(&mut rng, n_in);
            let layer = Dense::from_rows(&w, &b);
            for relu in [false, true] {
                let (mut want, mut got) = (vec![0.0; n_out], vec![0.0; n_out]);
                onboard::mlp::dense_f32(&w, &b, &x, &mut want, relu);
                layer.apply(&x, &mut got, relu);
                let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "{n_out}×{n_in} relu {relu}");
            }
        }
    }

    /// The input-major GT-set actor is `onboard::setnet::F32SetActor` bit for bit, at every
    /// K from 1 to K_max.
    #[test]
    fn set_actor_is_the_reference_bit_for_bit() {
        let mut rng = host_sim::rng::stream(9, 0, host_sim::rng::Purpose::Policy);
        let d = SetDims {
            base: Dims {
                n_uav: 3,
                n_gt: 12,
                n_int: 8,
                hidden: 40,
                layout: onboard::obs::ObsLayout::V3,
            },
            h1: 12,
            embed: 8,
        };
        let w = FloatSetActor {
            layers: d
                .lengths()
                .map(|(nw, nb)| (values(&mut rng, nw), values(&mut rng, nb))),
            kappa: [1.0, 2.0, 3.0],
        };
        let fast = SetActor::new(d, &w, true);
        let layers = core::array::from_fn(|i| (&w.layers[i].0[..], &w.layers[i].1[..]));
        let reference = onboard::setnet::F32SetActor::new(d, layers, w.kappa, true).unwrap();
        for k in 1..=12 {
            let mut obs = values(&mut rng, d.global() + 6 * k);
            obs[3 + 2] = 1.0; // neighbour 1 present
            let (mut a, mut b) = ([0.0f32; MAX_OUT], [0.0f32; MAX_OUT]);
            fast.forward(&obs, &mut a);
            reference.forward(&obs, &mut b);
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "K = {k}");
            assert_eq!(fast.dims_for(k), reference.dims_for(k));
        }
    }

    #[test]
    fn dense_by_hand() {
        // W = [[1, 2], [-3, 0.5], [0, -1]], b = (0.5, 1, -2), x = (2, -4).
        let layer = Dense::from_rows(&[1.0, 2.0, -3.0, 0.5, 0.0, -1.0], &[0.5, 1.0, -2.0]);
        let mut out = [9.0; 4];
        layer.apply(&[2.0, -4.0], &mut out, false);
        assert_eq!(
            out,
            [0.5 + 2.0 - 8.0, 1.0 - 6.0 - 2.0, -2.0 + 0.0 + 4.0, 9.0]
        );
        layer.apply(&[2.0, -4.0], &mut out, true);
        assert_eq!(out, [0.0, 0.0, 2.0, 9.0]);
        // Too short an output: nothing written.
        let mut short = [7.0; 2];
        layer.apply(&[2.0, -4.0], &mut short, false);
        assert_eq!(short, [7.0; 2]);
    }
}
