//! Running episodes and summarizing them: the figures of the CLI table (SPEC §7 metrics).

use crate::policy::{Monitored, Policy, PolicyError};
use crate::rng::episode_seed;
use crate::scenario::{Layout, Scenario, ScenarioError};
use crate::sim::Env;
use crate::trace::TraceWriter;
use serde::{Deserialize, Serialize};
use std::io;

pub use crate::summary::{nullable, EpisodeSummary};

/// Runs one episode to its end, writing every slot to `trace` if given.
pub fn run_episode(
    scenario: &Scenario,
    policy: &mut dyn Policy,
    episode: u64,
    seed: u64,
    trace: Option<&mut TraceWriter>,
) -> Result<EpisodeSummary, RunError> {
    run_episode_observed(scenario, policy, episode, seed, trace, &mut |_| {})
}

/// [`run_episode`], handing the environment to `after_slot` after every slot (its views are
/// the ones the slot's decisions were made from). The one episode loop of the workspace: the
/// CLI runs, the experiments, calibration and the agreement figures all go through it.
pub fn run_episode_observed(
    scenario: &Scenario,
    policy: &mut dyn Policy,
    episode: u64,
    seed: u64,
    mut trace: Option<&mut TraceWriter>,
    after_slot: &mut dyn FnMut(&Env),
) -> Result<EpisodeSummary, RunError> {
    let mut env = Env::new(scenario, seed)?;
    policy.check_scenario(scenario).map_err(RunError::Policy)?;
    if scenario.layout == Layout::Random {
        if let Some(w) = trace.as_deref_mut() {
            w.layout(episode, &env.gt_layout())?;
        }
    }
    // The liveness monitor, where the scenario turns it on, over whatever policy flies.
    let mut monitored;
    let policy: &mut dyn Policy = if scenario.monitor.enabled {
        monitored = Monitored::new(policy, scenario.num_uavs);
        &mut monitored
    } else {
        policy
    };
    let decisions = trace.as_ref().is_some_and(|w| w.decisions());
    policy.record_details(decisions);
    policy.begin_episode();
    while !env.done() {
        let report = env.step(policy, trace.is_some());
        if let Some(e) = policy.take_failure() {
            return Err(RunError::Policy(e));
        }
        if let Some(w) = trace.as_deref_mut() {
            let details: Vec<_> = (0..scenario.num_uavs).map(|u| policy.details(u)).collect();
            let by_rule: Vec<_> = (0..scenario.num_uavs)
                .map(|u| policy.rule_prior_decided(u))
                .collect();
            w.slot(episode, &report, &details, &by_rule)?;
        }
        after_slot(&env);
    }
    let mut summary = EpisodeSummary::from_totals(episode, seed, env.totals());
    summary.monitor_stalls = policy.monitor_stalls().map_or(0, u64::from);
    if let Some(w) = trace {
        w.episode(&summary)?;
    }
    Ok(summary)
}

/// Runs `episodes` episodes seeded from `run_seed` (episode e uses [`episode_seed`]).
pub fn run_episodes(
    scenario: &Scenario,
    policy: &mut dyn Policy,
    episodes: u64,
    run_seed: u64,
    trace: Option<&mut TraceWriter>,
) -> Result<Vec<EpisodeSummary>, RunError> {
    run_episodes_observed(scenario, policy, episodes, run_seed, trace, &mut |_| {})
}

/// [`run_episodes`] with [`run_episode_observed`]'s `after_slot`.
pub fn run_episodes_observed(
    scenario: &Scenario,
    policy: &mut dyn Policy,
    episodes: u64,
    run_seed: u64,
    mut trace: Option<&mut TraceWriter>,
    after_slot: &mut dyn FnMut(&Env),
) -> Result<Vec<EpisodeSummary>, RunError> {
    (0..episodes)
        .map(|e| {
            run_episode_observed(
                scenario,
                policy,
                e,
                episode_seed(run_seed, e),
                trace.as_deref_mut(),
                after_slot,
            )
        })
        .collect()
}

