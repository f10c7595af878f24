//! Feasible-action masks: the coverage set 𝒦^cov_u, the scheduling mask and the trajectory
//! mask Ψ^tra_u (`eq:action_masking`).
//!
//! Coverage is conservative: the SINR of GT k assumes **every** neighbour transmits
//! (I = Σ_{j∈𝒩_u} P G_{j,k}), so a UAV decides from neighbour positions alone and the realized
//! SINR, with fewer transmitters, is never lower. A masked entry is `false`.
//!
//! Degraded views: with GNSS error σ (per axis) the trajectory mask keeps margins sized for a
//! stated risk p ([`Params::gnss_k`] = k(p) = √(−2 ln p); p = 10⁻⁶ by default, k = 5.26). A
//! UAV's true position lies within [`own_margin_m`] = k σ of its estimate per axis, and the
//! true offset to a neighbour within [`neighbor_margin_m`] of the believed one: k √2 σ for
//! the difference of the two estimates (its length is Rayleigh with scale √2 σ, so it is
//! longer with probability exactly p per pair and slot) plus V_max τ per slot the report is
//! old. The trajectory mask keeps the next position [`own_margin_m`] inside the area and
//! d_safe + the neighbour's margin away from it. The guarantee below holds while every error
//! is within its bound; the simulator counts the pair-slots where one is not. Coverage applies no margin: it takes the view's positions as they
//! are (its worst case is over which neighbours transmit, not over position error). Under
//! [`CollisionRule::Paper`] with σ = 0 and fresh reports every margin is exactly 0 and the
//! trajectory mask is the paper's `eq:action_masking`; the default,
//! [`CollisionRule::Reachable`], masks more (below). Margins must not trap a UAV: from
//! inside a margin (outside the box, or nearer a neighbour than d_safe + its margin but not
//! nearer than d_safe) the moves that lead out of it stay allowed.
//!
//! # Keeping UAVs apart under simultaneous moves
//!
//! `eq:action_masking` keeps the next position d_safe from each neighbour's *current*
//! position, but every UAV moves in the same slot, so two UAVs that each respect it can end
//! closer than d_safe (`eq:uav_collision`). [`CollisionRule::Reachable`], the default, keeps
//! the constraint by construction. Write D = q_u − q̂_n for the UAV's believed offset from
//! neighbour n's report, m_n for [`neighbor_margin_m`] and δ_a for the displacement of move
//! a. A move a ≠ hover is allowed against n when it is
//!
//! - **clear of n's reach**: ‖D + δ_a − δ_b‖ ≥ d_safe + m_n for all 9 moves b of n (each of
//!   the positions n can reach in the slot, widened by the error of its report), or
//! - **separating**: D · δ_a / ‖δ_a‖ ≥ m_n (for every true offset T within m_n of D,
//!   T · δ_a ≥ 0: the move does not bring the UAV nearer any position n may be at),
//!
//! against every neighbour. Hover passes the rule except where the UAV believes itself
//! inside d_safe of a neighbour (below). Every move, hover included, must also pass the area
//! box of the paper's mask (kept as it is), so hover outside the margin-shrunk box is masked;
//! when every move is masked, hover is forced ([`Masks::forced_hover`]). Proof that ‖T(t+1)‖ ≥ d_safe whenever ‖T(t)‖ ≥ d_safe, for the true
//! offset T of any pair (u, n) both applying the rule, provided each true offset is within
//! its margin of the believed one (σ = 0 and fresh reports: exactly; with faults: the
//! margins' bounds; rounding: below). T(t+1) = T + δ_a − δ_b.
//!
//! - u's move is clear of n's reach: ‖D + δ_a − δ_b‖ ≥ d_safe + m_n for every b, and
//!   ‖T − D‖ ≤ m_n, so ‖T + δ_a − δ_b‖ ≥ d_safe whatever n does. The same if n's move is
//!   clear of u's reach.
//! - Otherwise each of the two hovers or separates: T · δ_a ≥ 0 and −T · δ_b ≥ 0 (n's
//!   offset is −T), so ‖T + δ_a − δ_b‖² = ‖T‖² + 2T·δ_a − 2T·δ_b + ‖δ_a − δ_b‖² ≥ ‖T‖².
//!   This covers both hover (δ = 0 on both sides: nothing moves), one hovers and the other
//!   separates, and both separate (parallel flight included: δ_a = δ_b keeps T).
//!
//! Every pair is covered because each UAV's move satisfies the rule against every neighbour
//! on its own. Neighbours are every other UAV by default; with a neighbour radius, UAVs
//! outside it must not be able to meet in one slot (the scenario requires radius ≥
//! d_safe + 2 V_max τ).
//!
//! Liveness (no two UAVs stuck hovering): with σ = 0 and fresh reports, the move whose
//! direction is nearest to D's is separating against n (D · e ≥ ‖D‖ cos 22.5° ≥ 0), and so
//! is any move within 90° of D; for a pair in an area wider than twice their reach, at least
//! one of the two has such a move inside the area (tested in `onboard/tests/collision.rs`).
//! With a margin, a separating move needs ‖D‖ cos 22.5° ≥ m_n: a pair believed nearer than
//! 1.09 m_n can certify no move and hovers until a report or position estimate separates
//! them. No rule without more communication can do better there: u cannot tell on which
//! side of it n is. A UAV that believes itself inside d_safe of a neighbour (a start the
//! scenario refuses, or a fault beyond the margins) may only take the moves within 67.5° of
//! straight away from it, ‖D‖ cos 67.5° or more along D (hover is masked, unless nothing
//! else is left). Then neither hovers nor flies parallel to the other: (δ_a − δ_b) · T > 0,
//! and the gap grows every slot until the pair is d_safe apart.
//!
//! # Rounding
//!
//! The mask computes in f32 on the view's f32 positions; the guarantee is on true positions
//! (f64 in the simulator, strictly: a pair closer than d_safe is a collision). Under
//! [`CollisionRule::Reachable`] the reach test keeps d_safe + m_n + ε, and a pair believed
//! within d_safe + ε counts as inside, with ε = [`rounding_allowance_m`] = d_area · 2⁻¹⁷
//! (7.6 mm at 1000 m). The derivation: coordinates are at most X = 2 d_area in magnitude
//! (area, one step, the margins' excursions), and every f32 operation errs by at most half
//! an ulp, ≤ X 2⁻²⁴ = d_area 2⁻²³. Per axis the computed offset D + δ_a − δ_b differs from the
//! true one by the rounding of the two positions into the view (2), of the two steps V_max τ e
//! (2), of the two additions (2), of the subtraction (1) and of the simulator's own f64
//! motion and clamping into the area (≤ 6, both UAVs, while their own GNSS bounds hold; the
//! simulator counts a slot where one fails as a failed bound), 13 d_area 2⁻²³ in all, √2 times that
//! in the plane (18.4 d_area 2⁻²³); squaring and comparing adds under 4 d_area 2⁻²³ (the
//! square, the sum of the two squares and (d_safe + m_n + ε)², relative 2⁻²⁴ each, of
//! distances ≤ X), and f32 d_safe itself at most d_area 2⁻²⁴. The sum, under 23 d_area 2⁻²³,
//! is less than half of ε = 64 d_area 2⁻²³, so a move clear of the reach ends
//! at least d_safe + ε/2 from the neighbour. The separating test needs no ε: a true T · δ_a
//! short of 0 by a rounding changes ‖T + δ_a − δ_b‖² by under 10⁻⁴ d_area m² (4 |δ| times the
//! offset's rounding), against ‖δ_a − δ_b‖² ≥ (2 − √2)(V_max τ)² (234 m² at V_max τ = 20 m)
//! unless both fly the same move (then T stays T, to f64's 10⁻¹³ m per slot, from
//! at least d_safe + ε/2: the inside rule makes a pair nearer than d_safe + ε move apart).
//! Start positions are validated on the positions themselves (`Scenario::validate`).
//!
//! [`CollisionRule::Paper`] keeps the paper's mask, with its escape clause for margins.

