//! The PPO update of every method (MA-HEAD-Net, Fixed-Gate, MAPPO, HAPPO, LSTM-MAPPO) without
//! autodiff: each minibatch's forward and backward pass written out by hand over preallocated
//! buffers, the matrix products through [`gemm`], then the same clipping and Adam step as
//! [`crate::optim`] — no tensor, no allocation per minibatch.
//!
//! Why by hand: the update is many small operations on 256-row tensors (the performance issue
//! measured 41 % element-wise work, 19 % allocation and copies in candle's graph, and only 29 %
//! in matrix kernels); a custom op per layer would keep the graph and its allocations. The
//! networks are fixed (two hidden layers, three heads, a gated fusion), so their derivatives
//! are short and each is stated next to its code ([`actor`], [`critic`]).
//!
//! candle's autodiff ([`crate::autodiff`], [`crate::learner::UpdateEngine::Autodiff`]) stays the
//! reference: `trainer/tests/handgrad.rs` compares every parameter's gradient and the
//! parameters after whole updates, for all five methods and both profiles. LSTM-MAPPO's cell
//! runs through each BPTT chunk, every chunk of a minibatch in one product per step
//! ([`lstm`]).
//!
//! Parameters live in candle variables between updates (checkpoints, export and the rollout
//! snapshot read them there); an update copies them into one flat vector θ with Adam's
//! moments ([`layout`]), runs every step of the schedule ([`crate::learner::run_schedule`],
//! through [`GradientEngine`]) on θ, and writes θ and the moments back.

pub mod actor;
pub mod critic;
pub mod gemm;
pub mod layout;
pub mod lstm;
pub mod math;
pub mod set_actor;

use crate::batch::Batch;
use crate::hyper::Hyper;
use crate::learner::{GradientEngine, Learner, Loss, Objective};
use crate::net::GateMode;
use actor::{ActorWork, AgentRows, LossCfg};
use candle_core::Result;
use critic::{CriticWork, ValueRows};
use layout::Layout;
use math::flat;

/// An update's batch as flat rows (copied out of the batch's tensors once per update).
#[derive(Debug, Default)]
struct FlatBatch {
    obs: Vec<Vec<f32>>,
    prior: Vec<Vec<f32>>,
    mask: Vec<Vec<f32>>,
    actions: Vec<Vec<u32>>,
    logp_old: Vec<Vec<f32>>,
    agent_valid: Vec<Option<Vec<f32>>>,
    valid: Option<Vec<f32>>,
    states: Vec<f32>,
    adv: Vec<f32>,
    targets: Vec<f32>,
    /// Per agent: (h, c) at each unit's start (LSTM actors).
    state: Vec<Option<(Vec<f32>, Vec<f32>)>>,
    chunk: usize,
}

impl FlatBatch {
    fn of(b: &Batch) -> Result<Self> {
        let mut f = FlatBatch {
            chunk: b.chunk,
            ..FlatBatch::default()
        };
        for (o, p, m, a, lp, st) in &b.agents {
            f.state.push(match st {
                Some((h, c)) => Some((flat(h)?, flat(c)?)),
                None => None,
            });
            f.obs.push(flat(o)?);
            f.prior.push(flat(p)?);
            f.mask.push(flat(m)?);
            f.actions.push(a.flatten_all()?.to_vec1::<u32>()?);
            f.logp_old.push(flat(lp)?);
        }
        f.agent_valid = b
            .agent_valid
            .iter()
            .map(|w| w.as_ref().map(flat).transpose())
            .collect::<Result<_>>()?;
        f.valid = b.valid.as_ref().map(flat).transpose()?;
        f.states = flat(&b.states)?;
        f.adv = flat(&b.adv)?;
        f.targets = flat(&b.targets)?;
        Ok(f)
    }

