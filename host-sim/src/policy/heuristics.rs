//! The heuristic baselines of the paper (Section V), each as SPEC §6 describes it.
//!
//! Every heuristic gives its UAVs distinct flight targets (a joint assignment or a partition):
//! heuristics that chase targets independently lock up, because two UAVs close together cover
//! nothing under the worst-case coverage rule (SPEC §6).
//!
//! Note on scheduling: with the worst-case coverage rule and γ_th ≥ 0 dB, two UAVs never cover
//! the same GT (γ_u ≥ γ_th needs P G_u ≥ γ_th P G_j, which puts GT k below γ_th for j), so a
//! UAV may pick among its own covered GTs without coordination. When a UAV covers some GT,
//! "no GT" is masked, so every heuristic then schedules some covered GT.

use super::{Decision, Policy, SlotContext};
use crate::rng::Rng;
use onboard::assign::{best_assignment, own_target};
use onboard::channel::horizontal_distance;
use onboard::config::N_MOVES;
use onboard::mask::Masks;
use onboard::moves::{next_position, DIRECTIONS, HOVER};
use onboard::real::sqrt_f32_each;
use onboard::view::GtStatus;
use onboard::{LocalView, Params};

/// 3-D UAV–GT distance d_{u,k}, m.
fn distance_3d(p: &Params, x: f32, y: f32, gt: &GtStatus) -> f32 {
    let r = horizontal_distance(x, y, gt.x, gt.y);
    let h = p.channel.height_diff_m;
    libm::sqrtf(r * r + h * h)
}

/// The allowed move that best points at (`tx`, `ty`) (largest cosine; ties: lowest index), or
/// hover when the target is within half a step (or nothing points towards it).
fn toward(view: &LocalView, p: &Params, masks: &Masks, tx: f32, ty: f32) -> usize {
    let (dx, dy) = (tx - view.x, ty - view.y);
    let dist = libm::sqrtf(dx * dx + dy * dy);
    let tra = masks.tra();
    if dist <= 0.5 * p.v_max_mps * p.tau_s && tra[HOVER] {
        return HOVER;
    }
    let mut best = (HOVER, 0.0f32);
    for (a, dir) in DIRECTIONS.iter().enumerate().skip(1) {
        let c = (dir[0] * dx + dir[1] * dy) / dist;
        if tra[a] && c > best.1 {
            best = (a, c);
        }
    }
    if tra[best.0] {
        best.0
    } else {
        first_allowed(tra)
    }
}

fn first_allowed(mask: &[bool]) -> usize {
    mask.iter().position(|&m| m).unwrap_or(HOVER)
}

/// Covered GT with the largest `key` (ties: lowest index; keys ≤ 0 lose to any positive key),
/// the lowest covered GT if every key is ≤ 0, and "no GT" if nothing is covered.
fn schedule_by(masks: &Masks, key: impl Fn(usize) -> f32) -> usize {
    let mut best: Option<(usize, f32)> = None;
    for k in 0..masks.no_gt() {
        if masks.covered(k) {
            let v = key(k);
            match best {
                Some((_, b)) if !(v > b) => {}
                _ => best = Some((k, v)),
            }
        }
    }
    best.map_or(masks.no_gt(), |(k, _)| k)
}

/// Index in 𝓛^int of the interval closest to `mini_slots` (ties: the shorter).
fn interval_closest(p: &Params, mini_slots: f32) -> usize {
    let mut best = (0usize, f32::INFINITY);
    for (i, &l) in p.intervals.iter().enumerate() {
        let e = (f32::from(l) - mini_slots).abs();
        if e < best.1 {
            best = (i, e);
        }
    }
    best.0
}

/// The paper's load-adaptive interval rule, argmax of S^int = 1 − |L̄ − (1 − ϱ^SP)| with
/// ϱ^SP = min(1, Σ_k Q^SP_k / Q^SP_max) and L̄ the normalized interval value (ties: shorter).
pub(crate) fn load_adaptive_interval(view: &LocalView, p: &Params) -> usize {
    let q: u32 = view.gts.iter().map(|g| u32::from(g.q_sp)).sum();
    let rho = (q as f32 / f32::from(p.q_max_sp)).min(1.0);
    let lo = f32::from(p.intervals[0]);
    let hi = f32::from(p.intervals[p.intervals.len() - 1]);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut best = (0usize, f32::NEG_INFINITY);
    for (i, &l) in p.intervals.iter().enumerate() {
        let s = 1.0 - ((f32::from(l) - lo) / span - (1.0 - rho)).abs();
        if s > best.1 {
            best = (i, s);
        }
    }
    best.0
}

