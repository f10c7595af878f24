//! Fixed capacities of the onboard runtime.
//!
//! Every buffer in `onboard` is sized by these constants; a scenario beyond them is rejected
//! when a [`crate::view::LocalView`] or [`crate::Params`] is built, never later. The paper's
//! U = 2 and K ≤ 40 are defaults of the scenario, not limits of the runtime.

/// Largest number of UAVs in a swarm (the UAV itself plus its neighbours).
pub const MAX_UAV: usize = 8;
/// Largest number of ground terminals (GTs) a UAV tracks. 128 so that a set of GTs fits a `u128`
/// bitmask in the assignment search.
pub const MAX_GT: usize = 128;
/// Number of trajectory actions: hover plus M = 8 directions at `V_max`.
pub const N_MOVES: usize = 9;
/// Largest size of the checkpoint-interval set 𝓛^int.
pub const MAX_INTERVALS: usize = 8;
