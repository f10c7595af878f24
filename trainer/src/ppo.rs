//! MAPPO / HAPPO updates (paper Section IV-E; SPEC §6): GAE (`eq:GAE`), the clipped surrogate
//! with one joint ratio per agent (`eq:actor_loss`), mean entropy over the heads, the value loss
//! (`eq:value_loss`) with value normalization, advantage normalization, global gradient-norm
//! clipping and Adam with a separate learning rate for gate heads and κ (`eq:total_loss`).

use crate::net::{
    clip_global_norm, policy_terms, ActorVars, Adam, Critic, Entropy, GateMode, PolicyBatch,
};
use crate::rollout::Step;
use candle_core::{DType, Device, Result, Tensor, Var};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

/// A named training protocol (SPEC §6): `paper` is Table I exactly; `default` departs from it
/// where a measured learning defect demands it (ARCHITECTURE.md, "Training profiles").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// The paper's Table I protocol (κ₀ = 1, entropy 0.05 on the fused policy, one global
    /// gradient clip, critic on clipped AoI at the actor's learning rate, T terminal, the last
    /// policy exported).
    Paper,
    /// The default: strong prior at initialisation, entropy only on the learned logits, a
    /// scale-free critic with its own learning rate and clip, bootstrap at the time limit, and
    /// the exported policy chosen by greedy validation.
    Default,
}

impl Profile {
    /// Every profile, in `--help` order.
    pub const ALL: [Profile; 2] = [Profile::Default, Profile::Paper];

    /// Its CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Paper => "paper",
            Profile::Default => "default",
        }
    }

    /// The profile of a CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// Which distribution the entropy bonus of `eq:actor_loss` is taken on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EntropyOn {
    /// The fused policy softmax(ζ z + (1 − ζ) κ B): rewards pushing ζ → 1 (away from the rule)
    /// whenever the prior is sharper than the learned logits.
    Fused,
    /// The learned logits alone, masked: regularizes z toward "no preference", so the fused
    /// policy toward the prior, and has no gradient on ζ or κ. For methods without priors the
    /// two are the same.
    Learned,
}

/// How the critic's global state encodes AoI (the observation `onboard` flies is unaffected).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CriticInput {
    /// AoI / Δ_th clipped at `onboard::obs::AOI_CLIP`, as the observation.
    ClippedAoi,
    /// ln(1 + AoI / Δ_th), unclipped: SP AoI stays visible beyond 10 Δ_th (where it dominates
    /// the reward) and the feature grows slowly.
    LogAoi,
}

/// PPO hyperparameters and protocol choices of a [`Profile`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Hyper {
    /// The profile these values came from.
    pub profile: Profile,
    /// Actor learning rate.
    pub lr: f64,
    /// Learning rate of gate heads and κ.
    pub gate_lr: f64,
    /// Critic learning rate.
    pub critic_lr: f64,
    /// Discount γ.
    pub gamma: f64,
    /// GAE λ.
    pub lambda: f64,
    /// Clip ε.
    pub clip: f64,
    /// Entropy coefficient.
    pub entropy: f64,
    /// What the entropy bonus is taken on.
    pub entropy_on: EntropyOn,
    /// Value-loss coefficient.
    pub value: f64,
    /// Epochs per update.
    pub epochs: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Transitions per update (across environments).
    pub buffer: usize,
    /// Max gradient norm of the actors (with `critic_max_grad_norm` = `None`: of everything).
    pub max_grad_norm: f64,
    /// Max gradient norm of the critic, clipped apart from the actors; `None`: one global clip
    /// over actors and critic together.
    pub critic_max_grad_norm: Option<f64>,
    /// Initial prior strength κ₀ (the paper does not give it).
    pub kappa0: f64,
    /// κ = exp(s) with s trained (a multiplicative step, always positive) instead of κ itself.
    pub log_kappa: bool,
    /// The critic's AoI features.
    pub critic_input: CriticInput,
    /// The time limit T is a truncation (bootstrap with V(s_T)), not a terminal state; energy
    /// exhaustion stays terminal.
    pub bootstrap_time_limit: bool,
    /// Export the policy with the best greedy validation objective (the initial one
    /// included), not the last one.
    pub select_best: bool,
    /// Greedy validation every this many training episodes (with `select_best`).
    pub validate_every: u64,
    /// Validation episodes (their own seed stream, apart from training and evaluation).
    pub validation_episodes: u64,
    /// Truncated-BPTT chunk length of recurrent actors (the MAPPO reference's
    /// `data_chunk_length`).
    pub bptt_chunk: usize,
}

