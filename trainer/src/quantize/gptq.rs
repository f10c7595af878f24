//! Weight rounding that minds the layer's inputs: GPTQ (Frantar et al., 2023, "GPTQ: Accurate
//! Post-Training Quantization for Generative Pre-trained Transformers"), per output channel,
//! symmetric int8, with the scales of round-to-nearest (s = max|w|/127).
//!
//! For a layer y = W x, rounding W to Ŵ costs E‖(W − Ŵ) x‖² over the calibration inputs,
//! = Σ_rows (w − ŵ)ᵀ H (w − ŵ) with H = E[x xᵀ]. The columns are quantized in order; the error
//! of column j, divided by U_jj, is taken off the later columns along row j of U, the upper
//! Cholesky factor of H⁻¹ — the exact least-squares compensation for the columns still free
//! (Optimal Brain Surgeon). H is dampened by 1 % of its mean diagonal, and an input that is
//! always 0 gets H_jj = 1 (its weight is then rounded to nearest: it never matters).
//!
//! Measured on the shipped K=40, d=1000 model (weights alone quantized, everything else f32,
//! 10 000 greedy decisions through `onboard::decide`): scheduling agreement with the f32
//! policy 0.9914 with round-to-nearest, 0.9976 with this.

use nalgebra::{Cholesky, DMatrix};

/// Quantizes `w` (`rows × cols`, row-major) per row to symmetric int8 with the row scales of
/// round-to-nearest, rounding each row with GPTQ's error compensation over the calibration
/// inputs `xs` (each of length `cols`). Without inputs it is round-to-nearest.
pub fn quantize_weights(
    w: &[f32],
    rows: usize,
    cols: usize,
    xs: &[Vec<f32>],
) -> (Vec<i8>, Vec<f64>) {
    let scales: Vec<f64> = (0..rows)
        .map(|r| {
            let max = w[r * cols..(r + 1) * cols]
                .iter()
                .fold(0.0f64, |m, &x| m.max(f64::from(x).abs()));
            if max > 0.0 {
                max / 127.0
            } else {
                1.0
            }
        })
        .collect();
    let round = |v: f64, s: f64| (v / s).round().clamp(-127.0, 127.0);
    let Some(u) = inverse_hessian_factor(cols, xs) else {
        let q = (0..rows * cols)
            .map(|k| round(f64::from(w[k]), scales[k / cols]) as i8)
            .collect();
        return (q, scales);
    };
    let mut q = vec![0i8; rows * cols];
    let mut row = vec![0.0f64; cols];
    for r in 0..rows {
        let s = scales[r];
        for (v, &x) in row.iter_mut().zip(&w[r * cols..(r + 1) * cols]) {
            *v = f64::from(x);
        }
        for j in 0..cols {
            let qj = round(row[j], s);
            q[r * cols + j] = qj as i8;
            let e = (row[j] - qj * s) / u[(j, j)];
            for k in j + 1..cols {
                row[k] -= e * u[(j, k)];
            }
        }
    }
    (q, scales)
}

/// U, upper triangular with H⁻¹ = Uᵀ U, for H = E[x xᵀ] over `xs`, dampened; `None` without
/// inputs or when H is not positive definite even so.
fn inverse_hessian_factor(cols: usize, xs: &[Vec<f32>]) -> Option<DMatrix<f64>> {
    if xs.is_empty() || cols == 0 {
        return None;
    }
    let mut h = DMatrix::<f64>::zeros(cols, cols);
    let mut x = vec![0.0f64; cols];
    for sample in xs {
        for (d, &s) in x.iter_mut().zip(sample) {
            *d = f64::from(s);
        }
        // Rank-one update over the non-zero entries (ReLU inputs are sparse).
        for (i, &xi) in x.iter().enumerate() {
            if xi == 0.0 {
                continue;
            }
            for (j, &xj) in x.iter().enumerate() {
                h[(i, j)] += xi * xj;
            }
        }
    }
    h /= xs.len() as f64;
    let mean_diag = h.diagonal().mean();
    let damp = if mean_diag > 0.0 {
        0.01 * mean_diag
    } else {
        1.0
    };
    for i in 0..cols {
        if h[(i, i)] == 0.0 {
            h[(i, i)] = 1.0;
        }
        h[(i, i)] += damp;
    }
    let hinv = Cholesky::new(h)?.inverse();
    // H⁻¹ = L Lᵀ (lower L), so U = Lᵀ.
    Some(Cholesky::new(hinv)?.l().transpose())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output_error(w: &[f32], q: &[i8], s: &[f64], cols: usize, xs: &[Vec<f32>]) -> f64 {
        xs.iter()
            .map(|x| {
                (0..w.len() / cols)
                    .map(|r| {
                        let d: f64 = (0..cols)
                            .map(|c| {
                                let k = r * cols + c;
                                (f64::from(w[k]) - f64::from(q[k]) * s[r]) * f64::from(x[c])
                            })
                            .sum();
                        d * d
                    })
                    .sum::<f64>()
            })
            .sum()
    }

    /// Round-to-nearest without inputs; with inputs, the same scales and a smaller output
    /// error on them — much smaller where inputs repeat, since a later copy can absorb an
    /// earlier one's rounding error; a column that is always 0 is rounded to nearest.
    #[test]
    fn compensates_rounding_on_the_layer_inputs() {
        let (rows, cols) = (6, 5);
        let w: Vec<f32> = (0..rows * cols)
            .map(|k| ((k * 37 % 23) as f32 - 11.0) * 0.0137)
            .collect();
        let (rtn, s) = quantize_weights(&w, rows, cols, &[]);
        for (k, &q) in rtn.iter().enumerate() {
            assert_eq!(f64::from(q), (f64::from(w[k]) / s[k / cols]).round());
        }
        let sample = |i: usize| {
            let a = ((i * 13 % 17) as f32) / 17.0;
            let b = ((i * 7 % 11) as f32) / 11.0;
            (a, b)
        };
        // Mildly correlated inputs.
        let xs: Vec<Vec<f32>> = (0..200)
            .map(|i| {
                let (a, b) = sample(i);
                vec![a, a + 0.01 * b, b, 0.5 * a + b, 0.0]
            })
            .collect();
        let (g, s2) = quantize_weights(&w, rows, cols, &xs);
        assert_eq!(s, s2, "the same scales");
        let (eg, er) = (
            output_error(&w, &g, &s, cols, &xs),
            output_error(&w, &rtn, &s, cols, &xs),
        );
        assert!(eg < er, "{eg} vs {er}");
        for r in 0..rows {
            let k = r * cols + cols - 1;
            assert_eq!(g[k], rtn[k]);
        }
        // Repeated inputs (a, a, b, b, a).
        let xs: Vec<Vec<f32>> = (0..200)
            .map(|i| {
                let (a, b) = sample(i);
                vec![a, a, b, b, a]
            })
            .collect();
        let (g, _) = quantize_weights(&w, rows, cols, &xs);
        let (eg, er) = (
            output_error(&w, &g, &s, cols, &xs),
            output_error(&w, &rtn, &s, cols, &xs),
        );
        assert!(eg < 0.5 * er, "{eg} vs {er}");
    }
}
