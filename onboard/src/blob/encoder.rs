//! The GT-set network's per-GT encoder (blob format 4, `set.rs`): two requantized ReLU layers,
//! x_k (8 inputs) → h_k (H₁) → e_k (E), run once per GT and so the part of the set network's
//! cost that grows with K.
//!
//! Each layer's constants (bias, Q31 multiplier, shift) are read out of the blob's bytes into
//! aligned words once per decision ([`EncoderLayer::of`]): reading them per GT cost more than
//! the multiply-accumulates. Channels with a right shift e ≥ 2 (every encoder channel of the
//! trained models) take [`ReluRequant`]'s one-product form, the others [`requantize_relu`].
//!
//! Two formulations of the same integers:
//! - **per layer** ([`EncoderLayer::apply`]): the layer kernel (`crate::kernel`), then the
//!   requantization of its accumulators; every shape, every shift;
//! - **fused** ([`Encoder::run`] with the `dsp` feature, when H₁ is 8, 16, 24 or 32, E a
//!   multiple of 4 and every channel takes the one-product form): four output channels at a
//!   time through `onboard_dsp::dot4_lanes_fixed`, their sums started at the biases and requantized from
//!   registers, and h_k laid out in int16 lane pairs as it is produced, so that the second
//!   layer reads its inputs without a layout pass, a call or per-row-group set-up (on
//!   Cortex-M4 these cost as much as the encoder's multiply-accumulates: 2 535 instructions
//!   per GT before, `scripts/firmware-check.sh` with `FW_NET=set`).
//!
//! Both give the same bits: the sums are taken modulo 2³² in either order (b + Σ w x), and the
//! requantization is the same function of them (tested against each other on every shift
//! class; the firmware check runs the golden vectors with each).

use super::set::LayerAt;
use super::view::rd_i32;
use crate::quant::{requantize_relu, ReluRequant};
use crate::setnet::{MAX_EMBED, MAX_SET_HIDDEN, SET_GT_INPUTS};

// The encoder's layers have at most this many outputs (H₁ and E).
const _: () = assert!(MAX_SET_HIDDEN >= MAX_EMBED);

/// The requantization constants of one output channel, one 16-byte record (a single `LDM`).
#[derive(Debug, Clone, Copy, Default)]
struct Channel {
    /// Bias.
    b: i32,
    /// Q31 multiplier.
    m: i32,
    /// 2^(e−2) for a right shift e ≥ 2 ([`ReluRequant::right_shift`]).
    nudge: i32,
    /// e − 1 for a right shift e ≥ 2.
    shr: u32,
}

/// One encoder layer: its weights in the blob and its channels' constants.
#[derive(Debug)]
pub(super) struct EncoderLayer<'a> {
    w: &'a [u8],
    ch: [Channel; MAX_SET_HIDDEN],
    /// The shifts as stored, for channels without the one-product form.
    shift: [i32; MAX_SET_HIDDEN],
    rows: usize,
    cols: usize,
    /// Every channel takes the one-product form.
    fast: bool,
}

impl<'a> EncoderLayer<'a> {
    /// The layer at `at` of the (validated) section `s`.
    pub(super) fn of(s: &'a [u8], at: &LayerAt) -> Self {
        let mut l = EncoderLayer {
            w: s.get(at.w..at.b()).unwrap_or(&[]),
            ch: [Channel::default(); MAX_SET_HIDDEN],
            shift: [0; MAX_SET_HIDDEN],
            rows: at.rows.min(MAX_SET_HIDDEN),
            cols: at.cols,
            fast: true,
        };
        for i in 0..l.rows {
            let (m, shift) = (rd_i32(s, at.m() + 4 * i), rd_i32(s, at.sh() + 4 * i));
            l.ch[i].b = rd_i32(s, at.b() + 4 * i);
            l.ch[i].m = m;
            l.shift[i] = shift;
            match ReluRequant::new(m, shift).right_shift() {
                Some((nudge, shr)) => (l.ch[i].nudge, l.ch[i].shr) = (nudge, shr),
                None => l.fast = false,
            }
        }
        l
    }

