//! The gradient side: actors and the centralized critic as candle variables, the fused masked
//! policy of the paper (`eq:logit_mixing`, `eq:hybrid_logits`, `eq:HEAD`). The optimizer is in
//! [`crate::optim`]. (A little over 400 lines: the actor, its LSTM cell and the fused policy
//! terms share the variables and the layer order the PPO ratio test pins down.)
//!
//! The actor computes exactly what `onboard::decide` computes on the rollout side — the same
//! layers, the same fusion ζ z + (1 − ζ) κ B with B the unit-strength priors (κ = 1) recorded
//! during the rollout — so the PPO ratio starts at 1 (see the `ratio_starts_at_one` test).

use crate::init::orthogonal;
use crate::set_net::SetActorVars;
use candle_core::{DType, Device, Result, Tensor, Var, D};
use host_sim::model::FloatActor;
use onboard::mlp::Dims;

pub use crate::optim::{clip_global_norm, Adam};

/// Additive mask of disallowed actions (their probability underflows to exactly 0).
pub const MASKED: f32 = -1e9;

fn var(data: &[f32], shape: &[usize], dev: &Device) -> Result<Var> {
    Var::from_tensor(&Tensor::from_slice(data, shape, dev)?)
}

fn linear(x: &Tensor, w: &Var, b: &Var) -> Result<Tensor> {
    x.matmul(&w.as_tensor().t()?)?.broadcast_add(b.as_tensor())
}

/// One actor: shared latent, three policy heads, three gate heads, κ.
pub struct ActorVars {
    /// Shape.
    pub dims: Dims,
    /// Hidden layer 1.
    pub w1: Var,
    /// Bias 1.
    pub b1: Var,
    /// Hidden layer 2.
    pub w2: Var,
    /// Bias 2.
    pub b2: Var,
    /// Policy heads (sch | tra | int rows).
    pub wh: Var,
    /// Policy-head biases.
    pub bh: Var,
    /// Gate heads (3 rows).
    pub wg: Var,
    /// Gate biases.
    pub bg: Var,
    /// The trained prior-strength parameter: κ = [κ_sch, κ_tra, κ_int] itself, or s with
    /// κ = exp(s) when `log_kappa` (see [`ActorVars::kappa`]).
    pub kappa: Var,
    /// Whether `kappa` holds ln κ.
    pub log_kappa: bool,
    /// LSTM cell between the two hidden layers (LSTM-MAPPO only).
    pub lstm: Option<LstmVars>,
    /// The gate heads read the second hidden layer without passing gradient back into it
    /// ([`crate::hyper::Hyper::gate_detach`]); the forward pass is the same.
    pub detach_gate: bool,
}

/// An LSTM cell of width H: gates = W_ih x + W_hh h + b in the order (i, f, g, o).
pub struct LstmVars {
    /// Input weights `[4H, H]`.
    pub w_ih: Var,
    /// Recurrent weights `[4H, H]`.
    pub w_hh: Var,
    /// Bias `[4H]`.
    pub b: Var,
}

/// Float LSTM weights (the rollout side's copy), rows `[out][in]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LstmWeights {
    /// W_ih `[4H·H]`.
    pub w_ih: Vec<f32>,
    /// W_hh `[4H·H]`.
    pub w_hh: Vec<f32>,
    /// b `[4H]`.
    pub b: Vec<f32>,
}

impl LstmWeights {
    /// Orthogonal init (gain 1), zero bias.
    pub fn init(h: usize, seed: u64, actor: u64) -> Self {
        let mut rng = host_sim::rng::stream(seed, 1000 + actor, host_sim::rng::Purpose::Policy);
        LstmWeights {
            w_ih: orthogonal(4 * h, h, 1.0, &mut rng),
            w_hh: orthogonal(4 * h, h, 1.0, &mut rng),
            b: vec![0.0; 4 * h],
        }
    }

