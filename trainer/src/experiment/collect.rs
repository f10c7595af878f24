//! Job results → the experiment's files: load ([`super::load`]), build the figures
//! ([`super::figures`]), render them ([`super::table`]). Reads only the job tree; a missing job
//! is reported, never invented.

use super::curves::training_curves;
use super::define::{Experiment, Protocol, Seeds};
use super::figures::{profiles, results_table, stats_table, summary, sweep_charts};
use super::load::{gather, gather_curves};
use super::load::{Curves, Results};
use super::reliance::reliance;
use super::table::Output;
use crate::error::{At, Result};
use std::path::{Path, PathBuf};

/// What a collection wrote and what it could not find.
#[derive(Debug, Default)]
pub struct Collected {
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Jobs without results.
    pub missing: Vec<String>,
}

/// Writes every output of `exp` into `out/<exp>/` from the results made under `proto`.
pub fn collect(exp: Experiment, out: &Path, seeds: Seeds, proto: Protocol) -> Result<Collected> {
    let dir = out.join(exp.name());
    std::fs::create_dir_all(&dir).at(&dir)?;
    let mut c = Collected::default();
    let results = gather(exp, out, seeds, proto, &mut c.missing);
    let curves = gather_curves(exp, out, seeds);
    for o in outputs(exp, &results, &curves)? {
        c.files.push(o.write(&dir)?);
    }
    Ok(c)
}

/// Every output of `exp`, in the order they are written.
pub fn outputs(exp: Experiment, results: &Results, curves: &Curves) -> Result<Vec<Output>> {
    if exp == Experiment::RuleReliance {
        return reliance(exp, curves);
    }
    let mut v = vec![
        Output::csv("results.csv", results_table(exp, results)),
        Output::csv("stats.csv", stats_table(exp, results)),
        Output::markdown("table.md", summary(exp, results)),
    ];
    if exp.is_curve() {
        v.extend(training_curves(exp, results, curves));
    }
    if exp == Experiment::RewardConvergence {
        v.extend(profiles(exp, results));
    }
    if exp.is_sweep() {
        v.extend(sweep_charts(exp, results));
    }
    Ok(v)
}
