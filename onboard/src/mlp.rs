//! The gated multi-head MLP of the actor (paper Section IV-D/E), f32 reference path.
//!
//! h = ReLU(W2 · ReLU(W1 · o + b1) + b2); one head layer W3 · h + b3 gives, in order, the
//! scheduling logits (K + 1), trajectory logits (9), interval logits (|𝓛^int|) and the three
//! gate logits (sch, tra, int), with ζ_i = σ(gate_i). Weights are row-major `[out][in]`.
//!
//! [`Network`] is what the decision pipeline ([`mod@crate::decide`]) needs from a network; the f32
//! path here and the int8 path ([`crate::blob`]) both implement it.

use crate::config::{MAX_HIDDEN, MAX_OUT, N_MOVES};
use crate::obs::ObsLayout;

/// Shape of an actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Dims {
    /// UAVs the observation was laid out for (neighbour slots = U − 1).
    pub n_uav: usize,
    /// GTs K.
    pub n_gt: usize,
    /// |𝓛^int|.
    pub n_int: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Observation layout the network reads.
    pub layout: ObsLayout,
}

impl Dims {
    /// Observation length.
    pub const fn obs(&self) -> usize {
        self.layout.dim(self.n_uav, self.n_gt)
    }
    /// Scheduling actions K + 1.
    pub const fn n_sch(&self) -> usize {
        self.n_gt + 1
    }
    /// Head-layer outputs: K + 1 + 9 + |𝓛^int| + 3.
    pub const fn out(&self) -> usize {
        self.n_sch() + N_MOVES + self.n_int + 3
    }
    /// Offset of the trajectory logits in the head output.
    pub const fn tra_offset(&self) -> usize {
        self.n_sch()
    }
    /// Offset of the interval logits.
    pub const fn int_offset(&self) -> usize {
        self.n_sch() + N_MOVES
    }
    /// Offset of the three gate logits.
    pub const fn gate_offset(&self) -> usize {
        self.n_sch() + N_MOVES + self.n_int
    }
}

/// What the decision pipeline needs from a network.
pub trait Network {
    /// Its shape (for a network that serves any number of GTs up to K_max, the shape at
    /// K = K_max).
    fn dims(&self) -> Dims;
    /// Its shape for a view of `n_gt` GTs, `None` if it cannot serve that many. An MLP serves
    /// exactly its K; a GT-set network any K ≤ K_max.
    fn dims_for(&self, n_gt: usize) -> Option<Dims> {
        let d = self.dims();
        (d.n_gt == n_gt).then_some(d)
    }
    /// Prior strengths κ = [κ_sch, κ_tra, κ_int].
    fn kappa(&self) -> [f32; 3];
    /// Whether rule priors and gates are used (false for MAPPO/HAPPO: ζ ≡ 1).
    fn uses_priors(&self) -> bool;
    /// Writes the head-layer output (real-valued logits; the int8 path dequantizes) for an
    /// observation of length `dims().obs()` into `out[..dims().out()]`.
    fn forward(&self, obs: &[f32], out: &mut [f32; MAX_OUT]);
}

/// An f32 actor over borrowed weight slices.
#[derive(Debug, Clone, Copy)]
pub struct F32Actor<'a> {
    dims: Dims,
    w1: &'a [f32],
    b1: &'a [f32],
    w2: &'a [f32],
    b2: &'a [f32],
    w3: &'a [f32],
    b3: &'a [f32],
    kappa: [f32; 3],
    uses_priors: bool,
}

/// The slices of an f32 actor did not match its shape, or the shape exceeds capacity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ShapeError;

impl core::fmt::Display for ShapeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("actor weights do not match the actor's shape or exceed onboard capacity")
    }
}

impl core::error::Error for ShapeError {}

/// Checks a shape against the onboard capacities.
pub fn check_dims(d: &Dims) -> Result<(), ShapeError> {
    let ok = d.n_uav >= 1
        && d.n_uav <= crate::config::MAX_UAV
        && d.n_gt >= 1
        && d.n_gt <= crate::config::MAX_GT
        && d.n_int >= 1
        && d.n_int <= crate::config::MAX_INTERVALS
        && d.hidden >= 1
        && d.hidden <= MAX_HIDDEN;
    if ok {
        Ok(())
    } else {
        Err(ShapeError)
    }
}

impl<'a> F32Actor<'a> {
    /// Wraps weight slices after checking every length against `dims`.
    pub fn new(
        dims: Dims,
        layers: [(&'a [f32], &'a [f32]); 3],
        kappa: [f32; 3],
        uses_priors: bool,
    ) -> Result<Self, ShapeError> {
        check_dims(&dims)?;
        let [(w1, b1), (w2, b2), (w3, b3)] = layers;
        let (d, h, o) = (dims.obs(), dims.hidden, dims.out());
        let ok = w1.len() == h * d
            && b1.len() == h
            && w2.len() == h * h
            && b2.len() == h
            && w3.len() == o * h
            && b3.len() == o;
        if !ok {
            return Err(ShapeError);
        }
        Ok(F32Actor {
            dims,
            w1,
            b1,
            w2,
            b2,
            w3,
            b3,
            kappa,
            uses_priors,
        })
    }
}

/// `out[o] = b[o] + Σ_i w[o][i] x[i]`, optionally ReLU; lengths are taken from the slices, so
/// mismatched input computes less rather than panicking.
#[inline]
pub fn dense_f32(w: &[f32], b: &[f32], x: &[f32], out: &mut [f32], relu: bool) {
    let n_in = x.len().max(1);
    for ((o, row), bias) in out.iter_mut().zip(w.chunks_exact(n_in)).zip(b) {
        let mut acc = *bias;
        for (wi, xi) in row.iter().zip(x) {
            acc += wi * xi;
        }
        *o = if relu && !(acc > 0.0) { 0.0 } else { acc };
    }
}

impl Network for F32Actor<'_> {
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
        let h = self.dims.hidden.min(MAX_HIDDEN);
        let d = self.dims.obs().min(obs.len());
        let mut h1 = [0.0f32; MAX_HIDDEN];
        let mut h2 = [0.0f32; MAX_HIDDEN];
        dense_f32(self.w1, self.b1, &obs[..d], &mut h1[..h], true);
        dense_f32(self.w2, self.b2, &h1[..h], &mut h2[..h], true);
        let o = self.dims.out().min(MAX_OUT);
        dense_f32(self.w3, self.b3, &h2[..h], &mut out[..o], false);
    }
}
