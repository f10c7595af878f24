//! The three matrix products of a dense layer's forward and backward pass, on row-major slices.
//!
//! Every product goes to the `gemm` crate (the one candle's CPU backend uses; packed SIMD
//! kernels chosen at run time, AVX2/FMA on x86-64) on strided views of our own buffers: no
//! copy, no allocation. On this update's shapes (256 rows, 41–246 columns) it ran 70–89
//! GFLOP/s on one core against 57–77 for `matrixmultiply`. Its entry point is `unsafe` (raw
//! pointers and strides); `product` is the one place that calls it, after checking every
//! extent against the slices, so the rest of the crate stays safe. A layer's weights are
//! row-major `[out][in]` as everywhere in the project; a batch of activations is row-major
//! `[rows][features]`.

/// A matrix inside a slice: rows × cols with row stride `rs` and column stride `cs`.
#[derive(Clone, Copy)]
struct Strided {
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl Strided {
    /// Row-major `rows × cols`.
    fn rows(rows: usize, cols: usize) -> Self {
        Strided {
            rows,
            cols,
            rs: cols,
            cs: 1,
        }
    }
    /// The transpose of a row-major `cols × rows` matrix.
    fn transposed(rows: usize, cols: usize) -> Self {
        Strided {
            rows,
            cols,
            rs: 1,
            cs: rows,
        }
    }
    /// The number of elements from its first to one past its last.
    fn extent(&self) -> usize {
        if self.rows == 0 || self.cols == 0 {
            0
        } else {
            (self.rows - 1) * self.rs + (self.cols - 1) * self.cs + 1
        }
    }
}

/// `c ← c·[accumulate] + a·b` for `a` m × k, `b` k × n, `c` m × n.
///
/// # Panics
/// If the shapes disagree or a slice is shorter than its matrix's extent (a bug in the
/// caller; the update's buffers are sized from the same layout).
fn product(
    c: &mut [f32],
    cm: Strided,
    a: &[f32],
    am: Strided,
    b: &[f32],
    bm: Strided,
    accumulate: bool,
) {
    let (m, k, n) = (am.rows, am.cols, bm.cols);
    assert!(bm.rows == k && cm.rows == m && cm.cols == n, "gemm: shapes");
    assert!(
        a.len() >= am.extent() && b.len() >= bm.extent() && c.len() >= cm.extent(),
        "gemm: extents"
    );
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..cm.extent()].fill(0.0);
        }
        return;
    }
    // SAFETY: the asserts above put every element the product reads of `a` and `b` and
    // writes of `c` (offsets up to (rows − 1)·rs + (cols − 1)·cs, strides positive) inside
    // their slices; `c` is borrowed mutably, so it aliases neither input; `Parallelism::None`
    // keeps the call on this thread.
    #[allow(unsafe_code)]
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            cm.cs as isize,
            cm.rs as isize,
            accumulate,
            a.as_ptr(),
            am.cs as isize,
            am.rs as isize,
            b.as_ptr(),
            bm.cs as isize,
            bm.rs as isize,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// `y[rows × out] = x[rows × in] · wᵀ + b` (w row-major `[out × in]`): the forward pass.
pub fn forward(x: &[f32], w: &[f32], b: &[f32], y: &mut [f32], rows: usize) {
    let (out, inp) = (b.len(), w.len() / b.len().max(1));
    let y = &mut y[..rows * out];
    for r in y.chunks_exact_mut(out) {
        r.copy_from_slice(b);
    }
    product(
        y,
        Strided::rows(rows, out),
        x,
        Strided::rows(rows, inp),
        w,
        Strided::transposed(inp, out),
        true,
    );
}

/// `dx[rows × in] = dy[rows × out] · w` (w row-major `[out × in]`): the input gradient.
pub fn input_grad(dy: &[f32], w: &[f32], dx: &mut [f32], rows: usize, out: usize) {
    let inp = w.len() / out.max(1);
    product(
        dx,
        Strided::rows(rows, inp),
        dy,
        Strided::rows(rows, out),
        w,
        Strided::rows(out, inp),
        false,
    );
}

/// `dw[out × in] += dyᵀ · x` and `db[out] += Σ_rows dy`: the weight and bias gradients
/// (accumulated, so that a shared actor sums its agents' terms).
pub fn weight_grad(dy: &[f32], x: &[f32], dw: &mut [f32], db: &mut [f32], rows: usize) {
    let out = db.len();
    weight_grad_only(dy, x, dw, rows, out);
    for r in dy[..rows * out].chunks_exact(out) {
        for (d, g) in db.iter_mut().zip(r) {
            *d += g;
        }
    }
}

/// Σ a_k b_k with eight partial sums (a vectorizable order; a float sum in one chain is not).
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// `dw[out × in] += dyᵀ · x` without a bias (the LSTM's recurrent weights).
pub fn weight_grad_only(dy: &[f32], x: &[f32], dw: &mut [f32], rows: usize, out: usize) {
    let inp = dw.len() / out.max(1);
    product(
        dw,
        Strided::rows(out, inp),
        dy,
        Strided::transposed(out, rows),
        x,
        Strided::rows(rows, inp),
        true,
    );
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
        *g = if a >= 0.0 { *g } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Small enough to check by hand; values are small dyadic numbers, so every sum is exact in
    // any order and the products must equal their definitions bit for bit.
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
    #[should_panic(expected = "gemm: extents")]
    fn a_short_slice_is_refused_before_the_kernel_runs() {
        let (x, w, b) = (vec![1.0f32; 10], vec![1.0f32; 12], vec![0.0f32; 3]);
        let mut y = vec![0.0f32; 9];
        forward(&x, &w, &b, &mut y, 3); // 3 rows of 4 inputs need 12 entries of x.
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