    fn agent(&self, u: usize) -> AgentRows<'_> {
        AgentRows {
            obs: &self.obs[u],
            prior: &self.prior[u],
            mask: &self.mask[u],
            actions: &self.actions[u],
            logp_old: &self.logp_old[u],
            weight: self
                .agent_valid
                .get(u)
                .and_then(Option::as_deref)
                .or(self.valid.as_deref()),
            state: self.state[u]
                .as_ref()
                .map(|(h, c)| (h.as_slice(), c.as_slice())),
            chunk: self.chunk,
        }
    }

    fn value(&self) -> ValueRows<'_> {
        ValueRows {
            states: &self.states,
            targets: &self.targets,
            valid: self.valid.as_deref(),
            rows: &[],
        }
    }
}

/// The hand-written update's state: θ, its gradient, Adam's moments and every buffer, sized
/// once for the learner's shapes and the minibatch size.
#[derive(Debug)]
pub struct Engine {
    layout: Layout,
    theta: Vec<f32>,
    grad: Vec<f32>,
    m: Vec<f32>,
    v: Vec<f32>,
    actor_work: ActorWork,
    critic_work: CriticWork,
    cap: usize,
    /// HAPPO's factor M per row, and the advantage it scales.
    factor: Vec<f32>,
    adv: Vec<f32>,
    logp: Vec<f32>,
    /// The current minibatch's rows (its units expanded by the chunk length).
    rows: Vec<u32>,
    /// The update's batch, flat (between [`GradientEngine::begin`] and
    /// [`GradientEngine::finish`]).
    batch: FlatBatch,
    /// Adam's step count during an update.
    t: u64,
}

fn loss_cfg(l: &Learner) -> LossCfg {
    let h = &l.hyper;
    LossCfg {
        gates: l.gates,
        entropy_on: h.entropy_on,
        entropy: h.entropy as f32,
        gate_prior: l.gate_prior() as f32,
        detach_gate: l.actor(0).detach_gate(),
        clip: ((1.0 - h.clip) as f32, (1.0 + h.clip) as f32),
        log_kappa: l.actor(0).log_kappa(),
        heads: {
            let d = l.actor(0).dims();
            [
                (0, d.n_sch()),
                (d.tra_offset(), onboard::N_MOVES),
                (d.int_offset(), d.n_int),
            ]
        },
    }
}

impl Engine {
    /// An engine for `l`, with θ and the moments loaded.
    pub fn new(l: &Learner) -> Result<Engine> {
        if !supports(l) {
            candle_core::bail!("the hand-written update has no sequential (HAPPO) recurrent actor");
        }
        let (layout, theta) = Layout::of(l)?;
        let (m, v) = layout.moments(l)?;
        let cap = l.hyper.batch.max(1);
        Ok(Engine {
            actor_work: ActorWork::new(cap, &layout.actors[0]),
            critic_work: CriticWork::new(cap, layout.critic.sdim, layout.critic.hidden),
            grad: vec![0.0; layout.len],
            layout,
            theta,
            m,
            v,
            cap,
            factor: Vec::new(),
            adv: Vec::new(),
            logp: Vec::new(),
            rows: Vec::new(),
            batch: FlatBatch::default(),
            t: 0,
        })
    }

    /// Reloads θ and the moments from `l` (its variables may have been changed: a checkpoint
    /// restored, a test's edit).
    pub fn reload(&mut self, l: &Learner) -> Result<()> {
        let (layout, theta) = Layout::of(l)?;
        let (m, v) = layout.moments(l)?;
        (self.layout, self.theta, self.m, self.v) = (layout, theta, m, v);
        Ok(())
    }

    /// Adds the gradient of `loss` on the batch units `units` to `self.grad`.
    fn accumulate(&mut self, l: &Learner, fb: &FlatBatch, loss: &Loss, units: &[u32]) {
        let cfg = loss_cfg(l);
        let mut rows = std::mem::take(&mut self.rows);
        rows.clear();
        let c = fb.chunk as u32;
        rows.extend(units.iter().flat_map(|&k| (0..c).map(move |t| k * c + t)));
        let mb = actor::Rows { units, rows: &rows };
        self.accumulate_rows(l, fb, loss, &mb, &cfg);
        self.rows = rows;
    }