use crate::channel::horizontal_distance;
use crate::config::{MAX_GT, MAX_UAV, N_MOVES};
use crate::moves::{next_position, DIRECTIONS, HOVER};
pub use crate::params::CollisionRule;
use crate::params::Params;
use crate::real::sqrt_f32;
use crate::view::{LocalView, Neighbor};

/// How far the UAV's true position may be from its own estimate per axis, m: k σ with
/// k = [`Params::gnss_k`] (one axis exceeds it with probability below p/2).
#[inline]
pub fn own_margin_m(p: &Params) -> f32 {
    p.gnss_k * p.gnss_sigma_m
}

/// How far neighbour `n`'s true offset may be from the believed one, m: k √2 σ with
/// k = [`Params::gnss_k`] (the difference of two independent 2-D errors, longer than that
/// with probability p) plus V_max τ per slot of the report's age.
#[inline]
pub fn neighbor_margin_m(p: &Params, n: &Neighbor) -> f32 {
    p.gnss_k * core::f32::consts::SQRT_2 * p.gnss_sigma_m
        + p.v_max_mps * p.tau_s * f32::from(n.age_slots)
}

/// The allowance ε for rounding that [`CollisionRule::Reachable`] adds to every neighbour's
/// margin, m: d_area · 2⁻¹⁷ (7.6 mm at 1000 m). It covers, with a factor above 2 to spare, how
/// far the mask's f32 offsets can be from the offsets of the simulator's (or the vehicle's)
/// true positions (module docs, "Rounding").
#[inline]
pub fn rounding_allowance_m(p: &Params) -> f32 {
    p.area_m * ROUNDING_SHARE
}

