//! # onboard-dsp — four int8 × int16 dot products at two multiply-accumulates per instruction
//!
//! [`matvec4`] computes `acc[r] = Σ_i w_r[i]·x[i]` four int8 weight rows at a time against one
//! int16 activation vector, the inner loop of `onboard`'s quantized layers. The activations are
//! first laid out once per layer by [`expand`] in int16 lane pairs in the order the DSP loop
//! consumes them ([`Expanded`], the order of CMSIS-NN's reordered weights, applied to the
//! activations): for each group of four inputs `(x0, x1, x2, x3)`, the words
//! `(x0 | x2 << 16)` and `(x1 | x3 << 16)`. On ARM (built for ARMv7E-M: the `thumbv7em-*`
//! targets, Cortex-M4 and M7) [`matvec4`] then runs the DSP-extension loop: one `LDRD` brings
//! four activations in their lanes, and per row one 32-bit load brings four int8 weights,
//! `SXTB16` (and `SXTB16 …, ROR #8`) sign-extends their even and odd bytes into the matching
//! int16 lanes, and two `SMLAD`s multiply both lane pairs and add them to the row's
//! accumulator — two MACs per instruction, the activation words shared by four rows, eight
//! columns per loop turn. Elsewhere the same lanes are multiplied in portable code; the
//! columns past the last group of four always are.
//!
//! **Invariants** (what makes the five `unsafe` blocks sound and the results exact):
//! - [`expand`] hands out only the prefix of its (possibly uninitialized) buffer that it wrote;
//! - the assembly reads only the lane words `[..2·groups]` and, of a chunk of exactly 4n
//!   weight bytes, `[r·n ..][..4·groups]` for r < 4, where `1 ≤ groups`, `2·groups` ≤ the
//!   lane words and `4·groups ≤ n` hold by construction ([`Expanded::groups`],
//!   `chunks_exact`); [`dot4_lanes_fixed`]'s reads the same ranges with n = STRIDE and
//!   groups = GROUPS, after checking those bounds on the slices it is given; both write only
//!   their register operands and the condition flags, never memory;
//! - word loads may be unaligned: ARMv7-M performs unaligned `LDR` unless `CCR.UNALIGN_TRP`
//!   is set (reset value: clear) — the same assumption the compiler makes for these targets;
//!   `LDRD` needs word alignment, which `[u32]` guarantees;
//! - the kernels agree bit for bit with the scalar reference `Σ w·x` (`dot4_reference`): sums
//!   are taken modulo 2³² everywhere (`SMLAD` wraps and only sets the sticky Q flag, which
//!   nothing reads; the portable code uses `wrapping_add`), and integer addition modulo 2³² does
//!   not depend on the order of the terms; the lanes hold the int16 activations exactly, and
//!   `SMLAD`'s 16 × 16-bit products of them with the sign-extended int8 weights are exact;
//! - the instructions exist on every ARMv7E-M core; `thumbv7m`/`thumbv6m` have no DSP
//!   extension and must not enable `onboard`'s `dsp` feature (the assembler refuses them).
#![no_std]
#![deny(missing_docs)]

use core::mem::MaybeUninit;

/// Activations laid out by [`expand`]: for group g of four inputs, `words[2g]` holds inputs
/// 4g and 4g+2 as int16 lanes (low, high), `words[2g+1]` inputs 4g+1 and 4g+3.
#[derive(Debug)]
pub struct Expanded<'a> {
    words: &'a [u32],
    x: &'a [i16],
}

impl<'a> Expanded<'a> {
    /// Complete groups of four inputs held in lanes.
    #[inline]
    pub fn groups(&self) -> usize {
        (self.words.len() / 2).min(self.x.len() / 4)
    }
}

