//! The trajectory action set 𝒱 = {0} ∪ {v_m}, m = 1…8 (paper Section II-B).
//!
//! Index 0 hovers; index m = 1…8 flies at V_max along angle (m − 1)·45° counter-clockwise from
//! +x. The table holds unit vectors; a velocity is `V_max` times an entry.

use crate::config::N_MOVES;
use crate::real::Real;
use core::f32::consts::FRAC_1_SQRT_2;

/// Index of the hover action.
pub const HOVER: usize = 0;

/// Unit direction of each trajectory action (hover is the zero vector).
pub const DIRECTIONS: [[f32; 2]; N_MOVES] = [
    [0.0, 0.0],
    [1.0, 0.0],
    [FRAC_1_SQRT_2, FRAC_1_SQRT_2],
    [0.0, 1.0],
    [-FRAC_1_SQRT_2, FRAC_1_SQRT_2],
    [-1.0, 0.0],
    [-FRAC_1_SQRT_2, -FRAC_1_SQRT_2],
    [0.0, -1.0],
    [FRAC_1_SQRT_2, -FRAC_1_SQRT_2],
];

/// Flight speed of a trajectory action: 0 for hover, `v_max` otherwise. Out-of-range indices
/// hover.
#[inline]
pub fn speed(action: usize, v_max: f32) -> f32 {
    if action == HOVER || action >= N_MOVES {
        0.0
    } else {
        v_max
    }
}

/// Position after one slot of action `action` at `speed` (`eq:trajectory`:
/// q(t+1) = q(t) + v τ, v = speed · direction), in f32 (onboard) or f64 (the simulator's
/// physics): one definition for both. Out-of-range indices hover.
#[inline]
pub fn trajectory<F: Real>(x: F, y: F, action: usize, speed: F, tau_s: F) -> (F, F) {
    let d = DIRECTIONS.get(action).copied().unwrap_or([0.0, 0.0]);
    let (dx, dy) = (F::from_f64(f64::from(d[0])), F::from_f64(f64::from(d[1])));
    (x + dx * speed * tau_s, y + dy * speed * tau_s)
}

/// [`trajectory`] onboard: f32, at v_max (hover has no direction, so it stays).
#[inline]
pub fn next_position(x: f32, y: f32, action: usize, v_max: f32, tau_s: f32) -> (f32, f32) {
    trajectory(x, y, action, v_max, tau_s)
}