    /// out = ReLU(requantize(b + W x)) through the layer kernel: `x` holds the layer's
    /// inputs, `out[..rows]` receives its outputs, `acc` is scratch (at least `rows` long).
    #[inline]
    pub(super) fn apply(&self, x: &[i16], out: &mut [i16], acc: &mut [i32]) {
        let rows = self.rows.min(out.len()).min(acc.len());
        let (Some(acc), Some(out), Some(x)) =
            (acc.get_mut(..rows), out.get_mut(..rows), x.get(..self.cols))
        else {
            return;
        };
        // The default encoder's shapes (8 -> 24 -> 16) through kernels specialized for them.
        match (rows, x.len()) {
            (24, 8) => crate::kernel::matvec_i8_fixed::<24, 8>(self.w, x, acc),
            (16, 24) => crate::kernel::matvec_i8_fixed::<16, 24>(self.w, x, acc),
            _ => crate::kernel::matvec_i8(self.w, x, acc),
        }
        for (((o, &a), c), &sh) in out
            .iter_mut()
            .zip(acc.iter())
            .zip(&self.ch)
            .zip(&self.shift)
        {
            let x = c.b.wrapping_add(a);
            *o = if self.fast {
                ReluRequant::right(x, c.m, c.nudge, c.shr)
            } else {
                requantize_relu(x, c.m, sh)
            };
        }
    }

    /// Whether [`EncoderLayer::apply_lanes`] serves this layer: every channel in the
    /// one-product form, whole groups of four rows.
    #[cfg(any(feature = "dsp", test))]
    fn lanes_ok(&self) -> bool {
        self.fast && self.rows.is_multiple_of(4) && self.w.len() == self.rows * self.cols
    }

    /// [`EncoderLayer::apply`] for a layer that [`EncoderLayer::lanes_ok`] admits, of `N`
    /// inputs given as lane pairs (`xl`: `N / 2` words), four channels at a time:
    /// `out[..rows]` receives the outputs and `out_lanes` (if at least `rows / 2` long) their
    /// lane pairs. `G` = N / 4 (the number of lane groups).
    #[cfg(any(feature = "dsp", test))]
    #[inline(always)]
    fn apply_lanes<const N: usize, const G: usize>(
        &self,
        xl: &[u32],
        out: &mut [i16],
        out_lanes: &mut [u32],
    ) {
        let mut ol = out_lanes.chunks_exact_mut(2);
        for ((rows, c), o) in self
            .w
            .chunks_exact(4 * N)
            .zip(self.ch.chunks_exact(4))
            .zip(out.chunks_exact_mut(4))
        {
            if let ([c0, c1, c2, c3], [o0, o1, o2, o3]) = (c, o) {
                let init = [c0.b, c1.b, c2.b, c3.b];
                let s = onboard_dsp::dot4_lanes_fixed::<N, G>(rows, xl, init).unwrap_or(init);
                let r = |x: i32, c: &Channel| ReluRequant::right(x, c.m, c.nudge, c.shr);
                let y = [r(s[0], c0), r(s[1], c1), r(s[2], c2), r(s[3], c3)];
                [*o0, *o1, *o2, *o3] = y;
                if let Some([e, d]) = ol.next() {
                    *e = onboard_dsp::lanes(y[0], y[2]);
                    *d = onboard_dsp::lanes(y[1], y[3]);
                }
            }
        }
    }
}

/// A GT's embedding (or the query q) in int16 lane pairs: for each group of four values
/// (v₀, v₁, v₂, v₃), the words (v₀ | v₂ ≪ 16) and (v₁ | v₃ ≪ 16) (`onboard_dsp`'s layout), a
/// last partial group padded with zeros. Two such rows give ⟨e, q⟩ as Σ of lane products
/// ([`dot_lanes`]); the fused encoder produces them as it goes.
pub(super) type EmbedLanes = [u32; MAX_EMBED / 2];