/// One int16 lane pair (`lo` in bits 0–15, `hi` in bits 16–31): with `lo` = input 4g + j and
/// `hi` = input 4g + j + 2 (j = 0, 1), word 2g + j of [`expand`]'s layout, for a caller that
/// produces activations four at a time and lays them out as it goes ([`dot4_lanes_fixed`]).
#[inline(always)]
pub fn lanes(lo: i16, hi: i16) -> u32 {
    u32::from(lo as u16) | (u32::from(hi as u16) << 16)
}

/// Lays every complete group of four of `x` out in lane pairs into `buf` (as many groups as `buf` holds
/// pairs of words for) and returns them with `x`, ready for [`matvec4`].
///
/// `buf` may be uninitialized: only the words written here are read, so a buffer sized for the
/// largest layer costs nothing to set up (clearing it cost more than the layout on
/// Cortex-M4).
#[inline]
pub fn expand<'a>(x: &'a [i16], buf: &'a mut [MaybeUninit<u32>]) -> Expanded<'a> {
    let mut used = 0;
    for (pair, q) in buf.chunks_exact_mut(2).zip(x.chunks_exact(4)) {
        if let ([e, o], [x0, x1, x2, x3]) = (pair, q) {
            e.write(lanes(*x0, *x2));
            o.write(lanes(*x1, *x3));
            used += 2;
        }
    }
    // SAFETY: the loop wrote `buf[..used]` pair by pair from the start (`used` ≤ buf.len()), so
    // that prefix is initialized; `MaybeUninit<u32>` has the layout of `u32`; the slice
    // borrows `buf` for 'a, which this function holds exclusively.
    let words = unsafe { core::slice::from_raw_parts(buf.as_ptr().cast::<u32>(), used) };
    Expanded { words, x }
}

/// `acc[r] = Σ_i w[r·n + i]·x[i]` (sums modulo 2³²) for the rows of `w` (row-major int8
/// stored as bytes, n columns: the length of the activations `xe` was made from) in complete
/// groups of four that `w` and `acc` both hold; returns the number of rows done, a multiple of 4 (the caller does the rest).
#[inline]
pub fn matvec4(w: &[u8], xe: &Expanded<'_>, acc: &mut [i32]) -> usize {
    let x = xe.x;
    let n = x.len();
    let groups = xe.groups();
    if n == 0 {
        return 0;
    }
    // 4n cannot wrap for a real slice, but a caller the compiler cannot see through must not
    // make `chunks_exact(0)` reachable (its panic would survive the link).
    let Some(stride4) = n.checked_mul(4) else {
        return 0;
    };
    let mut done = 0;
    for (rows, a) in w.chunks_exact(stride4).zip(acc.chunks_exact_mut(4)) {
        if let [a0, a1, a2, a3] = a {
            // Each chunk is exactly 4n bytes: row r's reads end at r·n + 4·groups ≤ 4n.
            let mut s = [0; 4];
            if groups > 0 {
                s = lanes_dot4(rows, n, xe.words, groups, s);
            }
            // The columns past the last group of four (fewer than four), row by row.
            if groups * 4 < n {
                s = dot4_add(rows, n, x, 4 * groups, s);
            }
            [*a0, *a1, *a2, *a3] = s;
            done += 4;
        }
    }
    done
}

