//! The normalized local observation o_{u,t} (paper Section IV-A-2), the one definition shared
//! by trainer, simulator and firmware.
//!
//! Layout (version [`OBS_LAYOUT_VERSION`]), for a model built for U UAVs and K GTs, length
//! 3 + 2(U − 1) + 6K:
//!
//! | entries | value | range |
//! | --- | --- | --- |
//! | 0, 1 | own x/d, y/d | [0, 1] |
//! | 2 | own E/E_init | [0, 1] |
//! | 3 + 2j, 4 + 2j | neighbour j (id order): (x_j − x_u)/d, (y_j − y_u)/d; zeros for an empty slot | [−1, 1] |
//! | then per GT k, 6 entries | (x_k − x_u)/d, (y_k − y_u)/d, Δ^LP_k/Δ^LP_th, Δ^SP_k/Δ^SP_th, Q^LP_k/Q_max, Q^SP_k | [−1, 1]², [0, 10]², [0, 1]² |
//!
//! Heights are constant (H, z_k) and therefore left out. Sanitizing rule (SPEC §8): every entry
//! is clamped to its range, and NaN becomes 0, so any view, however corrupt, gives a finite
//! observation inside the ranges the quantizer was calibrated on.

use crate::config::{GT_FEATURES, NEIGHBOR_FEATURES, OWN_FEATURES};
use crate::params::Params;
use crate::view::{GtStatus, LocalView};

/// Version of the observation layout; the model blob records the version it was trained on.
pub const OBS_LAYOUT_VERSION: u16 = 1;

/// Largest normalized AoI in the observation (AoI beyond 10 thresholds reads as 10).
pub const AOI_CLIP: f32 = 10.0;

/// Observation length for a model built for `n_uav` UAVs and `n_gt` GTs.
pub const fn obs_dim(n_uav: usize, n_gt: usize) -> usize {
    OWN_FEATURES + NEIGHBOR_FEATURES * n_uav.saturating_sub(1) + GT_FEATURES * n_gt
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

/// Writes the observation of `view` for a model built for `n_uav` UAVs into `out` and returns
/// the number of entries written: [`obs_dim`]`(n_uav, K)`, or fewer if `out` is shorter.
/// Neighbours beyond the first `n_uav − 1` are left out; missing ones read as zeros.
pub fn observe(view: &LocalView, p: &Params, n_uav: usize, out: &mut [f32]) -> usize {
    let d = p.area_m;
    let mut w = Writer { out, n: 0 };
    for v in own_features(view, p) {
        w.push(v);
    }
    let slots = n_uav.saturating_sub(1);
    let mut neighbors = view.neighbors.iter();
    for _ in 0..slots {
        match neighbors.next() {
            Some(nb) => {
                w.push(clean((nb.x - view.x) / d, -1.0, 1.0));
                w.push(clean((nb.y - view.y) / d, -1.0, 1.0));
            }
            None => {
                w.push(0.0);
                w.push(0.0);
            }
        }
    }
    for g in &view.gts {
        for v in gt_features(g, p, view.x, view.y) {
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