    /// One step of the cell in f32 (rollouts): updates `h` and `c` in place from input `x`.
    pub fn step(&self, x: &[f32], h: &mut [f32], c: &mut [f32]) {
        let n = h.len();
        let mut g = vec![0.0f32; 4 * n];
        onboard::mlp::dense_f32(&self.w_ih, &self.b, x, &mut g, false);
        let mut r = vec![0.0f32; 4 * n];
        onboard::mlp::dense_f32(&self.w_hh, &vec![0.0; 4 * n], h, &mut r, false);
        lstm_gates(&g, &r, h, c);
    }
}

/// The cell update from the input part `g = W_ih·x + b` and the recurrent part `r = W_hh·h`
/// (gates i, f, g, o in blocks of H): c ← f·c + i·g, h ← o·tanh(c).
pub fn lstm_gates(g: &[f32], r: &[f32], h: &mut [f32], c: &mut [f32]) {
    let n = h.len();
    let sig = |v: f32| 1.0 / (1.0 + (-v).exp());
    for k in 0..n {
        let i = sig(g[k] + r[k]);
        let f = sig(g[n + k] + r[n + k]);
        let gg = (g[2 * n + k] + r[2 * n + k]).tanh();
        let o = sig(g[3 * n + k] + r[3 * n + k]);
        c[k] = f * c[k] + i * gg;
        h[k] = o * c[k].tanh();
    }
}

impl ActorVars {
    /// From a float actor; with `log_kappa` the trained variable is ln κ (κ > 0 always, and a
    /// step of the gate learning rate changes κ by the same factor at any scale).
    pub fn from_float(a: &FloatActor, dims: Dims, log_kappa: bool, dev: &Device) -> Result<Self> {
        let kappa: Vec<f32> = if log_kappa {
            a.kappa
                .iter()
                .map(|k| k.max(f32::MIN_POSITIVE).ln())
                .collect()
        } else {
            a.kappa.to_vec()
        };
        let (d, h) = (dims.obs(), dims.hidden);
        let g = dims.gate_offset();
        Ok(ActorVars {
            dims,
            w1: var(&a.w1, &[h, d], dev)?,
            b1: var(&a.b1, &[h], dev)?,
            w2: var(&a.w2, &[h, h], dev)?,
            b2: var(&a.b2, &[h], dev)?,
            wh: var(&a.w3[..g * h], &[g, h], dev)?,
            bh: var(&a.b3[..g], &[g], dev)?,
            wg: var(&a.w3[g * h..], &[3, h], dev)?,
            bg: var(&a.b3[g..], &[3], dev)?,
            kappa: var(&kappa, &[3], dev)?,
            log_kappa,
            lstm: None,
            detach_gate: false,
        })
    }

    /// Adds an LSTM cell with the given weights (LSTM-MAPPO).
    pub fn with_lstm(mut self, w: &LstmWeights, dev: &Device) -> Result<Self> {
        let h = self.dims.hidden;
        self.lstm = Some(LstmVars {
            w_ih: var(&w.w_ih, &[4 * h, h], dev)?,
            w_hh: var(&w.w_hh, &[4 * h, h], dev)?,
            b: var(&w.b, &[4 * h], dev)?,
        });
        Ok(self)
    }

    /// The float LSTM weights, if any.
    pub fn lstm_weights(&self) -> Result<Option<LstmWeights>> {
        let flat = |v: &Var| v.as_tensor().flatten_all()?.to_vec1::<f32>();
        self.lstm
            .as_ref()
            .map(|l| {
                Ok(LstmWeights {
                    w_ih: flat(&l.w_ih)?,
                    w_hh: flat(&l.w_hh)?,
                    b: flat(&l.b)?,
                })
            })
            .transpose()
    }

