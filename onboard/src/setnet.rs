//! The GT-set actor (issue 42), f32 reference path: a network that does not depend on GT order
//! and serves any number of GTs K ≤ K_max (Deep Sets, Zaheer et al. 2017; the entity encoders
//! of multi-agent RL).
//!
//! It reads the observation of layout 3 ([`crate::obs`]), split into the global entries g
//! (own position and energy, the neighbour slots: 3 + 4(U − 1)) and one row x_k per GT
//! ([`gt_inputs`]: its 6 entries, its distance from the UAV and from the nearest present
//! neighbour). Then, with weights row-major `[out][in]`:
//!
//! - encoder, shared by every GT: e_k = ReLU(W_e2 ReLU(W_e1 x_k + b_e1) + b_e2), 8 → H₁ → E;
//! - context: c = ReLU(W_c [mean_k e_k; max_k e_k; g] + b_c), 2E + G → C (mean and max over
//!   the view's GTs, in index order; both 0 with no GT);
//! - query: q = W_q c + b_q, C → E;
//! - scheduling logit of GT k: ⟨e_k, q⟩ (no bias: one added to every GT's logit would change
//!   nothing, since the mask allows either GTs or "no GT", never both, so its gradient is 0);
//!   every other output from the context:
//!   ["no GT" | 9 trajectory | |𝓛^int| interval | 3 gates] = W_h c + b_h.
//!
//! The output has the MLP's layout at the view's K ([`Dims::out`]), so masks, priors, gates
//! and fusion are unchanged. Permuting the GTs permutes their logits (up to f32 summation order:
//! the mean sums in index order).

use crate::config::{MAX_GT, MAX_HIDDEN, MAX_OUT, MAX_UAV, N_MOVES, OWN_FEATURES};
use crate::mlp::{check_dims, dense_f32, Dims, Network, ShapeError};
use crate::obs::ObsLayout;
use crate::real::sqrt_f32;

/// Inputs per GT row: the observation's 6 GT entries, r_own and r_nb.
pub const SET_GT_INPUTS: usize = 8;
/// Largest hidden width of the per-GT encoder (H₁).
pub const MAX_SET_HIDDEN: usize = 32;
/// Largest GT embedding width (E).
pub const MAX_EMBED: usize = 32;
/// Largest global input: own 3 and 4 per neighbour slot.
pub const MAX_GLOBAL: usize = OWN_FEATURES + 4 * (MAX_UAV - 1);
/// Largest context input 2E + G.
pub const MAX_CONTEXT_IN: usize = 2 * MAX_EMBED + MAX_GLOBAL;
/// r_own and r_nb (in units of d_area) are clamped to [0, this]; with no neighbour present
/// r_nb is this.
pub const FAR: f32 = 1.5;
/// Outputs of the context head: "no GT", 9 moves, the intervals, 3 gates.
pub const fn head_outputs(n_int: usize) -> usize {
    1 + N_MOVES + n_int + 3
}

/// Shape of a GT-set actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SetDims {
    /// The shape at K = K_max: `n_gt` is K_max, `hidden` the context width C, `layout` 3.
    pub base: Dims,
    /// Encoder hidden width H₁.
    pub h1: usize,
    /// Embedding width E.
    pub embed: usize,
}

impl SetDims {
    /// Global inputs G = 3 + 4(U − 1).
    pub const fn global(&self) -> usize {
        OWN_FEATURES + 4 * self.base.n_uav.saturating_sub(1)
    }
    /// Context inputs 2E + G.
    pub const fn context_in(&self) -> usize {
        2 * self.embed + self.global()
    }
    /// Outputs of the context head.
    pub const fn head_out(&self) -> usize {
        head_outputs(self.base.n_int)
    }
    /// The shape for a view of `n_gt` GTs, if it serves that many (1 ≤ K ≤ K_max).
    pub const fn for_gts(&self, n_gt: usize) -> Option<Dims> {
        if n_gt >= 1 && n_gt <= self.base.n_gt {
            let mut d = self.base;
            d.n_gt = n_gt;
            Some(d)
        } else {
            None
        }
    }
    /// Weight and bias lengths of the five layers: encoder 1 and 2, context, query, head.
    pub const fn lengths(&self) -> [(usize, usize); 5] {
        let (h1, e, c) = (self.h1, self.embed, self.base.hidden);
        [
            (h1 * SET_GT_INPUTS, h1),
            (e * h1, e),
            (c * self.context_in(), c),
            (e * c, e),
            (self.head_out() * c, self.head_out()),
        ]
    }
}

