//! Shared helpers of the cross-crate tests in `tests/tests/`.
#![deny(missing_docs)]

use host_sim::model::FloatPolicy;
use host_sim::scenario::Scenario;
use onboard::blob::Method;
use onboard::obs::ObsLayout;
pub use trainer::quantize::QuantSetActor;
use trainer::quantize::{quantize_policy, QuantPolicy, QuantSetPolicy};

/// A scenario by built-in name with overrides.
pub fn scenario(name: &str, set: &[&str]) -> Scenario {
    host_sim::cli::load(name, set).expect("valid scenario")
}

/// A freshly initialized float policy for `s` and its calibrated int8 quantization.
pub fn model(
    s: &Scenario,
    method: Method,
    hidden: usize,
    shared: bool,
    seed: u64,
) -> (FloatPolicy, QuantPolicy, Vec<u8>) {
    model_in(s, method, hidden, shared, seed, ObsLayout::V1)
}

/// [`model`] reading observation layout `layout`.
pub fn model_in(
    s: &Scenario,
    method: Method,
    hidden: usize,
    shared: bool,
    seed: u64,
    layout: ObsLayout,
) -> (FloatPolicy, QuantPolicy, Vec<u8>) {
    let mut dims = s.dims(hidden);
    dims.layout = layout;
    let n_actors = if shared { 1 } else { s.num_uavs };
    let mut fp = trainer::init::float_policy(dims, method, s.intervals.clone(), n_actors, seed)
        .expect("init");
    // Give the learned logits and κ a realistic spread instead of the 0.01-gain init, so the
    // comparisons exercise the whole head layer.
    for (i, a) in fp.actors.iter_mut().enumerate() {
        for (j, w) in a.w3.iter_mut().enumerate() {
            *w *= 40.0 + (j % 7) as f32;
        }
        for (j, b) in a.b1.iter_mut().enumerate() {
            *b = ((j * 37 + i * 11) % 17) as f32 * 0.02 - 0.15;
        }
        a.kappa = [1.5, 0.8 + i as f32 * 0.1, 2.0];
    }
    let q = quantize_policy(&fp, s, 2, 120, seed).expect("quantize");
    let blob = q.to_blob();
    (fp, q, blob)
}

/// A freshly initialized GT-set policy for `s` (context width `context`, encoder widths `h1`
/// and `embed`, serving up to `k_max` GTs) and its calibrated int8 quantization (blob format
/// 4), calibrated on rollouts of `s` (whose K may be below `k_max`).
#[allow(clippy::too_many_arguments)]
pub fn set_model(
    s: &Scenario,
    method: Method,
    context: usize,
    h1: usize,
    embed: usize,
    k_max: usize,
    shared: bool,
    seed: u64,
) -> (FloatPolicy, QuantSetPolicy, Vec<u8>) {
    let mut dims = s.dims(context);
    dims.layout = ObsLayout::V3;
    dims.n_gt = k_max;
    let n_actors = if shared { 1 } else { s.num_uavs };
    let mut fp = trainer::init::float_set_policy(
        dims,
        h1,
        embed,
        method,
        s.intervals.clone(),
        n_actors,
        seed,
    )
    .expect("init");
    // A realistic spread of logits and biases instead of the 0.01-gain head and zero biases,
    // so that the comparisons exercise every layer (ReLUs both on and off).
    let set = fp.set.as_mut().expect("a set policy");
    for (i, a) in set.actors.iter_mut().enumerate() {
        for (l, (w, b)) in a.layers.iter_mut().enumerate() {
            if l == 4 {
                for (j, v) in w.iter_mut().enumerate() {
                    *v *= 40.0 + (j % 7) as f32;
                }
            }
            for (j, v) in b.iter_mut().enumerate() {
                *v = ((j * 37 + i * 11 + l * 5) % 17) as f32 * 0.03 - 0.2;
            }
        }
        a.kappa = [1.5, 0.8 + i as f32 * 0.1, 2.0];
    }
    let obs = trainer::quantize::rollout_observations(&fp, s, 2, 120, seed).expect("rollouts");
    let q = trainer::quantize::set::quantize_set_actors(&fp, &obs).expect("a set policy");
    let blob = q.to_blob();
    (fp, q, blob)
}

/// A deterministic xorshift generator for test inputs.
pub struct XorShift(pub u64);

impl XorShift {
    /// Next raw value.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((self.next_u64() >> 40) as f32 / (1u64 << 24) as f32)
    }

    /// A value for adversarial inputs: mostly in range, sometimes NaN, ±∞, huge or negative.
    pub fn wild(&mut self, lo: f32, hi: f32) -> f32 {
        match self.next_u64() % 16 {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => f32::NEG_INFINITY,
            3 => 1e30,
            4 => -1e30,
            5 => -self.range(lo, hi),
            _ => self.range(lo, hi),
        }
    }
}
