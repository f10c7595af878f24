//! The normalized local observation o_{u,t} (paper Section IV-A-2), the one definition shared
//! by trainer, simulator and firmware.
//!
//! Three layouts ([`ObsLayout`]); the model blob records the one its model was trained on, and
//! the runtime reads all three. For a model built for U UAVs and K GTs, length
//! 3 + n(U − 1) + 6K with n = 2 (layout 1) or 4 (layouts 2 and 3):
//!
//! | entries | value | range |
//! | --- | --- | --- |
//! | 0, 1 | own x/d, y/d | [0, 1] |
//! | 2 | own E/E_init | [0, 1] |
//! | 3 + nj, 4 + nj | neighbour j (id order): (x_j − x_u)/d, (y_j − y_u)/d; zeros for an empty slot | [−1, 1] |
//! | 5 + nj, 6 + nj (layouts 2, 3) | neighbour j present (1) or absent (0); age of its report a_j/[`AGE_CLIP`] (1 for an empty slot) | {0, 1}, [0, 1] |
//! | then per GT k, 6 entries (layouts 1, 2) | (x_k − x_u)/d, (y_k − y_u)/d, Δ^LP_k/Δ^LP_th, Δ^SP_k/Δ^SP_th, Q^LP_k/Q_max, Q^SP_k | [−1, 1]², [0, 10]², [0, 1]² |
//! | then per GT k, 6 entries (layout 3) | (x_k − x_u)/d, (y_k − y_u)/d, ln(1 + Δ^LP_k/Δ^LP_th), ln(1 + Δ^SP_k/Δ^SP_th), Q^LP_k/Q_max, Q^SP_k | [−1, 1]², [0, ln 1001]², [0, 1]² |
//!
//! Layout 1 is the paper's: it cannot tell an absent neighbour from one at the UAV's own
//! position, nor a fresh report from a stale one. Layout 2 adds both, for models trained with
//! faults (a lost UAV, lost reports); with every neighbour present and fresh its extra entries
//! are constant (1, 0). Layout 3, the trainer's default, is layout 2 with the AoI entries
//! log-scaled instead of clipped at 10 Δ_th: a GT whose age keeps growing keeps changing the
//! input (in layouts 1 and 2 most AoI entries of a stalled episode sit at the clip, so the
//! observation, and the greedy action, stop changing); ln(1 + 1000) is reached only at
//! 1000 thresholds, the age of a GT never served in a whole episode of the defaults
//! (T = 1000 slots of 1 s, Δ_th ≥ 1 s).
//!
//! Heights are constant (H, z_k) and therefore left out. Sanitizing rule (SPEC §8): every entry
//! is clamped to its range, and NaN becomes 0, so any view, however corrupt, gives a finite
//! observation inside the ranges the quantizer was calibrated on.

use crate::config::{GT_FEATURES, OWN_FEATURES};
use crate::params::Params;
use crate::view::{GtStatus, LocalView};

/// Largest normalized AoI in the observation (AoI beyond 10 thresholds reads as 10).
pub const AOI_CLIP: f32 = 10.0;

/// Largest log-scaled AoI of layout 3: ln(1 + 1000) (AoI beyond 1000 thresholds reads as it).
pub const LOG_AOI_CLIP: f32 = 6.908_755;

/// Report age (slots) that reads as 1 in layouts 2 and 3; older reports read as 1 too.
pub const AGE_CLIP: f32 = 10.0;

/// An observation layout: what a model's input entries mean (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ObsLayout {
    /// Layout 1, the paper's: neighbours as relative positions only.
    #[default]
    V1,
    /// Layout 2: each neighbour slot adds presence and report age.
    V2,
    /// Layout 3: layout 2 with the AoI entries ln(1 + Δ/Δ_th), clipped only at
    /// [`LOG_AOI_CLIP`].
    V3,
}

impl ObsLayout {
    /// The layout of a version number as blobs and metadata record it.
    pub const fn from_version(v: u16) -> Option<ObsLayout> {
        match v {
            1 => Some(ObsLayout::V1),
            2 => Some(ObsLayout::V2),
            3 => Some(ObsLayout::V3),
            _ => None,
        }
    }

    /// Its version number.
    pub const fn version(self) -> u16 {
        match self {
            ObsLayout::V1 => 1,
            ObsLayout::V2 => 2,
            ObsLayout::V3 => 3,
        }
    }

    /// Entries per neighbour slot.
    pub const fn neighbor_features(self) -> usize {
        match self {
            ObsLayout::V1 => 2,
            ObsLayout::V2 | ObsLayout::V3 => 4,
        }
    }

    /// Whether neighbour slots carry presence and report age.
    pub const fn has_neighbor_status(self) -> bool {
        !matches!(self, ObsLayout::V1)
    }

