//! The update's gradients by candle's autodiff on the loss graph: the reference engine that
//! the hand-written one ([`crate::handgrad`]) is tested against, and the one the update falls
//! back to where that has no pass.
//!
//! The losses are the paper's: the clipped surrogate with one joint ratio per agent
//! (`eq:actor_loss`), the mean entropy over the heads, the gate prior, and the value loss
//! (`eq:value_loss`), summed as in `eq:total_loss`; then global gradient-norm clipping and Adam
//! with a separate learning rate for gate heads and κ.

use crate::batch::Batch;
use crate::hyper::EntropyOn;
use crate::learner::{GradientEngine, Learner, Loss, Objective};
use crate::net::{clip_global_norm, policy_terms, Entropy, PolicyBatch};
use candle_core::{DType, Result, Tensor};

/// The autodiff engine's state within one update: HAPPO's factor M per row (none outside
/// HAPPO's agent phase).
#[derive(Debug, Default)]
pub struct Autodiff {
    factor: Option<Tensor>,
}

impl GradientEngine for Autodiff {
    fn begin(&mut self, _: &Learner, _: &Batch) -> Result<()> {
        self.factor = None;
        Ok(())
    }

    fn step(
        &mut self,
        l: &mut Learner,
        b: &Batch,
        objective: Objective,
        units: &[u32],
    ) -> Result<()> {
        let idx = Tensor::from_slice(units, units.len(), &l.dev)?;
        let loss = match objective {
            Objective::Joint { n_uav } => {
                let mut loss = (l.value_loss(b, &idx)? * l.hyper.value)?;
                // A shared actor learns from every agent's samples.
                for u in 0..n_uav {
                    loss = (loss + l.actor_loss(b, u, &idx, None)?)?;
                }
                loss
            }
            Objective::Value => (l.value_loss(b, &idx)? * l.hyper.value)?,
            Objective::Actor { u } => l.actor_loss(b, u, &idx, self.factor.as_ref())?,
        };
        l.apply(&loss)
    }

    fn reset_factor(&mut self, l: &Learner, b: &Batch) -> Result<()> {
        self.factor = Some(Tensor::ones(b.n, DType::F32, &l.dev)?);
        Ok(())
    }

    fn fold_ratio(&mut self, l: &Learner, b: &Batch, u: usize) -> Result<()> {
        let all = Tensor::arange(0u32, b.units as u32, &l.dev)?;
        let (pb, lp_old) = policy_batch(b, u, &all, &b.rows(&all)?)?;
        let lp = policy_terms(l.actor(u), &pb, l.gates, Entropy::None)?.logp;
        let mut ratio = (lp - lp_old)?.exp()?;
        if let Some(w) = b.agent_valid.get(u).and_then(Option::as_ref) {
            // A lost UAV's rows were not its decisions: their factor stays 1.
            ratio = ((ratio * w)? + (w.affine(-1.0, 1.0))?)?;
        }
        let m = match self.factor.take() {
            Some(m) => m,
            None => Tensor::ones(b.n, DType::F32, &l.dev)?,
        };
        self.factor = Some((m * ratio)?.detach());
        Ok(())
    }

    fn finish(&mut self, _: &mut Learner) -> Result<()> {
        self.factor = None;
        Ok(())
    }
}

/// Agent `u`'s policy inputs on the units `units` (rows `rows`), and the old log-probs.
fn policy_batch(
    b: &Batch,
    u: usize,
    units: &Tensor,
    rows: &Tensor,
) -> Result<(PolicyBatch, Tensor)> {
    let (o, p, m, a, lp, st) = &b.agents[u];
    let state = match st {
        Some((h, c)) => Some((h.index_select(units, 0)?, c.index_select(units, 0)?)),
        None => None,
    };
    Ok((
        PolicyBatch {
            obs: o.index_select(rows, 0)?,
            prior: p.index_select(rows, 0)?,
            mask: m.index_select(rows, 0)?,
            actions: a.index_select(rows, 0)?,
            state,
            chunk: b.chunk,
        },
        lp.index_select(rows, 0)?,
    ))
}

impl Learner {
    /// The PPO ratios of agent `u` on the first `k` transitions of `b`, padding left out (for
    /// the start-at-one check).
    pub fn ratios(&self, b: &Batch, u: usize, k: usize) -> Result<Vec<f32>> {
        let units = Tensor::arange(0u32, k.div_ceil(b.chunk).min(b.units) as u32, &self.dev)?;
        let rows = b.rows(&units)?;
        let (pb, lp_old) = policy_batch(b, u, &units, &rows)?;
        let lp = policy_terms(self.actor(u), &pb, self.gates, Entropy::None)?.logp;
        let r: Vec<f32> = (lp - lp_old)?.exp()?.to_vec1()?;
        let keep: Vec<f32> = match &b.valid {
            Some(w) => w.index_select(&rows, 0)?.to_vec1()?,
            None => vec![1.0; r.len()],
        };
        Ok(r.into_iter()
            .zip(keep)
            .filter(|(_, w)| *w > 0.0)
            .map(|(r, _)| r)
            .take(k)
            .collect())
    }

