//! The GT-set actor on the gradient side (issue 42): the layers of `onboard::setnet` as
//! candle variables, on a minibatch laid out per GT.
//!
//! A minibatch of B observations with up to K GTs arrives as per-GT rows `[B, K, 8]`
//! (`onboard::setnet::gt_inputs` of each), their presence `[B, K]` (1 for a GT of the view,
//! 0 for padding up to K_max) and the global entries `[B, G]`. Padded GTs add nothing to the
//! pooled context: the mean divides by the number present, and the max is taken over
//! embeddings that are ≥ 0 after their ReLU with the padded ones zeroed. Their scheduling
//! logits are computed and then masked like any disallowed action.

use candle_core::{Device, Result, Tensor, Var, D};
pub use host_sim::model::FloatSetActor;
use onboard::setnet::{SetDims, SET_GT_INPUTS};

fn var(data: &[f32], shape: &[usize], dev: &Device) -> Result<Var> {
    Var::from_tensor(&Tensor::from_slice(data, shape, dev)?)
}

/// `x · wᵀ + b` over the last dimension of `x` (2-D or 3-D).
fn linear(x: &Tensor, w: &Var, b: &Var) -> Result<Tensor> {
    x.broadcast_matmul(&w.as_tensor().t()?)?
        .broadcast_add(b.as_tensor())
}

/// A GT-set actor as candle variables.
pub struct SetActorVars {
    /// Shape.
    pub dims: SetDims,
    /// Encoder layers (weight, bias): 8 → H₁ → E.
    pub enc: [(Var, Var); 2],
    /// Context layer, 2E + G → C.
    pub ctx: (Var, Var),
    /// Query layer, C → E.
    pub query: (Var, Var),
    /// "No GT", trajectory and interval rows of the head, from the context.
    pub head: (Var, Var),
    /// The three gate rows, from the context.
    pub gate: (Var, Var),
    /// The trained prior-strength parameter (κ, or ln κ with `log_kappa`), as in
    /// [`crate::net::ActorVars`].
    pub kappa: Var,
    /// Whether `kappa` holds ln κ.
    pub log_kappa: bool,
    /// The gate rows read the context without passing gradient back into it.
    pub detach_gate: bool,
}

impl SetActorVars {
    /// From float weights; with `log_kappa` the trained variable is ln κ.
    pub fn from_weights(
        w: &FloatSetActor,
        dims: SetDims,
        log_kappa: bool,
        dev: &Device,
    ) -> Result<Self> {
        let fits = w
            .layers
            .iter()
            .zip(dims.lengths())
            .all(|((wv, bv), (nw, nb))| wv.len() == nw && bv.len() == nb);
        if !fits {
            return Err(candle_core::Error::Msg(
                "set actor weights do not match its shape".into(),
            ));
        }
        let (h1, e, c) = (dims.h1, dims.embed, dims.base.hidden);
        let n_head = dims.head_out() - 3;
        let l = &w.layers;
        Ok(SetActorVars {
            dims,
            enc: [
                (
                    var(&l[0].0, &[h1, SET_GT_INPUTS], dev)?,
                    var(&l[0].1, &[h1], dev)?,
                ),
                (var(&l[1].0, &[e, h1], dev)?, var(&l[1].1, &[e], dev)?),
            ],
            ctx: (
                var(&l[2].0, &[c, dims.context_in()], dev)?,
                var(&l[2].1, &[c], dev)?,
            ),
            query: (var(&l[3].0, &[e, c], dev)?, var(&l[3].1, &[e], dev)?),
            head: (
                var(&l[4].0[..n_head * c], &[n_head, c], dev)?,
                var(&l[4].1[..n_head], &[n_head], dev)?,
            ),
            gate: (
                var(&l[4].0[n_head * c..], &[3, c], dev)?,
                var(&l[4].1[n_head..], &[3], dev)?,
            ),
            kappa: var(
                &if log_kappa {
                    w.kappa.map(|k| k.max(f32::MIN_POSITIVE).ln())
                } else {
                    w.kappa
                },
                &[3],
                dev,
            )?,
            log_kappa,
            detach_gate: false,
        })
    }