/// ε / d_area = 2⁻¹⁷.
const ROUNDING_SHARE: f32 = 1.0 / 131_072.0;

/// Masks of one UAV for one slot. `true` = allowed.
#[derive(Debug, Clone, PartialEq)]
pub struct Masks {
    sch: [bool; MAX_GT + 1],
    tra: [bool; N_MOVES],
    num_gts: usize,
    num_covered: usize,
    forced_hover: bool,
}

impl Masks {
    /// Scheduling mask over K + 1 actions: GT indices 0…K−1, then "no GT" at index K.
    #[inline]
    pub fn sch(&self) -> &[bool] {
        self.sch.get(..self.num_gts + 1).unwrap_or(&self.sch)
    }

    /// Trajectory mask over the 9 moves.
    #[inline]
    pub fn tra(&self) -> &[bool; N_MOVES] {
        &self.tra
    }

    /// Index of the "no GT" scheduling action (= K).
    #[inline]
    pub fn no_gt(&self) -> usize {
        self.num_gts
    }

    /// Whether GT `k` is in the coverage set.
    #[inline]
    pub fn covered(&self, k: usize) -> bool {
        k < self.num_gts && self.sch[k]
    }

    /// |𝒦^cov_u|.
    #[inline]
    pub fn num_covered(&self) -> usize {
        self.num_covered
    }

    /// Whether every move failed `eq:action_masking` and hover was allowed as the fallback.
    #[inline]
    pub fn forced_hover(&self) -> bool {
        self.forced_hover
    }
}

/// A transmitter whose power a GT receives, as the UAV's view names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transmitter {
    /// The UAV itself.
    Own,
    /// Neighbour `i` of the view (`view.neighbors[i]`).
    Neighbor(usize),
}

/// Power GT `k` receives from `tx`, W, from the positions in the view (0 for an index out of
/// range): the terms [`coverage_sinr`] adds up.
#[inline]
pub fn received_power(view: &LocalView, p: &Params, tx: Transmitter, k: usize) -> f32 {
    let Some(gt) = view.gts.get(k) else {
        return 0.0;
    };
    let (x, y) = match tx {
        Transmitter::Own => (view.x, view.y),
        Transmitter::Neighbor(i) => match view.neighbors.get(i) {
            Some(n) => (n.x, n.y),
            None => return 0.0,
        },
    };
    p.channel.received_w(horizontal_distance(x, y, gt.x, gt.y))
}

/// Worst-case coverage SINR of GT `k` for the UAV of `view` (linear): own received power over
/// noise plus the power of every neighbour (summed in neighbour order). Returns 0 for `k` out
/// of range.
pub fn coverage_sinr(view: &LocalView, p: &Params, k: usize) -> f32 {
    if k >= view.gts.len() {
        return 0.0;
    }
    let signal = received_power(view, p, Transmitter::Own, k);
    let mut interference = 0.0f32;
    for i in 0..view.neighbors.len() {
        interference += received_power(view, p, Transmitter::Neighbor(i), k);
    }
    p.channel.sinr(signal, interference)
}

