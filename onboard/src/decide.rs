//! From a local view to a decision: observation, masks, priors, network, gates, fusion
//! (`eq:logit_mixing`), masking, softmax (`eq:hybrid_logits`) and selection.
//!
//! - Masked logits are −∞: they get probability 0 and are never selected.
//! - Greedy selection is the argmax over allowed actions; ties and NaN go to the lowest index
//!   (NaN counts as −∞).
//! - Sampling draws from the masked softmax with the caller's `rand_core` RNG (24-bit uniform).
//! - All-masked fallback (SPEC §8): a head with no allowed action returns hover, "no GT", or
//!   the longest interval. (The masks of [`crate::mask`] always allow one action; the fallback
//!   covers masks from elsewhere.)
//! - Rule reliance of head i is 1 − ζ_i.

use crate::config::{MAX_OBS, MAX_OUT, N_MOVES};
use crate::mask::{self, Masks};
use crate::mlp::{Dims, Network};
use crate::moves::HOVER;
use crate::obs::observe;
use crate::params::Params;
use crate::prior::{self, Priors};
use crate::view::LocalView;
use rand_core::RngCore;

/// One UAV's decision a_u(t) = (k_u, v_u, L^int_u) as action indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Decision {
    /// Scheduled GT index, or K for "no GT": one index per UAV and slot, so the scheduling
    /// variables are binary (`eq:ak_01`) and a UAV serves at most one GT (`eq:ak_sum`) by
    /// construction.
    pub gt: usize,
    /// Trajectory action index (0 = hover, 1…8 = directions).
    pub mv: usize,
    /// Index into 𝓛^int: the checkpoint interval is one of the set (`eq:checkpoint_interval`).
    pub interval: usize,
}

/// How to turn the fused distribution into an action.
pub enum Selection<'r, R: RngCore> {
    /// Argmax (evaluation, deployment).
    Greedy,
    /// A draw from the masked softmax (training rollouts).
    Sample(&'r mut R),
}

/// The RNG type of a greedy decision: uninhabited, so `Selection::<NoRng>::Greedy` needs no
/// generator at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoRng {}

impl RngCore for NoRng {
    fn next_u32(&mut self) -> u32 {
        match *self {}
    }
    fn next_u64(&mut self) -> u64 {
        match *self {}
    }
    fn fill_bytes(&mut self, _dst: &mut [u8]) {
        match *self {}
    }
}

/// Greedy selection without an RNG.
pub const GREEDY: Selection<'static, NoRng> = Selection::Greedy;

/// Logits of the three heads in one buffer: sch (K + 1) | tra (9) | int (|𝓛^int|).
#[derive(Debug, Clone, PartialEq)]
pub struct HeadLogits {
    values: [f32; MAX_OUT],
    dims: Dims,
}

impl HeadLogits {
    fn zero(dims: Dims) -> Self {
        HeadLogits {
            values: [0.0; MAX_OUT],
            dims,
        }
    }
    /// Scheduling logits.
    pub fn sch(&self) -> &[f32] {
        self.values.get(..self.dims.n_sch()).unwrap_or(&[])
    }
    /// Trajectory logits.
    pub fn tra(&self) -> &[f32] {
        self.values
            .get(self.dims.tra_offset()..self.dims.int_offset())
            .unwrap_or(&[])
    }
    /// Interval logits.
    pub fn int(&self) -> &[f32] {
        self.values
            .get(self.dims.int_offset()..self.dims.gate_offset())
            .unwrap_or(&[])
    }
}

/// Everything computed on the way to a decision (what `--trace-decisions` shows).
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The decision.
    pub decision: Decision,
    /// The masks it respects.
    pub masks: Masks,
    /// The rule priors (zeros for networks without priors).
    pub priors: Priors,
    /// Learned logits z^learn (dequantized on the int8 path).
    pub learned: HeadLogits,
    /// Gates ζ = [ζ_sch, ζ_tra, ζ_int] (1 for networks without priors).
    pub gates: [f32; 3],
    /// Fused logits z^final before masking.
    pub fused: HeadLogits,
}

/// Why no decision could be made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DecideError {
    /// The view has a different number of GTs than the network was built for.
    GtCountMismatch,
    /// The view has more GTs than the network serves (its K, or a GT-set network's K_max).
    TooManyGts,
    /// The scenario's interval set has a different size than the network's interval head.
    IntervalCountMismatch,
}