/// One int16 lane pair (`lo` in bits 0–15, `hi` in bits 16–31).
#[inline(always)]
fn lane_pair(lo: i16, hi: i16) -> u32 {
    u32::from(lo as u16) | (u32::from(hi as u16) << 16)
}

/// `v` (at most `MAX_EMBED` values) into lane pairs ([`EmbedLanes`]), zero-padded to a
/// multiple of four; the words past them are left alone.
#[inline]
pub(super) fn pack_lanes(v: &[i16], out: &mut EmbedLanes) {
    for (pair, q) in out.chunks_exact_mut(2).zip(v.chunks(4)) {
        let at = |i: usize| q.get(i).copied().unwrap_or(0);
        if let [lo, hi] = pair {
            *lo = lane_pair(at(0), at(2));
            *hi = lane_pair(at(1), at(3));
        }
    }
}

/// Σ_i a_i b_i, exact in i64, over the first `words` lane words of two rows laid out by
/// [`pack_lanes`] (the same value as over the int16 values: the padding is 0).
#[inline]
pub(super) fn dot_lanes(a: &EmbedLanes, b: &EmbedLanes, words: usize) -> i64 {
    let lo = |v: u32| i64::from(v as u16 as i16);
    let hi = |v: u32| i64::from((v >> 16) as u16 as i16);
    a.iter()
        .zip(b)
        .take(words)
        .fold(0i64, |s, (&x, &y)| s + lo(x) * lo(y) + hi(x) * hi(y))
}

/// The lane words of a row of `e` values ([`EmbedLanes`]).
pub(super) const fn lane_words(e: usize) -> usize {
    e.div_ceil(4) * 2
}

/// The encoder's working memory across the GTs of one decision.
#[derive(Debug)]
pub(super) struct Scratch {
    /// The per-layer form's accumulators.
    acc: [i32; MAX_SET_HIDDEN],
    /// The fused form's h_k in lane pairs.
    #[cfg_attr(not(feature = "dsp"), allow(dead_code))]
    lanes: [u32; MAX_SET_HIDDEN / 2],
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch {
            acc: [0; MAX_SET_HIDDEN],
            lanes: [0; MAX_SET_HIDDEN / 2],
        }
    }
}

/// Both encoder layers of one decision.
#[derive(Debug)]
pub(super) struct Encoder<'a> {
    l1: EncoderLayer<'a>,
    l2: EncoderLayer<'a>,
    /// Both layers take the fused form (see the module docs).
    #[cfg(any(feature = "dsp", test))]
    fused: bool,
}

impl<'a> Encoder<'a> {
    /// The encoder of the (validated) section `s`, its layers at `l1` and `l2`.
    pub(super) fn new(s: &'a [u8], l1: &LayerAt, l2: &LayerAt) -> Self {
        let (l1, l2) = (EncoderLayer::of(s, l1), EncoderLayer::of(s, l2));
        Encoder {
            #[cfg(any(feature = "dsp", test))]
            fused: l1.lanes_ok()
                && l2.lanes_ok()
                && l1.cols == SET_GT_INPUTS
                && l2.cols == l1.rows
                && FUSED_H1.contains(&l1.rows),
            l1,
            l2,
        }
    }

    /// h = ReLU(requantize(b₁ + W₁ x)) into `h[..H₁]`, e = ReLU(requantize(b₂ + W₂ h)) into
    /// `e[..E]` and into `el` as [`pack_lanes`] lays it out; `s` is scratch, kept by the
    /// caller across GTs (clearing it per GT cost a call).
    #[inline(always)]
    pub(super) fn run(
        &self,
        x: &[i16; SET_GT_INPUTS],
        h: &mut [i16],
        e: &mut [i16],
        el: &mut EmbedLanes,
        s: &mut Scratch,
    ) {
        #[cfg(feature = "dsp")]
        if self.fused {
            // E is a multiple of 4 here: the layer writes every lane word of e.
            self.run_fused(x, h, e, el, &mut s.lanes);
            return;
        }
        self.run_layers(x, h, e, &mut s.acc);
        pack_lanes(e, el);
    }

