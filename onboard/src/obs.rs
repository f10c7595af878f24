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
    if x.is_nan() {
        0.0
    } else if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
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
        let mut f = gt_features(g, p, view.x, view.y);
        if layout == ObsLayout::V3 {
            f[2] = log_aoi(g.aoi_lp_s, p.aoi_th_lp_s);
            f[3] = log_aoi(g.aoi_sp_s, p.aoi_th_sp_s);
        }
        for v in f {
            w.push(v);
        }
    }
    w.n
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

/// Layout 3's AoI entry: ln(1 + Δ/Δ_th) (`log1pf`), clamped to [0, [`LOG_AOI_CLIP`]], NaN → 0.
#[inline]
pub fn log_aoi(aoi_s: f32, threshold_s: f32) -> f32 {
    let r = clean(aoi_s / threshold_s, 0.0, f32::MAX);
    clean(libm::log1pf(r), 0.0, LOG_AOI_CLIP)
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
}
