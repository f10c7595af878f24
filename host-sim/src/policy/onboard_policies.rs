//! Policies that run the `onboard` runtime exactly as firmware does: `rule-only`, the int8
//! path `model:FILE.q8` and the f32 path `model-f32:FILE.safetensors`.
//!
//! Each UAV decides from its own view only (decentralized execution); the masks `onboard`
//! computes inside `decide` are the same the simulator enforces. Model policies act greedily
//! (argmax), as in evaluation and deployment.

use super::{Decision, DecisionDetails, Heads, Policy, PolicyError, ShapeMismatch, SlotContext};
use crate::model::{FloatPolicy, ModelError};
use crate::rng::Rng;
use onboard::blob::QModel;
use onboard::decide::{decide, rule_only_with_masks, Outcome, Selection};
use onboard::mlp::Network;
use onboard::obs::{observe, ObsLayout};

fn details_from(outcome: &Outcome, obs: Vec<f32>, network: bool) -> DecisionDetails {
    let d = outcome.decision;
    DecisionDetails {
        obs,
        masks_sch: outcome.masks.sch().to_vec(),
        masks_tra: outcome.masks.tra().to_vec(),
        target: outcome.priors.target(),
        priors: Heads {
            sch: outcome.priors.sch().to_vec(),
            tra: outcome.priors.tra().to_vec(),
            int: outcome.priors.int().to_vec(),
        },
        learned: network.then(|| Heads {
            sch: outcome.learned.sch().to_vec(),
            tra: outcome.learned.tra().to_vec(),
            int: outcome.learned.int().to_vec(),
        }),
        gates: network.then_some(outcome.gates),
        fused: Heads {
            sch: outcome.fused.sch().to_vec(),
            tra: outcome.fused.tra().to_vec(),
            int: outcome.fused.int().to_vec(),
        },
        chosen: [d.gt, d.mv, d.interval],
    }
}

fn observation(ctx: &SlotContext<'_>, u: usize, layout: ObsLayout, n_uav: usize) -> Vec<f32> {
    let mut obs = vec![0.0f32; onboard::MAX_OBS];
    let n = observe(&ctx.views[u], ctx.params, layout, n_uav, &mut obs);
    obs.truncate(n);
    obs
}

/// Greedy decisions of every UAV through `onboard::decide` on the network `actor(u)`, keeping
/// their details in `last` when `record`. Shapes are checked against the scenario before a run
/// (`check_scenario`); a view that still did not fit would keep the safe default decision.
fn act_greedy<N: Network>(
    ctx: &SlotContext<'_>,
    out: &mut [Decision],
    last: &mut Vec<DecisionDetails>,
    record: bool,
    actor: impl Fn(usize) -> N,
) {
    last.clear();
    for (u, d) in out.iter_mut().enumerate() {
        let net = actor(u);
        if let Ok(o) = decide::<_, Rng>(&net, &ctx.views[u], ctx.params, Selection::Greedy) {
            *d = o.decision;
            if record {
                last.push(details_from(
                    &o,
                    observation(ctx, u, net.dims().layout, net.dims().n_uav),
                    true,
                ));
            }
        }
    }
}

/// `rule-only`: argmax of the masked rule priors (κ = 1), the paper's ablation baseline.
#[derive(Debug, Clone, Default)]
pub struct RuleOnly {
    last: Vec<DecisionDetails>,
    record: bool,
}

impl Policy for RuleOnly {
    fn name(&self) -> &str {
        "rule-only"
    }

    fn act(&mut self, ctx: &SlotContext<'_>, _rng: &mut Rng, out: &mut [Decision]) {
        self.last.clear();
        for (u, d) in out.iter_mut().enumerate() {
            // The slot's masks are mask::compute of these views (SlotContext::masks).
            let masks = &ctx.masks[u];
            let (dec, priors) = rule_only_with_masks(&ctx.views[u], ctx.params, masks);
            *d = dec;
            if self.record {
                self.last.push(DecisionDetails {
                    obs: observation(ctx, u, ObsLayout::V1, ctx.views.len()),
                    masks_sch: masks.sch().to_vec(),
                    masks_tra: masks.tra().to_vec(),
                    target: priors.target(),
                    priors: Heads {
                        sch: priors.sch().to_vec(),
                        tra: priors.tra().to_vec(),
                        int: priors.int().to_vec(),
                    },
                    learned: None,
                    gates: None,
                    fused: Heads {
                        sch: priors.sch().to_vec(),
                        tra: priors.tra().to_vec(),
                        int: priors.int().to_vec(),
                    },
                    chosen: [dec.gt, dec.mv, dec.interval],
                });
            }
        }
    }