impl Hyper {
    /// The paper's Table I protocol (SPEC §6), with κ₀ = 1.
    pub fn paper() -> Self {
        Hyper {
            profile: Profile::Paper,
            lr: 5e-5,
            gate_lr: 1e-4,
            critic_lr: 5e-5,
            gamma: 0.99,
            lambda: 0.95,
            clip: 0.1,
            entropy: 0.05,
            entropy_on: EntropyOn::Fused,
            value: 0.5,
            epochs: 4,
            batch: 256,
            buffer: 512,
            max_grad_norm: 0.5,
            critic_max_grad_norm: None,
            kappa0: 1.0,
            log_kappa: false,
            critic_input: CriticInput::ClippedAoi,
            bootstrap_time_limit: false,
            select_best: false,
            validate_every: 50,
            validation_episodes: 4,
            bptt_chunk: 10,
        }
    }

    /// The default profile: Table I where no learning defect was measured, and these departures
    /// (ARCHITECTURE.md lists the measurement behind each).
    pub fn default_profile() -> Self {
        Hyper {
            profile: Profile::Default,
            lr: 1.5e-4,
            gate_lr: 3e-4,
            critic_lr: 5e-4,
            entropy: 0.01,
            entropy_on: EntropyOn::Learned,
            critic_max_grad_norm: Some(10.0),
            kappa0: 8.0,
            log_kappa: true,
            critic_input: CriticInput::LogAoi,
            bootstrap_time_limit: true,
            select_best: true,
            ..Self::paper()
        }
    }

    /// `base` with one field set from `KEY=VALUE` (the field names of the manifest's `hyper`;
    /// the value is read as JSON, else as a string). The profile name stays `base`'s: an
    /// overridden run is told apart by its `hyper` values and its checkpoint fingerprint.
    pub fn with_override(base: &Hyper, kv: &str) -> crate::error::Result<Hyper> {
        let config = |m: String| crate::error::Error::Config(m);
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| config("expected KEY=VALUE".into()))?;
        let mut json = serde_json::to_value(base)?;
        let obj = json
            .as_object_mut()
            .ok_or_else(|| config("not an object".into()))?;
        if k == "profile" || !obj.contains_key(k) {
            let known: Vec<&str> = obj
                .keys()
                .map(String::as_str)
                .filter(|k| *k != "profile")
                .collect();
            return Err(config(format!(
                "unknown key `{k}` (known: {})",
                known.join(", ")
            )));
        }
        let value = serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.into()));
        obj.insert(k.to_string(), value);
        let h: Hyper = serde_json::from_value(json).map_err(|e| config(format!("`{k}`: {e}")))?;
        h.check()?;
        Ok(h)
    }

    /// Checks that every value is usable: learning rates, clips and κ₀ positive and finite,
    /// γ and λ in [0, 1], coefficients non-negative, counts at least 1. The error names the
    /// field.
    pub fn check(&self) -> crate::error::Result<()> {
        let positive = [
            ("lr", self.lr),
            ("gate_lr", self.gate_lr),
            ("critic_lr", self.critic_lr),
            ("clip", self.clip),
            ("max_grad_norm", self.max_grad_norm),
            ("kappa0", self.kappa0),
            (
                "critic_max_grad_norm",
                self.critic_max_grad_norm.unwrap_or(1.0),
            ),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(crate::error::Error::Config(format!(
                    "`{k}` = {v}: must be a positive number"
                )));
            }
        }
        if !(self.kappa0 as f32).is_finite() {
            return Err(crate::error::Error::Config(format!(
                "`kappa0` = {}: beyond the f32 range",
                self.kappa0
            )));
        }
        for (k, v) in [("gamma", self.gamma), ("lambda", self.lambda)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(crate::error::Error::Config(format!(
                    "`{k}` = {v}: must be in [0, 1]"
                )));
            }
        }
        for (k, v) in [("entropy", self.entropy), ("value", self.value)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(crate::error::Error::Config(format!(
                    "`{k}` = {v}: must be a non-negative number"
                )));
            }
        }
        let counts = [
            ("epochs", self.epochs as u64),
            ("batch", self.batch as u64),
            ("buffer", self.buffer as u64),
            ("validate_every", self.validate_every),
            ("validation_episodes", self.validation_episodes),
            ("bptt_chunk", self.bptt_chunk as u64),
        ];
        for (k, v) in counts {
            if v == 0 {
                return Err(crate::error::Error::Config(format!(
                    "`{k}` must be at least 1"
                )));
            }
        }
        Ok(())
    }

    /// The values of a profile.
    pub fn of(profile: Profile) -> Self {
        match profile {
            Profile::Paper => Self::paper(),
            Profile::Default => Self::default_profile(),
        }
    }
}

