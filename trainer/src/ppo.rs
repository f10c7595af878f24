//! MAPPO / HAPPO updates (paper Section IV-E; SPEC §6): GAE (`eq:GAE`), the clipped surrogate
//! with one joint ratio per agent (`eq:actor_loss`), mean entropy over the heads, the value loss
//! (`eq:value_loss`) with value normalization, advantage normalization, global gradient-norm
//! clipping and Adam with a separate learning rate for gate heads and κ (`eq:total_loss`).

use crate::net::{
    clip_global_norm, policy_terms, ActorVars, Adam, Critic, Entropy, GateMode, PolicyBatch,
};
use crate::rollout::Step;
use candle_core::{DType, Device, Result, Tensor, Var};
use onboard::blob::Method;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

pub use crate::batch::{gae, normalize_advantages, row_layout, AgentTensors, Batch, ValueNorm};
pub use crate::hyper::{CriticInput, EntropyOn, Hyper, Profile};

/// How an update computes its gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateEngine {
    /// By hand over flat buffers ([`crate::fused`]).
    Fused,
    /// candle's autodiff on the loss graph (the reference).
    Autodiff,
}

/// A loss of the update, for the gradient comparison between the two engines.
#[derive(Debug, Clone)]
pub enum Loss {
    /// c_v · value loss + every agent's policy loss (MAPPO's one step per minibatch).
    Joint {
        /// Agents.
        n_uav: usize,
    },
    /// c_v · value loss (HAPPO's critic steps).
    Value,
    /// Agent `u`'s policy loss, its advantage scaled by HAPPO's factor M (per row).
    Actor {
        /// The agent.
        u: usize,
        /// M per row of the batch, or none (M ≡ 1).
        factor: Option<Vec<f32>>,
    },
}

/// The learner: actors (one per UAV or one shared), critic, optimizer, value normalizer.
pub struct Learner {
    /// Actors.
    pub actors: Vec<ActorVars>,
    /// Critic.
    pub critic: Critic,
    /// Optimizer over [`Learner::params`].
    pub adam: Adam,
    /// Value normalizer.
    pub vnorm: ValueNorm,
    /// Gate behaviour.
    pub gates: GateMode,
    /// Whether gate heads are trained (false for Fixed-Gate and the methods without priors).
    pub train_gates: bool,
    /// Whether κ is trained.
    pub train_kappa: bool,
    /// HAPPO's sequential agent updates.
    pub sequential: bool,
    /// Hyperparameters.
    pub hyper: Hyper,
    /// Device.
    pub dev: Device,
    /// Which engine [`Learner::update`] uses.
    pub engine: UpdateEngine,
    /// The hand-written engine's buffers, kept between updates (built at the first one).
    pub fused: Option<Box<crate::fused::Engine>>,
}

impl Learner {
    /// The learner `trainer train` starts from for `method`: its gate behaviour, which of gates
    /// and κ are trained and whether agents update in turn (HAPPO), a fresh value normalizer,
    /// and Adam over [`Learner::params`].
    pub fn new(
        actors: Vec<ActorVars>,
        critic: Critic,
        method: Method,
        hyper: Hyper,
        dev: &Device,
    ) -> Result<Learner> {
        let (gates, train_gates, train_kappa, sequential) = match method {
            Method::MaHeadNet => (GateMode::Learned, true, true, false),
            Method::FixedGate => (GateMode::Learned, false, true, false),
            Method::Mappo => (GateMode::NoPriors, false, false, false),
            Method::Happo => (GateMode::NoPriors, false, false, true),
            Method::LstmMappo => (GateMode::NoPriors, false, false, false),
        };
        let mut actors = actors;
        for a in &mut actors {
            a.detach_gate = train_gates && hyper.gate_detach;
        }
        let mut l = Learner {
            actors,
            critic,
            adam: Adam {
                m: Vec::new(),
                v: Vec::new(),
                t: 0,
            },
            vnorm: ValueNorm::default(),
            gates,
            train_gates,
            train_kappa,
            sequential,
            hyper,
            dev: dev.clone(),
            engine: UpdateEngine::Fused,
            fused: None,
        };
        let (p, _) = l.params();
        l.adam = Adam::new(&p)?;
        Ok(l)
    }

    /// Every trained parameter (shared handles) with its learning rate, in a fixed order.
    pub fn params(&self) -> (Vec<Var>, Vec<f64>) {
        let (mut p, mut lr) = (Vec::new(), Vec::new());
        for a in &self.actors {
            for v in a.base_params() {
                p.push(v.clone());
                lr.push(self.hyper.lr);
            }
            if self.train_gates {
                p.push(a.wg.clone());
                p.push(a.bg.clone());
                lr.push(self.hyper.gate_lr);
                lr.push(self.hyper.gate_lr);
            }
            if self.train_kappa {
                p.push(a.kappa.clone());
                lr.push(self.hyper.gate_lr);
            }
        }
        for v in self.critic.params() {
            p.push(v.clone());
            lr.push(self.hyper.critic_lr);
        }
        (p, lr)
    }

    /// GAE over per-environment sequences, value targets, and the tensors of one update
    /// ([`crate::batch::build`]).
    pub fn prepare(
        &mut self,
        envs: &[(Vec<Step>, Option<Vec<f32>>)],
        n_uav: usize,
    ) -> Result<Batch> {
        let cx = crate::batch::Context {
            critic: &self.critic,
            vnorm: &mut self.vnorm,
            hyper: &self.hyper,
            recurrent: self.actors.iter().any(|a| a.lstm.is_some()),
            dev: &self.dev,
        };
        crate::batch::build(cx, envs, n_uav)
    }