    /// The largest AoI entry: [`AOI_CLIP`] (AoI / Δ_th), or [`LOG_AOI_CLIP`] (layout 3).
    pub const fn aoi_max(self) -> f32 {
        match self {
            ObsLayout::V3 => LOG_AOI_CLIP,
            ObsLayout::V1 | ObsLayout::V2 => AOI_CLIP,
        }
    }

    /// Observation length for a model built for `n_uav` UAVs and `n_gt` GTs.
    pub const fn dim(self, n_uav: usize, n_gt: usize) -> usize {
        OWN_FEATURES + self.neighbor_features() * n_uav.saturating_sub(1) + GT_FEATURES * n_gt
    }
}

/// Observation length of layout 1 for a model built for `n_uav` UAVs and `n_gt` GTs.
pub const fn obs_dim(n_uav: usize, n_gt: usize) -> usize {
    ObsLayout::V1.dim(n_uav, n_gt)
}

/// `x` clamped to [lo, hi], NaN → 0.
#[inline]
pub fn clean(x: f32, lo: f32, hi: f32) -> f32 {
    // In range, nearly every call: one comparison on each side (NaN fails every comparison,
    // so it falls through to the end). The same result as testing NaN first, in two
    // comparisons instead of three on the observation's every entry.
    if x >= lo && x <= hi {
        x
    } else if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        0.0
    }
}

/// [`clean`] to [−1, 1]: one comparison of |x| in range.
#[inline]
pub fn clean_unit(x: f32) -> f32 {
    if x.abs() <= 1.0 {
        x
    } else {
        clean(x, -1.0, 1.0)
    }
}

/// [`clean`] to [0, 1]: [+0, 1] by one unsigned comparison of the bits (positive floats order
/// as their bits; a negative, −0 or NaN is above), else the full rule.
#[inline]
pub fn clean_01(x: f32) -> f32 {
    if x.to_bits() <= 1.0f32.to_bits() {
        x
    } else {
        clean(x, 0.0, 1.0)
    }
}

/// Writes the observation of `view` in `layout` for a model built for `n_uav` UAVs into `out`
/// and returns the number of entries written: `layout.dim(n_uav, K)`, or fewer if `out` is
/// shorter. Neighbours beyond the first `n_uav − 1` are left out; missing ones read as an
/// empty slot.
pub fn observe(
    view: &LocalView,
    p: &Params,
    layout: ObsLayout,
    n_uav: usize,
    out: &mut [f32],
) -> usize {
    let d = p.area_m;
    let mut w = Writer { out, n: 0 };
    for v in own_features(view, p) {
        w.push(v);
    }
    let slots = n_uav.saturating_sub(1);
    let mut neighbors = view.neighbors.iter();
    for _ in 0..slots {
        let nb = neighbors.next();
        match nb {
            Some(nb) => {
                w.push(clean((nb.x - view.x) / d, -1.0, 1.0));
                w.push(clean((nb.y - view.y) / d, -1.0, 1.0));
            }
            None => {
                w.push(0.0);
                w.push(0.0);
            }
        }
        if layout.has_neighbor_status() {
            match nb {
                Some(nb) => {
                    w.push(1.0);
                    w.push(clean(f32::from(nb.age_slots) / AGE_CLIP, 0.0, 1.0));
                }
                None => {
                    w.push(0.0);
                    w.push(1.0);
                }
            }
        }
    }
    for g in &view.gts {
        let f = if layout == ObsLayout::V3 {
            gt_features_v3(g, p, view.x, view.y)
        } else {
            gt_features(g, p, view.x, view.y)
        };
        w.push6(f);
    }
    w.n
}

/// [`gt_features`] with layout 3's AoI entries ([`log_aoi`]), without computing the clipped
/// ratios they replace.
#[inline]
fn gt_features_v3(g: &GtStatus, p: &Params, x0: f32, y0: f32) -> [f32; GT_FEATURES] {
    let d = p.area_m;
    [
        clean_unit((g.x - x0) / d),
        clean_unit((g.y - y0) / d),
        log_aoi(g.aoi_lp_s, p.aoi_th_lp_s),
        log_aoi(g.aoi_sp_s, p.aoi_th_sp_s),
        clean_01(f32::from(g.q_lp) / f32::from(p.q_max_lp)),
        // clean(Q^SP, 0, 1) of a count: 1 from one on.
        if g.q_sp >= 1 { 1.0 } else { 0.0 },
    ]
}

/// The own-status entries 0–2: x/d, y/d, E/E_init, each clamped to [0, 1].
#[inline]
pub fn own_features(view: &LocalView, p: &Params) -> [f32; OWN_FEATURES] {
    [
        clean(view.x / p.area_m, 0.0, 1.0),
        clean(view.y / p.area_m, 0.0, 1.0),
        clean(view.energy_j / p.e_init_j, 0.0, 1.0),
    ]
}

