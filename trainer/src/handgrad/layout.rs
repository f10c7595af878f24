//! Where each parameter lives in the update's one flat parameter vector θ, and which ranges of
//! it are trained (in [`crate::ppo::Learner::params`] order, so that Adam's moments map one to
//! one onto the learner's).

use super::math::flat;
use crate::learner::Learner;
use crate::net::ActorVars;
use crate::set_net::SetActorVars;
use candle_core::{Result, Tensor};
use onboard::setnet::SetDims;
use std::ops::Range;

/// One actor's ranges in θ: the head layer's policy rows and gate rows are adjacent
/// (`w3` = policy rows then gate rows, as in [`host_sim::model::FloatActor`]), so the head
/// layer is one matrix product. For a GT-set actor (`set`), `hidden` is the context width C,
/// the head layer is the context head ("no GT", trajectory, interval and gate rows, from the
/// context), W₁ … b₂ are empty and the trunk's ranges are in [`SetAt`].
#[derive(Debug, Clone)]
pub struct ActorAt {
    /// Observation length.
    pub obs: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Policy logits (K + 1 + 9 + |𝓛|).
    pub logits: usize,
    /// W₁, b₁.
    pub w1: Range<usize>,
    /// b₁.
    pub b1: Range<usize>,
    /// W₂.
    pub w2: Range<usize>,
    /// b₂.
    pub b2: Range<usize>,
    /// Head layer: policy rows then the 3 gate rows.
    pub w3: Range<usize>,
    /// Head biases: policy then gates.
    pub b3: Range<usize>,
    /// κ's trained variable (κ itself or ln κ).
    pub kappa: Range<usize>,
    /// The LSTM cell between the hidden layers (LSTM-MAPPO).
    pub lstm: Option<LstmAt>,
    /// The GT-set trunk (issue 42).
    pub set: Option<SetAt>,
}

/// A GT-set actor's trunk in θ (each bias right after its weights).
#[derive(Debug, Clone)]
pub struct SetAt {
    /// Its shape (K = K_max).
    pub dims: SetDims,
    /// Encoder 1 (8 → H₁), encoder 2 (H₁ → E), context (2E + G → C), query (C → E):
    /// (weights, bias).
    pub layers: [(Range<usize>, Range<usize>); 4],
}

/// An LSTM cell's ranges in θ (`b` right after `w_ih`, so that they take one weight-gradient
/// call).
#[derive(Debug, Clone)]
pub struct LstmAt {
    /// Width H.
    pub hidden: usize,
    /// W_ih `[4H × H]`.
    pub w_ih: Range<usize>,
    /// b `[4H]`.
    pub b: Range<usize>,
    /// W_hh `[4H × H]`.
    pub w_hh: Range<usize>,
}

/// The critic's ranges in θ.
#[derive(Debug, Clone)]
pub struct CriticAt {
    /// State length.
    pub sdim: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Weights of the three layers.
    pub w: [Range<usize>; 3],
    /// Biases of the three layers.
    pub b: [Range<usize>; 3],
}

/// A trained range with its learning rate.
#[derive(Debug, Clone)]
pub struct Trained {
    /// Its range in θ.
    pub range: Range<usize>,
    /// Learning rate.
    pub lr: f32,
    /// Whether it is the critic's (clipped apart with `critic_max_grad_norm`).
    pub critic: bool,
}

/// θ's layout for one learner.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Per actor.
    pub actors: Vec<ActorAt>,
    /// The critic.
    pub critic: CriticAt,
    /// Trained ranges in [`Learner::params`] order.
    pub trained: Vec<Trained>,
    /// θ's length.
    pub len: usize,
}