    /// [`Encoder::run`] layer by layer.
    #[inline(always)]
    fn run_layers(&self, x: &[i16; SET_GT_INPUTS], h: &mut [i16], e: &mut [i16], acc: &mut [i32]) {
        let h1 = self.l1.rows.min(h.len());
        self.l1.apply(x, h, acc);
        self.l2.apply(h.get(..h1).unwrap_or(&[]), e, acc);
    }

    /// [`Encoder::run`] fused (for an encoder whose `fused` holds: H₁ one of [`FUSED_H1`]).
    #[cfg(any(feature = "dsp", test))]
    #[inline(always)]
    fn run_fused(
        &self,
        x: &[i16; SET_GT_INPUTS],
        h: &mut [i16],
        e: &mut [i16],
        el: &mut EmbedLanes,
        hl: &mut [u32; MAX_SET_HIDDEN / 2],
    ) {
        use onboard_dsp::lanes;
        let xl = [
            lanes(x[0], x[2]),
            lanes(x[1], x[3]),
            lanes(x[4], x[6]),
            lanes(x[5], x[7]),
        ];
        self.l1.apply_lanes::<8, 2>(&xl, h, hl);
        // The second layer's shape is a constant of each kernel (its row offsets immediates).
        match self.l1.rows {
            8 => self.l2.apply_lanes::<8, 2>(hl, e, el),
            16 => self.l2.apply_lanes::<16, 4>(hl, e, el),
            24 => self.l2.apply_lanes::<24, 6>(hl, e, el),
            _ => self.l2.apply_lanes::<32, 8>(hl, e, el),
        }
    }
}

/// The encoder widths H₁ the fused form serves (each a kernel of its own); E any multiple of 4.
#[cfg(any(feature = "dsp", test))]
const FUSED_H1: [usize; 4] = [8, 16, 24, 32];
const _: () = assert!(MAX_SET_HIDDEN == 32);