    /// Back to a float actor (the rollout side's weights).
    pub fn to_float(&self) -> Result<FloatActor> {
        let flat = |v: &Var| v.as_tensor().flatten_all()?.to_vec1::<f32>();
        let mut w3 = flat(&self.wh)?;
        w3.extend(flat(&self.wg)?);
        let mut b3 = flat(&self.bh)?;
        b3.extend(flat(&self.bg)?);
        let k: Vec<f32> = self.kappa()?.to_vec1()?;
        Ok(FloatActor {
            w1: flat(&self.w1)?,
            b1: flat(&self.b1)?,
            w2: flat(&self.w2)?,
            b2: flat(&self.b2)?,
            w3,
            b3,
            kappa: [k[0], k[1], k[2]],
        })
    }

    /// κ `[3]` as the fusion uses it.
    pub fn kappa(&self) -> Result<Tensor> {
        if self.log_kappa {
            self.kappa.as_tensor().exp()
        } else {
            Ok(self.kappa.as_tensor().clone())
        }
    }

    /// Parameters trained with the base learning rate.
    pub fn base_params(&self) -> Vec<&Var> {
        let mut v = vec![&self.w1, &self.b1, &self.w2, &self.b2, &self.wh, &self.bh];
        if let Some(l) = &self.lstm {
            v.extend([&l.w_ih, &l.w_hh, &l.b]);
        }
        v
    }

    /// Gate heads and κ (the gate learning rate).
    pub fn gate_params(&self) -> Vec<&Var> {
        vec![&self.wg, &self.bg, &self.kappa]
    }

    /// Learned logits `[B, K+1+9+|𝓛|]` and gate logits `[B, 3]`. With an LSTM cell, the rows
    /// are `B / chunk` chunks of `chunk` consecutive steps, `state` the recurrent state (h, c)
    /// at each chunk's start (each `[B / chunk, H]`), and the cell, between the first hidden
    /// layer and the second, runs through each chunk with the gradient flowing back through
    /// its steps (truncated BPTT).
    pub fn forward(
        &self,
        obs: &Tensor,
        state: Option<(&Tensor, &Tensor)>,
        chunk: usize,
    ) -> Result<(Tensor, Tensor)> {
        let mut h1 = linear(obs, &self.w1, &self.b1)?.relu()?;
        if let (Some(l), Some((h0, c0))) = (&self.lstm, state) {
            let n = self.dims.hidden;
            let (rows, chunk) = (h1.dim(0)?, chunk.max(1));
            let x = linear(&h1, &l.w_ih, &l.b)?.reshape((rows / chunk, chunk, 4 * n))?;
            let w_hh = l.w_hh.as_tensor().t()?;
            let (mut h, mut c) = (h0.clone(), c0.clone());
            let mut outs = Vec::with_capacity(chunk);
            for t in 0..chunk {
                let g = (x.narrow(1, t, 1)?.squeeze(1)? + h.matmul(&w_hh)?)?;
                let i = candle_nn::ops::sigmoid(&g.narrow(1, 0, n)?)?;
                let f = candle_nn::ops::sigmoid(&g.narrow(1, n, n)?)?;
                let gg = g.narrow(1, 2 * n, n)?.tanh()?;
                let o = candle_nn::ops::sigmoid(&g.narrow(1, 3 * n, n)?)?;
                c = ((f * &c)? + (i * gg)?)?;
                h = (o * c.tanh()?)?;
                outs.push(h.clone());
            }
            h1 = if chunk == 1 {
                h
            } else {
                Tensor::stack(&outs, 1)?.reshape((rows, n))?
            };
        }
        let h2 = linear(&h1, &self.w2, &self.b2)?.relu()?;
        let gate_in = if self.detach_gate {
            h2.detach()
        } else {
            h2.clone()
        };
        Ok((
            linear(&h2, &self.wh, &self.bh)?,
            linear(&gate_in, &self.wg, &self.bg)?,
        ))
    }
}

