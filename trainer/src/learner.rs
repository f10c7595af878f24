//! The learner and the one PPO schedule (paper Section IV-E; SPEC §6), below both gradient
//! engines.
//!
//! [`Learner`] holds what a run trains: actors, critic, Adam's state, the value normalizer and
//! which parts of the network are trained, with the one parameter order
//! ([`Learner::params`]) that checkpoints, both engines and the gradient test share.
//! [`run_schedule`] is the update's schedule — epochs, shuffled minibatches, HAPPO's critic
//! phase and agent order, the seed of every shuffle — written once; it drives a
//! [`GradientEngine`], which computes each step's gradient and takes the Adam step.
//! Two engines implement it: candle's autodiff on the loss graph ([`crate::autodiff`], the
//! reference) and the hand-written passes over flat buffers ([`crate::handgrad`], the default).
//! [`crate::ppo`] chooses between them.

use crate::batch::{Batch, ValueNorm};
use crate::hyper::Hyper;
use crate::net::{ActorRef, ActorVars, Adam, Critic, GateMode};
use crate::rollout::Step;
use crate::set_net::SetActorVars;
use candle_core::{Device, Result, Var};
use onboard::blob::Method;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// How an update computes its gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateEngine {
    /// By hand over flat buffers ([`crate::handgrad`]), the default.
    Hand,
    /// candle's autodiff on the loss graph ([`crate::autodiff`], the reference).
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

/// What one step of the schedule minimizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// c_v · value loss + every agent's policy loss (`eq:total_loss`).
    Joint {
        /// Agents.
        n_uav: usize,
    },
    /// c_v · value loss (`eq:value_loss`): HAPPO's critic steps.
    Value,
    /// Agent `u`'s policy loss (`eq:actor_loss`), its advantage scaled by the engine's current
    /// HAPPO factor M ([`GradientEngine::reset_factor`], [`GradientEngine::fold_ratio`]).
    Actor {
        /// The agent.
        u: usize,
    },
}

/// A way of computing the update's gradients, driven by [`run_schedule`].
pub trait GradientEngine {
    /// Starts an update of `l` on `b` (loads parameters and batch where the engine keeps its
    /// own copies).
    fn begin(&mut self, l: &Learner, b: &Batch) -> Result<()>;
    /// One optimizer step: the gradient of `objective` on the batch units `units`, clipped
    /// (`Hyper::max_grad_norm`, `Hyper::critic_max_grad_norm`), then Adam.
    fn step(
        &mut self,
        l: &mut Learner,
        b: &Batch,
        objective: Objective,
        units: &[u32],
    ) -> Result<()>;
    /// HAPPO: sets the factor M to 1 on every row.
    fn reset_factor(&mut self, l: &Learner, b: &Batch) -> Result<()>;
    /// HAPPO: M ← M · ρ_u on every row, ρ_u agent `u`'s ratio after its steps (a lost UAV's
    /// rows keep their factor).
    fn fold_ratio(&mut self, l: &Learner, b: &Batch, u: usize) -> Result<()>;
    /// Ends the update: writes parameters and Adam's state back into `l`.
    fn finish(&mut self, l: &mut Learner) -> Result<()>;
}