/// **AoI-STO-Lite** — a light version of AoI-aware sensing scheduling and trajectory
/// optimization (Long et al., 2024, the paper's `Long2024AoISTO`):
/// - scheduling, SP first: the covered GT with a pending SP and the largest SP AoI; else the
///   covered GT with queued LPs and the largest LP AoI; else the lowest covered GT;
/// - trajectory: towards the most SP-urgent GT, score (Δ^SP/Δ^SP_th) / ln(1 + d), assigned
///   jointly over the group so that targets are distinct;
/// - checkpoint interval: the shortest in 𝓛^int (maximal SP preemption).
#[derive(Debug, Clone, Copy, Default)]
pub struct AoiStoLite;

impl Policy for AoiStoLite {
    fn name(&self) -> &str {
        "aoi-sto-lite"
    }

    fn act(&mut self, ctx: &SlotContext<'_>, _rng: &mut Rng, out: &mut [Decision]) {
        let p = ctx.params;
        for (u, d) in out.iter_mut().enumerate() {
            let (v, m) = (&ctx.views[u], &ctx.masks[u]);
            let sp_first = schedule_by(m, |k| {
                if v.gts[k].q_sp > 0 {
                    v.gts[k].aoi_sp_s
                } else {
                    0.0
                }
            });
            d.gt = if sp_first < m.no_gt() && v.gts[sp_first].q_sp > 0 {
                sp_first
            } else {
                schedule_by(m, |k| {
                    if v.gts[k].q_lp > 0 {
                        v.gts[k].aoi_lp_s
                    } else {
                        0.0
                    }
                })
            };
            let target = own_target(v, |x, y, k| {
                let g = &v.gts[k];
                g.aoi_sp_s / p.aoi_th_sp_s / libm::logf(1.0 + distance_3d(p, x, y, g))
            });
            d.mv = match target {
                Some(k) => toward(v, p, m, v.gts[k].x, v.gts[k].y),
                None => first_allowed(m.tra()),
            };
            d.interval = 0;
        }
    }
}

/// Normalized age of the classes with queued packets, A_k = (Δ^LP/Δ^LP_th)·I(Q^LP>0) +
/// (Δ^SP/Δ^SP_th)·I(Q^SP>0).
fn queued_age(p: &Params, g: &GtStatus) -> f32 {
    let lp = if g.q_lp > 0 {
        g.aoi_lp_s / p.aoi_th_lp_s
    } else {
        0.0
    };
    let sp = if g.q_sp > 0 {
        g.aoi_sp_s / p.aoi_th_sp_s
    } else {
        0.0
    };
    lp + sp
}

/// **AoI-Hungarian** — centralized maximum-weight matching of UAVs to GTs (Kuhn's Hungarian
/// method, `Kuhn1955Hungarian`, on AoI-aware weights after Kadota et al. 2018
/// `Kadota2018AoIScheduling`):
/// - scheduling: match on w_{u,k} = A_k · (1 − ε) over covered pairs (success probability
///   1 − ε on a covered link, 0 otherwise); a UAV left unmatched takes its lowest covered GT;
/// - trajectory: match on w_{u,k} = A_k / ln(1 + d_{u,k}) over all pairs and fly to the
///   matched GT;
/// - checkpoint interval: fixed at the value of 𝓛^int closest to 10 mini-slots (50 ms), since
///   the matching has no notion of preemption.
///
/// The matching is computed exactly by [`onboard::assign::best_assignment`], which returns the
/// same optimum as the Hungarian algorithm, with deterministic tie-breaking.
#[derive(Debug, Clone, Copy, Default)]
pub struct AoiHungarian;

impl Policy for AoiHungarian {
    fn name(&self) -> &str {
        "aoi-hungarian"
    }

    fn act(&mut self, ctx: &SlotContext<'_>, _rng: &mut Rng, out: &mut [Decision]) {
        let p = ctx.params;
        let n = out.len();
        let k_total = ctx.views[0].num_gts();
        // All views carry the same GT statuses: read them from UAV 0's.
        let gts = &ctx.views[0].gts;
        let success = 1.0 - ctx.scenario.eps_target as f32;
        // A lost UAV gets no value, so the assignment leaves the GTs to the others.
        let active = |u: usize| ctx.active.get(u).copied().unwrap_or(true);
        let sched = best_assignment(n, k_total, |u, k| {
            if active(u) && ctx.masks[u].covered(k) {
                queued_age(p, &gts[k]) * success
            } else {
                0.0
            }
        });
        let fly = best_assignment(n, k_total, |u, k| {
            let v = &ctx.views[u];
            if !active(u) {
                return 0.0;
            }
            queued_age(p, &gts[k]) / libm::logf(1.0 + distance_3d(p, v.x, v.y, &gts[k]))
        });
        let interval = interval_closest(p, 10.0);
        for (u, d) in out.iter_mut().enumerate() {
            let (v, m) = (&ctx.views[u], &ctx.masks[u]);
            d.gt = sched.target(u).unwrap_or_else(|| schedule_by(m, |_| 0.0));
            d.mv = match fly.target(u) {
                Some(k) => toward(v, p, m, gts[k].x, gts[k].y),
                None => first_allowed(m.tra()),
            };
            d.interval = interval;
        }
    }
}