    /// Agent `u`'s clipped surrogate and entropy (`eq:actor_loss`), with the gate prior.
    fn actor_loss(
        &self,
        b: &Batch,
        u: usize,
        units: &Tensor,
        factor: Option<&Tensor>,
    ) -> Result<Tensor> {
        let rows = b.rows(units)?;
        let (pb, lp_old) = policy_batch(b, u, units, &rows)?;
        let which = match self.hyper.entropy_on {
            EntropyOn::Fused => Entropy::Fused,
            EntropyOn::Learned => Entropy::Learned,
        };
        let terms = policy_terms(self.actor(u), &pb, self.gates, which)?;
        let ent = terms.entropy.expect("an entropy was asked for");
        let lp = terms.logp;
        let mut adv = b.adv.index_select(&rows, 0)?;
        if let Some(m) = factor {
            // HAPPO: the factor M of the agents updated before multiplies the advantage,
            // outside the clip.
            adv = (adv * m.index_select(&rows, 0)?)?;
        }
        let ratio = (lp - lp_old)?.exp()?;
        let clipped = ratio.clamp(1.0 - self.hyper.clip, 1.0 + self.hyper.clip)?;
        let surr = (ratio * &adv)?.minimum(&(clipped * &adv)?)?;
        let loss = (b.mean_for(u, &surr, &rows)?.neg()?
            - (b.mean_for(u, &ent, &rows)? * self.hyper.entropy)?)?;
        match self.gate_prior() {
            0.0 => Ok(loss),
            c => loss + (b.mean_for(u, &terms.gate_logits.sqr()?.sum(1)?, &rows)? * c)?,
        }
    }

    /// The value loss (`eq:value_loss`).
    fn value_loss(&self, b: &Batch, units: &Tensor) -> Result<Tensor> {
        let rows = b.rows(units)?;
        let v = self.critic.forward(&b.states.index_select(&rows, 0)?)?;
        b.mean(&(v - b.targets.index_select(&rows, 0)?)?.sqr()?, &rows)
    }

    fn apply(&mut self, loss: &Tensor) -> Result<()> {
        let grads = loss.backward()?;
        let (params, lrs) = self.params();
        let mut g: Vec<Tensor> = params
            .iter()
            .map(|p| {
                grads
                    .get(p.as_tensor())
                    .cloned()
                    .map_or_else(|| p.as_tensor().zeros_like(), Ok)
            })
            .collect::<Result<_>>()?;
        match self.hyper.critic_max_grad_norm {
            None => {
                clip_global_norm(&mut g, self.hyper.max_grad_norm)?;
            }
            Some(critic_norm) => {
                // The critic's parameters come last in `params`; each side is clipped alone, so
                // a large value gradient cannot shrink the actors' step (or the reverse).
                let split = g.len() - self.critic.params().len();
                let (actors, critic) = g.split_at_mut(split);
                clip_global_norm(actors, self.hyper.max_grad_norm)?;
                clip_global_norm(critic, critic_norm)?;
            }
        }
        self.adam.step(&params, &g, &lrs)
    }

    /// `loss` on the units `units` of `b` as a candle scalar (its graph reaches every
    /// parameter; the gradient test's reference).
    pub fn loss(&self, b: &Batch, loss: &Loss, units: &[u32]) -> Result<Tensor> {
        let idx = Tensor::from_slice(units, units.len(), &self.dev)?;
        match loss {
            Loss::Joint { n_uav } => {
                let mut l = (self.value_loss(b, &idx)? * self.hyper.value)?;
                for u in 0..*n_uav {
                    l = (l + self.actor_loss(b, u, &idx, None)?)?;
                }
                Ok(l)
            }
            Loss::Value => self.value_loss(b, &idx)? * self.hyper.value,
            Loss::Actor { u, factor } => {
                let m = factor
                    .as_ref()
                    .map(|f| Tensor::from_slice(f, f.len(), &self.dev))
                    .transpose()?;
                self.actor_loss(b, *u, &idx, m.as_ref())
            }
        }
    }

    /// The gradient of `loss` per trained parameter in [`Learner::params`] order (zero where
    /// the loss does not reach it), by autodiff.
    pub fn autodiff_gradient(
        &self,
        b: &Batch,
        loss: &Loss,
        units: &[u32],
    ) -> Result<Vec<Vec<f32>>> {
        let grads = self.loss(b, loss, units)?.backward()?;
        self.params()
            .0
            .iter()
            .map(|p| match grads.get(p.as_tensor()) {
                Some(g) => g.flatten_all()?.to_vec1::<f32>(),
                None => Ok(vec![0.0; p.as_tensor().elem_count()]),
            })
            .collect()
    }
}