/// `init[r] + Σ_{i < 4·GROUPS} w[r·STRIDE + i]·x[i]` (modulo 2³²) for the four rows r < 4 of
/// `w` (row r at `r·STRIDE`), where `words[..2·GROUPS]` hold the inputs in [`expand`]'s layout
/// (built with [`lanes`]): one row group of [`matvec4`] for a shape known at compile time,
/// for a caller whose layer is small and runs many times (the GT-set network's per-GT
/// encoder), which keeps its activations in lanes and starts the sums from the biases. On ARM
/// the loop is unrolled and the rows' offsets are immediates, so the kernel holds 10 registers
/// and leaves the caller's loop its own (around [`matvec4`]'s loop, with 13 registers taken,
/// the encoder spilled more instructions than it multiplied).
///
/// `None` unless 1 ≤ GROUPS, 4·GROUPS ≤ STRIDE, 3·STRIDE < 4096 (an immediate offset),
/// `2·GROUPS ≤ words.len()` and `3·STRIDE + 4·GROUPS ≤ w.len()` (the bounds the loop reads
/// within).
#[inline(always)]
pub fn dot4_lanes_fixed<const STRIDE: usize, const GROUPS: usize>(
    w: &[u8],
    words: &[u32],
    init: [i32; 4],
) -> Option<[i32; 4]> {
    let span = GROUPS.checked_mul(4)?;
    let rows3 = STRIDE.checked_mul(3)?;
    let fits = GROUPS >= 1
        && span <= STRIDE
        && rows3 < 4096
        && GROUPS.checked_mul(2)? <= words.len()
        && rows3.checked_add(span)? <= w.len();
    fits.then(|| lanes_dot4_fixed::<STRIDE, GROUPS>(w, words, init))
}

/// [`dot4_lanes_fixed`] past its checks (portable: the general loop).
#[cfg(not(target_arch = "arm"))]
#[inline(always)]
fn lanes_dot4_fixed<const STRIDE: usize, const GROUPS: usize>(
    w: &[u8],
    words: &[u32],
    init: [i32; 4],
) -> [i32; 4] {
    lanes_dot4(w, STRIDE, words, GROUPS, init)
}

/// [`dot4_lanes_fixed`] past its checks (ARM: `GROUPS` half-turns unrolled, immediate row
/// offsets).
#[cfg(target_arch = "arm")]
#[inline(always)]
fn lanes_dot4_fixed<const STRIDE: usize, const GROUPS: usize>(
    w: &[u8],
    words: &[u32],
    init: [i32; 4],
) -> [i32; 4] {
    use core::arch::asm;
    let [mut a0, mut a1, mut a2, mut a3] = init;
    // SAFETY: see the crate invariants; the caller checked 1 ≤ GROUPS, 4·GROUPS ≤ STRIDE,
    // 2·GROUPS ≤ words.len() and 3·STRIDE + 4·GROUPS ≤ w.len(). Half-turn g (g < GROUPS)
    // reads lane words 2g and 2g + 1 (LDRD, word-aligned as `[u32]` is) and word g of each
    // row: bytes r·STRIDE + 4g .. + 4 for r < 4, the last ending at 3·STRIDE + 4·GROUPS.
    unsafe {
        asm!(
            ".rept {groups}",
            "ldrd {xe}, {xo}, [{xp}], #8",
            "ldr {t}, [{w0}, #{s1}]",
            "sxtb16 {u}, {t}",
            "smlad {a1}, {u}, {xe}, {a1}",
            "sxtb16 {u}, {t}, ror #8",
            "smlad {a1}, {u}, {xo}, {a1}",
            "ldr {t}, [{w0}, #{s2}]",
            "sxtb16 {u}, {t}",
            "smlad {a2}, {u}, {xe}, {a2}",
            "sxtb16 {u}, {t}, ror #8",
            "smlad {a2}, {u}, {xo}, {a2}",
            "ldr {t}, [{w0}, #{s3}]",
            "sxtb16 {u}, {t}",
            "smlad {a3}, {u}, {xe}, {a3}",
            "sxtb16 {u}, {t}, ror #8",
            "smlad {a3}, {u}, {xo}, {a3}",
            "ldr {t}, [{w0}], #4",
            "sxtb16 {u}, {t}",
            "smlad {a0}, {u}, {xe}, {a0}",
            "sxtb16 {u}, {t}, ror #8",
            "smlad {a0}, {u}, {xo}, {a0}",
            ".endr",
            groups = const GROUPS,
            s1 = const STRIDE,
            s2 = const 2 * STRIDE,
            s3 = const 3 * STRIDE,
            xp = inout(reg) words.as_ptr() => _,
            w0 = inout(reg) w.as_ptr() => _,
            a0 = inout(reg) a0,
            a1 = inout(reg) a1,
            a2 = inout(reg) a2,
            a3 = inout(reg) a3,
            xe = out(reg) _,
            xo = out(reg) _,
            t = out(reg) _,
            u = out(reg) _,
            options(nostack, readonly, pure),
        );
    }
    [a0, a1, a2, a3]
}

