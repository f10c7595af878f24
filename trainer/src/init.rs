//! Training initialisation: orthogonal weights (the MAPPO reference's init) for the actors,
//! the critic and the LSTM cells, drawn from the `Policy` stream of the run's seed.

use host_sim::model::{FloatActor, FloatPolicy, FloatSetActor, FloatSetNet, ModelError};
use host_sim::rng::{gaussian, stream, Purpose, Rng};
use onboard::blob::Method;
use onboard::mlp::{check_dims, Dims};
use onboard::setnet::{check_set_dims, SetDims, SET_GT_INPUTS};

/// An orthogonal [rows × cols] matrix scaled by `gain` (rows orthonormal when rows ≤ cols,
/// columns otherwise): Gram–Schmidt on a Gaussian matrix, the MAPPO reference's init.
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut Rng) -> Vec<f32> {
    let (n, m) = if rows <= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    // n orthonormal vectors of length m.
    let mut q: Vec<Vec<f64>> = Vec::with_capacity(n);
    while q.len() < n {
        let mut v: Vec<f64> = (0..m).map(|_| gaussian(rng)).collect();
        for _ in 0..2 {
            for u in &q {
                let d: f64 = v.iter().zip(u).map(|(a, b)| a * b).sum();
                for (a, b) in v.iter_mut().zip(u) {
                    *a -= d * b;
                }
            }
        }
        let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if norm > 1e-8 {
            v.iter_mut().for_each(|a| *a /= norm);
            q.push(v);
        }
    }
    let mut out = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let x = if rows <= cols { q[r][c] } else { q[c][r] };
            out[r * cols + c] = (gain * x) as f32;
        }
    }
    out
}

/// Freshly initialized actors: orthogonal weights (gain √2 for the hidden layers, 0.01 for
/// the policy and gate heads), zero biases (so every gate starts at ζ = ½), κ = 1; actor `a`
/// draws from stream `a` of `seed`. The Fixed-Gate ablation gets zero gate weights, so its
/// gates stay at ζ = ½. The scenario name is left empty for the caller.
pub fn float_policy(
    dims: Dims,
    method: Method,
    intervals: Vec<u16>,
    n_actors: usize,
    seed: u64,
) -> Result<FloatPolicy, ModelError> {
    check_dims(&dims)?;
    let (d, h, o) = (dims.obs(), dims.hidden, dims.out());
    let actors = actors(n_actors, seed, |rng| {
        let w1 = orthogonal(h, d, std::f64::consts::SQRT_2, rng);
        let w2 = orthogonal(h, h, std::f64::consts::SQRT_2, rng);
        let mut w3 = orthogonal(o, h, 0.01, rng);
        freeze_gates(method, &mut w3, dims.gate_offset(), h);
        FloatActor {
            w1,
            b1: vec![0.0; h],
            w2,
            b2: vec![0.0; h],
            w3,
            b3: vec![0.0; o],
            kappa: [1.0; 3],
        }
    });
    policy(dims, method, intervals, actors, None)
}

/// `n_actors` actors (at least one), actor `a` made from stream `a` of `seed`.
fn actors<A>(n_actors: usize, seed: u64, mut make: impl FnMut(&mut Rng) -> A) -> Vec<A> {
    (0..n_actors.max(1))
        .map(|a| make(&mut stream(seed, a as u64, Purpose::Policy)))
        .collect()
}

/// Fixed-Gate's gates stay at ζ = ½: the head's gate rows (from row `gate_row` on, `cols`
/// wide) zero.
fn freeze_gates(method: Method, head: &mut [f32], gate_row: usize, cols: usize) {
    if method == Method::FixedGate {
        head[gate_row * cols..].iter_mut().for_each(|w| *w = 0.0);
    }
}