    fn accumulate_rows(
        &mut self,
        l: &Learner,
        fb: &FlatBatch,
        loss: &Loss,
        mb: &actor::Rows<'_>,
        cfg: &LossCfg,
    ) {
        let rows = mb.rows;
        let value = |e: &mut Engine| {
            let vr = ValueRows { rows, ..fb.value() };
            critic::value_pass(
                &e.theta,
                &mut e.grad,
                &e.layout.critic,
                &mut e.critic_work,
                &vr,
                l.hyper.value as f32,
            );
        };
        match loss {
            Loss::Joint { n_uav } => {
                value(self);
                for u in 0..*n_uav {
                    let at = &self.layout.actors[l.actor_index(u)];
                    actor::policy_pass(
                        &self.theta,
                        &mut self.grad,
                        at,
                        &mut self.actor_work,
                        &fb.agent(u),
                        &fb.adv,
                        mb,
                        cfg,
                    );
                }
            }
            Loss::Value => value(self),
            Loss::Actor { u, .. } => {
                let at = &self.layout.actors[l.actor_index(*u)];
                actor::policy_pass(
                    &self.theta,
                    &mut self.grad,
                    at,
                    &mut self.actor_work,
                    &fb.agent(*u),
                    &self.adv,
                    mb,
                    cfg,
                );
            }
        }
    }

    /// Clips the gradient (globally, or actors and critic apart) and takes one Adam step,
    /// Adam's step count in `self.t`.
    fn apply(&mut self, h: &Hyper) {
        // The gradient norm over the trained ranges `keep` selects, each range's sum of
        // squares in f32 and their total in f64 (as `optim::clip_global_norm`).
        let norm = |keep: &dyn Fn(&layout::Trained) -> bool| -> f64 {
            self.layout
                .trained
                .iter()
                .filter(|s| keep(s))
                .map(|s| {
                    let g = &self.grad[s.range.clone()];
                    f64::from(gemm::dot(g, g))
                })
                .sum::<f64>()
                .sqrt()
        };
        let scale = |n: f64, max: f64| {
            if n > max {
                (max / (n + 1e-6)) as f32
            } else {
                1.0
            }
        };
        let (sa, sc) = match h.critic_max_grad_norm {
            None => {
                let s = scale(norm(&|_| true), h.max_grad_norm);
                (s, s)
            }
            Some(cn) => (
                scale(norm(&|s| !s.critic), h.max_grad_norm),
                scale(norm(&|s| s.critic), cn),
            ),
        };
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-5f32);
        self.t += 1;
        let c1 = (1.0 / (1.0 - b1.powi(self.t as i32))) as f32;
        let c2 = (1.0 / (1.0 - b2.powi(self.t as i32))) as f32;
        let (b1, b2) = (b1 as f32, b2 as f32);
        let (nb1, nb2) = ((1.0 - 0.9f64) as f32, (1.0 - 0.999f64) as f32);
        for s in &self.layout.trained {
            let sg = if s.critic { sc } else { sa };
            let r = s.range.clone();
            let (lr, theta) = (s.lr, &mut self.theta[r.clone()]);
            let (m, v, grad) = (
                &mut self.m[r.clone()],
                &mut self.v[r.clone()],
                &self.grad[r],
            );
            for (((th, m), v), &g) in theta.iter_mut().zip(m).zip(v).zip(grad) {
                let g = g * sg;
                *m = *m * b1 + g * nb1;
                *v = *v * b2 + g * g * nb2;
                *th -= (*m * c1) / ((*v * c2).sqrt() + eps) * lr;
            }
        }
    }

    /// ∂loss/∂θ on the units `units` (rows for feed-forward actors), per trained parameter in
    /// [`Learner::params`] order (the gradient test's view; the update never leaves θ).
    pub fn gradient(
        &mut self,
        l: &Learner,
        b: &Batch,
        loss: &Loss,
        units: &[u32],
    ) -> Result<Vec<Vec<f32>>> {
        self.reload(l)?;
        let fb = FlatBatch::of(b)?;
        self.set_factor(&fb, loss);
        self.grad.fill(0.0);
        for c in units.chunks((self.cap / fb.chunk).max(1)) {
            self.accumulate(l, &fb, loss, c);
        }
        Ok(self
            .layout
            .trained
            .iter()
            .map(|s| self.grad[s.range.clone()].to_vec())
            .collect())
    }

    /// The advantage HAPPO's next agent learns from: A · M per row.
    fn scale_advantage(&mut self) {
        scaled_advantage(&self.batch.adv, Some(&self.factor), &mut self.adv);
    }

    fn set_factor(&mut self, fb: &FlatBatch, loss: &Loss) {
        let factor = match loss {
            Loss::Actor { factor, .. } => factor.as_deref(),
            _ => None,
        };
        scaled_advantage(&fb.adv, factor, &mut self.adv);
    }
}