/// Checks a set shape against the onboard capacities: the MLP's, layout 3, H₁ and E within
/// their maxima, the context within [`MAX_HIDDEN`].
pub fn check_set_dims(d: &SetDims) -> Result<(), ShapeError> {
    check_dims(&d.base)?;
    let ok = d.base.layout == ObsLayout::V3
        && d.h1 >= 1
        && d.h1 <= MAX_SET_HIDDEN
        && d.embed >= 1
        && d.embed <= MAX_EMBED
        && d.base.n_gt <= MAX_GT;
    if ok {
        Ok(())
    } else {
        Err(ShapeError)
    }
}

/// The number of GTs an observation of `len` entries holds for `d` (its global part first),
/// if whole.
pub fn gts_in(d: &SetDims, len: usize) -> Option<usize> {
    let rest = len.checked_sub(d.global())?;
    (rest % crate::config::GT_FEATURES == 0).then_some(rest / crate::config::GT_FEATURES)
}

/// The input row of GT `k` from an observation of layout 3 with `n_uav` − 1 neighbour slots:
/// its 6 entries, r_own = ‖(Δx, Δy)‖ and r_nb, the distance to the nearest present neighbour
/// (both in units of d_area, clamped to [0, [`FAR`]]; r_nb = [`FAR`] with none). Entries past
/// the observation read as 0.
pub fn gt_inputs(obs: &[f32], n_uav: usize, k: usize, x: &mut [f32; SET_GT_INPUTS]) {
    let slots = n_uav.saturating_sub(1);
    let base = OWN_FEATURES + 4 * slots + crate::config::GT_FEATURES * k;
    for (i, v) in x.iter_mut().take(crate::config::GT_FEATURES).enumerate() {
        *v = obs.get(base + i).copied().unwrap_or(0.0);
    }
    let (gx, gy) = (x[0], x[1]);
    x[6] = at_most(sqrt_f32(gx * gx + gy * gy), FAR);
    let mut near = FAR;
    for j in 0..slots {
        let n = OWN_FEATURES + 4 * j;
        let present = obs.get(n + 2).copied().unwrap_or(0.0) > 0.5;
        if present {
            let dx = gx - obs.get(n).copied().unwrap_or(0.0);
            let dy = gy - obs.get(n + 1).copied().unwrap_or(0.0);
            near = at_most(sqrt_f32(dx * dx + dy * dy), near);
        }
    }
    x[7] = near;
}

/// `v.min(bound)` for a `bound` that is not NaN: `bound` for a NaN `v`, as `f32::min` gives.
/// A compare and a select on Cortex-M4F, where `f32::min` is a call to `fminf` (twice per GT
/// here). Zeros of both signs never meet: the values are square roots of sums of squares
/// (+0 or more) and the bounds positive or such a root.
#[inline]
fn at_most(v: f32, bound: f32) -> f32 {
    if v < bound {
        v
    } else {
        bound
    }
}

/// An f32 GT-set actor over borrowed weight slices (layers as in [`SetDims::lengths`]).
#[derive(Debug, Clone, Copy)]
pub struct F32SetActor<'a> {
    dims: SetDims,
    layers: [(&'a [f32], &'a [f32]); 5],
    kappa: [f32; 3],
    uses_priors: bool,
}

impl<'a> F32SetActor<'a> {
    /// Wraps weight slices after checking every length against `dims`.
    pub fn new(
        dims: SetDims,
        layers: [(&'a [f32], &'a [f32]); 5],
        kappa: [f32; 3],
        uses_priors: bool,
    ) -> Result<Self, ShapeError> {
        check_set_dims(&dims)?;
        let ok = layers
            .iter()
            .zip(dims.lengths())
            .all(|((w, b), (nw, nb))| w.len() == nw && b.len() == nb);
        if !ok {
            return Err(ShapeError);
        }
        Ok(F32SetActor {
            dims,
            layers,
            kappa,
            uses_priors,
        })
    }

    /// Its set shape.
    pub fn set_dims(&self) -> SetDims {
        self.dims
    }