/// The policy of fresh actors, its intervals checked against the head.
fn policy(
    dims: Dims,
    method: Method,
    intervals: Vec<u16>,
    actors: Vec<FloatActor>,
    set: Option<FloatSetNet>,
) -> Result<FloatPolicy, ModelError> {
    if intervals.len() != dims.n_int {
        return Err(ModelError::IntervalCount);
    }
    Ok(FloatPolicy {
        dims,
        method,
        intervals,
        scenario: String::new(),
        actors,
        set,
    })
}

/// A freshly initialized GT-set policy ([`onboard::setnet`]) of shape `dims` (`n_gt` = K_max,
/// `hidden` = the context width C, layout 3) with encoder widths `h1` and `embed`, in the
/// MLP's conventions: orthogonal weights with gain √2 for the encoder, context and query
/// layers, 0.01 for the head (policy and gate rows), zero biases, κ = 1, actor `a` from
/// stream `a` of `seed`; Fixed-Gate's gate rows zero.
pub fn float_set_policy(
    dims: Dims,
    h1: usize,
    embed: usize,
    method: Method,
    intervals: Vec<u16>,
    n_actors: usize,
    seed: u64,
) -> Result<FloatPolicy, ModelError> {
    let sd = SetDims {
        base: dims,
        h1,
        embed,
    };
    check_set_dims(&sd)?;
    let c = dims.hidden;
    let root2 = std::f64::consts::SQRT_2;
    let actors = actors(n_actors, seed, |rng| {
        let enc1 = orthogonal(h1, SET_GT_INPUTS, root2, rng);
        let enc2 = orthogonal(embed, h1, root2, rng);
        let ctx = orthogonal(c, sd.context_in(), root2, rng);
        let query = orthogonal(embed, c, root2, rng);
        let mut head = orthogonal(sd.head_out(), c, 0.01, rng);
        freeze_gates(method, &mut head, sd.head_out() - 3, c);
        FloatSetActor {
            layers: [
                (enc1, vec![0.0; h1]),
                (enc2, vec![0.0; embed]),
                (ctx, vec![0.0; c]),
                (query, vec![0.0; embed]),
                (head, vec![0.0; sd.head_out()]),
            ],
            kappa: [1.0; 3],
        }
    });
    let set = FloatSetNet { h1, embed, actors };
    policy(dims, method, intervals, Vec::new(), Some(set))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dims() -> Dims {
        Dims {
            n_uav: 2,
            n_gt: 5,
            n_int: 8,
            hidden: 16,
            layout: onboard::obs::ObsLayout::V1,
        }
    }

    #[test]
    fn orthogonal_rows_are_orthonormal() {
        let mut rng = stream(1, 0, Purpose::Policy);
        let w = orthogonal(6, 10, 1.0, &mut rng);
        for i in 0..6 {
            for j in 0..6 {
                let d: f32 = (0..10).map(|c| w[i * 10 + c] * w[j * 10 + c]).sum();
                assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-5);
            }
        }
        let tall = orthogonal(10, 4, 2.0, &mut rng);
        for i in 0..4 {
            let d: f32 = (0..10).map(|r| tall[r * 4 + i] * tall[r * 4 + i]).sum();
            assert!((d - 4.0).abs() < 1e-4);
        }
    }

    #[test]
    fn fixed_gate_init_has_constant_gates() {
        let p = float_policy(
            dims(),
            Method::FixedGate,
            vec![1, 2, 5, 10, 20, 50, 100, 200],
            1,
            3,
        )
        .unwrap();
        let h = dims().hidden;
        assert!(p.actors[0].w3[dims().gate_offset() * h..]
            .iter()
            .all(|&w| w == 0.0));
        assert!(p.actors[0].w3[..dims().gate_offset() * h]
            .iter()
            .any(|&w| w != 0.0));
    }

    #[test]
    fn a_wrong_interval_set_is_refused() {
        let e = float_policy(dims(), Method::MaHeadNet, vec![1, 2], 2, 1).unwrap_err();
        assert_eq!(e, ModelError::IntervalCount, "{e}");
    }
}