/// `out` = A · M per row, or A where there is no factor M.
fn scaled_advantage(adv: &[f32], factor: Option<&[f32]>, out: &mut Vec<f32>) {
    out.clear();
    match factor {
        Some(m) => out.extend(adv.iter().zip(m).map(|(a, m)| a * m)),
        None => out.extend_from_slice(adv),
    }
}

impl GradientEngine for Engine {
    fn begin(&mut self, l: &Learner, b: &Batch) -> Result<()> {
        self.reload(l)?;
        self.batch = FlatBatch::of(b)?;
        self.t = l.adam.t;
        scaled_advantage(&self.batch.adv, None, &mut self.adv);
        Ok(())
    }

    fn step(
        &mut self,
        l: &mut Learner,
        _: &Batch,
        objective: Objective,
        units: &[u32],
    ) -> Result<()> {
        let loss = match objective {
            Objective::Joint { n_uav } => Loss::Joint { n_uav },
            Objective::Value => Loss::Value,
            // The advantage in `self.adv` carries the factor already.
            Objective::Actor { u } => Loss::Actor { u, factor: None },
        };
        let fb = std::mem::take(&mut self.batch);
        self.grad.fill(0.0);
        self.accumulate(l, &fb, &loss, units);
        self.batch = fb;
        self.apply(&l.hyper);
        Ok(())
    }

    fn reset_factor(&mut self, _: &Learner, b: &Batch) -> Result<()> {
        self.factor.clear();
        self.factor.resize(b.n, 1.0);
        self.scale_advantage();
        Ok(())
    }

    fn fold_ratio(&mut self, l: &Learner, b: &Batch, u: usize) -> Result<()> {
        // M ← M · ρ_u over every row (a lost UAV's rows keep their factor).
        let cfg = loss_cfg(l);
        let fb = std::mem::take(&mut self.batch);
        let all: Vec<u32> = (0..b.n as u32).collect();
        self.logp.resize(self.cap, 0.0);
        let ai = l.actor_index(u);
        let rows = fb.agent(u);
        let w = fb.agent_valid.get(u).and_then(Option::as_deref);
        for c in all.chunks(self.cap) {
            actor::logp(
                &self.theta,
                &self.layout.actors[ai],
                &mut self.actor_work,
                &rows,
                &actor::Rows { units: c, rows: c },
                &cfg,
                &mut self.logp,
            );
            for (k, &i) in c.iter().enumerate() {
                let i = i as usize;
                let mut r = (self.logp[k] - rows.logp_old[i]).exp();
                if let Some(w) = w {
                    r = r * w[i] + (1.0 - w[i]);
                }
                self.factor[i] *= r;
            }
        }
        self.batch = fb;
        self.scale_advantage();
        Ok(())
    }

    fn finish(&mut self, l: &mut Learner) -> Result<()> {
        l.adam.t = self.t;
        self.batch = FlatBatch::default();
        self.layout.store(l, &self.theta, &self.m, &self.v)
    }
}

/// Whether the update of `l` can run by hand: every method, with the MLP or the GT-set actor
/// (a recurrent actor updated in HAPPO's sequence, which no method is, would need the cell in
/// the factor pass).
pub fn supports(l: &Learner) -> bool {
    !(l.sequential && l.actors.iter().any(|a| a.lstm.is_some()))
        && matches!(l.gates, GateMode::Learned | GateMode::NoPriors)
}