/// The scalar reference: one multiply-accumulate per term, over columns `from..` of the first
/// four rows of `w` that it holds completely (row r is `w[r·stride..][..stride]`), against
/// `x[from..]`.
#[inline]
pub fn dot4_reference(w: &[u8], stride: usize, x: &[i16], from: usize) -> [i32; 4] {
    dot4_add(w, stride, x, from, [0; 4])
}

/// `init` plus [`dot4_reference`]'s sums, added in place (how [`matvec4`] does its columns
/// past the last group of four).
#[inline]
fn dot4_add(w: &[u8], stride: usize, x: &[i16], from: usize, init: [i32; 4]) -> [i32; 4] {
    let mut s = init;
    let xt = x.get(from..).unwrap_or(&[]);
    for (acc, row) in s.iter_mut().zip(w.chunks_exact(stride.max(1))) {
        // Row r's weight `from + j` meets input `from + j`, as many as both hold.
        for (&wi, &xi) in row.get(from..).unwrap_or(&[]).iter().zip(xt) {
            *acc = acc.wrapping_add(i32::from(wi as i8) * i32::from(xi));
        }
    }
    s
}

/// `init` plus the first `4·groups` columns of the four rows (row r at `r·stride`) against the
/// lane pairs; the caller guarantees the bounds of the invariants (`1 ≤ groups`,
/// `2·groups ≤ words.len()`, `3·stride + 4·groups ≤ w.len()`).
#[cfg(not(target_arch = "arm"))]
#[inline(always)]
fn lanes_dot4(w: &[u8], stride: usize, words: &[u32], groups: usize, init: [i32; 4]) -> [i32; 4] {
    let lo = |v: u32| i32::from(v as u16 as i16);
    let hi = |v: u32| i32::from((v >> 16) as u16 as i16);
    core::array::from_fn(|r| {
        let row = w.get(r * stride..).unwrap_or(&[]);
        let mut acc = init[r];
        for (q, pair) in row.chunks_exact(4).zip(words.chunks_exact(2)).take(groups) {
            if let ([w0, w1, w2, w3], [e, o]) = (q, pair) {
                // SMLAD semantics: both lane products added to the accumulator, modulo 2³².
                for (wa, wb, v) in [(w0, w2, *e), (w1, w3, *o)] {
                    acc = acc
                        .wrapping_add(i32::from(*wa as i8) * lo(v))
                        .wrapping_add(i32::from(*wb as i8) * hi(v));
                }
            }
        }
        acc
    })
}