// The fused form lays x_k out in two groups of four.
const _: () = assert!(SET_GT_INPUTS == 8);

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::test_rng::xorshift;
    use std::vec::Vec;

    /// A section holding two encoder layers (8 → h1 → e) with random weights and biases small
    /// enough for exact sums, multipliers in [2³⁰, 2³¹) and shifts drawn from `shifts`.
    fn section(h1: usize, e: usize, shifts: &[i32], seed: u32) -> (Vec<u8>, LayerAt, LayerAt) {
        let mut next = xorshift(seed);
        let l1 = LayerAt {
            w: 0,
            rows: h1,
            cols: SET_GT_INPUTS,
        };
        let l2 = LayerAt {
            w: l1.end(),
            rows: e,
            cols: h1,
        };
        let mut s = Vec::new();
        for l in [&l1, &l2] {
            s.extend((0..l.rows * l.cols).map(|_| next() as u8));
            let mut words = |f: &mut dyn FnMut() -> i32| {
                for _ in 0..l.rows {
                    s.extend(f().to_le_bytes());
                }
            };
            words(&mut || (next() as i32) >> 12);
            words(&mut || (1 << 30) + (next() >> 2) as i32);
            let mut pick = xorshift(seed ^ 0x5bd1_e995);
            words(&mut || shifts[pick() as usize % shifts.len()]);
        }
        assert_eq!(s.len(), l2.end());
        (s, l1, l2)
    }

    /// ⟨a, b⟩ through the lanes is the plain sum, on every width (padding included) and at
    /// the int16 extremes; the words past a row are left alone.
    #[test]
    fn lanes_dot_is_the_sum() {
        let mut next = xorshift(0x7777_1234);
        for n in 0..=MAX_EMBED {
            for round in 0..20 {
                let v = |next: &mut dyn FnMut() -> u32| -> Vec<i16> {
                    (0..n)
                        .map(|i| match round {
                            0 => i16::MIN,
                            1 => [i16::MAX, i16::MIN][i % 2],
                            _ => next() as i16,
                        })
                        .collect()
                };
                let (a, b) = (v(&mut next), v(&mut next));
                let (mut la, mut lb) = ([9u32; MAX_EMBED / 2], [9u32; MAX_EMBED / 2]);
                pack_lanes(&a, &mut la);
                pack_lanes(&b, &mut lb);
                let want: i64 = a
                    .iter()
                    .zip(&b)
                    .map(|(&x, &y)| i64::from(x) * i64::from(y))
                    .sum();
                assert_eq!(dot_lanes(&la, &lb, lane_words(n)), want, "{n} values");
                assert!(
                    la[lane_words(n)..].iter().all(|&w| w == 9),
                    "{n}: past the row"
                );
            }
        }
        // By hand: (1, 2, 3, 4, 5) → (1 | 3 ≪ 16, 2 | 4 ≪ 16, 5, 0).
        let mut l = [0u32; MAX_EMBED / 2];
        pack_lanes(&[1, 2, 3, 4, 5], &mut l);
        assert_eq!(l[..4], [0x0003_0001, 0x0004_0002, 5, 0]);
    }

    /// The fused form equals the per-layer form bit for bit on random inputs (int16 extremes
    /// included), on the default shape and others, and is chosen only where it applies.
    #[test]
    fn fused_is_the_per_layer_form() {
        let mut next = xorshift(0x0bad_cafe);
        for (h1, e, shifts, fused) in [
            (24, 16, &[-2, -9, -17, -31][..], true),
            (32, 32, &[-12][..], true),
            (8, 4, &[-3, -30][..], true),
            (16, 28, &[-20][..], true),
            (4, 4, &[-3][..], false),
            (20, 16, &[-9][..], false),
            // A channel without the one-product form, and widths not a multiple of 4.
            (24, 16, &[-5, -1][..], false),
            (24, 16, &[0, 3][..], false),
            (22, 16, &[-9][..], false),
            (24, 13, &[-9][..], false),
        ] {
            let (s, l1, l2) = section(h1, e, shifts, next());
            let enc = Encoder::new(&s, &l1, &l2);
            assert_eq!(enc.fused, fused, "{h1} -> {e}, shifts {shifts:?}");
            for round in 0..200 {
                let x: [i16; 8] = core::array::from_fn(|i| match round {
                    0 => i16::MAX,
                    1 => i16::MIN,
                    2 => [i16::MAX, i16::MIN][i % 2],
                    _ => next() as i16,
                });
                let mut acc = [0i32; MAX_SET_HIDDEN];
                let (mut h0, mut e0) = ([0i16; MAX_SET_HIDDEN], [0i16; MAX_EMBED]);
                enc.run_layers(&x, &mut h0[..h1], &mut e0[..e], &mut acc);
                // The outputs of the per-layer form, one by one from the definition.
                let by_hand = |l: &EncoderLayer, x: &[i16], o: usize| {
                    let c = &l.ch[o];
                    let sum = (0..l.cols).fold(c.b, |a, i| {
                        a.wrapping_add(i32::from(l.w[o * l.cols + i] as i8) * i32::from(x[i]))
                    });
                    requantize_relu(sum, c.m, l.shift[o])
                };
                for o in 0..h1 {
                    assert_eq!(h0[o], by_hand(&enc.l1, &x, o), "h[{o}]");
                }
                for o in 0..e {
                    assert_eq!(e0[o], by_hand(&enc.l2, &h0[..h1], o), "e[{o}]");
                }
                if fused {
                    let (mut h, mut ef) = ([0i16; MAX_SET_HIDDEN], [0i16; MAX_EMBED]);
                    let (mut hl, mut el) = ([0u32; MAX_SET_HIDDEN / 2], [7u32; MAX_EMBED / 2]);
                    enc.run_fused(&x, &mut h[..h1], &mut ef[..e], &mut el, &mut hl);
                    assert_eq!((h, ef), (h0, e0), "{h1} -> {e}, round {round}");
                    let mut packed = [7u32; MAX_EMBED / 2];
                    pack_lanes(&e0[..e], &mut packed);
                    assert_eq!(el, packed, "{h1} -> {e}: lanes as pack_lanes lays them out");
                }
            }
        }
    }
}
