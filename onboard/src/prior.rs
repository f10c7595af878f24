//! The rule priors b^rule_{u,i} of the three heads (paper Section IV-C), computed from raw
//! values (AoI in seconds, distances in metres) and scaled by κ_i.
//!
//! - Scheduling: C^sch_{u,k} = (Δ^LP_k/Δ^LP_th) / ln(1 + d_{u,k}) · I(Q^LP_k > 0), d the 3-D
//!   distance; the joint assignment k* over {u} ∪ 𝒩_u ([`crate::assign`]); `b_sch[k*] = κ_sch`.
//!   When the assignment gives this UAV "no GT", the prior is κ_sch on the "no GT" action K.
//! - Trajectory: `b_tra[v] = κ_tra · max(0, cos(d*, v))`, d* = q_{k*} − q_u in 3-D; 0 for hover
//!   and when the UAV has no target.
//! - Interval: ϱ^SP = min(1, Σ_k Q^SP_k / Q^SP_max), L̄_l = (L_l − L_min)/(L_max − L_min) on the
//!   interval *values*, S_l = 1 − |L̄_l − (1 − ϱ^SP)|, `b_int[l] = κ_int · S_l`.

use crate::assign::own_target;
use crate::channel::horizontal_distance;
use crate::config::{MAX_GT, MAX_INTERVALS, N_MOVES};
use crate::moves::DIRECTIONS;
use crate::params::Params;
use crate::view::{GtStatus, LocalView};

/// The three prior vectors of one UAV.
#[derive(Debug, Clone, PartialEq)]
pub struct Priors {
    sch: [f32; MAX_GT + 1],
    tra: [f32; N_MOVES],
    int: [f32; MAX_INTERVALS],
    n_gt: usize,
    n_int: usize,
    target: Option<usize>,
}

impl Priors {
    /// Scheduling prior over K + 1 actions.
    pub fn sch(&self) -> &[f32] {
        self.sch.get(..self.n_gt + 1).unwrap_or(&self.sch)
    }
    /// Trajectory prior over the 9 moves.
    pub fn tra(&self) -> &[f32; N_MOVES] {
        &self.tra
    }
    /// Interval prior over 𝓛^int.
    pub fn int(&self) -> &[f32] {
        self.int.get(..self.n_int).unwrap_or(&self.int)
    }
    /// The assigned target k* (`None` for "no GT").
    pub fn target(&self) -> Option<usize> {
        self.target
    }

    /// These priors, computed at unit strengths κ = (1, 1, 1), at strengths `kappa`: bit for
    /// bit what [`compute`] gives for `kappa` (each entry of [`compute`] is one product κ·v,
    /// or a literal 0 where v is 0 on the scheduling and trajectory heads), for any κ,
    /// negative or not finite included.
    pub fn scaled(&self, kappa: [f32; 3]) -> Priors {
        let mut p = self.clone();
        let keep_zero = |v: f32, k: f32| if v == 0.0 { 0.0 } else { k * v };
        for b in p.sch.iter_mut() {
            *b = keep_zero(*b, kappa[0]);
        }
        for b in p.tra.iter_mut() {
            *b = keep_zero(*b, kappa[1]);
        }
        for b in p.int.iter_mut() {
            *b *= kappa[2];
        }
        p
    }
}

/// Scheduling score C^sch of GT `g` for a UAV at (`x`, `y`).
#[inline]
pub fn sch_score(p: &Params, x: f32, y: f32, g: &GtStatus) -> f32 {
    if g.q_lp == 0 {
        return 0.0;
    }
    let r = horizontal_distance(x, y, g.x, g.y);
    let h = p.channel.height_diff_m;
    let d = crate::real::sqrt_f32(r * r + h * h);
    (g.aoi_lp_s / p.aoi_th_lp_s) / libm::logf(1.0 + d)
}

/// Load-adaptive interval scores S^int_l (unscaled), written to `out`; returns |𝓛^int|.
pub fn interval_scores(view: &LocalView, p: &Params, out: &mut [f32; MAX_INTERVALS]) -> usize {
    let q: u32 = view.gts.iter().map(|g| u32::from(g.q_sp)).sum();
    let rho = clamp01(q as f32 / f32::from(p.q_max_sp));
    let n = p.intervals.len();
    let (lo, hi) = match (p.intervals.first(), p.intervals.last()) {
        (Some(&a), Some(&b)) => (f32::from(a), f32::from(b)),
        _ => return 0,
    };
    let span = if hi > lo { hi - lo } else { 1.0 };
    for (o, &l) in out.iter_mut().zip(p.intervals.iter()) {
        let lbar = (f32::from(l) - lo) / span;
        *o = 1.0 - libm::fabsf(lbar - (1.0 - rho));
    }
    n
}

fn clamp01(x: f32) -> f32 {
    if x.is_nan() || x < 0.0 {
        0.0
    } else if x > 1.0 {
        1.0
    } else {
        x
    }
}

/// Computes the priors of the UAV of `view` with strengths κ = [κ_sch, κ_tra, κ_int].
pub fn compute(view: &LocalView, p: &Params, kappa: [f32; 3]) -> Priors {
    let n_gt = view.num_gts();
    let mut pr = Priors {
        sch: [0.0; MAX_GT + 1],
        tra: [0.0; N_MOVES],
        int: [0.0; MAX_INTERVALS],
        n_gt,
        n_int: 0,
        target: None,
    };
    let target = own_target(view, |x, y, k| match view.gts.get(k) {
        Some(g) => sch_score(p, x, y, g),
        None => 0.0,
    });
    pr.target = target;
    if let Some(b) = pr.sch.get_mut(target.unwrap_or(n_gt)) {
        *b = kappa[0];
    }
    if let Some(g) = target.and_then(|k| view.gts.get(k)) {
        let (dx, dy) = (g.x - view.x, g.y - view.y);
        let dz = -p.channel.height_diff_m;
        let norm = crate::real::sqrt_f32(dx * dx + dy * dy + dz * dz);
        if norm > 0.0 {
            // Skip hover (index 0): its prior is 0.
            for (b, dir) in pr.tra.iter_mut().zip(DIRECTIONS.iter()).skip(1) {
                let c = (dx * dir[0] + dy * dir[1]) / norm;
                *b = if c > 0.0 { kappa[1] * c } else { 0.0 };
            }
        }
    }
    let mut s = [0.0f32; MAX_INTERVALS];
    pr.n_int = interval_scores(view, p, &mut s);
    for (b, v) in pr.int.iter_mut().zip(s.iter()) {
        *b = kappa[2] * v;
    }
    pr
}