/// Whittle index of one class with age `h` slots, weight `w` and success probability `p`:
/// W = w · ½ p h (h + 2/p − 1) (Kadota et al. 2018, the index for an unreliable channel; Hsu
/// 2018 `Hsu2018WhittleAoI` derives the stochastic-arrival analogue).
fn whittle(w: f32, p: f32, h: f32) -> f32 {
    w * 0.5 * p * h * (h + 2.0 / p - 1.0)
}

/// **WI-Lyap** — Whittle-index scheduling with Lyapunov-drift movement (after Hsu 2018
/// `Hsu2018WhittleAoI`):
/// - per GT index W_k = Σ_c whittle(1/Δ^c_th, 1 − ε, Δ^c_k/τ) over its tracked classes;
/// - scheduling: the covered GT with the largest index among those with queued packets;
/// - trajectory: GTs are partitioned by nearest UAV (ties: lower id), and the UAV takes the
///   allowed move (hover included) that minimizes Σ_{k in its cell} W_k · ‖q_u + vτ − q_k‖:
///   the drift of the quadratic age Lyapunov function falls as the service probability of
///   high-index GTs rises, and distance is its first-order proxy. The partition keeps UAVs
///   on distinct GTs;
/// - checkpoint interval: the paper's load-adaptive rule (argmax of S^int).
#[derive(Debug, Clone, Default)]
pub struct WiLyap {
    /// Per GT of the UAV's cell: (x, y, W_k); reused across slots.
    cell: Vec<(f32, f32, f32)>,
}

/// Σ_{k in the cell} W_k · ‖q_u + v_a τ − q_k‖ for every move a, each summed in cell order as
/// `Iterator::sum` does (from −0.0), so the bits are those of one sum per move; the nine moves
/// go side by side through [`sqrt_f32_each`], which the compiler vectorizes.
fn move_costs(v: &LocalView, p: &Params, cell: &[(f32, f32, f32)]) -> [f32; N_MOVES] {
    let mut nx = [0.0f32; N_MOVES];
    let mut ny = [0.0f32; N_MOVES];
    for a in 0..N_MOVES {
        (nx[a], ny[a]) = next_position(v.x, v.y, a, p.v_max_mps, p.tau_s);
    }
    let mut cost = [-0.0f32; N_MOVES];
    for &(x, y, w) in cell {
        // horizontal_distance's arithmetic, lane by lane.
        let mut d2 = [0.0f32; N_MOVES];
        for a in 0..N_MOVES {
            let (dx, dy) = (nx[a] - x, ny[a] - y);
            d2[a] = dx * dx + dy * dy;
        }
        let d = sqrt_f32_each(d2);
        for a in 0..N_MOVES {
            cost[a] += w * d[a];
        }
    }
    cost
}

impl Policy for WiLyap {
    fn name(&self) -> &str {
        "wi-lyap"
    }

    fn act(&mut self, ctx: &SlotContext<'_>, _rng: &mut Rng, out: &mut [Decision]) {
        let p = ctx.params;
        let success = 1.0 - ctx.scenario.eps_target as f32;
        for (u, d) in out.iter_mut().enumerate() {
            let (v, m) = (&ctx.views[u], &ctx.masks[u]);
            let index = |g: &GtStatus| {
                whittle(1.0 / p.aoi_th_lp_s, success, g.aoi_lp_s / p.tau_s)
                    + whittle(1.0 / p.aoi_th_sp_s, success, g.aoi_sp_s / p.tau_s)
            };
            d.gt = schedule_by(m, |k| {
                let g = &v.gts[k];
                if g.q_lp > 0 || g.q_sp > 0 {
                    index(g)
                } else {
                    0.0
                }
            });
            // Cell of this UAV: GTs for which no neighbour is strictly nearer (ties: lower id).
            self.cell.clear();
            for g in &v.gts {
                let me = horizontal_distance(v.x, v.y, g.x, g.y);
                let mine = v.neighbors.iter().all(|n| {
                    let dn = horizontal_distance(n.x, n.y, g.x, g.y);
                    me < dn || (me == dn && v.id < n.id)
                });
                if mine {
                    self.cell.push((g.x, g.y, index(g)));
                }
            }
            let tra = m.tra();
            let mut best = (first_allowed(tra), f32::INFINITY);
            for (a, &cost) in move_costs(v, p, &self.cell).iter().enumerate() {
                if tra[a] && cost < best.1 {
                    best = (a, cost);
                }
            }
            d.mv = best.0;
            d.interval = load_adaptive_interval(v, p);
        }
    }
}
