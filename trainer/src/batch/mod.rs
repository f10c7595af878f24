//! The data of one PPO update: every environment's transitions laid out in rows and units
//! (BPTT chunks for recurrent actors), with the critic's values turned into normalized
//! advantages (`eq:GAE`) and normalized value targets ([`ValueNorm`]).

use crate::hyper::Hyper;
use crate::net::Critic;
use crate::rollout::Step;
use candle_core::{Device, Result, Tensor};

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
    /// Per agent: the weight of each row for its policy loss (0 for padding and for the
    /// rows after the UAV was lost) `[N]`; `None` when every row of the agent counts as in
    /// [`Batch::valid`].
    pub agent_valid: Vec<Option<Tensor>>,
    /// Global states `[N, S]`.
    pub states: Tensor,
    /// Normalized advantages `[N]`.
    pub adv: Tensor,
    /// Normalized value targets `[N]`.
    pub targets: Tensor,
}

impl Batch {
    /// The rows of the units `units`.
    pub(crate) fn rows(&self, units: &Tensor) -> Result<Tensor> {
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

    /// The mean of agent `u`'s `x` `[B]` over the rows `rows`, padding and the rows of a lost
    /// UAV excluded.
    pub(crate) fn mean_for(&self, u: usize, x: &Tensor, rows: &Tensor) -> Result<Tensor> {
        match self.agent_valid.get(u).and_then(Option::as_ref) {
            None => self.mean(x, rows),
            Some(w) => {
                let w = w.index_select(rows, 0)?;
                (x * &w)?.sum_all()? / f64::from(w.sum_all()?.to_scalar::<f32>()?.max(1.0))
            }
        }
    }

    /// The mean of `x` `[B]` over the rows `rows`, padding excluded.
    pub(crate) fn mean(&self, x: &Tensor, rows: &Tensor) -> Result<Tensor> {
        match &self.valid {
            None => x.mean_all(),
            Some(w) => {
                let w = w.index_select(rows, 0)?;
                (x * &w)?.sum_all()? / f64::from(w.sum_all()?.to_scalar::<f32>()?.max(1.0))
            }
        }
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

/// Advantages scaled to mean 0 and standard deviation 1 over the batch (ε = 1e-8).
pub fn normalize_advantages(adv: &[f64]) -> Vec<f32> {
    let n = adv.len();
    let mean = adv.iter().sum::<f64>() / n.max(1) as f64;
    let std = (adv.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / n.max(1) as f64).sqrt();
    adv.iter()
        .map(|a| ((a - mean) / (std + 1e-8)) as f32)
        .collect()
}

/// The rows of an update: row → transition index over all environments (`None` = padding
/// of an environment's last chunk), and each unit's (chunk's) first transition. Chunks of
/// `chunk` consecutive transitions never cross an environment.
pub fn row_layout(
    envs: &[(Vec<Step>, Option<Vec<f32>>)],
    chunk: usize,
) -> (Vec<Option<usize>>, Vec<usize>) {
    let (mut order, mut starts): (Vec<Option<usize>>, Vec<usize>) = (Vec::new(), Vec::new());
    let mut off = 0usize;
    for (steps, _) in envs {
        for i in (0..steps.len()).step_by(chunk) {
            starts.push(off + i);
            order.extend((i..i + chunk).map(|t| (t < steps.len()).then_some(off + t)));
        }
        off += steps.len();
    }
    (order, starts)
}

/// Agent `u`'s tensors over the rows `order` (see [`row_layout`]): observations, priors,
/// masks, actions, old log-probs, and for a recurrent actor the cell state at each unit start.
fn agent_rows(
    flat: &[&Step],
    order: &[Option<usize>],
    starts: &[usize],
    u: usize,
    recurrent: bool,
    dev: &Device,
) -> Result<AgentTensors> {
    let rows = order.len();
    let first = &flat[0].agents[u];
    let (d, pw) = (first.obs.len(), first.prior.len());
    let (mut o, mut p, mut m): (Vec<f32>, Vec<f32>, Vec<f32>) =
        (Vec::new(), Vec::new(), Vec::new());
    let (mut a, mut lp): (Vec<u32>, Vec<f32>) = (Vec::new(), Vec::new());
    for r in order {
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
        for &i in starts {
            hs.extend(&flat[i].agents[u].state.0);
            cs.extend(&flat[i].agents[u].state.1);
        }
        let h = hs.len() / starts.len().max(1);
        Some((
            Tensor::from_slice(&hs, (starts.len(), h), dev)?,
            Tensor::from_slice(&cs, (starts.len(), h), dev)?,
        ))
    } else {
        None
    };
    Ok((
        Tensor::from_slice(&o, (rows, d), dev)?,
        Tensor::from_slice(&p, (rows, pw), dev)?,
        Tensor::from_slice(&m, (rows, pw), dev)?,
        Tensor::from_slice(&a, (rows, 3), dev)?,
        Tensor::from_slice(&lp, rows, dev)?,
        state,
    ))
}

/// What [`build`] needs of the learner: its critic and value normalizer, γ, λ and the BPTT
/// chunk length, and the device.
pub struct Context<'a> {
    /// The critic whose values the advantages start from.
    pub critic: &'a Critic,
    /// The value normalizer (updated with the batch's targets).
    pub vnorm: &'a mut ValueNorm,
    /// The protocol (γ, λ, BPTT chunk).
    pub hyper: &'a Hyper,
    /// Whether the actors are recurrent (rows in BPTT chunks).
    pub recurrent: bool,
    /// Device.
    pub dev: &'a Device,
}

/// GAE over per-environment sequences, value targets, and the tensors of one update.
pub fn build(
    cx: Context<'_>,
    envs: &[(Vec<Step>, Option<Vec<f32>>)],
    n_uav: usize,
) -> Result<Batch> {
    let dev = cx.dev.clone();
    let sdim = envs
        .iter()
        .find_map(|(s, _)| s.first().map(|x| x.state.len()))
        .unwrap_or(1);
    let (adv_n, targets) = advantages(cx.critic, cx.vnorm, cx.hyper, cx.dev, envs, sdim)?;
    let flat: Vec<&Step> = envs.iter().flat_map(|(s, _)| s).collect();
    let recurrent = cx.recurrent;
    let chunk = if recurrent {
        cx.hyper.bptt_chunk.max(1)
    } else {
        1
    };
    let (order, starts) = row_layout(envs, chunk);
    let rows = order.len();
    let padded = order.iter().any(Option::is_none);
    let pick =
        |f: &dyn Fn(usize) -> f32| -> Vec<f32> { order.iter().map(|o| o.map_or(0.0, f)).collect() };
    let mut states: Vec<f32> = Vec::with_capacity(rows * sdim);
    for o in &order {
        match o {
            Some(i) => states.extend(&flat[*i].state),
            None => states.extend(std::iter::repeat_n(0.0, sdim)),
        }
    }
    let agents = (0..n_uav)
        .map(|u| agent_rows(&flat, &order, &starts, u, recurrent, &dev))
        .collect::<Result<Vec<_>>>()?;
    let agent_valid = (0..n_uav)
        .map(|u| agent_weights(&flat, &order, u, &dev))
        .collect::<Result<Vec<_>>>()?;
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
        agent_valid,
        states: Tensor::from_slice(&states, (rows, sdim), &dev)?,
        adv: Tensor::from_slice(&pick(&|i| adv_n[i]), rows, &dev)?,
        targets: Tensor::from_slice(&pick(&|i| targets[i]), rows, &dev)?,
    })
}

