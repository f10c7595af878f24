//! The matrix–vector kernel of the quantized layers (`crate::blob`): int8 weights against
//! int16 activations, apart from the model format it serves: `acc[o] = Σ_i w[o][i] · x[i]`,
//! sums modulo 2³² (stored, not added, so the accumulators need no clearing between layers;
//! a validated blob keeps every true sum inside i32, so they are exact).
//!
//! [`matvec_i8_reference`] is the portable kernel, the reference every other one is checked
//! against. With the `dsp` feature (ARMv7E-M targets: Cortex-M4/M7) [`matvec_i8`] lays the
//! activations out in lane pairs once (`onboard_dsp::expand`, into an uninitialized buffer)
//! and runs four rows at a time through `onboard_dsp::matvec4` (SXTB16 + SMLAD, two
//! multiply-accumulates per instruction; the `unsafe` stays in that crate). Both give the same
//! bits: integer addition modulo 2³² does not depend on the order of the terms (the firmware
//! check runs the golden vectors with each kernel).

/// The layer kernel the crate is built with (see the module docs).
#[inline]
pub fn matvec_i8(w: &[u8], x: &[i16], acc: &mut [i32]) {
    #[cfg(feature = "dsp")]
    matvec_i8_dsp(w, x, acc);
    #[cfg(not(feature = "dsp"))]
    matvec_i8_reference(w, x, acc);
}

/// [`matvec_i8`] for a layer of `R` rows and `C` columns known at compile time, inlined into
/// its caller so that the kernel is specialized for the shape: the GT-set encoder's small
/// layers run once per GT, and the generic kernel's per-call set-up (laying out the inputs,
/// starting each row group) cost as much as their multiply-accumulates. The same sums
/// (whatever the rows `w`, `x` and `acc` hold beyond the shape is left alone).
#[inline(always)]
pub fn matvec_i8_fixed<const R: usize, const C: usize>(w: &[u8], x: &[i16], acc: &mut [i32]) {
    let (Some(w), Some(x), Some(acc)) = (w.get(..R * C), x.get(..C), acc.get_mut(..R)) else {
        return;
    };
    // Lane words for up to 32 inputs (the encoder's widths), else the general buffer.
    #[cfg(feature = "dsp")]
    if C <= 32 {
        matvec_i8_dsp_body::<16>(w, x, acc);
    } else {
        matvec_i8_dsp_body::<{ 2 * (MAX_OBS / 4) }>(w, x, acc);
    }
    #[cfg(not(feature = "dsp"))]
    matvec_i8_reference(w, x, acc);
}

/// Four rows at a time through the DSP kernel; the rows left over (fewer than four, or all
/// that follow a short weight slice) through the reference, which thus decides every edge case.
#[cfg(any(feature = "dsp", test))]
use crate::config::MAX_OBS;

/// Four rows at a time through the DSP kernel; the rows left over (fewer than four, or all
/// that follow a short weight slice) through the reference, which thus decides every edge case.
/// Not inlined: its 1.6 KiB lane buffer then lives only during the call, not in the frame of
/// the whole pass (the MLP decision's stack 13 088 → 11 448 B, and no slower).
#[cfg(any(feature = "dsp", test))]
#[inline(never)]
fn matvec_i8_dsp(w: &[u8], x: &[i16], acc: &mut [i32]) {
    matvec_i8_dsp_body::<{ 2 * (MAX_OBS / 4) }>(w, x, acc);
}

/// [`matvec_i8_dsp`] with a lane buffer of `N` words (2 per 4 inputs).
#[cfg(any(feature = "dsp", test))]
#[inline(always)]
fn matvec_i8_dsp_body<const N: usize>(w: &[u8], x: &[i16], acc: &mut [i32]) {
    // The activations laid out in lanes once for all the row groups (an input longer than the
    // buffer holds widens its first columns; the rest goes through the kernel's scalar tail).
    // Left uninitialized: `expand` hands out only the words it writes.
    let mut buf = [core::mem::MaybeUninit::uninit(); N];
    let xe = onboard_dsp::expand(x, &mut buf);
    let rows = onboard_dsp::matvec4(w, &xe, acc);
    let (Some(w_rest), Some(acc_rest)) = (
        rows.checked_mul(x.len()).and_then(|b| w.get(b..)),
        acc.get_mut(rows..),
    ) else {
        return;
    };
    matvec_i8_reference(w_rest, x, acc_rest);
}

