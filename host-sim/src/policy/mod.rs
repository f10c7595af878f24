//! The policy interface the simulator calls each slot, and the policies that ship with it.
//!
//! A policy sees, for every UAV, exactly what that UAV knows (its [`LocalView`]) and the masks
//! `onboard` computed from it, and writes one [`Decision`] per UAV. Decentralized policies
//! (everything that flies) use only `views[u]` and `masks[u]` for UAV u; the centralized
//! heuristic `aoi-hungarian` may read all of them. The simulator executes a decision only if the
//! masks allow it (see [`crate::sim`]).

mod error;
mod heuristics;
mod hil;
mod monitored;
mod onboard_policies;
mod random;
mod view_dump;

pub use error::{PolicyError, ShapeMismatch};
pub use heuristics::{AoiHungarian, AoiStoLite, WiLyap};
pub use hil::{HilError, HilPolicy, Machine};
pub use monitored::Monitored;
pub use onboard_policies::{F32Policy, Q8Policy, RuleOnly};
pub use random::RandomPolicy;
pub use view_dump::ViewDump;

use crate::rng::Rng;
use crate::scenario::Scenario;
use onboard::mask::Masks;
use onboard::LocalView;
use serde::Serialize;

pub use onboard::decide::Decision;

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
    /// Whether each UAV still flies (a lost UAV's decision is not executed; centralized
    /// policies leave it out).
    pub active: &'a [bool],
}

/// Values of the three heads.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Heads {
    /// Scheduling head (K + 1).
    pub sch: Vec<f32>,
    /// Trajectory head (9).
    pub tra: Vec<f32>,
    /// Interval head (|𝓛^int|).
    pub int: Vec<f32>,
}

/// What one UAV's decision was made of (the `decision` object of `--trace-decisions`).
#[derive(Debug, Clone, PartialEq)]
pub struct DecisionDetails {
    /// The normalized observation.
    pub obs: Vec<f32>,
    /// Scheduling mask (true = allowed).
    pub masks_sch: Vec<bool>,
    /// Trajectory mask.
    pub masks_tra: Vec<bool>,
    /// The prior's target k*.
    pub target: Option<usize>,
    /// Rule priors.
    pub priors: Heads,
    /// Learned logits (None without a network).
    pub learned: Option<Heads>,
    /// Gates ζ (None without a network).
    pub gates: Option<[f32; 3]>,
    /// Fused logits.
    pub fused: Heads,
    /// Chosen action indices: GT, move, interval index.
    pub chosen: [usize; 3],
}

/// A policy for all UAVs of the swarm.
pub trait Policy {
    /// The name the CLI knows it by.
    fn name(&self) -> &str;
    /// Writes one decision per UAV into `out` (`out.len()` = U). `rng` is the policy stream.
    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]);
    /// Called after the simulator enforced the masks and resolved the GT conflicts of the
    /// slot `act` decided: `served[u]` is what UAV `u` executes (its GT is the one it serves).
    /// The liveness monitor learns progress from it, not from what the policy asked for.
    fn served(&mut self, _ctx: &SlotContext<'_>, _served: &[Decision]) {}
    /// Called before the first slot of every episode (recurrent policies reset their state).
    fn begin_episode(&mut self) {}
    /// Asks the policy to keep [`DecisionDetails`] of its last decisions (for traces).
    fn record_details(&mut self, _on: bool) {}
    /// Details of UAV `u`'s last decision, if the policy records them.
    fn details(&self, _u: usize) -> Option<&DecisionDetails> {
        None
    }
    /// Whether the liveness monitor's rule prior decided UAV `u`'s last slot (`None`: no
    /// monitor).
    fn rule_prior_decided(&self, _u: usize) -> Option<bool> {
        None
    }
    /// Stalls the liveness monitor handed to the rule prior this episode (`None`: no monitor).
    fn monitor_stalls(&self) -> Option<u32> {
        None
    }
    /// One line about the policy's link after a run (a HIL policy: decisions, replies that
    /// failed their frame check, wall time per decision); `None` for a policy without one.
    fn link_report(&self) -> Option<String> {
        None
    }
    /// Why the policy cannot go on (a HIL link that failed), taken once: the run stops after
    /// the slot with this error.
    fn take_failure(&mut self) -> Option<PolicyError> {
        None
    }
    /// Whether the policy was learned for its swarm (a model): the liveness monitor's
    /// lost-partner fallback applies to it, not to a heuristic built for any swarm.
    fn learned(&self) -> bool {
        false
    }
    /// Whether the policy can fly `scenario` (a model built for other dimensions cannot).
    fn check_scenario(&self, _scenario: &Scenario) -> Result<(), PolicyError> {
        Ok(())
    }
}