    /// e_k of GT `k` into `e[..E]`.
    fn embed(&self, obs: &[f32], k: usize, e: &mut [f32; MAX_EMBED]) {
        let d = &self.dims;
        let mut x = [0.0f32; SET_GT_INPUTS];
        gt_inputs(obs, d.base.n_uav, k, &mut x);
        let mut h = [0.0f32; MAX_SET_HIDDEN];
        let [(w1, b1), (w2, b2), ..] = self.layers;
        dense_f32(w1, b1, &x, &mut h[..d.h1], true);
        dense_f32(w2, b2, &h[..d.h1], &mut e[..d.embed], true);
    }
}

impl Network for F32SetActor<'_> {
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
        let d = &self.dims;
        let n = gts_in(d, obs.len()).unwrap_or(0).min(d.base.n_gt);
        let (e_w, c_w) = (d.embed, d.base.hidden.min(MAX_HIDDEN));
        // Pooling, in GT index order: the sum (then the mean) and the max (e ≥ 0, so 0 is
        // the max of no GT).
        let mut input = [0.0f32; MAX_CONTEXT_IN];
        let mut e = [0.0f32; MAX_EMBED];
        for k in 0..n {
            self.embed(obs, k, &mut e);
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
        let [_, _, (wc, bc), (wq, bq), (wh, bh)] = self.layers;
        let mut c = [0.0f32; MAX_HIDDEN];
        dense_f32(wc, bc, &input[..d.context_in()], &mut c[..c_w], true);
        let mut q = [0.0f32; MAX_EMBED];
        dense_f32(wq, bq, &c[..c_w], &mut q[..e_w], false);
        for k in 0..n {
            self.embed(obs, k, &mut e);
            let mut acc = 0.0f32;
            for i in 0..e_w {
                acc += e[i] * q[i];
            }
            out[k] = acc;
        }
        // "No GT", trajectory, interval and gates from the context, after the K GT logits.
        let mut head = [0.0f32; MAX_OUT];
        let h = d.head_out().min(MAX_OUT);
        dense_f32(wh, bh, &c[..c_w], &mut head[..h], false);
        for (dst, src) in out.iter_mut().skip(n).zip(&head[..h]) {
            *dst = *src;
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec;
    use std::vec::Vec;

    fn weights(dims: &SetDims, seed: u32) -> [(Vec<f32>, Vec<f32>); 5] {
        let mut next = crate::test_rng::xorshift(seed | 1);
        let mut gen = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| (next() % 2001) as f32 / 1000.0 - 1.0)
                .collect()
        };
        dims.lengths().map(|(w, b)| (gen(w), gen(b)))
    }

    fn dims() -> SetDims {
        SetDims {
            base: Dims {
                n_uav: 3,
                n_gt: 10,
                n_int: 8,
                hidden: 16,
                layout: ObsLayout::V3,
            },
            h1: 12,
            embed: 8,
        }
    }

    /// An observation of layout 3 with `k` GTs, GT i's entries a function of `gt[i]`.
    fn obs(d: &SetDims, gts: &[u32]) -> Vec<f32> {
        let mut o = vec![0.4, 0.6, 0.9];
        // Neighbour 1 present at (0.1, −0.2), neighbour 2 absent.
        o.extend([0.1, -0.2, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(o.len(), d.global());
        for &g in gts {
            let f = g as f32;
            o.extend([
                (f * 0.37).sin() * 0.8,
                (f * 0.71).cos() * 0.8,
                (f * 0.13) % 3.0,
                (f * 0.29) % 2.0,
                (f * 0.11) % 1.0,
                (g % 2) as f32,
            ]);
        }
        o
    }

    #[test]
    fn the_gt_row_by_hand() {
        let d = dims();
        let o = obs(&d, &[1, 2]);
        let mut x = [0.0; SET_GT_INPUTS];
        gt_inputs(&o, 3, 1, &mut x);
        let (gx, gy) = (o[d.global() + 6], o[d.global() + 7]);
        assert_eq!(&x[..6], &o[d.global() + 6..d.global() + 12]);
        assert!((x[6] - (gx * gx + gy * gy).sqrt()).abs() < 1e-6);
        // The absent neighbour at (0, 0) does not count; the present one at (0.1, −0.2) does.
        let r = ((gx - 0.1).powi(2) + (gy + 0.2).powi(2)).sqrt();
        assert!((x[7] - r.min(FAR)).abs() < 1e-6, "{} vs {r}", x[7]);
        // No neighbour present: r_nb is FAR.
        let mut alone = o.clone();
        alone[5] = 0.0;
        gt_inputs(&alone, 3, 1, &mut x);
        assert_eq!(x[7], FAR);
    }

    #[test]
    fn any_k_up_to_k_max_and_permuted_gts_permute_their_logits() {
        let d = dims();
        let w = weights(&d, 9);
        let layers = core::array::from_fn(|i| (w[i].0.as_slice(), w[i].1.as_slice()));
        let net = F32SetActor::new(d, layers, [1.0; 3], true).unwrap();
        assert_eq!(net.dims_for(0), None);
        assert_eq!(net.dims_for(11), None);
        let gts = [3u32, 8, 1, 6, 4, 9, 2];
        let mut a = [0.0; MAX_OUT];
        net.forward(&obs(&d, &gts), &mut a);
        let k = gts.len();
        let dk = net.dims_for(k).unwrap();
        assert_eq!(dk.out(), k + 1 + 9 + 8 + 3);
        // The reversed order: GT logits reversed, everything else the same (to f32 summation
        // order in the mean).
        let rev: Vec<u32> = gts.iter().rev().copied().collect();
        let mut b = [0.0; MAX_OUT];
        net.forward(&obs(&d, &rev), &mut b);
        for i in 0..k {
            assert!(
                (a[i] - b[k - 1 - i]).abs() < 1e-4,
                "GT {i}: {} {}",
                a[i],
                b[k - 1 - i]
            );
        }
        for i in k..dk.out() {
            assert!((a[i] - b[i]).abs() < 1e-4, "output {i}");
        }
        // The logits are not all equal: the network sees the GTs.
        assert!(a[..k].iter().any(|&v| (v - a[0]).abs() > 1e-3));
        // One GT more changes the context for every output.
        let mut c = [0.0; MAX_OUT];
        net.forward(&obs(&d, &[3, 8, 1, 6, 4, 9, 2, 5]), &mut c);
        assert!((c[0] - a[0]).abs() > 1e-6);
    }

    #[test]
    fn the_decision_pipeline_runs_it_at_any_k_up_to_k_max() {
        use crate::decide::{decide, DecideError, GREEDY};
        use crate::view::GtStatus;
        let d = dims();
        let w = weights(&d, 5);
        let layers = core::array::from_fn(|i| (w[i].0.as_slice(), w[i].1.as_slice()));
        let net = F32SetActor::new(d, layers, [1.0; 3], true).unwrap();
        let p = crate::Params::paper();
        for k in [1usize, 4, 10, 11] {
            let mut v = crate::LocalView::new(0, 500.0, 500.0, 1e5);
            for i in 0..k {
                let g = GtStatus {
                    x: 80.0 * i as f32,
                    y: 300.0,
                    aoi_lp_s: 3.0 * i as f32,
                    aoi_sp_s: 1.0,
                    q_lp: 1,
                    q_sp: 0,
                };
                v.gts.push(g).unwrap();
            }
            let r = decide(&net, &v, &p, GREEDY);
            if k <= 10 {
                let o = r.unwrap();
                assert!(o.decision.gt <= k && o.masks.sch()[o.decision.gt]);
                assert_eq!(o.fused.sch().len(), k + 1);
            } else {
                assert_eq!(r.unwrap_err(), DecideError::TooManyGts);
            }
        }
    }

    #[test]
    fn shapes_are_checked() {
        let d = dims();
        let w = weights(&d, 3);
        let mut layers: [(&[f32], &[f32]); 5] =
            core::array::from_fn(|i| (w[i].0.as_slice(), w[i].1.as_slice()));
        assert!(F32SetActor::new(d, layers, [1.0; 3], true).is_ok());
        layers[2].0 = &w[2].0[1..];
        assert_eq!(
            F32SetActor::new(d, layers, [1.0; 3], true).unwrap_err(),
            ShapeError
        );
        let mut wide = d;
        wide.embed = MAX_EMBED + 1;
        assert!(check_set_dims(&wide).is_err());
        let mut v2 = d;
        v2.base.layout = ObsLayout::V2;
        assert!(check_set_dims(&v2).is_err());
    }
}