/// Whether GT `k` is covered: [`coverage_sinr`] ≥ γ_th (NaN compares false: a corrupt view
/// covers nothing).
#[inline]
pub fn covered(view: &LocalView, p: &Params, k: usize) -> bool {
    coverage_sinr(view, p, k) >= p.gamma_th
}

/// Whether a move keeps the UAV inside [0, d_area]² (from outside the margin-shrunk area, the
/// moves that bring it nearer are allowed) and apart from every neighbour by `p.collision`:
/// [`CollisionRule::Reachable`] as in the module docs, or [`CollisionRule::Paper`], at least
/// d_safe from every neighbour's current position (`eq:action_masking`) with the margins of
/// the module docs, inside a neighbour's margin the moves that keep d_safe and take it
/// farther.
pub fn move_allowed(view: &LocalView, p: &Params, action: usize) -> bool {
    move_allowed_keeping(view, p, action, &keep_distances(view, p))
}

/// d_safe + [`neighbor_margin_m`] of every neighbour, in view order (computed once per mask).
#[inline]
fn keep_distances(view: &LocalView, p: &Params) -> [f32; MAX_UAV - 1] {
    let mut keep = [0.0f32; MAX_UAV - 1];
    for (k, n) in keep.iter_mut().zip(&view.neighbors) {
        *k = p.d_safe_m + neighbor_margin_m(p, n);
    }
    keep
}

/// [`move_allowed`] with each neighbour's keep distance given.
///
/// Kept out of line: inlined into the nine-move loop of the masks it costs ~2.5 KB of flash
/// on Cortex-M4 for about 1 % fewer instructions per mask.
#[inline(never)]
fn move_allowed_keeping(
    view: &LocalView,
    p: &Params,
    action: usize,
    keep: &[f32; MAX_UAV - 1],
) -> bool {
    let (nx, ny) = next_position(view.x, view.y, action, p.v_max_mps, p.tau_s);
    // `eq:move`, the area box, shrunk by the own position's margin.
    let m = own_margin_m(p);
    let (lo, hi) = (m, p.area_m - m);
    let inside = nx >= lo && nx <= hi && ny >= lo && ny <= hi;
    // A UAV that believes itself outside the allowed box (GNSS error, the margin) may take the
    // moves that bring it nearer on one axis without taking it farther on the other; inside
    // the box this never applies. Per axis, not the sum: a diagonal move that gains more on
    // one axis than it loses on the other would still carry the true position out of the
    // area on the second.
    let excess = |v: f32| (lo - v).max(0.0) + (v - hi).max(0.0);
    let (ex, ey) = (excess(view.x), excess(view.y));
    let (nex, ney) = (excess(nx), excess(ny));
    let nearer = nex <= ex && ney <= ey && nex + ney < ex + ey;
    // Inside a neighbour's margin (but not inside d_safe) the moves that take the UAV farther
    // from it are allowed, so two UAVs that drifted into each other's margins separate
    // instead of hovering; with no margin this adds nothing.
    if !(inside || nearer) {
        return false;
    }
    match p.collision {
        CollisionRule::Reachable => view
            .neighbors
            .iter()
            .zip(keep)
            .all(|(n, &k)| kept_apart(view, p, action, (nx, ny), n, k)),
        CollisionRule::Paper => view.neighbors.iter().zip(keep).all(|(n, &k)| {
            let d = horizontal_distance(nx, ny, n.x, n.y);
            d >= k || (d >= p.d_safe_m && d > horizontal_distance(view.x, view.y, n.x, n.y))
        }),
    }
}

/// A little below cos 67.5°: the three moves nearest to a direction (two when it lies half
/// way between two moves) have at least this share of their length along it, with room for
/// rounding; the perpendicular ones do not.
const AWAY_COS: f32 = 0.38;