/// Why a run failed.
#[derive(Debug)]
pub enum RunError {
    /// The scenario is invalid.
    Scenario(ScenarioError),
    /// Writing the trace failed.
    Io(io::Error),
    /// The policy cannot fly this scenario, or stopped.
    Policy(PolicyError),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Scenario(e) => e.fmt(f),
            RunError::Io(e) => write!(f, "writing the trace: {e}"),
            RunError::Policy(e) => write!(f, "--policy: {e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<ScenarioError> for RunError {
    fn from(e: ScenarioError) -> Self {
        RunError::Scenario(e)
    }
}

impl From<io::Error> for RunError {
    fn from(e: io::Error) -> Self {
        RunError::Io(e)
    }
}

/// Mean and half-width of the 95 % confidence interval (Student t) of `xs`; NaN entries are
/// skipped. The half-width is 0 for fewer than two values.
pub fn mean_ci95(xs: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let v: Vec<f64> = xs.into_iter().filter(|x| !x.is_nan()).collect();
    let n = v.len();
    if n == 0 {
        return (f64::NAN, 0.0);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    // Two-sided 97.5 % quantiles of Student's t for 1…30 degrees of freedom.
    const T975: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    let t = T975.get(n - 2).copied().unwrap_or(1.960);
    (mean, t * (var / n as f64).sqrt())
}

/// Mean ± 95 % interval of every figure over a run's episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSummary {
    /// Policy name.
    pub policy: String,
    /// Scenario name.
    pub scenario: String,
    /// Number of episodes.
    pub episodes: usize,
    /// (mean, 95 % half-width) of LP AoI, s.
    #[serde(deserialize_with = "nullable::pair")]
    pub aoi_lp: (f64, f64),
    /// SP AoI, s.
    #[serde(deserialize_with = "nullable::pair")]
    pub aoi_sp: (f64, f64),
    /// Objective P1.
    #[serde(deserialize_with = "nullable::pair")]
    pub objective: (f64, f64),
    /// LP PSR.
    #[serde(deserialize_with = "nullable::pair")]
    pub psr_lp: (f64, f64),
    /// SP PSR.
    #[serde(deserialize_with = "nullable::pair")]
    pub psr_sp: (f64, f64),
    /// Return.
    #[serde(rename = "return")]
    #[serde(deserialize_with = "nullable::pair")]
    pub ret: (f64, f64),
    /// Total collisions over the run.
    pub collisions: u64,
    /// Total boundary violations over the run.
    pub boundary: u64,
    /// Episodes ended by energy before T.
    pub energy_violations: u64,
    /// Total masked decisions replaced.
    pub mask_violations: u64,
    /// Every episode.
    pub per_episode: Vec<EpisodeSummary>,
}

impl RunSummary {
    /// Aggregates episodes.
    pub fn new(policy: &str, scenario: &str, eps: Vec<EpisodeSummary>) -> Self {
        let col = |f: fn(&EpisodeSummary) -> f64| mean_ci95(eps.iter().map(f));
        RunSummary {
            policy: policy.into(),
            scenario: scenario.into(),
            episodes: eps.len(),
            aoi_lp: col(|e| e.aoi_lp),
            aoi_sp: col(|e| e.aoi_sp),
            objective: col(|e| e.objective),
            psr_lp: col(|e| e.psr_lp),
            psr_sp: col(|e| e.psr_sp),
            ret: col(|e| e.ret),
            collisions: eps.iter().map(|e| e.collisions).sum(),
            boundary: eps.iter().map(|e| e.boundary).sum(),
            energy_violations: eps.iter().map(|e| u64::from(e.energy_violation)).sum(),
            mask_violations: eps.iter().map(|e| e.mask_violations).sum(),
            per_episode: eps,
        }
    }
}

/// One policy's objective P1 against a baseline's on the same episodes (`host-sim compare
/// --baseline`): with `layout = random` every episode flies its own layout, so these are
/// per-layout figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Against {
    /// The geometric mean over the episodes of P1 / P1 of the baseline (P1 floored at 10⁻⁹ so
    /// that a zero cannot make it infinite or NaN).
    pub ratio: f64,
    /// Episodes where the policy's P1 exceeds the baseline's.
    pub worse: usize,
    /// Episodes compared.
    pub episodes: usize,
}