/// Agent `u`'s row weights for its policy loss: 1 where the row is a transition in which the
/// UAV still flew, 0 for padding and after its loss; `None` when no transition is a lost
/// UAV's (then [`Batch::valid`] alone weighs the rows, as without faults).
fn agent_weights(
    flat: &[&Step],
    order: &[Option<usize>],
    u: usize,
    dev: &Device,
) -> Result<Option<Tensor>> {
    let counts = |i: usize| flat[i].agents.get(u).is_none_or(|a| a.active);
    if order.iter().flatten().all(|&i| counts(i)) {
        return Ok(None);
    }
    let w: Vec<f32> = order
        .iter()
        .map(|o| o.map_or(0.0, |i| f32::from(u8::from(counts(i)))))
        .collect();
    Tensor::from_slice(&w, order.len(), dev).map(Some)
}

/// Normalized advantages and normalized value targets of every transition, in environment
/// order: the critic's values of all states and bootstrap states in one pass, GAE per
/// environment (`eq:GAE`), targets Â + V; the value normalizer is updated with the targets
/// first.
fn advantages(
    critic: &Critic,
    vnorm: &mut ValueNorm,
    hyper: &Hyper,
    dev: &Device,
    envs: &[(Vec<Step>, Option<Vec<f32>>)],
    sdim: usize,
) -> Result<(Vec<f32>, Vec<f32>)> {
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
    let st = Tensor::from_slice(&all_states, (rows, sdim), dev)?;
    let v_all: Vec<f32> = critic.forward(&st)?.to_vec1()?;
    let (g, l) = (hyper.gamma, hyper.lambda);
    let mut adv: Vec<f64> = Vec::new();
    let mut ret: Vec<f64> = Vec::new();
    let mut at = 0usize;
    for (steps, boot) in envs {
        let n = steps.len();
        let v: Vec<f64> = v_all[at..at + n]
            .iter()
            .map(|&x| vnorm.denormalize(f64::from(x)))
            .collect();
        let v_boot = if boot.is_some() {
            vnorm.denormalize(f64::from(v_all[at + n]))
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
    vnorm.update(&ret);
    let targets: Vec<f32> = ret.iter().map(|&r| vnorm.normalize(r) as f32).collect();
    Ok((normalize_advantages(&adv), targets))
}

#[cfg(test)]
mod tests;
