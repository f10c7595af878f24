//! The three matrix products of a dense layer's forward and backward pass, on row-major slices.
//!
//! Every product goes through nalgebra's `gemm` on strided views of our own buffers, which hands
//! matrices of these sizes to the `matrixmultiply` crate's packed, SIMD kernels (runtime-chosen
//! AVX2/FMA on x86-64): no copy, no allocation, no `unsafe` here. A layer's weights are
//! row-major `[out][in]` as everywhere in the project; a batch of activations is row-major
//! `[rows][features]`.

use nalgebra::{DMatrixView, DMatrixViewMut};

/// `y[rows × out] = x[rows × in] · wᵀ + b` (w row-major `[out × in]`): the forward pass.
pub fn forward(x: &[f32], w: &[f32], b: &[f32], y: &mut [f32], rows: usize) {
    let (out, inp) = (b.len(), w.len() / b.len().max(1));
    let y = &mut y[..rows * out];
    for r in y.chunks_exact_mut(out) {
        r.copy_from_slice(b);
    }
    let xv = DMatrixView::from_slice_with_strides(&x[..rows * inp], rows, inp, inp, 1);
    let wt = DMatrixView::from_slice_with_strides(w, inp, out, 1, inp);
    let mut yv = DMatrixViewMut::from_slice_with_strides_mut(y, rows, out, out, 1);
    yv.gemm(1.0, &xv, &wt, 1.0);
}

/// `dx[rows × in] = dy[rows × out] · w` (w row-major `[out × in]`): the input gradient.
pub fn input_grad(dy: &[f32], w: &[f32], dx: &mut [f32], rows: usize, out: usize) {
    let inp = w.len() / out.max(1);
    let dyv = DMatrixView::from_slice_with_strides(&dy[..rows * out], rows, out, out, 1);
    let wv = DMatrixView::from_slice_with_strides(w, out, inp, inp, 1);
    let mut dxv = DMatrixViewMut::from_slice_with_strides_mut(&mut dx[..rows * inp], rows, inp, inp, 1);
    dxv.gemm(1.0, &dyv, &wv, 0.0);
}

/// `dw[out × in] += dyᵀ · x` and `db[out] += Σ_rows dy`: the weight and bias gradients
/// (accumulated, so that a shared actor sums its agents' terms).
pub fn weight_grad(dy: &[f32], x: &[f32], dw: &mut [f32], db: &mut [f32], rows: usize) {
    let (out, inp) = (db.len(), dw.len() / db.len().max(1));
    let dyt = DMatrixView::from_slice_with_strides(&dy[..rows * out], out, rows, 1, out);
    let xv = DMatrixView::from_slice_with_strides(&x[..rows * inp], rows, inp, inp, 1);
    let mut dwv = DMatrixViewMut::from_slice_with_strides_mut(dw, out, inp, inp, 1);
    dwv.gemm(1.0, &dyt, &xv, 1.0);
    for r in dy[..rows * out].chunks_exact(out) {
        for (d, g) in db.iter_mut().zip(r) {
            *d += g;
        }
    }
}

/// ReLU in place, keeping the pre-activation: `h = max(a, 0)`.
pub fn relu(a: &[f32], h: &mut [f32]) {
    for (h, &a) in h.iter_mut().zip(a) {
        *h = a.max(0.0);
    }
}

/// The gradient through a ReLU, in place: `g ← g · [a ≥ 0]` (candle's convention at 0, so
/// that the autodiff reference and this path agree exactly there).
pub fn relu_grad(a: &[f32], g: &mut [f32]) {
    for (g, &a) in g.iter_mut().zip(a) {
        if !(a >= 0.0) {
            *g = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Small enough to check by hand, large enough (> 5 in every dimension) that nalgebra hands
    // the products to matrixmultiply, the path the update takes.
    fn naive(x: &[f32], w: &[f32], rows: usize, inp: usize, out: usize) -> Vec<f32> {
        let mut y = vec![0.0; rows * out];
        for r in 0..rows {
            for o in 0..out {
                y[r * out + o] = (0..inp).map(|k| x[r * inp + k] * w[o * inp + k]).sum();
            }
        }
        y
    }

    fn seq(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 7 % 13) as f32 - 6.0) * s).collect()
    }

    #[test]
    fn the_three_products_match_their_definitions() {
        let (rows, inp, out) = (9, 7, 8);
        let x = seq(rows * inp, 0.5);
        let w = seq(out * inp, 0.25);
        let b = seq(out, 1.0);
        let mut y = vec![0.0; rows * out];
        forward(&x, &w, &b, &mut y, rows);
        let want = naive(&x, &w, rows, inp, out);
        for r in 0..rows {
            for o in 0..out {
                assert_eq!(y[r * out + o], want[r * out + o] + b[o]);
            }
        }
        // dx = dy · w is x·wᵀ with w transposed: [rows × out] · [out × inp].
        let dy = seq(rows * out, 0.125);
        let mut dx = vec![1.0; rows * inp];
        input_grad(&dy, &w, &mut dx, rows, out);
        let mut wt = vec![0.0; inp * out];
        for o in 0..out {
            for k in 0..inp {
                wt[k * out + o] = w[o * inp + k];
            }
        }
        assert_eq!(dx, naive(&dy, &wt, rows, out, inp));
        // dw += dyᵀ x, db += Σ dy, on top of what was there.
        let mut dw = vec![1.0; out * inp];
        let mut db = vec![2.0; out];
        weight_grad(&dy, &x, &mut dw, &mut db, rows);
        for o in 0..out {
            for k in 0..inp {
                let s: f32 = (0..rows).map(|r| dy[r * out + o] * x[r * inp + k]).sum();
                assert_eq!(dw[o * inp + k], 1.0 + s);
            }
            let s: f32 = (0..rows).map(|r| dy[r * out + o]).sum();
            assert_eq!(db[o], 2.0 + s);
        }
    }

    #[test]
    fn relu_gradient_passes_at_zero_as_candle_does() {
        let a = [-1.0, 0.0, 2.0, f32::NAN];
        let mut h = [9.0; 4];
        relu(&a, &mut h);
        assert_eq!(&h[..3], &[0.0, 0.0, 2.0]);
        let mut g = [1.0; 4];
        relu_grad(&a, &mut g);
        assert_eq!(g, [0.0, 1.0, 1.0, 0.0]);
    }
}