    fn actor(&self, u: usize) -> &ActorVars {
        &self.actors[if self.actors.len() > u { u } else { 0 }]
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

    /// The PPO ratios of agent `u` on the first `k` transitions of `b`, padding left out (for
    /// the start-at-one check).
    pub fn ratios(&self, b: &Batch, u: usize, k: usize) -> Result<Vec<f32>> {
        let units = Tensor::arange(0u32, k.div_ceil(b.chunk).min(b.units) as u32, &self.dev)?;
        let rows = b.rows(&units)?;
        let (pb, lp_old) = Self::policy_batch(b, u, &units, &rows)?;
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

    fn actor_loss(
        &self,
        b: &Batch,
        u: usize,
        units: &Tensor,
        factor: Option<&Tensor>,
    ) -> Result<Tensor> {
        let rows = b.rows(units)?;
        let (pb, lp_old) = Self::policy_batch(b, u, units, &rows)?;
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

    /// The gate prior's coefficient c_g of this learner: [`Hyper::gate_prior`] where gates are
    /// trained, else 0 (Fixed-Gate's logits are the constant 0; no gates without priors).
    pub fn gate_prior(&self) -> f64 {
        if self.train_gates {
            self.hyper.gate_prior
        } else {
            0.0
        }
    }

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

    /// Shuffled minibatches of units of `b` (`batch` transitions each, rounded down to whole
    /// units).
    pub fn minibatch_rows(&self, b: &Batch, seed: u64) -> Vec<Vec<u32>> {
        let n = b.units;
        let mut idx: Vec<u32> = (0..n as u32).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for i in (1..n).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            idx.swap(i, j);
        }
        idx.chunks((self.hyper.batch / b.chunk).max(1))
            .map(<[u32]>::to_vec)
            .collect()
    }

    fn minibatches(&self, b: &Batch, seed: u64) -> Vec<Tensor> {
        self.minibatch_rows(b, seed)
            .iter()
            .filter_map(|c| Tensor::from_slice(c, c.len(), &Device::Cpu).ok())
            .collect()
    }

    /// HAPPO's agent order for the update of `seed`.
    pub fn happo_order(&self, n_uav: usize, seed: u64) -> Vec<usize> {
        let mut order: Vec<usize> = (0..n_uav).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(host_sim::rng::mix(seed ^ 0xA5A5));
        for i in (1..order.len()).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
        order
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

    /// One PPO update on `b`; `seed` fixes minibatch order and (HAPPO) agent order. The
    /// [`UpdateEngine`] decides how the gradients are computed; the schedule is the same.
    pub fn update(&mut self, b: &Batch, n_uav: usize, seed: u64) -> Result<()> {
        if self.engine == UpdateEngine::Fused && crate::fused::supports(self) {
            let mut e = match self.fused.take() {
                Some(e) => e,
                None => Box::new(crate::fused::Engine::new(self)?),
            };
            let r = e.update(self, b, n_uav, seed);
            self.fused = Some(e);
            return r;
        }
        self.update_autodiff(b, n_uav, seed)
    }

    fn update_autodiff(&mut self, b: &Batch, n_uav: usize, seed: u64) -> Result<()> {
        let h = self.hyper;
        if !self.sequential {
            for epoch in 0..h.epochs {
                for idx in self.minibatches(b, host_sim::rng::mix(seed ^ epoch as u64)) {
                    let mut loss = (self.value_loss(b, &idx)? * h.value)?;
                    // A shared actor learns from every agent's samples.
                    for u in 0..n_uav {
                        loss = (loss + self.actor_loss(b, u, &idx, None)?)?;
                    }
                    self.apply(&loss)?;
                }
            }
            return Ok(());
        }
        // HAPPO: the critic first, then the agents one by one in a random order.
        for epoch in 0..h.epochs {
            for idx in self.minibatches(b, host_sim::rng::mix(seed ^ epoch as u64)) {
                let loss = (self.value_loss(b, &idx)? * h.value)?;
                self.apply(&loss)?;
            }
        }
        let order = self.happo_order(n_uav, seed);
        let mut m = Tensor::ones(b.n, DType::F32, &self.dev)?;
        for &u in &order {
            for epoch in 0..h.epochs {
                for idx in
                    self.minibatches(b, host_sim::rng::mix(seed ^ (epoch as u64) << 8 ^ u as u64))
                {
                    let loss = self.actor_loss(b, u, &idx, Some(&m))?;
                    self.apply(&loss)?;
                }
            }
            let all = Tensor::arange(0u32, b.units as u32, &self.dev)?;
            let (pb, lp_old) = Self::policy_batch(b, u, &all, &b.rows(&all)?)?;
            let lp = policy_terms(self.actor(u), &pb, self.gates, Entropy::None)?.logp;
            let mut ratio = (lp - lp_old)?.exp()?;
            if let Some(w) = b.agent_valid.get(u).and_then(Option::as_ref) {
                // A lost UAV's rows were not its decisions: their factor stays 1.
                ratio = ((ratio * w)? + (w.affine(-1.0, 1.0))?)?;
            }
            m = (m * ratio)?.detach();
        }
        Ok(())
    }
}