    fn record_details(&mut self, on: bool) {
        self.record = on;
    }

    fn details(&self, u: usize) -> Option<&DecisionDetails> {
        self.last.get(u)
    }
}

/// The int8 onboard path over a `.q8` blob.
pub struct Q8Policy {
    name: String,
    model: QModel<Vec<u8>>,
    last: Vec<DecisionDetails>,
    record: bool,
}

impl Q8Policy {
    /// Validates `bytes` as a blob and keeps them (the view owns its storage).
    pub fn new(name: String, bytes: Vec<u8>) -> Result<Self, ModelError> {
        let model = QModel::new(bytes)?;
        Ok(Q8Policy {
            name,
            model,
            last: Vec::new(),
            record: false,
        })
    }

    /// The validated blob.
    pub fn model(&self) -> &QModel<Vec<u8>> {
        &self.model
    }
}

impl Policy for Q8Policy {
    fn name(&self) -> &str {
        &self.name
    }

    fn act(&mut self, ctx: &SlotContext<'_>, _rng: &mut Rng, out: &mut [Decision]) {
        let model = &self.model;
        act_greedy(ctx, out, &mut self.last, self.record, |u| model.actor(u));
    }

    fn record_details(&mut self, on: bool) {
        self.record = on;
    }

    fn details(&self, u: usize) -> Option<&DecisionDetails> {
        self.last.get(u)
    }

    fn learned(&self) -> bool {
        true
    }

    fn check_scenario(&self, s: &crate::scenario::Scenario) -> Result<(), PolicyError> {
        let h = self.model.header();
        let set = matches!(self.model.net(), onboard::blob::NetLayout::Set(..));
        check_model_shape(s, h.dims(), set, &h.intervals[..usize::from(h.n_int)])
    }
}

/// The f32 onboard path over a safetensors policy.
pub struct F32Policy {
    name: String,
    policy: FloatPolicy,
    last: Vec<DecisionDetails>,
    record: bool,
}

impl F32Policy {
    /// Wraps a float policy.
    pub fn new(name: String, policy: FloatPolicy) -> Self {
        F32Policy {
            name,
            policy,
            last: Vec::new(),
            record: false,
        }
    }
}

impl Policy for F32Policy {
    fn name(&self) -> &str {
        &self.name
    }

    fn learned(&self) -> bool {
        true
    }

    fn act(&mut self, ctx: &SlotContext<'_>, _rng: &mut Rng, out: &mut [Decision]) {
        let policy = &self.policy;
        act_greedy(ctx, out, &mut self.last, self.record, |u| policy.actor(u));
    }

    fn record_details(&mut self, on: bool) {
        self.record = on;
    }

    fn details(&self, u: usize) -> Option<&DecisionDetails> {
        self.last.get(u)
    }

    fn check_scenario(&self, s: &crate::scenario::Scenario) -> Result<(), PolicyError> {
        if self.policy.method == onboard::blob::Method::LstmMappo {
            return Err(PolicyError::Recurrent);
        }
        check_model_shape(
            s,
            self.policy.dims,
            self.policy.set.is_some(),
            &self.policy.intervals,
        )
    }
}

/// [`check_shape`] for a model of shape `d`: a GT-set network (`set`) serves any K ≤ K_max
/// (`d.n_gt`), so the rest is checked at the scenario's K.
fn check_model_shape(
    s: &crate::scenario::Scenario,
    d: onboard::mlp::Dims,
    set: bool,
    intervals: &[u16],
) -> Result<(), PolicyError> {
    if !set {
        return check_shape(s, d, intervals);
    }
    if s.num_gts > d.n_gt {
        return Err(ShapeMismatch::GtsAbove {
            k_max: d.n_gt,
            scenario: s.num_gts,
        }
        .into());
    }
    let mut at = d;
    at.n_gt = s.num_gts;
    check_shape(s, at, intervals)
}

/// A model fits a scenario when K, U and 𝓛^int agree.
fn check_shape(
    s: &crate::scenario::Scenario,
    d: onboard::mlp::Dims,
    intervals: &[u16],
) -> Result<(), PolicyError> {
    if d.n_gt != s.num_gts {
        return Err(ShapeMismatch::Gts {
            model: d.n_gt,
            scenario: s.num_gts,
        }
        .into());
    }
    if d.n_uav != s.num_uavs {
        return Err(ShapeMismatch::Uavs {
            model: d.n_uav,
            scenario: s.num_uavs,
        }
        .into());
    }
    if intervals != s.intervals.as_slice() {
        return Err(ShapeMismatch::Intervals {
            model: intervals.to_vec(),
            scenario: s.intervals.clone(),
        }
        .into());
    }
    Ok(())
}