/// [`CollisionRule::Reachable`] (keeps `eq:uav_collision`) for move `action` (ending at `next`)
/// against neighbour `n` kept `keep` = d_safe + its margin away: hover, a separating move, or
/// a move clear of the neighbour's reach (module docs). A UAV that believes itself inside d_safe of `n` (only a
/// fault or a start the scenario refuses puts it there) may take only the moves within 67.5°
/// of straight away from it; hover is then masked, so a forced hover is the only way to
/// stay.
#[inline]
fn kept_apart(
    view: &LocalView,
    p: &Params,
    action: usize,
    next: (f32, f32),
    n: &Neighbor,
    keep: f32,
) -> bool {
    let (dx, dy) = (view.x - n.x, view.y - n.y);
    let d2 = dx * dx + dy * dy;
    // d_safe + ε: a pair within the rounding allowance of d_safe counts as inside, so it moves
    // apart instead of flying parallel on the boundary (module docs, "Rounding").
    let eps = rounding_allowance_m(p);
    let inside = d2 < (p.d_safe_m + eps) * (p.d_safe_m + eps);
    if action == HOVER {
        return !inside;
    }
    let e = DIRECTIONS.get(action).copied().unwrap_or([0.0, 0.0]);
    let margin = keep - p.d_safe_m;
    let away = dx * e[0] + dy * e[1];
    if inside {
        away >= margin.max(sqrt_f32(d2) * AWAY_COS)
    } else {
        away >= margin || clear_of_reach(next, n, p, keep + eps)
    }
}

/// Whether (`nx`, `ny`) is at least `keep` from each of the 9 positions neighbour `n` can
/// reach from its report in one slot (squared distances: no square root).
#[inline]
fn clear_of_reach((nx, ny): (f32, f32), n: &Neighbor, p: &Params, keep: f32) -> bool {
    let keep2 = keep * keep;
    (0..N_MOVES).all(|b| {
        let (rx, ry) = next_position(n.x, n.y, b, p.v_max_mps, p.tau_s);
        let (dx, dy) = (nx - rx, ny - ry);
        dx * dx + dy * dy >= keep2
    })
}

/// Computes both masks for one UAV.
///
/// - Scheduling: GT k is allowed iff γ^cov_{u,k} ≥ γ_th; "no GT" (index K) is allowed only
///   when no GT is covered, so exactly one of the two kinds is ever available.
/// - Trajectory: `p.collision`'s rule ([`move_allowed`]); if every move is masked, hover is
///   forced (under [`CollisionRule::Reachable`] only when hover leaves the area box).
pub fn compute(view: &LocalView, p: &Params) -> Masks {
    build(view, p, |k| covered(view, p, k))
}

/// [`compute`] with the received powers supplied: `power(tx, k)` must equal
/// [`received_power`]`(view, p, tx, k)` bit for bit. A host holding every UAV's view can then
/// compute each UAV–GT power once per slot instead of once per view that sees the UAV.
pub fn compute_with_powers(
    view: &LocalView,
    p: &Params,
    power: impl Fn(Transmitter, usize) -> f32,
) -> Masks {
    build(view, p, |k| {
        // The sums of coverage_sinr, in its order.
        let mut interference = 0.0f32;
        for i in 0..view.neighbors.len() {
            interference += power(Transmitter::Neighbor(i), k);
        }
        p.channel.sinr(power(Transmitter::Own, k), interference) >= p.gamma_th
    })
}

/// Both masks, with GT coverage decided by `covered`.
#[inline]
fn build(view: &LocalView, p: &Params, covered: impl Fn(usize) -> bool) -> Masks {
    let k_total = view.num_gts();
    let mut sch = [false; MAX_GT + 1];
    let mut num_covered = 0;
    for k in 0..k_total {
        if covered(k) {
            if let Some(s) = sch.get_mut(k) {
                *s = true;
                num_covered += 1;
            }
        }
    }
    if let Some(s) = sch.get_mut(k_total) {
        *s = num_covered == 0;
    }
    let mut tra = [false; N_MOVES];
    let mut any = false;
    let keep = keep_distances(view, p);
    for (a, slot) in tra.iter_mut().enumerate() {
        *slot = move_allowed_keeping(view, p, a, &keep);
        any |= *slot;
    }
    if !any {
        tra[HOVER] = true;
    }
    Masks {
        sch,
        tra,
        num_gts: k_total,
        num_covered,
        forced_hover: !any,
    }
}