impl Layout {
    /// The layout of `l`'s parameters, and θ filled from them.
    pub fn of(l: &Learner) -> Result<(Layout, Vec<f32>)> {
        let mut theta: Vec<f32> = Vec::new();
        let mut push = |t: &Tensor| -> Result<Range<usize>> {
            let v = flat(t)?;
            let r = theta.len()..theta.len() + v.len();
            theta.extend(v);
            Ok(r)
        };
        let mut actors = Vec::new();
        let mut trained = Vec::new();
        let h = &l.hyper;
        // An actor's ranges train at the actor's learning rate, its gates and κ at the gates'.
        let base = |r: &Range<usize>| Trained {
            range: r.clone(),
            lr: h.lr as f32,
            critic: false,
        };
        let gate = |r: &Range<usize>| Trained {
            range: r.clone(),
            lr: h.gate_lr as f32,
            critic: false,
        };
        // Gates, then κ, where the method trains them (`Learner::params` order).
        let gates_and_kappa = |trained: &mut Vec<Trained>,
                               wg: &Range<usize>,
                               bg: &Range<usize>,
                               kappa: &Range<usize>| {
            if l.train_gates {
                trained.extend([gate(wg), gate(bg)]);
            }
            if l.train_kappa {
                trained.push(gate(kappa));
            }
        };
        for a in &l.actors {
            let d = a.dims;
            let w1 = push(a.w1.as_tensor())?;
            let b1 = push(a.b1.as_tensor())?;
            let w2 = push(a.w2.as_tensor())?;
            let b2 = push(a.b2.as_tensor())?;
            let wh = push(a.wh.as_tensor())?;
            let wg = push(a.wg.as_tensor())?;
            let bh = push(a.bh.as_tensor())?;
            let bg = push(a.bg.as_tensor())?;
            let kappa = push(a.kappa.as_tensor())?;
            let lstm = match &a.lstm {
                Some(c) => {
                    let w_ih = push(c.w_ih.as_tensor())?;
                    let b = push(c.b.as_tensor())?;
                    let w_hh = push(c.w_hh.as_tensor())?;
                    Some(LstmAt {
                        hidden: d.hidden,
                        w_ih,
                        b,
                        w_hh,
                    })
                }
                None => None,
            };
            trained.extend([&w1, &b1, &w2, &b2, &wh, &bh].map(base));
            if let Some(c) = &lstm {
                trained.extend([&c.w_ih, &c.w_hh, &c.b].map(base));
            }
            gates_and_kappa(&mut trained, &wg, &bg, &kappa);
            actors.push(ActorAt {
                obs: d.obs(),
                hidden: d.hidden,
                logits: d.gate_offset(),
                w1,
                b1,
                w2,
                b2,
                w3: wh.start..wg.end,
                b3: bh.start..bg.end,
                kappa,
                lstm,
                set: None,
            });
        }
        for a in &l.set_actors {
            let d = a.dims;
            let [(w1, b1), (w2, b2)] = &a.enc;
            let mut layers = Vec::new();
            for (w, b) in [
                (w1, b1),
                (w2, b2),
                (&a.ctx.0, &a.ctx.1),
                (&a.query.0, &a.query.1),
            ] {
                let wr = push(w.as_tensor())?;
                let br = push(b.as_tensor())?;
                layers.push((wr, br));
            }
            let wh = push(a.head.0.as_tensor())?;
            let wg = push(a.gate.0.as_tensor())?;
            let bh = push(a.head.1.as_tensor())?;
            let bg = push(a.gate.1.as_tensor())?;
            let kappa = push(a.kappa.as_tensor())?;
            // `SetActorVars::base_params` order, then gates and κ as `Learner::params`.
            for (w, b) in &layers {
                trained.extend([base(w), base(b)]);
            }
            trained.extend([base(&wh), base(&bh)]);
            gates_and_kappa(&mut trained, &wg, &bg, &kappa);
            let layers: [(Range<usize>, Range<usize>); 4] = [
                layers[0].clone(),
                layers[1].clone(),
                layers[2].clone(),
                layers[3].clone(),
            ];
            actors.push(ActorAt {
                obs: d.global() + onboard::config::GT_FEATURES * d.base.n_gt,
                hidden: d.base.hidden,
                logits: d.base.gate_offset(),
                w1: 0..0,
                b1: 0..0,
                w2: 0..0,
                b2: 0..0,
                w3: wh.start..wg.end,
                b3: bh.start..bg.end,
                kappa,
                lstm: None,
                set: Some(SetAt { dims: d, layers }),
            });
        }
        let mut w = Vec::new();
        let mut b = Vec::new();
        for (wv, bv) in &l.critic.layers {
            let (wr, br) = (push(wv.as_tensor())?, push(bv.as_tensor())?);
            trained.push(Trained {
                range: wr.clone(),
                lr: h.critic_lr as f32,
                critic: true,
            });
            trained.push(Trained {
                range: br.clone(),
                lr: h.critic_lr as f32,
                critic: true,
            });
            w.push(wr);
            b.push(br);
        }
        let (hidden, sdim) = l.critic.layers[0].0.as_tensor().dims2()?;
        let critic = CriticAt {
            sdim,
            hidden,
            w: [w[0].clone(), w[1].clone(), w[2].clone()],
            b: [b[0].clone(), b[1].clone(), b[2].clone()],
        };
        let len = theta.len();
        Ok((
            Layout {
                actors,
                critic,
                trained,
                len,
            },
            theta,
        ))
    }