/// Names of the built-in policies [`by_name`] knows (besides `model:FILE` and `model-f32:FILE`).
pub const POLICY_NAMES: [&str; 5] = [
    "random",
    "rule-only",
    "aoi-sto-lite",
    "aoi-hungarian",
    "wi-lyap",
];

/// Builds a policy by its CLI name: a built-in name, `model:FILE.q8` (int8 onboard path) or
/// `model-f32:FILE.safetensors` (f32 onboard path).
pub fn by_name(name: &str) -> Result<Box<dyn Policy>, PolicyError> {
    let read = |path: &str| {
        std::fs::read(path).map_err(|source| PolicyError::ModelFile {
            path: path.to_string(),
            source,
        })
    };
    fn model(path: &str) -> impl Fn(crate::model::ModelError) -> PolicyError + '_ {
        move |source| PolicyError::Model {
            path: path.to_string(),
            source,
        }
    }
    if let Some(path) = name.strip_prefix("model:") {
        let p = Q8Policy::new(name.to_string(), read(path)?).map_err(model(path))?;
        return Ok(Box::new(p));
    }
    if let Some(rest) = name.strip_prefix("hil:qemu:") {
        // [MACHINE:]FIRMWARE.elf[@MODEL.q8]
        let (machine, rest) = hil::Machine::split(rest);
        let (fw, model) = match rest.split_once('@') {
            Some((f, m)) => (f, Some(m)),
            None => (rest, None),
        };
        return Ok(Box::new(HilPolicy::qemu(
            name.to_string(),
            machine,
            fw,
            model,
        )?));
    }
    if let Some(rest) = name.strip_prefix("hil:serial:") {
        // PORT[@BAUD][@MODEL.q8]: a number after the first @ is the baud rate.
        let mut parts = rest.splitn(3, '@');
        let port = parts.next().unwrap_or_default();
        let (mut baud, mut model) = (115_200, None);
        for part in parts {
            match part.parse::<u32>() {
                Ok(b) if model.is_none() => baud = b,
                _ => model = Some(part),
            }
        }
        return Ok(Box::new(HilPolicy::serial(
            name.to_string(),
            port,
            baud,
            model,
        )?));
    }
    if name.starts_with("hil:") {
        return Err(PolicyError::UnknownHilLink(name.to_string()));
    }
    if let Some(path) = name.strip_prefix("model-f32:") {
        let fp = crate::model::FloatPolicy::from_safetensors(&read(path)?).map_err(model(path))?;
        return Ok(Box::new(F32Policy::new(name.to_string(), fp)));
    }
    match name {
        "random" => Ok(Box::new(RandomPolicy)),
        "adversarial" => Ok(Box::new(random::Adversarial)),
        "rule-only" => Ok(Box::new(RuleOnly::default())),
        "aoi-sto-lite" => Ok(Box::new(AoiStoLite)),
        "aoi-hungarian" => Ok(Box::new(AoiHungarian)),
        "wi-lyap" => Ok(Box::new(WiLyap::default())),
        _ => Err(PolicyError::Unknown(name.to_string())),
    }
}