/// The actor one agent's policy terms come from: the paper's MLP ([`ActorVars`], with its
/// optional LSTM cell) or a GT-set actor ([`SetActorVars`]).
#[derive(Clone, Copy)]
pub enum ActorRef<'a> {
    /// The MLP.
    Mlp(&'a ActorVars),
    /// The GT-set network.
    Set(&'a SetActorVars),
}

impl ActorRef<'_> {
    /// Its shape (at K_max for a GT-set actor).
    pub fn dims(&self) -> Dims {
        match self {
            ActorRef::Mlp(a) => a.dims,
            ActorRef::Set(a) => a.dims.base,
        }
    }

    /// κ `[3]` as the fusion uses it.
    pub fn kappa(&self) -> Result<Tensor> {
        match self {
            ActorRef::Mlp(a) => a.kappa(),
            ActorRef::Set(a) => a.kappa(),
        }
    }

    /// Whether its κ variable holds ln κ.
    pub fn log_kappa(&self) -> bool {
        match self {
            ActorRef::Mlp(a) => a.log_kappa,
            ActorRef::Set(a) => a.log_kappa,
        }
    }

    /// Whether its gate rows read the last hidden layer detached.
    pub fn detach_gate(&self) -> bool {
        match self {
            ActorRef::Mlp(a) => a.detach_gate,
            ActorRef::Set(a) => a.detach_gate,
        }
    }

    /// Learned and gate logits on a minibatch.
    pub fn forward(&self, b: &PolicyBatch) -> Result<(Tensor, Tensor)> {
        match self {
            ActorRef::Mlp(a) => a.forward(&b.obs, b.state.as_ref().map(|(h, c)| (h, c)), b.chunk),
            ActorRef::Set(a) => a.forward_obs(&b.obs),
        }
    }
}

/// A minibatch for one agent, as tensors.
pub struct PolicyBatch {
    /// Observations `[B, D]`.
    pub obs: Tensor,
    /// Unit-strength priors `[B, K+1+9+|𝓛|]`.
    pub prior: Tensor,
    /// Additive masks (0 or [`MASKED`]) `[B, K+1+9+|𝓛|]`.
    pub mask: Tensor,
    /// Chosen action per head `[B, 3]` (u32).
    pub actions: Tensor,
    /// Recurrent state at the start of each chunk, (h, c) each `[B / chunk, H]` (LSTM actors
    /// only).
    pub state: Option<(Tensor, Tensor)>,
    /// Rows per chunk: the recurrent cell runs through each chunk's rows in order from its
    /// stored state (truncated BPTT); 1 for feed-forward actors.
    pub chunk: usize,
}

/// How the gates behave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GateMode {
    /// ζ = σ(gate logits).
    Learned,
    /// No priors, ζ ≡ 1 (MAPPO, HAPPO).
    NoPriors,
}

/// Which entropy [`policy_terms`] computes (candle evaluates eagerly, so an entropy nobody
/// reads would still cost its forward ops).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entropy {
    /// None: log-probabilities only.
    None,
    /// Of the fused masked policy.
    Fused,
    /// Of softmax(z^learn) under the same masks (the fused one for methods without priors).
    Learned,
}

/// What the PPO losses need of a policy on a minibatch.
pub struct PolicyTerms {
    /// log π(a | o) of the chosen joint action, summed over the three heads `[B]`.
    pub logp: Tensor,
    /// Mean over the heads of the entropy asked for `[B]` (`None` for [`Entropy::None`]).
    pub entropy: Option<Tensor>,
    /// Gates ζ `[B, 3]`.
    pub zeta: Tensor,
    /// Gate logits g `[B, 3]` (ζ = σ(g) with learned gates).
    pub gate_logits: Tensor,
}

/// Entropy of a row-wise log-softmax.
fn entropy_of(lsm: &Tensor) -> Result<Tensor> {
    (lsm.exp()? * lsm)?.sum(1)?.neg()
}