impl Default for Hyper {
    fn default() -> Self {
        Self::default_profile()
    }
}

/// Running mean and variance of value targets (the MAPPO reference's `ValueNorm`, β = 0.99999).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValueNorm {
    /// Running mean.
    pub mean: f64,
    /// Running mean of squares.
    pub mean_sq: f64,
    /// Debiasing term.
    pub debias: f64,
}

impl Default for ValueNorm {
    fn default() -> Self {
        ValueNorm {
            mean: 0.0,
            mean_sq: 0.0,
            debias: 0.0,
        }
    }
}

impl ValueNorm {
    const BETA: f64 = 0.99999;

    /// Folds a batch of targets in.
    pub fn update(&mut self, xs: &[f64]) {
        let n = xs.len().max(1) as f64;
        let m = xs.iter().sum::<f64>() / n;
        let m2 = xs.iter().map(|x| x * x).sum::<f64>() / n;
        self.mean = Self::BETA * self.mean + (1.0 - Self::BETA) * m;
        self.mean_sq = Self::BETA * self.mean_sq + (1.0 - Self::BETA) * m2;
        self.debias = Self::BETA * self.debias + (1.0 - Self::BETA);
    }

    fn stats(&self) -> (f64, f64) {
        if self.debias <= 0.0 {
            return (0.0, 1.0);
        }
        let mean = self.mean / self.debias;
        let var = (self.mean_sq / self.debias - mean * mean).max(1e-2);
        (mean, var.sqrt())
    }

    /// (x − μ)/σ.
    pub fn normalize(&self, x: f64) -> f64 {
        let (m, s) = self.stats();
        (x - m) / s
    }

    /// x σ + μ.
    pub fn denormalize(&self, x: f64) -> f64 {
        let (m, s) = self.stats();
        x * s + m
    }
}

/// Generalized advantage estimation (`eq:GAE`) over one environment's consecutive
/// transitions: δ_t = r_t + γ V(s_{t+1}) (1 − done_t) − V(s_t), Â_t = δ_t + γλ (1 − done_t)
/// Â_{t+1}. `values` are V(s_t) for each transition, `v_boot` is V of the state after the last
/// one (used only if that transition is not terminal). Returns Â; the value target is Â + V.
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    v_boot: f64,
    dones: &[bool],
    gamma: f64,
    lambda: f64,
) -> Vec<f64> {
    let n = rewards.len();
    let mut a = vec![0.0f64; n];
    let mut next_adv = 0.0;
    for t in (0..n).rev() {
        let next_v = if t + 1 < n { values[t + 1] } else { v_boot };
        let nonterminal = if dones[t] { 0.0 } else { 1.0 };
        let delta = rewards[t] + gamma * next_v * nonterminal - values[t];
        next_adv = delta + gamma * lambda * nonterminal * next_adv;
        a[t] = next_adv;
    }
    a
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
}

/// One agent's rollout data as tensors: observation, prior, mask, actions and old log-prob per
/// row, and the recurrent state (h, c) at the start of each unit (LSTM actors).
pub type AgentTensors = (
    Tensor,
    Tensor,
    Tensor,
    Tensor,
    Tensor,
    Option<(Tensor, Tensor)>,
);

/// Rollout data of one update. Rows are grouped in *units* of `chunk` consecutive transitions
/// of one environment (`chunk` = 1 for feed-forward actors; the BPTT chunk length for recurrent
/// ones, the last unit of an environment padded with rows of weight 0); minibatches are drawn
/// over units.
pub struct Batch {
    /// Rows (transitions and padding), `units · chunk`.
    pub n: usize,
    /// Units.
    pub units: usize,
    /// Rows per unit.
    pub chunk: usize,
    /// Weight of each row (1 transition, 0 padding) `[N]`; `None` when nothing is padded.
    pub valid: Option<Tensor>,
    /// Per agent: its tensors.
    pub agents: Vec<AgentTensors>,
    /// Global states `[N, S]`.
    pub states: Tensor,
    /// Normalized advantages `[N]`.
    pub adv: Tensor,
    /// Normalized value targets `[N]`.
    pub targets: Tensor,
}