impl core::fmt::Display for DecideError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DecideError::GtCountMismatch => {
                f.write_str("the view's GT count differs from the model's")
            }
            DecideError::TooManyGts => {
                f.write_str("the view holds more GTs than the model serves (its K_max)")
            }
            DecideError::IntervalCountMismatch => {
                f.write_str("the interval set differs from the model's")
            }
        }
    }
}

impl core::error::Error for DecideError {}

/// The logistic function σ(x) = 1/(1 + e^{−x}), NaN → ½.
#[inline]
pub fn sigmoid(x: f32) -> f32 {
    if x.is_nan() {
        return 0.5;
    }
    1.0 / (1.0 + crate::real::expf_f32(-x))
}

/// `eq:logit_mixing`: z^final = ζ z^learn + (1 − ζ) b^rule, element-wise into `out`.
#[inline]
pub fn fuse(learned: &[f32], prior: &[f32], gate: f32, out: &mut [f32]) {
    for ((o, z), b) in out.iter_mut().zip(learned).zip(prior) {
        *o = gate * z + (1.0 - gate) * b;
    }
}

#[inline]
fn key(x: f32) -> f32 {
    if x.is_nan() {
        f32::NEG_INFINITY
    } else {
        x
    }
}

/// Argmax of `logits` over entries allowed by `mask` (all allowed when `None`); ties and NaN go
/// to the lowest index. `None` when nothing is allowed.
pub fn argmax_allowed(logits: &[f32], mask: Option<&[bool]>) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, &z) in logits.iter().enumerate() {
        let allowed = mask.is_none_or(|m| m.get(i).copied().unwrap_or(false));
        if !allowed {
            continue;
        }
        let z = key(z);
        match best {
            Some((_, b)) if !(z > b) => {}
            _ => best = Some((i, z)),
        }
    }
    best.map(|(i, _)| i)
}