    /// Writes θ and Adam's moments back into the learner's variables and tensors.
    pub fn store(&self, l: &mut Learner, theta: &[f32], m: &[f32], v: &[f32]) -> Result<()> {
        let set = |var: &candle_core::Var, r: &Range<usize>| -> Result<()> {
            let shape = var.as_tensor().shape().clone();
            var.set(&Tensor::from_slice(&theta[r.clone()], shape, &l.dev)?)
        };
        for (a, at) in l.actors.iter().zip(&self.actors) {
            store_actor(a, at, &set)?;
        }
        for (a, at) in l.set_actors.iter().zip(&self.actors) {
            store_set_actor(a, at, &set)?;
        }
        for ((wv, bv), (wr, br)) in l
            .critic
            .layers
            .iter()
            .zip(self.critic.w.iter().zip(&self.critic.b))
        {
            set(wv, wr)?;
            set(bv, br)?;
        }
        for (i, t) in self.trained.iter().enumerate() {
            let shape = l.adam.m[i].shape().clone();
            l.adam.m[i] = Tensor::from_slice(&m[t.range.clone()], shape.clone(), &l.dev)?;
            l.adam.v[i] = Tensor::from_slice(&v[t.range.clone()], shape, &l.dev)?;
        }
        Ok(())
    }

    /// Adam's moments laid out as θ (zero outside the trained ranges).
    pub fn moments(&self, l: &Learner) -> Result<(Vec<f32>, Vec<f32>)> {
        let (mut m, mut v) = (vec![0.0f32; self.len], vec![0.0f32; self.len]);
        for (i, t) in self.trained.iter().enumerate() {
            m[t.range.clone()].copy_from_slice(&flat(&l.adam.m[i])?);
            v[t.range.clone()].copy_from_slice(&flat(&l.adam.v[i])?);
        }
        Ok((m, v))
    }
}

fn store_actor(
    a: &ActorVars,
    at: &ActorAt,
    set: &dyn Fn(&candle_core::Var, &Range<usize>) -> Result<()>,
) -> Result<()> {
    let h = at.hidden;
    let wh = at.w3.start..at.w3.start + at.logits * h;
    let wg = wh.end..at.w3.end;
    let bh = at.b3.start..at.b3.start + at.logits;
    let bg = bh.end..at.b3.end;
    set(&a.w1, &at.w1)?;
    set(&a.b1, &at.b1)?;
    set(&a.w2, &at.w2)?;
    set(&a.b2, &at.b2)?;
    set(&a.wh, &wh)?;
    set(&a.wg, &wg)?;
    set(&a.bh, &bh)?;
    set(&a.bg, &bg)?;
    if let (Some(c), Some(r)) = (&a.lstm, &at.lstm) {
        set(&c.w_ih, &r.w_ih)?;
        set(&c.w_hh, &r.w_hh)?;
        set(&c.b, &r.b)?;
    }
    set(&a.kappa, &at.kappa)
}

fn store_set_actor(
    a: &SetActorVars,
    at: &ActorAt,
    set: &dyn Fn(&candle_core::Var, &Range<usize>) -> Result<()>,
) -> Result<()> {
    let Some(sa) = &at.set else {
        candle_core::bail!("a GT-set actor laid out as an MLP");
    };
    let [(w1, b1), (w2, b2)] = &a.enc;
    for ((w, b), (wr, br)) in [
        (w1, b1),
        (w2, b2),
        (&a.ctx.0, &a.ctx.1),
        (&a.query.0, &a.query.1),
    ]
    .into_iter()
    .zip(&sa.layers)
    {
        set(w, wr)?;
        set(b, br)?;
    }
    let c = at.hidden;
    let n_head = at.b3.len() - 3;
    let wh = at.w3.start..at.w3.start + n_head * c;
    let bh = at.b3.start..at.b3.start + n_head;
    set(&a.head.0, &wh)?;
    set(&a.gate.0, &(wh.end..at.w3.end))?;
    set(&a.head.1, &bh)?;
    set(&a.gate.1, &(bh.end..at.b3.end))?;
    set(&a.kappa, &at.kappa)
}
