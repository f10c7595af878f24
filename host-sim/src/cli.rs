//! The command-line arguments both binaries (`host-sim`, `trainer`) share, and the one way a
//! scenario is loaded from a name or file plus `--set` overrides (the binaries and the tests
//! all go through [`load`]).

use crate::scenario::{Scenario, ScenarioError};

/// `--scenario` and `--set`.
#[derive(clap::Args, Debug, Clone, PartialEq, Eq)]
pub struct ScenarioArgs {
    /// Built-in scenario name (see `host-sim scenarios`) or path of a TOML scenario file.
    #[arg(long, default_value = "paper-k20-a1000")]
    pub scenario: String,
    /// Override a scenario field, e.g. `--set W=2e6`, `--set people.lambda_high=2`. Aliases:
    /// U, K, d (area_m), W (bandwidth_hz), rho_oh, rho_lambda (burstiness), T (slots).
    /// `--set mask.collision=paper` flies the paper's trajectory mask (which lets two UAVs that
    /// move at once collide) instead of the collision-free default. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ScenarioArgs {
    /// The scenario with the overrides applied, validated.
    pub fn load(&self) -> Result<Scenario, LoadError> {
        load(&self.scenario, &self.set)
    }
}

/// Why a scenario could not be loaded.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadError {
    /// The name is not a built-in and not a readable, valid TOML file; or the result of the
    /// overrides is not a valid scenario.
    Scenario(ScenarioError),
    /// One override does not apply.
    Set {
        /// The `KEY=VALUE` given.
        assignment: String,
        /// Why.
        err: ScenarioError,
    },
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Scenario(e) => e.fmt(f),
            LoadError::Set { assignment, err } => write!(f, "--set {assignment}: {err}"),
        }
    }
}

impl std::error::Error for LoadError {}

impl From<ScenarioError> for LoadError {
    fn from(e: ScenarioError) -> Self {
        LoadError::Scenario(e)
    }
}

/// Scenario `name_or_path` ([`Scenario::load`]) with every `KEY=VALUE` of `set` applied in
/// order ([`Scenario::set`]), then validated.
pub fn load(name_or_path: &str, set: &[impl AsRef<str>]) -> Result<Scenario, LoadError> {
    let mut s = Scenario::load(name_or_path)?;
    for kv in set {
        let kv = kv.as_ref();
        s.set(kv).map_err(|err| LoadError::Set {
            assignment: kv.to_string(),
            err,
        })?;
    }
    s.validate()?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_apply_in_order_and_name_the_culprit() {
        let s = load("paper-k20-a1000", &["W=2e6", "T=7", "T=9"]).unwrap();
        assert_eq!((s.bandwidth_hz, s.slots), (2e6, 9));
        let e = load("paper-k20-a1000", &["T=7", "nonsense=1"]).unwrap_err();
        assert!(matches!(&e, LoadError::Set { assignment, .. } if assignment == "nonsense=1"));
        assert!(e.to_string().starts_with("--set nonsense=1: "), "{e}");
        // Each override is fine alone; the result is not (validation after all of them).
        let e = load("paper-k20-a1000", &["W=-1"]).unwrap_err();
        assert!(matches!(e, LoadError::Scenario(_)), "{e}");
        assert!(matches!(
            load("no-such-scenario", &[] as &[&str]),
            Err(LoadError::Scenario(_))
        ));
    }
}