/// The six entries of GT `g` seen from (`x0`, `y0`): (x_k − x0)/d, (y_k − y0)/d,
/// Δ^LP_k/Δ^LP_th, Δ^SP_k/Δ^SP_th, Q^LP_k/Q_max, Q^SP_k, clamped as the layout table says.
/// The critic's global state uses it from the origin (absolute positions).
#[inline]
pub fn gt_features(g: &GtStatus, p: &Params, x0: f32, y0: f32) -> [f32; GT_FEATURES] {
    let d = p.area_m;
    [
        clean((g.x - x0) / d, -1.0, 1.0),
        clean((g.y - y0) / d, -1.0, 1.0),
        clean(g.aoi_lp_s / p.aoi_th_lp_s, 0.0, AOI_CLIP),
        clean(g.aoi_sp_s / p.aoi_th_sp_s, 0.0, AOI_CLIP),
        clean(f32::from(g.q_lp) / f32::from(p.q_max_lp), 0.0, 1.0),
        clean(f32::from(g.q_sp), 0.0, 1.0),
    ]
}

/// Layout 3's AoI entry: ln(1 + Δ/Δ_th) ([`log1p_fast`] of the ratio clamped to [0, 1000]),
/// clamped to [0, [`LOG_AOI_CLIP`]], NaN → 0.
#[inline]
pub fn log_aoi(aoi_s: f32, threshold_s: f32) -> f32 {
    let q = aoi_s / threshold_s;
    // [+0, 1000] by one unsigned comparison of the bits (positive floats order as their bits;
    // a negative, −0, NaN or larger value is above), else the full rule: the same result.
    let r = if q.to_bits() <= 1000.0f32.to_bits() {
        q
    } else {
        clean(q, 0.0, 1000.0)
    };
    // On [0, 1000] the logarithm is finite and ≥ 0 (0 at 0): only the top needs the clamp.
    let l = log1p_fast(r);
    if l > LOG_AOI_CLIP {
        LOG_AOI_CLIP
    } else {
        l
    }
}

/// ln(1 + x) for x in [0, 1000] in about 20 single-precision instructions (`libm::log1pf`
/// takes about 75 on a Cortex-M4F, which made layout 3's observation 2.4 times layout 2's),
/// with the same bits on every IEEE target (only +, −, ×, ÷ and bit operations; Rust never
/// fuses a multiply and an add). Written here because no `no_std` crate offers a logarithm
/// that is both this cheap and exact to the f32 input's rounding (micromath's `ln` errs by
/// about 10⁻³). Absolute error below 5 · 10⁻⁷ over [0, 1000] (tested against f64), which is
/// 1/100 000 of the int8 quantizer's step on this input.
///
/// y = 1 + x = 2^k m with m in [√½, √2) (from y's bits), s = (m − 1)/(m + 1), and
/// ln y = k ln 2 + 2 atanh s = k ln 2 + 2 (s + s³/3 + s⁵/5 + s⁷/7) (|s| ≤ 0.1716, so the first
/// omitted term is below 3 · 10⁻⁸).
#[inline]
pub fn log1p_fast(x: f32) -> f32 {
    const SQRT_HALF_BITS: u32 = 0x3f35_04f3;
    const ONE_BITS: u32 = 0x3f80_0000;
    let y = 1.0 + x;
    // Shift the octave by half so that the mantissa lands in [√½, √2): k = ⌊log2(y/√½)⌋.
    let yb = y.to_bits();
    let ix = yb.wrapping_add(ONE_BITS - SQRT_HALF_BITS);
    let k = (ix >> 23) as i32 - 127;
    // m = y / 2^k, its bits (ix & 0x7fffff) + √½'s, written as y's bits less k octaves: the
    // same bits with one constant fewer to load.
    let m = f32::from_bits(yb.wrapping_sub(ix & 0xff80_0000).wrapping_add(ONE_BITS));
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let atanh2 = s * (2.0 + z * (2.0 / 3.0 + z * (2.0 / 5.0 + z * (2.0 / 7.0))));
    k as f32 * core::f32::consts::LN_2 + atanh2
}

struct Writer<'a> {
    out: &'a mut [f32],
    n: usize,
}

impl Writer<'_> {
    #[inline]
    fn push(&mut self, v: f32) {
        if let Some(slot) = self.out.get_mut(self.n) {
            *slot = v;
            self.n += 1;
        }
    }

    /// Six entries with one capacity check (entry by entry where fewer than six fit).
    #[inline]
    fn push6(&mut self, f: [f32; GT_FEATURES]) {
        if let Some(slots) = self.out.get_mut(self.n..self.n + GT_FEATURES) {
            slots.copy_from_slice(&f);
            self.n += GT_FEATURES;
        } else {
            for v in f {
                self.push(v);
            }
        }
    }
}