impl Batch {
    /// The rows of the units `units`.
    fn rows(&self, units: &Tensor) -> Result<Tensor> {
        if self.chunk == 1 {
            return Ok(units.clone());
        }
        let u: Vec<u32> = units.to_vec1()?;
        let c = self.chunk as u32;
        let rows: Vec<u32> = u
            .iter()
            .flat_map(|&k| (0..c).map(move |t| k * c + t))
            .collect();
        Tensor::from_slice(&rows, rows.len(), units.device())
    }

    /// The mean of `x` `[B]` over the rows `rows`, padding excluded.
    fn mean(&self, x: &Tensor, rows: &Tensor) -> Result<Tensor> {
        match &self.valid {
            None => x.mean_all(),
            Some(w) => {
                let w = w.index_select(rows, 0)?;
                (x * &w)?.sum_all()? / f64::from(w.sum_all()?.to_scalar::<f32>()?.max(1.0))
            }
        }
    }
}

impl Learner {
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

    fn actor(&self, u: usize) -> &ActorVars {
        &self.actors[if self.actors.len() > u { u } else { 0 }]
    }

    /// GAE over per-environment sequences, value targets, and the tensors of one update.
    pub fn prepare(
        &mut self,
        envs: &[(Vec<Step>, Option<Vec<f32>>)],
        n_uav: usize,
    ) -> Result<Batch> {
        let dev = self.dev.clone();
        let mut all_states: Vec<f32> = Vec::new();
        let mut rows = 0usize;
        for (steps, boot) in envs {
            for s in steps {
                all_states.extend(&s.state);
                rows += 1;
            }
            if let Some(b) = boot {
                all_states.extend(b);
                rows += 1;
            }
        }
        let sdim = envs
            .iter()
            .find_map(|(s, _)| s.first().map(|x| x.state.len()))
            .unwrap_or(1);
        let st = Tensor::from_slice(&all_states, (rows, sdim), &dev)?;
        let v_all: Vec<f32> = self.critic.forward(&st)?.to_vec1()?;
        let (g, l) = (self.hyper.gamma, self.hyper.lambda);
        let mut adv: Vec<f64> = Vec::new();
        let mut ret: Vec<f64> = Vec::new();
        let mut at = 0usize;
        for (steps, boot) in envs {
            let n = steps.len();
            let v: Vec<f64> = v_all[at..at + n]
                .iter()
                .map(|&x| self.vnorm.denormalize(f64::from(x)))
                .collect();
            let v_boot = if boot.is_some() {
                self.vnorm.denormalize(f64::from(v_all[at + n]))
            } else {
                0.0
            };
            at += n + usize::from(boot.is_some());
            let rewards: Vec<f64> = steps.iter().map(|s| f64::from(s.reward)).collect();
            let dones: Vec<bool> = steps.iter().map(|s| s.done).collect();
            let a = gae(&rewards, &v, v_boot, &dones, g, l);
            ret.extend(a.iter().zip(&v).map(|(a, v)| a + v));
            adv.extend(a);
        }
        self.vnorm.update(&ret);
        let targets: Vec<f32> = ret
            .iter()
            .map(|&r| self.vnorm.normalize(r) as f32)
            .collect();
        let n = adv.len();
        let mean = adv.iter().sum::<f64>() / n.max(1) as f64;
        let std =
            (adv.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / n.max(1) as f64).sqrt();
        let adv_n: Vec<f32> = adv
            .iter()
            .map(|a| ((a - mean) / (std + 1e-8)) as f32)
            .collect();
        let flat: Vec<&Step> = envs.iter().flat_map(|(s, _)| s).collect();
        let recurrent = self.actors.iter().any(|a| a.lstm.is_some());
        let chunk = if recurrent {
            self.hyper.bptt_chunk.max(1)
        } else {
            1
        };
        // Row → transition (None = padding), and each unit's first transition.
        let (mut order, mut starts): (Vec<Option<usize>>, Vec<usize>) = (Vec::new(), Vec::new());
        let mut off = 0usize;
        for (steps, _) in envs {
            for i in (0..steps.len()).step_by(chunk) {
                starts.push(off + i);
                order.extend((i..i + chunk).map(|t| (t < steps.len()).then_some(off + t)));
            }
            off += steps.len();
        }
        let rows = order.len();
        let padded = order.iter().any(Option::is_none);
        let pick = |f: &dyn Fn(usize) -> f32| -> Vec<f32> {
            order.iter().map(|o| o.map_or(0.0, f)).collect()
        };
        let mut states: Vec<f32> = Vec::with_capacity(rows * sdim);
        for o in &order {
            match o {
                Some(i) => states.extend(&flat[*i].state),
                None => states.extend(std::iter::repeat_n(0.0, sdim)),
            }
        }
        let mut agents = Vec::new();
        for u in 0..n_uav {
            let first = &flat[0].agents[u];
            let (d, pw) = (first.obs.len(), first.prior.len());
            let (mut o, mut p, mut m): (Vec<f32>, Vec<f32>, Vec<f32>) =
                (Vec::new(), Vec::new(), Vec::new());
            let (mut a, mut lp): (Vec<u32>, Vec<f32>) = (Vec::new(), Vec::new());
            for r in &order {
                match r {
                    Some(i) => {
                        let x = &flat[*i].agents[u];
                        o.extend(&x.obs);
                        p.extend(&x.prior);
                        m.extend(&x.mask);
                        a.extend(x.actions);
                        lp.push(x.logp);
                    }
                    None => {
                        // Padding: every action allowed, so its (weight-0) terms stay finite.
                        o.extend(std::iter::repeat_n(0.0, d));
                        p.extend(std::iter::repeat_n(0.0, pw));
                        m.extend(std::iter::repeat_n(0.0, pw));
                        a.extend([0; 3]);
                        lp.push(0.0);
                    }
                }
            }
            let state = if recurrent {
                let (mut hs, mut cs): (Vec<f32>, Vec<f32>) = (Vec::new(), Vec::new());
                for &i in &starts {
                    hs.extend(&flat[i].agents[u].state.0);
                    cs.extend(&flat[i].agents[u].state.1);
                }
                let h = hs.len() / starts.len().max(1);
                Some((
                    Tensor::from_slice(&hs, (starts.len(), h), &dev)?,
                    Tensor::from_slice(&cs, (starts.len(), h), &dev)?,
                ))
            } else {
                None
            };
            agents.push((
                Tensor::from_slice(&o, (rows, d), &dev)?,
                Tensor::from_slice(&p, (rows, pw), &dev)?,
                Tensor::from_slice(&m, (rows, pw), &dev)?,
                Tensor::from_slice(&a, (rows, 3), &dev)?,
                Tensor::from_slice(&lp, rows, &dev)?,
                state,
            ));
        }
        let valid: Vec<f32> = pick(&|_| 1.0);
        Ok(Batch {
            n: rows,
            units: starts.len(),
            chunk,
            valid: if padded {
                Some(Tensor::from_slice(&valid, rows, &dev)?)
            } else {
                None
            },
            agents,
            states: Tensor::from_slice(&states, (rows, sdim), &dev)?,
            adv: Tensor::from_slice(&pick(&|i| adv_n[i]), rows, &dev)?,
            targets: Tensor::from_slice(&pick(&|i| targets[i]), rows, &dev)?,
        })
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
        b.mean(&surr, &rows)?.neg()? - (b.mean(&ent, &rows)? * self.hyper.entropy)?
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
    fn minibatches(&self, b: &Batch, seed: u64) -> Vec<Tensor> {
        let n = b.units;
        let mut idx: Vec<u32> = (0..n as u32).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for i in (1..n).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            idx.swap(i, j);
        }
        idx.chunks((self.hyper.batch / b.chunk).max(1))
            .filter_map(|c| Tensor::from_slice(c, c.len(), &Device::Cpu).ok())
            .collect()
    }

    /// One PPO update on `b`; `seed` fixes minibatch order and (HAPPO) agent order.
    pub fn update(&mut self, b: &Batch, n_uav: usize, seed: u64) -> Result<()> {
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
        let mut order: Vec<usize> = (0..n_uav).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(host_sim::rng::mix(seed ^ 0xA5A5));
        for i in (1..order.len()).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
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
            m = (m * (lp - lp_old)?.exp()?)?.detach();
        }
        Ok(())
    }
}