    /// Back to float weights (the rollout side's copy).
    pub fn to_float(&self) -> Result<FloatSetActor> {
        let flat = |v: &Var| v.as_tensor().flatten_all()?.to_vec1::<f32>();
        let [(w1, b1), (w2, b2)] = &self.enc;
        let mut wh = flat(&self.head.0)?;
        wh.extend(flat(&self.gate.0)?);
        let mut bh = flat(&self.head.1)?;
        bh.extend(flat(&self.gate.1)?);
        let k: Vec<f32> = self.kappa()?.to_vec1()?;
        Ok(FloatSetActor {
            layers: [
                (flat(w1)?, flat(b1)?),
                (flat(w2)?, flat(b2)?),
                (flat(&self.ctx.0)?, flat(&self.ctx.1)?),
                (flat(&self.query.0)?, flat(&self.query.1)?),
                (wh, bh),
            ],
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

    /// Parameters trained with the base learning rate: every layer but the gate rows.
    pub fn base_params(&self) -> Vec<&Var> {
        let [(w1, b1), (w2, b2)] = &self.enc;
        vec![
            w1,
            b1,
            w2,
            b2,
            &self.ctx.0,
            &self.ctx.1,
            &self.query.0,
            &self.query.1,
            &self.head.0,
            &self.head.1,
        ]
    }

    /// Learned and gate logits for observations `[B, D]` of layout 3 with the actor's K_max
    /// GTs each (the set inputs are computed from them on the host: they carry no
    /// gradient).
    pub fn forward_obs(&self, obs: &Tensor) -> Result<(Tensor, Tensor)> {
        let d = self.dims;
        let rows: Vec<Vec<f32>> = obs.to_vec2()?;
        let k = d.base.n_gt;
        let (mut x, mut p, mut g) = (Vec::new(), Vec::new(), Vec::new());
        for o in &rows {
            let n = onboard::setnet::gts_in(&d, o.len()).unwrap_or(0);
            let (a, b, c) = set_inputs(&d, o, n, k);
            x.extend(a);
            p.extend(b);
            g.extend(c);
        }
        let n = rows.len();
        let dev = obs.device();
        self.forward(
            &Tensor::from_vec(x, (n, k, SET_GT_INPUTS), dev)?,
            &Tensor::from_vec(p, (n, k), dev)?,
            &Tensor::from_vec(g, (n, d.global()), dev)?,
        )
    }

    /// Learned logits `[B, K + 1 + 9 + |𝓛|]` (the K GTs of the rows, padded ones included,
    /// then the context's outputs) and gate logits `[B, 3]`, for per-GT `rows` `[B, K, 8]`,
    /// their `present` `[B, K]` (1 or 0) and the `global` entries `[B, G]`.
    pub fn forward(
        &self,
        rows: &Tensor,
        present: &Tensor,
        global: &Tensor,
    ) -> Result<(Tensor, Tensor)> {
        let [(w1, b1), (w2, b2)] = &self.enc;
        let e = linear(&linear(rows, w1, b1)?.relu()?, w2, b2)?.relu()?;
        let e = e.broadcast_mul(&present.unsqueeze(2)?)?;
        // Mean over the present GTs (at least one counted, so an empty view pools to 0).
        let n = present.sum_keepdim(1)?.maximum(1.0)?;
        let mean = e.sum(1)?.broadcast_div(&n)?;
        let max = e.max(1)?;
        let input = Tensor::cat(&[&mean, &max, global], 1)?;
        let c = linear(&input, &self.ctx.0, &self.ctx.1)?.relu()?;
        let q = linear(&c, &self.query.0, &self.query.1)?;
        let sch = e.broadcast_mul(&q.unsqueeze(1)?)?.sum(D::Minus1)?;
        let head = linear(&c, &self.head.0, &self.head.1)?;
        let gate_in = if self.detach_gate { c.detach() } else { c };
        let gates = linear(&gate_in, &self.gate.0, &self.gate.1)?;
        Ok((Tensor::cat(&[&sch, &head], 1)?, gates))
    }

    /// Every variable, in the order of [`FloatSetActor::layers`] (the head's gate rows last),
    /// then κ.
    pub fn params(&self) -> Vec<&Var> {
        let mut p = self.base_params();
        p.extend([&self.gate.0, &self.gate.1, &self.kappa]);
        p
    }
}

/// The set actor's inputs for one observation of layout 3 with `n_gt` GTs, padded to
/// `k_max`: per-GT rows `[k_max · 8]`, presence `[k_max]` and the global entries `[G]`.
pub fn set_inputs(
    dims: &SetDims,
    obs: &[f32],
    n_gt: usize,
    k_max: usize,
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let mut rows = vec![0.0f32; k_max * SET_GT_INPUTS];
    let mut present = vec![0.0f32; k_max];
    for k in 0..n_gt.min(k_max) {
        let mut x = [0.0f32; SET_GT_INPUTS];
        onboard::setnet::gt_inputs(obs, dims.base.n_uav, k, &mut x);
        rows[k * SET_GT_INPUTS..(k + 1) * SET_GT_INPUTS].copy_from_slice(&x);
        present[k] = 1.0;
    }
    (rows, present, obs[..dims.global().min(obs.len())].to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use onboard::mlp::{Dims, Network};
    use onboard::obs::ObsLayout;

    fn dims() -> SetDims {
        SetDims {
            base: Dims {
                n_uav: 3,
                n_gt: 12,
                n_int: 8,
                hidden: 24,
                layout: ObsLayout::V3,
            },
            h1: 16,
            embed: 8,
        }
    }

    fn weights(d: &SetDims) -> FloatSetActor {
        let mut s = 12345u32;
        let mut gen = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| {
                    s ^= s << 13;
                    s ^= s >> 17;
                    s ^= s << 5;
                    (s % 2001) as f32 / 2000.0 - 0.5
                })
                .collect()
        };
        FloatSetActor {
            layers: d.lengths().map(|(w, b)| (gen(w), gen(b))),
            kappa: [1.0, 2.0, 0.5],
        }
    }

    fn obs(d: &SetDims, k: usize, salt: f32) -> Vec<f32> {
        let mut o = vec![0.3, 0.7, 0.8, 0.1, -0.2, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(o.len(), d.global());
        for i in 0..k {
            let f = i as f32 + salt;
            o.extend([
                (f * 0.37).sin() * 0.8,
                (f * 0.71).cos() * 0.8,
                (f * 0.13) % 3.0,
                (f * 0.29) % 2.0,
                (f * 0.11) % 1.0,
                (i % 2) as f32,
            ]);
        }
        o
    }

    /// The candle forward on a padded minibatch of views with 5 and 12 GTs equals the onboard
    /// f32 reference on each view (to summation order), padding changing nothing.
    #[test]
    fn the_gradient_side_computes_the_onboard_reference() {
        let d = dims();
        let w = weights(&d);
        let dev = Device::Cpu;
        let vars = SetActorVars::from_weights(&w, d, false, &dev).unwrap();
        let layers = core::array::from_fn(|i| (&w.layers[i].0[..], &w.layers[i].1[..]));
        let reference = onboard::setnet::F32SetActor::new(d, layers, w.kappa, true).unwrap();
        let cases = [(5usize, 0.5f32), (12, 1.5)];
        let (mut rows, mut present, mut global) = (Vec::new(), Vec::new(), Vec::new());
        for &(k, salt) in &cases {
            let (r, p, g) = set_inputs(&d, &obs(&d, k, salt), k, d.base.n_gt);
            rows.extend(r);
            present.extend(p);
            global.extend(g);
        }
        let b = cases.len();
        let t = |v: &[f32], s: &[usize]| Tensor::from_slice(v, s, &dev).unwrap();
        let (z, g) = vars
            .forward(
                &t(&rows, &[b, d.base.n_gt, SET_GT_INPUTS]),
                &t(&present, &[b, d.base.n_gt]),
                &t(&global, &[b, d.global()]),
            )
            .unwrap();
        let z: Vec<Vec<f32>> = z.to_vec2().unwrap();
        let g: Vec<Vec<f32>> = g.to_vec2().unwrap();
        for (i, &(k, salt)) in cases.iter().enumerate() {
            let mut out = [0.0f32; onboard::MAX_OUT];
            reference.forward(&obs(&d, k, salt), &mut out);
            let dk = reference.dims_for(k).unwrap();
            // The K GT logits, then "no GT", moves and intervals after the padded columns.
            let kmax = d.base.n_gt;
            for j in 0..k {
                assert!((z[i][j] - out[j]).abs() < 1e-4, "view {i}, GT {j}");
            }
            for j in 0..(dk.gate_offset() - k) {
                assert!(
                    (z[i][kmax + j] - out[k + j]).abs() < 1e-4,
                    "view {i}, output {j}"
                );
            }
            for j in 0..3 {
                assert!((g[i][j] - out[dk.gate_offset() + j]).abs() < 1e-4);
            }
        }
    }

    /// Every variable gets a gradient from a loss on the scheduling logits.
    #[test]
    fn every_variable_learns() {
        let d = dims();
        let w = weights(&d);
        let dev = Device::Cpu;
        let vars = SetActorVars::from_weights(&w, d, false, &dev).unwrap();
        let (r, p, g) = set_inputs(&d, &obs(&d, 7, 0.2), 7, d.base.n_gt);
        let t = |v: &[f32], s: &[usize]| Tensor::from_slice(v, s, &dev).unwrap();
        let (z, gl) = vars
            .forward(
                &t(&r, &[1, d.base.n_gt, SET_GT_INPUTS]),
                &t(&p, &[1, d.base.n_gt]),
                &t(&g, &[1, d.global()]),
            )
            .unwrap();
        let loss = (z.sqr().unwrap().sum_all().unwrap() + gl.sum_all().unwrap()).unwrap();
        let grads = loss.backward().unwrap();
        // κ only enters through the fusion, outside this forward.
        for (i, v) in vars.params().iter().enumerate().take(12) {
            let gv = grads.get(v.as_tensor()).expect("a gradient");
            let norm: f32 = gv.sqr().unwrap().sum_all().unwrap().to_scalar().unwrap();
            assert!(norm > 0.0, "variable {i} has a zero gradient");
        }
    }
}