/// One half-turn of the DSP loop: four activations (LDRD of two lane words) against the next
/// word of each of the four rows, two SMLAD per row. The loop runs it twice per turn.
#[cfg(target_arch = "arm")]
macro_rules! half_turn {
    () => {
        concat!(
            "ldrd {xe}, {xo}, [{xp}], #8\n",
            "ldr {t}, [{w0}, {s}]\n",
            "sxtb16 {u}, {t}\n",
            "smlad {a1}, {u}, {xe}, {a1}\n",
            "sxtb16 {u}, {t}, ror #8\n",
            "smlad {a1}, {u}, {xo}, {a1}\n",
            "ldr {t}, [{w2}, {s}]\n",
            "sxtb16 {u}, {t}\n",
            "smlad {a3}, {u}, {xe}, {a3}\n",
            "sxtb16 {u}, {t}, ror #8\n",
            "smlad {a3}, {u}, {xo}, {a3}\n",
            "ldr {t}, [{w2}], #4\n",
            "sxtb16 {u}, {t}\n",
            "smlad {a2}, {u}, {xe}, {a2}\n",
            "sxtb16 {u}, {t}, ror #8\n",
            "smlad {a2}, {u}, {xo}, {a2}\n",
            "ldr {t}, [{w0}], #4\n",
            "sxtb16 {u}, {t}\n",
            "smlad {a0}, {u}, {xe}, {a0}\n",
            "sxtb16 {u}, {t}, ror #8\n",
            "smlad {a0}, {u}, {xo}, {a0}\n",
        )
    };
}
#[cfg(target_arch = "arm")]
#[inline(always)]
fn lanes_dot4(w: &[u8], stride: usize, words: &[u32], groups: usize, init: [i32; 4]) -> [i32; 4] {
    use core::arch::asm;
    let [mut a0, mut a1, mut a2, mut a3] = init;
    let mut xp = words.as_ptr();
    let mut w0 = w.as_ptr();
    // SAFETY (of both `add`s): 2·stride < 3·stride + 4·groups ≤ w.len(), inside `w`;
    // 2·groups ≤ words.len(), one past the end at most.
    let mut w2 = unsafe { w0.add(2 * stride) };
    let xend = unsafe { xp.add(2 * groups) };
    // An odd number of groups enters the two-group loop at its second half (`t` brings the
    // flag in, then serves as the weight word).
    let odd = (groups & 1) as u32;
    // SAFETY: see the crate invariants. Each half-turn reads the next two words of `words`
    // (LDRD, word-aligned as `[u32]` is) and the next word of each row (rows 1 and 3 at
    // `stride` past rows 0 and 2), `groups` half-turns in all: row r's reads end at
    // r·stride + 4·groups ≤ w.len(), the lane reads at 2·groups ≤ words.len().
    unsafe {
        asm!(
            "cmp {t}, #0",
            "bne 3f",
            "2:",
            half_turn!(),
            "3:",
            half_turn!(),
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
            t = inout(reg) odd => _,
            u = out(reg) _,
            options(nostack, readonly),
        );
    }
    let _ = (xp, w0, w2);
    [a0, a1, a2, a3]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn by_hand() {
        // Rows r = 0..4 are (r, −r, 2, 127, 9) as int8 bytes (n = 5), a fifth row (1, 1, 1,
        // 1, 1) is left to the caller; x = (1, 2, −3, −32768, 4); acc holds 10·r before.
        let mut w = [0u8; 25];
        for (i, b) in w.iter_mut().enumerate() {
            let r = (i / 5) as i8;
            *b = if r == 4 {
                1
            } else {
                [r, r.wrapping_neg(), 2, 127, 9][i % 5] as u8
            };
        }
        let x = [1i16, 2, -3, -32768, 4];
        let mut buf = [MaybeUninit::uninit(); 4];
        let xe = expand(&x, &mut buf);
        assert_eq!(xe.groups(), 1);
        // Lanes: (x0, x2) = (1, −3), (x1, x3) = (2, −32768); the buffer's second pair unused.
        assert_eq!(xe.words, [0xFFFD_0001, 0x8000_0002]);
        let mut acc = [0, 10, 20, 30, 40];
        assert_eq!(matvec4(&w, &xe, &mut acc), 4);
        // r − 2r − 6 − 127·32768 + 36 (what acc held is overwritten); the fifth untouched.
        let want: [i32; 5] = core::array::from_fn(|r| {
            if r < 4 {
                -(r as i32) - 6 - 127 * 32768 + 36
            } else {
                40
            }
        });
        assert_eq!(acc, want);
        assert_eq!(dot4_reference(&w, 5, &x, 2), [-6 - 127 * 32768 + 36; 4]);
        // Too few accumulators or weights for a group: nothing done.
        let xe = expand(&x, &mut buf);
        assert_eq!(matvec4(&w[..19], &xe, &mut acc), 0);
        assert_eq!(matvec4(&w, &xe, &mut acc[..3]), 0);
    }

    /// One row group from lanes built by hand, with the sums starting at `init`; every bound
    /// the loop relies on refused.
    #[test]
    fn dot4_lanes_fixed_by_hand() {
        // Four rows of 8 weights (stride 10: two spare bytes per row), x = 1..=8.
        let w: [u8; 40] = core::array::from_fn(|i| ((i % 10) as i8 - (i / 10) as i8) as u8);
        let x: [i16; 8] = core::array::from_fn(|i| i as i16 + 1);
        let words = [
            lanes(x[0], x[2]),
            lanes(x[1], x[3]),
            lanes(x[4], x[6]),
            lanes(x[5], x[7]),
        ];
        assert_eq!(words[0], 0x0003_0001);
        let init = [100, -5, 0, i32::MAX];
        let got = dot4_lanes_fixed::<10, 2>(&w, &words, init).unwrap();
        for r in 0..4 {
            // Row r is (j − r) for j = 0..8: Σ (j − r)(j + 1).
            let want = (0..8).map(|j| (j - r as i32) * (j + 1)).sum::<i32>();
            assert_eq!(got[r], init[r].wrapping_add(want), "row {r}");
        }
        // One group: row 1's first four weights (−1, 0, 1, 2) against (1, 2, 3, 4).
        assert_eq!(
            dot4_lanes_fixed::<10, 1>(&w, &words, init).map(|s| s[1]),
            Some(-5 + (-1 + 3 + 2 * 4))
        );
        // The exact bound passes (the last row's 8 bytes end at 3·10 + 8 = 38), one less not.
        assert_eq!(dot4_lanes_fixed::<10, 2>(&w[..38], &words, init), Some(got));
        assert_eq!(
            dot4_lanes_fixed::<10, 2>(&w[..37], &words, init),
            None,
            "last row short"
        );
        assert_eq!(
            dot4_lanes_fixed::<7, 2>(&w, &words, init),
            None,
            "stride below 8"
        );
        assert_eq!(
            dot4_lanes_fixed::<10, 2>(&w, &words[..3], init),
            None,
            "lanes short"
        );
        assert_eq!(
            dot4_lanes_fixed::<10, 0>(&w, &words, init),
            None,
            "no group"
        );
        assert_eq!(
            dot4_lanes_fixed::<2000, 2>(&[0; 6100], &words, init),
            None,
            "offset"
        );
    }

    /// Every group-count parity and tail length against the scalar sums, with a lane buffer
    /// too short for all the groups too (the rest then goes through the reference).
    #[test]
    fn lanes_agree_with_the_reference() {
        let mut state = 0x2545_F491u32;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state
        };
        for n in [1usize, 3, 4, 5, 8, 11, 12, 16, 31, 245] {
            let mut w = [0u8; 9 * 245];
            w.iter_mut().for_each(|b| *b = next() as u8);
            let mut x = [0i16; 245];
            x.iter_mut().for_each(|v| *v = next() as i16);
            let (w, x) = (&w[..9 * n], &x[..n]);
            for words in [2 * (n / 4), 2, 0] {
                let mut buf = [MaybeUninit::uninit(); 124];
                let xe = expand(x, &mut buf[..words]);
                let mut acc = [7i32; 9];
                assert_eq!(matvec4(w, &xe, &mut acc), 8);
                for r in 0..9 {
                    let want = if r < 8 {
                        x.iter().zip(&w[r * n..]).fold(0i32, |s, (&xi, &wi)| {
                            s.wrapping_add(i32::from(xi) * i32::from(wi as i8))
                        })
                    } else {
                        7
                    };
                    assert_eq!(acc[r], want, "n {n}, {words} words, row {r}");
                }
            }
        }
    }
}