/// `acc[o] = Σ_i w[o][i] · x[i]` for the rows of `w` (row-major, `x.len()` columns). Rows past
/// `acc.len()` are ignored, accumulators past the rows of `w` keep what they held; no index can
/// go out of bounds.
///
/// Two formulations of the same sums (integer addition modulo 2³² does not depend on the order
/// of the terms): on ARM two rows at a time (`two_rows`: each activation load serves two
/// multiply-accumulates, `ldrsh` + `smlabb` per MAC on Cortex-M4), elsewhere (the host) one
/// row at a time as a plain fold, which the compiler vectorizes: on x86-64 the two-row loop
/// took twice as long per decision, and the fold takes 1.3 instructions per MAC more on
/// Cortex-M4 (`scripts/firmware-check.sh`, portable kernel). The firmware check compares the
/// ARM one, run under QEMU, with digests the host computed with the other.
#[inline]
pub fn matvec_i8_reference(w: &[u8], x: &[i16], acc: &mut [i32]) {
    #[cfg(target_arch = "arm")]
    two_rows(w, x, acc);
    #[cfg(not(target_arch = "arm"))]
    for (d, row) in acc.iter_mut().zip(w.chunks_exact(x.len().max(1))) {
        *d = dot1(row, x);
    }
}

/// [`matvec_i8_reference`] two rows at a time (its ARM formulation; tested against the other on
/// the host).
#[cfg(any(target_arch = "arm", test))]
#[inline]
fn two_rows(w: &[u8], x: &[i16], acc: &mut [i32]) {
    let n = x.len().max(1);
    let mut rows = w.chunks_exact(n);
    let mut accs = acc.chunks_exact_mut(2);
    for a in accs.by_ref() {
        let (r0, r1) = match (rows.next(), rows.next()) {
            (Some(r0), Some(r1)) => (r0, r1),
            // The weights end inside this pair of accumulators: one row, or none, is left.
            (r0, _) => {
                if let (Some(row), Some(d)) = (r0, a.first_mut()) {
                    *d = dot1(row, x);
                }
                return;
            }
        };
        let (mut s0, mut s1) = (0i32, 0i32);
        let (xc, wc0, wc1) = (x.chunks_exact(4), r0.chunks_exact(4), r1.chunks_exact(4));
        let (xt, t0, t1) = (xc.remainder(), wc0.remainder(), wc1.remainder());
        for ((xq, q0), q1) in xc.zip(wc0).zip(wc1) {
            if let (Ok(xq), Ok(q0), Ok(q1)) = (
                <[i16; 4]>::try_from(xq),
                <[u8; 4]>::try_from(q0),
                <[u8; 4]>::try_from(q1),
            ) {
                for k in 0..4 {
                    let xi = i32::from(xq[k]);
                    s0 = s0.wrapping_add(i32::from(q0[k] as i8) * xi);
                    s1 = s1.wrapping_add(i32::from(q1[k] as i8) * xi);
                }
            }
        }
        for ((&xi, &a0), &a1) in xt.iter().zip(t0).zip(t1) {
            let xi = i32::from(xi);
            s0 = s0.wrapping_add(i32::from(a0 as i8) * xi);
            s1 = s1.wrapping_add(i32::from(a1 as i8) * xi);
        }
        for (d, s) in a.iter_mut().zip([s0, s1]) {
            *d = s;
        }
    }
    for (d, row) in accs.into_remainder().iter_mut().zip(rows) {
        *d = dot1(row, x);
    }
}