/// The learner: actors (one per UAV or one shared), critic, optimizer, value normalizer.
pub struct Learner {
    /// MLP actors (empty when the actors are GT-set networks).
    pub actors: Vec<ActorVars>,
    /// GT-set actors (issue 42; empty for the paper's MLP). Exactly one of `actors` and
    /// `set_actors` is non-empty.
    pub set_actors: Vec<SetActorVars>,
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
    /// Which engine `Learner::update` ([`crate::ppo`]) uses.
    pub engine: UpdateEngine,
    /// The hand-written engine's buffers, kept between updates (built at the first one).
    pub hand: Option<Box<dyn GradientEngine>>,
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
            set_actors: Vec::new(),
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
            engine: UpdateEngine::Hand,
            hand: None,
        };
        let (p, _) = l.params();
        l.adam = Adam::new(&p)?;
        Ok(l)
    }

    /// The learner of [`Learner::new`] over GT-set actors.
    pub fn new_set(
        actors: Vec<SetActorVars>,
        critic: Critic,
        method: Method,
        hyper: Hyper,
        dev: &Device,
    ) -> Result<Learner> {
        let mut l = Learner::new(Vec::new(), critic, method, hyper, dev)?;
        l.set_actors = actors;
        for a in &mut l.set_actors {
            a.detach_gate = l.train_gates && hyper.gate_detach;
        }
        let (p, _) = l.params();
        l.adam = Adam::new(&p)?;
        Ok(l)
    }

    /// Every trained parameter (shared handles) with its learning rate, in a fixed order
    /// (per actor: base parameters, then gate rows, then κ, as trained; then the critic).
    pub fn params(&self) -> (Vec<Var>, Vec<f64>) {
        let (mut p, mut lr) = (Vec::new(), Vec::new());
        for a in &self.set_actors {
            for v in a.base_params() {
                p.push(v.clone());
                lr.push(self.hyper.lr);
            }
            if self.train_gates {
                p.push(a.gate.0.clone());
                p.push(a.gate.1.clone());
                lr.push(self.hyper.gate_lr);
                lr.push(self.hyper.gate_lr);
            }
            if self.train_kappa {
                p.push(a.kappa.clone());
                lr.push(self.hyper.gate_lr);
            }
        }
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

    /// The index of agent `u`'s actor: its own, or the shared actor 0.
    pub fn actor_index(&self, u: usize) -> usize {
        if self.actors.len().max(self.set_actors.len()) > u {
            u
        } else {
            0
        }
    }

    /// Agent `u`'s actor (its own, or the shared one).
    pub fn actor(&self, u: usize) -> ActorRef<'_> {
        let i = self.actor_index(u);
        match self.set_actors.get(i) {
            Some(a) => ActorRef::Set(a),
            None => ActorRef::Mlp(&self.actors[i]),
        }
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

    /// The gate prior's coefficient c_g of this learner: [`Hyper::gate_prior`] where gates are
    /// trained, else 0 (Fixed-Gate's logits are the constant 0; no gates without priors).
    pub fn gate_prior(&self) -> f64 {
        if self.train_gates {
            self.hyper.gate_prior
        } else {
            0.0
        }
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
}

/// The shuffle seed of epoch `epoch` of the update of `seed` (the joint and critic steps).
fn epoch_seed(seed: u64, epoch: usize) -> u64 {
    host_sim::rng::mix(seed ^ epoch as u64)
}

/// The shuffle seed of agent `u`'s epoch `epoch` in HAPPO's update of `seed`.
fn agent_epoch_seed(seed: u64, epoch: usize, u: usize) -> u64 {
    host_sim::rng::mix(seed ^ (epoch as u64) << 8 ^ u as u64)
}

/// One PPO update of `l` on `b` through `engine`; `seed` fixes the minibatch order and
/// (HAPPO) the agent order. MAPPO-style methods take one joint step per minibatch for
/// `Hyper::epochs` epochs; HAPPO takes the critic's epochs first, then each agent's in
/// [`Learner::happo_order`], its advantage scaled by the factor M of the agents before it.
pub fn run_schedule(
    l: &mut Learner,
    engine: &mut dyn GradientEngine,
    b: &Batch,
    n_uav: usize,
    seed: u64,
) -> Result<()> {
    engine.begin(l, b)?;
    let epochs = l.hyper.epochs;
    if !l.sequential {
        for epoch in 0..epochs {
            for units in l.minibatch_rows(b, epoch_seed(seed, epoch)) {
                engine.step(l, b, Objective::Joint { n_uav }, &units)?;
            }
        }
    } else {
        for epoch in 0..epochs {
            for units in l.minibatch_rows(b, epoch_seed(seed, epoch)) {
                engine.step(l, b, Objective::Value, &units)?;
            }
        }
        engine.reset_factor(l, b)?;
        for u in l.happo_order(n_uav, seed) {
            for epoch in 0..epochs {
                for units in l.minibatch_rows(b, agent_epoch_seed(seed, epoch, u)) {
                    engine.step(l, b, Objective::Actor { u }, &units)?;
                }
            }
            engine.fold_ratio(l, b, u)?;
        }
    }
    engine.finish(l)
}
