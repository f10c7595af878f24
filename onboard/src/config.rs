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
// `Params::paper` holds the paper's eight intervals.
const _: () = assert!(MAX_INTERVALS >= 8);
/// Largest hidden width of the gated MLP.
pub const MAX_HIDDEN: usize = 256;
/// Features of the UAV itself in the observation: x/d, y/d, E/E_init.
pub const OWN_FEATURES: usize = 3;
/// Largest number of features per neighbour slot (observation layout 2: relative x/d, y/d,
/// presence, report age; layout 1 has the first two).
pub const NEIGHBOR_FEATURES: usize = 4;
/// Features per GT: relative x/d, y/d, LP AoI, SP AoI, LP queue, SP queue.
pub const GT_FEATURES: usize = 6;
/// Largest observation length (layout 2).
pub const MAX_OBS: usize = OWN_FEATURES + NEIGHBOR_FEATURES * (MAX_UAV - 1) + GT_FEATURES * MAX_GT;
/// Largest output of the head layer: K + 1 scheduling, 9 trajectory, |𝓛^int| interval logits
/// and 3 gate logits.
pub const MAX_OUT: usize = MAX_GT + 1 + N_MOVES + MAX_INTERVALS + 3;
