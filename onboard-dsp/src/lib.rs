//! # onboard-dsp — four int8 dot products at two multiply-accumulates per instruction
//!
//! [`dot4`] computes `Σ_i w_r[i]·x[i]` for four weight rows against one int8 activation
//! vector, the inner loop of `onboard`'s int8 layers. On ARM (built for ARMv7E-M: the
//! `thumbv7em-*` targets, Cortex-M4 and M7) it runs the DSP-extension loop CMSIS-NN uses: one
//! 32-bit load brings four int8 values, `SXTB16` (and `SXTB16 …, ROR #8`) sign-extends the
//! even and the odd bytes into two int16 lanes, and `SMLAD` multiplies both lane pairs and adds
//! them to an accumulator — two MACs per instruction, the activation word shared by four rows.
//! Elsewhere, and for the tail of fewer than four columns, it is [`dot4_portable`].
//!
//! **Invariants** (what makes the one `unsafe` block sound and the results exact):
//! - the assembly reads only `x[..body]` and `w[r·stride ..][..body]` for r < 4, with
//!   `body ≤ x.len()` a positive multiple of 4 and `3·stride + x.len() ≤ w.len()` checked
//!   before it runs (else the portable loop does all the work); it writes only its register
//!   operands and the condition flags, and never the stack;
//! - word loads may be unaligned: ARMv7-M performs unaligned `LDR` unless `CCR.UNALIGN_TRP`
//!   is set (reset value: clear) — the same assumption the compiler makes for these targets;
//! - the two kernels agree bit for bit: sums are taken modulo 2³² in both (`SMLAD` wraps and
//!   only sets the sticky Q flag, which nothing reads; the portable loop uses `wrapping_add`),
//!   and integer addition modulo 2³² does not depend on the order of the terms;
//! - the instructions exist on every ARMv7E-M core; `thumbv7m`/`thumbv6m` have no DSP
//!   extension and must not enable `onboard`'s `dsp` feature (the assembler refuses them).
#![no_std]
#![deny(missing_docs)]

/// Rows r = 0, 1, 2, 3 of `w` start at byte `r·stride`; returns `Σ_i w_r[i]·x[i]` over
/// `i < x.len()` for each (weights are int8 stored as bytes), modulo 2³². A row that `w` does
/// not hold in full sums only the weights it holds.
#[inline]
pub fn dot4(w: &[u8], stride: usize, x: &[i8]) -> [i32; 4] {
    #[cfg(target_arch = "arm")]
    {
        arm::dot4(w, stride, x)
    }
    #[cfg(not(target_arch = "arm"))]
    {
        dot4_portable(w, stride, x, 0)
    }
}

/// The reference: one multiply-accumulate per term, over columns `from..x.len()`.
#[inline]
pub fn dot4_portable(w: &[u8], stride: usize, x: &[i8], from: usize) -> [i32; 4] {
    let mut s = [0i32; 4];
    for (r, acc) in s.iter_mut().enumerate() {
        let row = r
            .checked_mul(stride)
            .and_then(|start| start.checked_add(from))
            .and_then(|start| w.get(start..))
            .unwrap_or(&[]);
        // Row r's weight `from + j` meets input `from + j`, as many as both hold.
        for (&wi, &xi) in row.iter().zip(x.get(from..).unwrap_or(&[])) {
            *acc = acc.wrapping_add(i32::from(wi as i8) * i32::from(xi));
        }
    }
    s
}

#[cfg(target_arch = "arm")]
mod arm {
    use core::arch::asm;