/// One row against `x`, modulo 2³².
#[inline]
fn dot1(row: &[u8], x: &[i16]) -> i32 {
    x.iter().zip(row).fold(0i32, |s, (&xi, &wi)| {
        s.wrapping_add(i32::from(wi as i8) * i32::from(xi))
    })
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::test_rng::xorshift;
    use std::vec::Vec;

    /// The four-row grouping (with `onboard_dsp`'s portable loop on this host; the firmware
    /// check runs the ARM one) against the reference, on every shape class the layers meet and
    /// on short weight slices: same accumulators bit for bit.
    #[test]
    fn grouped_kernel_is_the_reference() {
        let mut next = xorshift(0x9E37_79B9);
        for &(rows, cols) in &[
            (1, 1),
            (3, 5),
            (4, 4),
            (61, 128),
            (128, 245),
            (128, 128),
            (9, 3),
        ] {
            let w: Vec<u8> = (0..rows * cols).map(|_| next() as u8).collect();
            let x: Vec<i16> = (0..cols).map(|_| next() as i16).collect();
            let bias: Vec<i32> = (0..rows).map(|_| next() as i32).collect();
            for cut in [w.len(), w.len().saturating_sub(cols + 1), w.len() / 2] {
                let (mut want, mut got) = (bias.clone(), bias.clone());
                matvec_i8_reference(&w[..cut], &x, &mut want);
                matvec_i8_dsp(&w[..cut], &x, &mut got);
                assert_eq!(got, want, "{rows}×{cols}, {cut} weight bytes");
            }
        }
    }

    /// The fixed-shape kernel (its small lane buffer) is the reference on the encoder's shapes,
    /// on inputs wider than its buffer, and on short slices (then it leaves `acc` alone).
    #[test]
    fn fixed_shape_kernel_is_the_reference() {
        let mut next = xorshift(0x1234_5679);
        fn both<const R: usize, const C: usize>(w: &[u8], x: &[i16], held: &[i32]) {
            let (mut want, mut got, mut dsp) = (held.to_vec(), held.to_vec(), held.to_vec());
            if w.len() >= R * C && x.len() >= C && held.len() >= R {
                matvec_i8_reference(&w[..R * C], &x[..C], &mut want[..R]);
            }
            matvec_i8_fixed::<R, C>(w, x, &mut got);
            assert_eq!(got, want, "{R}×{C}");
            if let (Some(w), Some(x), Some(a)) = (w.get(..R * C), x.get(..C), dsp.get_mut(..R)) {
                matvec_i8_dsp_body::<16>(w, x, a);
            }
            assert_eq!(dsp, want, "{R}×{C}, 16 lane words");
        }
        for _ in 0..20 {
            let w: Vec<u8> = (0..24 * 40).map(|_| next() as u8).collect();
            let x: Vec<i16> = (0..40).map(|_| next() as i16).collect();
            let held: Vec<i32> = (0..30).map(|_| next() as i32).collect();
            both::<24, 8>(&w, &x, &held);
            both::<16, 24>(&w, &x, &held);
            both::<5, 3>(&w, &x, &held);
            // 40 inputs: more than 16 lane words hold; the rest through the scalar tail.
            both::<20, 40>(&w, &x, &held);
            // Too short a slice: nothing changes.
            both::<24, 8>(&w[..100], &x, &held);
            both::<16, 24>(&w, &x[..10], &held);
        }
    }

    /// The two formulations of the reference give the same accumulators, on every shape
    /// class and on short weight slices (rows ending inside a pair of accumulators).
    #[test]
    fn two_rows_is_the_row_fold() {
        let mut next = xorshift(0x2545_F491);
        for &(rows, cols) in &[(1, 1), (3, 5), (4, 4), (61, 128), (128, 245), (9, 3)] {
            let w: Vec<u8> = (0..rows * cols).map(|_| next() as u8).collect();
            let x: Vec<i16> = (0..cols).map(|_| next() as i16).collect();
            let held: Vec<i32> = (0..rows + 1).map(|_| next() as i32).collect();
            for cut in [w.len(), w.len().saturating_sub(cols + 1), w.len() / 2] {
                let (mut want, mut got) = (held.clone(), held.clone());
                for (d, row) in want.iter_mut().zip(w[..cut].chunks_exact(cols)) {
                    *d = dot1(row, &x);
                }
                two_rows(&w[..cut], &x, &mut got);
                assert_eq!(got, want, "{rows}×{cols}, {cut} weight bytes");
            }
        }
    }

    #[test]
    fn reference_by_hand() {
        // W = [[1, -2], [127, -128], [3, 4]] as bytes, x = (5, -1); acc held (10, 0, -1, 9).
        // Then x = (32767, −32768), the int16 extremes.
        let w = [1u8, (-2i8) as u8, 127, 128, 3, 4];
        let mut acc = [10, 0, -1, 9];
        matvec_i8_reference(&w, &[5, -1], &mut acc);
        // The sums replace what was there; the fourth accumulator has no row and keeps 9 (the
        // third row ends the weights inside the second pair of accumulators).
        assert_eq!(acc, [5 + 2, 635 + 128, 15 - 4, 9]);
        // An odd number of accumulators: the third row alone.
        let mut acc = [0, 0, 4];
        matvec_i8_reference(&w, &[5, -1], &mut acc);
        assert_eq!(acc, [7, 763, 11]);
        matvec_i8_reference(&w, &[32767, -32768], &mut acc);
        assert_eq!(
            acc,
            [
                32767 + 65536,
                127 * 32767 + 128 * 32768,
                3 * 32767 - 4 * 32768
            ]
        );
    }
}
