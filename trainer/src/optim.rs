//! The optimizer: Adam over parameter groups with their own learning rates, and global
//! gradient-norm clipping.

use candle_core::{Result, Tensor, Var};

/// Adam (ε = 1e-5, β = (0.9, 0.999)) over named parameter groups, with its moments kept as
/// plain tensors so that checkpoints can store them.
pub struct Adam {
    /// First moments, one per parameter.
    pub m: Vec<Tensor>,
    /// Second moments.
    pub v: Vec<Tensor>,
    /// Steps taken.
    pub t: u64,
}

impl Adam {
    /// Zero moments for `params`.
    pub fn new(params: &[Var]) -> Result<Self> {
        let m = params
            .iter()
            .map(|p| p.as_tensor().zeros_like())
            .collect::<Result<Vec<_>>>()?;
        let v = m.clone();
        Ok(Adam { m, v, t: 0 })
    }

    /// One step: parameter i moves with learning rate `lrs[i]` along its (already clipped)
    /// gradient `grads[i]`.
    pub fn step(&mut self, params: &[Var], grads: &[Tensor], lrs: &[f64]) -> Result<()> {
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-5f64);
        self.t += 1;
        let c1 = 1.0 - b1.powi(self.t as i32);
        let c2 = 1.0 - b2.powi(self.t as i32);
        for i in 0..params.len() {
            let g = &grads[i];
            self.m[i] = ((&self.m[i] * b1)? + (g * (1.0 - b1))?)?;
            self.v[i] = ((&self.v[i] * b2)? + (g.sqr()? * (1.0 - b2))?)?;
            let mhat = (&self.m[i] / c1)?;
            let vhat = (&self.v[i] / c2)?;
            let upd = (mhat / (vhat.sqrt()? + eps)?)?;
            params[i].set(&(params[i].as_tensor() - (upd * lrs[i])?)?)?;
        }
        Ok(())
    }
}

/// Scales `grads` so that their global L2 norm is at most `max_norm`; returns the norm.
pub fn clip_global_norm(grads: &mut [Tensor], max_norm: f64) -> Result<f64> {
    let mut total = 0.0f64;
    for g in grads.iter() {
        total += f64::from(g.sqr()?.sum_all()?.to_scalar::<f32>()?);
    }
    let norm = total.sqrt();
    if norm > max_norm {
        let s = max_norm / (norm + 1e-6);
        for g in grads.iter_mut() {
            *g = (&*g * s)?;
        }
    }
    Ok(norm)
}