    pub(super) fn dot4(w: &[u8], stride: usize, x: &[i8]) -> [i32; 4] {
        let n = x.len();
        let body = n - n % 4;
        let fits = stride
            .checked_mul(3)
            .and_then(|s| s.checked_add(n))
            .is_some_and(|need| need <= w.len());
        if body == 0 || !fits {
            return super::dot4_portable(w, stride, x, 0);
        }
        let (mut a0, mut a1, mut a2, mut a3) = (0i32, 0i32, 0i32, 0i32);
        let mut xp = x.as_ptr();
        let mut w0 = w.as_ptr();
        // SAFETY (of `add`): 2·stride < 3·stride + n ≤ w.len(), inside `w`.
        let mut w2 = unsafe { w0.add(2 * stride) };
        // SAFETY: see the crate invariants. `body ≥ 4` and `body ≤ n ≤ x.len()`: the loop runs
        // body/4 times, each reading the next word of x and of each row (rows 1 and 3 at
        // `stride` past rows 0 and 2); row r's reads end at r·stride + body ≤ 3·stride + n ≤
        // w.len().
        unsafe {
            let xend = xp.add(body);
            asm!(
                "2:",
                "ldr {xo}, [{xp}], #4",
                "sxtb16 {xe}, {xo}",
                "sxtb16 {xo}, {xo}, ror #8",
                "ldr {t}, [{w0}, {s}]",
                "sxtb16 {u}, {t}",
                "smlad {a1}, {u}, {xe}, {a1}",
                "sxtb16 {u}, {t}, ror #8",
                "smlad {a1}, {u}, {xo}, {a1}",
                "ldr {t}, [{w2}, {s}]",
                "sxtb16 {u}, {t}",
                "smlad {a3}, {u}, {xe}, {a3}",
                "sxtb16 {u}, {t}, ror #8",
                "smlad {a3}, {u}, {xo}, {a3}",
                "ldr {t}, [{w2}], #4",
                "sxtb16 {u}, {t}",
                "smlad {a2}, {u}, {xe}, {a2}",
                "sxtb16 {u}, {t}, ror #8",
                "smlad {a2}, {u}, {xo}, {a2}",
                "ldr {t}, [{w0}], #4",
                "sxtb16 {u}, {t}",
                "smlad {a0}, {u}, {xe}, {a0}",
                "sxtb16 {u}, {t}, ror #8",
                "smlad {a0}, {u}, {xo}, {a0}",
                "cmp {xp}, {xend}",
                "bne 2b",
                xp = inout(reg) xp,
                w0 = inout(reg) w0,
                w2 = inout(reg) w2,
                xend = in(reg) xend,
                s = in(reg) stride,
                a0 = inout(reg) a0,
                a1 = inout(reg) a1,
                a2 = inout(reg) a2,
                a3 = inout(reg) a3,
                xe = out(reg) _,
                xo = out(reg) _,
                t = out(reg) _,
                u = out(reg) _,
                options(nostack, readonly),
            );
        }
        let _ = (xp, w0, w2);
        let tail = super::dot4_portable(w, stride, x, body);
        [
            a0.wrapping_add(tail[0]),
            a1.wrapping_add(tail[1]),
            a2.wrapping_add(tail[2]),
            a3.wrapping_add(tail[3]),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn by_hand() {
        // Row r is (r, -r, 2, 127, 9) as int8 bytes, stride 5; x = (1, 2, -3, -128).
        let w: [u8; 20] = core::array::from_fn(|i| {
            let r = (i / 5) as i8;
            [r, r.wrapping_neg(), 2, 127, 9][i % 5] as u8
        });
        let x = [1i8, 2, -3, -128];
        // r·1 − 2r − 6 − 16256 (the fifth weight has no input).
        let want: [i32; 4] = core::array::from_fn(|r| r as i32 - 2 * r as i32 - 6 - 16256);
        assert_eq!(dot4(&w, 5, &x), want);
        assert_eq!(dot4_portable(&w, 5, &x, 0), want);
        // Columns from 2 on only.
        assert_eq!(dot4_portable(&w, 5, &x, 2), [-6 - 16256; 4]);
        // A short slice: row 3 holds only its first two weights.
        let want: [i32; 4] = core::array::from_fn(|r| {
            if r < 3 {
                r as i32 - 2 * r as i32 - 6 - 16256
            } else {
                3 - 6
            }
        });
        assert_eq!(dot4(&w[..17], 5, &x), want);
    }
}
