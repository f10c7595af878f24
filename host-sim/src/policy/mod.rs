//! The policy interface the simulator calls each slot, and the policies that ship with it.
//!
//! A policy sees, for every UAV, exactly what that UAV knows (its [`LocalView`]) and the masks
//! `onboard` computed from it, and writes one [`Decision`] per UAV. Decentralized policies
//! (everything that flies) use only `views[u]` and `masks[u]` for UAV u; the centralized
//! heuristic `aoi-hungarian` may read all of them. The simulator executes a decision only if the
//! masks allow it (see [`crate::sim`]).

mod heuristics;
mod random;

pub use heuristics::{AoiHungarian, AoiStoLite, WiLyap};
pub use random::RandomPolicy;

use crate::rng::Rng;
use crate::scenario::Scenario;
use onboard::mask::Masks;
use onboard::LocalView;

/// One UAV's decision for one slot: a_u(t) = (k_u, v_u, L^int_u).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Decision {
    /// Scheduled GT index, or K for "no GT".
    pub gt: usize,
    /// Trajectory action index (0 = hover, 1…8 = directions).
    pub mv: usize,
    /// Index into the checkpoint-interval set 𝓛^int.
    pub interval: usize,
}

/// Everything a policy may read in one slot.
pub struct SlotContext<'a> {
    /// The slot t, counted from 1.
    pub t: usize,
    /// The scenario being simulated.
    pub scenario: &'a Scenario,
    /// Onboard constants of the scenario.
    pub params: &'a onboard::Params,
    /// Local view of each UAV, by UAV id.
    pub views: &'a [LocalView],
    /// Masks of each UAV, by UAV id.
    pub masks: &'a [Masks],
}

/// A policy for all UAVs of the swarm.
pub trait Policy {
    /// The name the CLI knows it by.
    fn name(&self) -> &str;
    /// Writes one decision per UAV into `out` (`out.len()` = U). `rng` is the policy stream.
    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]);
}

/// Names of the policies [`by_name`] builds.
pub const POLICY_NAMES: [&str; 4] = ["random", "aoi-sto-lite", "aoi-hungarian", "wi-lyap"];

/// Builds a policy by its CLI name.
pub fn by_name(name: &str) -> Result<Box<dyn Policy>, String> {
    match name {
        "random" => Ok(Box::new(RandomPolicy)),
        "aoi-sto-lite" => Ok(Box::new(AoiStoLite)),
        "aoi-hungarian" => Ok(Box::new(AoiHungarian)),
        "wi-lyap" => Ok(Box::new(WiLyap::default())),
        _ => Err(format!(
            "unknown policy `{name}` (known: {})",
            POLICY_NAMES.join(", ")
        )),
    }
}