/// [`Against`] of `run` against `baseline`, pairing episodes by index (both flew the same
/// seeds); `None` if their episode counts differ or are 0.
pub fn against(run: &RunSummary, baseline: &RunSummary) -> Option<Against> {
    let (a, b) = (&run.per_episode, &baseline.per_episode);
    if a.len() != b.len() || a.is_empty() {
        return None;
    }
    let floor = |x: f64| x.max(1e-9);
    let log_sum: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (floor(x.objective) / floor(y.objective)).ln())
        .sum();
    Some(Against {
        ratio: (log_sum / a.len() as f64).exp(),
        worse: a
            .iter()
            .zip(b)
            .filter(|(x, y)| x.objective > y.objective)
            .count(),
        episodes: a.len(),
    })
}

/// Formats run summaries as an aligned text table, one row per run.
pub fn table(runs: &[RunSummary]) -> String {
    let f = |(m, h): (f64, f64), prec: usize| {
        if m.is_nan() {
            "-".to_string()
        } else {
            format!("{m:.prec$} ± {h:.prec$}")
        }
    };
    let header = [
        "policy",
        "LP AoI (s)",
        "SP AoI (s)",
        "objective P1",
        "LP PSR",
        "SP PSR",
        "return",
        "coll.",
        "bound.",
        "energy",
    ];
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            vec![
                r.policy.clone(),
                f(r.aoi_lp, 2),
                f(r.aoi_sp, 3),
                f(r.objective, 2),
                f(r.psr_lp, 3),
                f(r.psr_sp, 3),
                f(r.ret, 0),
                r.collisions.to_string(),
                r.boundary.to_string(),
                r.energy_violations.to_string(),
            ]
        })
        .collect();
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in &rows {
        for (w, c) in width.iter_mut().zip(row) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: Vec<String>| {
        let mut s = String::new();
        for (i, (c, w)) in cells.iter().zip(&width).enumerate() {
            let pad = w - c.chars().count();
            if i == 0 {
                s.push_str(c);
                s.push_str(&" ".repeat(pad));
            } else {
                s.push_str("  ");
                s.push_str(&" ".repeat(pad));
                s.push_str(c);
            }
        }
        s.trim_end().to_string()
    };
    let mut out = line(header.iter().map(|h| h.to_string()).collect());
    out.push('\n');
    for row in rows {
        out.push_str(&line(row));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(p1: &[f64]) -> RunSummary {
        let eps = p1
            .iter()
            .enumerate()
            .map(|(i, &o)| {
                // Every other field at its zero, through the file format.
                serde_json::from_value(serde_json::json!({
                    "episode": i, "seed": 0, "slots": 1, "return": 0.0, "aoi_lp": 0.0,
                    "aoi_sp": 0.0, "objective": o, "psr_lp": 0.0, "psr_sp": 0.0,
                    "collisions": 0, "boundary": 0, "energy_violation": false,
                    "mask_violations": 0
                }))
                .unwrap()
            })
            .collect();
        RunSummary::new("p", "s", eps)
    }

    /// Ratios 2, ½ and 1 have geometric mean 1; one episode is worse; a zero P1 is floored,
    /// not infinite; unequal runs are not compared.
    #[test]
    fn against_by_hand() {
        let a = against(&run(&[200.0, 50.0, 80.0]), &run(&[100.0, 100.0, 80.0])).unwrap();
        assert!((a.ratio - 1.0).abs() < 1e-12);
        assert_eq!((a.worse, a.episodes), (1, 3));
        let z = against(&run(&[0.0, 4.0]), &run(&[0.0, 1.0])).unwrap();
        assert!((z.ratio - 2.0).abs() < 1e-12, "{}", z.ratio);
        assert!(against(&run(&[1.0]), &run(&[1.0, 2.0])).is_none());
        assert!(against(&run(&[]), &run(&[])).is_none());
    }
}