/// The fused masked policy of `eq:logit_mixing` / `eq:hybrid_logits` on a minibatch, its joint
/// log-probability over the three heads (`eq:HEAD`), with the entropy `which` asks for.
pub fn policy_terms(
    actor: ActorRef<'_>,
    b: &PolicyBatch,
    gates: GateMode,
    which: Entropy,
) -> Result<PolicyTerms> {
    let d = actor.dims();
    let (z, gl) = actor.forward(b)?;
    let zeta = match gates {
        GateMode::Learned => candle_nn::ops::sigmoid(&gl)?,
        GateMode::NoPriors => gl.ones_like()?,
    };
    let kappa = match gates {
        GateMode::Learned => Some(actor.kappa()?),
        GateMode::NoPriors => None,
    };
    let heads = [
        (0usize, d.n_sch()),
        (d.tra_offset(), onboard::N_MOVES),
        (d.int_offset(), d.n_int),
    ];
    let mut logp: Option<Tensor> = None;
    let mut ent: Option<Tensor> = None;
    let add = |acc: Option<Tensor>, x: Tensor| -> Result<Tensor> {
        match acc {
            Some(t) => t + x,
            None => Ok(x),
        }
    };
    for (i, (off, n)) in heads.into_iter().enumerate() {
        let zh = z.narrow(1, off, n)?;
        let mh = b.mask.narrow(1, off, n)?;
        let fused = match &kappa {
            None => zh.clone(),
            Some(k) => {
                let zeta_h = zeta.narrow(1, i, 1)?;
                let bh = b
                    .prior
                    .narrow(1, off, n)?
                    .broadcast_mul(&k.narrow(0, i, 1)?)?;
                (zh.broadcast_mul(&zeta_h)? + bh.broadcast_mul(&(zeta_h.affine(-1.0, 1.0)?))?)?
            }
        };
        let lsm = candle_nn::ops::log_softmax(&(fused + &mh)?, D::Minus1)?;
        let a = b.actions.narrow(1, i, 1)?.contiguous()?;
        let lp = lsm.gather(&a, 1)?.squeeze(1)?;
        let h = match which {
            Entropy::None => None,
            Entropy::Learned if kappa.is_some() => Some(entropy_of(&candle_nn::ops::log_softmax(
                &(&zh + &mh)?,
                D::Minus1,
            )?)?),
            Entropy::Fused | Entropy::Learned => Some(entropy_of(&lsm)?),
        };
        logp = Some(add(logp, lp)?);
        if let Some(h) = h {
            ent = Some(add(ent, h)?);
        }
    }
    Ok(PolicyTerms {
        logp: logp.expect("three heads"),
        entropy: ent.map(|e| e.affine(1.0 / 3.0, 0.0)).transpose()?,
        zeta,
        gate_logits: gl,
    })
}

/// The centralized critic V_φ(s): an MLP on the global state.
pub struct Critic {
    /// Layers (w, b).
    pub layers: Vec<(Var, Var)>,
}

impl Critic {
    /// Orthogonal init (gain √2, output gain 1), zero biases.
    pub fn init(state_dim: usize, hidden: usize, seed: u64, dev: &Device) -> Result<Self> {
        let mut rng = host_sim::rng::stream(seed, 999, host_sim::rng::Purpose::Policy);
        let shapes = [
            (hidden, state_dim, std::f64::consts::SQRT_2),
            (hidden, hidden, std::f64::consts::SQRT_2),
            (1, hidden, 1.0),
        ];
        let mut layers = Vec::new();
        for (o, i, gain) in shapes {
            let w = orthogonal(o, i, gain, &mut rng);
            layers.push((var(&w, &[o, i], dev)?, Var::zeros(o, DType::F32, dev)?));
        }
        Ok(Critic { layers })
    }

    /// V(s) for states `[B, S]` → `[B]`.
    pub fn forward(&self, s: &Tensor) -> Result<Tensor> {
        let mut x = s.clone();
        for (i, (w, b)) in self.layers.iter().enumerate() {
            x = linear(&x, w, b)?;
            if i + 1 < self.layers.len() {
                x = x.relu()?;
            }
        }
        x.squeeze(1)
    }

    /// Its parameters.
    pub fn params(&self) -> Vec<&Var> {
        self.layers.iter().flat_map(|(w, b)| [w, b]).collect()
    }
}