/// Uniform draw in [0, 1) with 24 random bits.
#[inline]
pub fn uniform_f32(rng: &mut impl RngCore) -> f32 {
    (rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Masked softmax probabilities of `logits` into `out` (`eq:hybrid_logits`; 0 for masked
/// entries); returns false
/// when nothing is allowed or the logits are not finite enough to normalize.
pub fn masked_softmax(logits: &[f32], mask: Option<&[bool]>, out: &mut [f32]) -> bool {
    let allowed = |i: usize| mask.is_none_or(|m| m.get(i).copied().unwrap_or(false));
    let mut max = f32::NEG_INFINITY;
    for (i, &z) in logits.iter().enumerate() {
        if allowed(i) && key(z) > max {
            max = key(z);
        }
    }
    if !max.is_finite() {
        return false;
    }
    let mut sum = 0.0f32;
    for (i, (o, &z)) in out.iter_mut().zip(logits).enumerate() {
        *o = if allowed(i) && !z.is_nan() {
            crate::real::expf_f32(z - max)
        } else {
            0.0
        };
        sum += *o;
    }
    if !(sum > 0.0 && sum.is_finite()) {
        return false;
    }
    for o in out.iter_mut() {
        *o /= sum;
    }
    true
}

/// Draws from the masked softmax; falls back to the argmax when the distribution is degenerate.
pub fn sample_allowed(
    logits: &[f32],
    mask: Option<&[bool]>,
    rng: &mut impl RngCore,
) -> Option<usize> {
    let mut p = [0.0f32; MAX_OUT];
    let n = logits.len().min(MAX_OUT);
    let (logits, p) = (&logits[..n], &mut p[..n]);
    if !masked_softmax(logits, mask, p) {
        return argmax_allowed(logits, mask);
    }
    let u = uniform_f32(rng);
    let mut acc = 0.0f32;
    let mut last = None;
    for (i, &pi) in p.iter().enumerate() {
        if pi > 0.0 {
            acc += pi;
            last = Some(i);
            if u < acc {
                return Some(i);
            }
        }
    }
    // Rounding left u ≥ Σp: the last allowed entry.
    last
}

fn select<R: RngCore>(
    logits: &[f32],
    mask: Option<&[bool]>,
    sel: &mut Selection<'_, R>,
) -> Option<usize> {
    match sel {
        Selection::Greedy => argmax_allowed(logits, mask),
        Selection::Sample(rng) => sample_allowed(logits, mask, *rng),
    }
}

/// Runs the whole decision for the UAV of `view` with network `net`.
pub fn decide<N: Network, R: RngCore>(
    net: &N,
    view: &LocalView,
    params: &Params,
    sel: Selection<'_, R>,
) -> Result<Outcome, DecideError> {
    let k = view.num_gts();
    let Some(dims) = net.dims_for(k) else {
        return Err(if k > net.dims().n_gt {
            DecideError::TooManyGts
        } else {
            DecideError::GtCountMismatch
        });
    };
    if params.intervals.len() != dims.n_int {
        return Err(DecideError::IntervalCountMismatch);
    }
    let mut obs = [0.0f32; MAX_OBS];
    let n_obs = observe(view, params, dims.layout, dims.n_uav, &mut obs);
    let masks = mask::compute(view, params);
    let kappa = if net.uses_priors() {
        net.kappa()
    } else {
        [0.0; 3]
    };
    let priors = prior::compute(view, params, kappa);
    Ok(decide_with(
        net,
        obs.get(..n_obs).unwrap_or(&obs),
        masks,
        priors,
        sel,
    ))
}

/// The network's part of [`decide`] on inputs already computed: the observation `obs`, the
/// masks, and the priors at the network's strengths κ (`prior::compute(view, params, κ)`, or
/// zeros for a network without priors). [`decide`] is exactly this after computing them; a
/// caller that needs them anyway (the trainer records them) computes them once.
pub fn decide_with<N: Network, R: RngCore>(
    net: &N,
    obs: &[f32],
    masks: Masks,
    priors: Priors,
    mut sel: Selection<'_, R>,
) -> Outcome {
    // The shape at the view's K (the masks hold K + 1 scheduling entries).
    let dims = net.dims_for(masks.no_gt()).unwrap_or_else(|| net.dims());
    let uses_priors = net.uses_priors();
    let mut raw = [0.0f32; MAX_OUT];
    net.forward(obs, &mut raw);
    let mut learned = HeadLogits::zero(dims);
    let g = dims.gate_offset();
    for (l, r) in learned.values.iter_mut().zip(raw.iter()).take(g) {
        *l = *r;
    }
    let gates = match raw.get(g..g + 3) {
        Some(&[a, b, c]) if uses_priors => [sigmoid(a), sigmoid(b), sigmoid(c)],
        _ => [1.0; 3],
    };

    // fused = sch | tra | int, each written through `fuse`, which stops at the shorter input.
    let mut fused = HeadLogits::zero(dims);
    {
        let (fs, rest) = fused.values.split_at_mut(dims.tra_offset().min(MAX_OUT));
        let (ft, fi) = rest.split_at_mut(N_MOVES.min(rest.len()));
        fuse(learned.sch(), priors.sch(), gates[0], fs);
        fuse(learned.tra(), priors.tra(), gates[1], ft);
        fuse(learned.int(), priors.int(), gates[2], fi);
    }
    let sch_mask = masks.sch();
    let gt = select(fused.sch(), Some(sch_mask), &mut sel).unwrap_or(masks.no_gt());
    let mv = select(fused.tra(), Some(masks.tra()), &mut sel).unwrap_or(HOVER);
    let interval = select(fused.int(), None, &mut sel).unwrap_or(dims.n_int.saturating_sub(1));
    Outcome {
        decision: Decision { gt, mv, interval },
        masks,
        priors,
        learned,
        gates,
        fused,
    }
}

/// The `rule-only` baseline: argmax of the masked rule priors (κ = 1 for every head).
pub fn decide_rule_only(view: &LocalView, params: &Params) -> (Decision, Priors, Masks) {
    let masks = mask::compute(view, params);
    let (decision, priors) = rule_only_with_masks(view, params, &masks);
    (decision, priors, masks)
}

/// [`decide_rule_only`] with the view's masks already computed (`mask::compute(view, params)`;
/// a host that has them saves computing them twice).
pub fn rule_only_with_masks(
    view: &LocalView,
    params: &Params,
    masks: &Masks,
) -> (Decision, Priors) {
    let priors = prior::compute(view, params, [1.0; 3]);
    let gt = argmax_allowed(priors.sch(), Some(masks.sch())).unwrap_or(masks.no_gt());
    let mv = argmax_allowed(priors.tra(), Some(masks.tra())).unwrap_or(HOVER);
    let n_int = priors.int().len();
    let interval = argmax_allowed(priors.int(), None).unwrap_or(n_int.saturating_sub(1));
    (Decision { gt, mv, interval }, priors)
}
