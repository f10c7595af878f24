//! `trainer stats`: every method's held-out P1 at a point, with interval estimates
//! ([`super::rliable`]): mean and IQM with bootstrap 95 % intervals over runs, the trap
//! episodes, and for the reference method (MA-HEAD-Net) against each other the difference of
//! means and the probability of improvement, each with its interval.
//!
//! Reads a jobs directory (`<jobs>/<point>/<method>/seed<s>/`): a learned job's
//! `manifest.json` (its int8 evaluation, or f32 where there is none or when asked), else its
//! `eval.json` (the heuristics, evaluated on the same held-out episodes).

use super::job_result::{EvalEpisode, JobResult};
use super::rliable::{bootstrap_ci, iqm, mean, pooled, prob_improvement, Estimate, Resample, REPS};
use crate::error::{At, Error, Result};
use crate::train::Manifest;
use std::path::Path;

/// An episode is a trap when its P1 exceeds this multiple of its method's median.
pub const TRAP_FACTOR: f64 = 3.0;

/// One method's held-out P1 at a point: per seed, per episode.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodScores {
    /// Method name (the job directory's).
    pub method: String,
    /// Where the scores came from: `int8`, `f32` (a learned policy) or `eval` (`eval.json`).
    pub path: &'static str,
    /// `runs[s][e]`: P1 of episode e of seed s (seeds in directory order).
    pub runs: Vec<Vec<f64>>,
}

/// Reads every method of `point` under `jobs`; learned methods' int8 evaluation unless `f32`
/// (LSTM-MAPPO has none: f32). Methods in name order, seeds in number order; a seed
/// directory with neither file (unfinished) is skipped.
pub fn load_point(jobs: &Path, point: &str, f32: bool) -> Result<Vec<MethodScores>> {
    let dir = jobs.join(point);
    let mut methods: Vec<String> = std::fs::read_dir(&dir)
        .at(&dir)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    methods.sort();
    let mut out = Vec::new();
    for method in methods {
        let mdir = dir.join(&method);
        let mut seeds: Vec<(u64, std::path::PathBuf)> = std::fs::read_dir(&mdir)
            .at(&mdir)?
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                name.strip_prefix("seed")?
                    .parse()
                    .ok()
                    .map(|s: u64| (s, e.path()))
            })
            .collect();
        seeds.sort();
        let (mut runs, mut path) = (Vec::new(), "eval");
        for (_, s) in seeds {
            let manifest = s.join("manifest.json");
            let eval = s.join("eval.json");
            let episodes: Vec<f64> = if manifest.exists() {
                let m = Manifest::read(&manifest)?;
                let summary = match (&m.eval_int8, f32) {
                    (Some(q), false) => {
                        path = "int8";
                        q
                    }
                    _ => {
                        path = "f32";
                        &m.eval_f32
                    }
                };
                summary.per_episode.iter().map(|e| e.objective).collect()
            } else if eval.exists() {
                let text = std::fs::read_to_string(&eval).at(&eval)?;
                let r: JobResult = serde_json::from_str(&text).at(&eval)?;
                r.episodes
                    .iter()
                    .map(|e: &EvalEpisode| e.objective)
                    .collect()
            } else {
                continue;
            };
            if !episodes.is_empty() {
                runs.push(episodes);
            }
        }
        if !runs.is_empty() {
            out.push(MethodScores { method, path, runs });
        }
    }
    if out.is_empty() {
        return Err(Error::Config(format!(
            "{}: no finished job (manifest.json or eval.json)",
            dir.display()
        )));
    }
    Ok(out)
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Method.
    pub method: String,
    /// Scores' source.
    pub path: &'static str,
    /// Seeds and episodes.
    pub seeds: usize,
    /// Episodes over all seeds.
    pub episodes: usize,
    /// Mean P1 and its interval.
    pub mean: Estimate,
    /// IQM of P1 and its interval.
    pub iqm: Estimate,
    /// Episodes above [`TRAP_FACTOR`] × the method's median.
    pub traps: usize,
    /// Against the reference: mean(reference) − mean(this) and its interval (negative: the
    /// reference is better), and P(reference better than this) and its interval; `None` on
    /// the reference's own row.
    pub vs_reference: Option<(Estimate, Estimate)>,
}

/// The rows of a point: every method's estimates, and each against `reference`. Seeded
/// (`seed`): the same scores give the same intervals.
pub fn rows(scores: &[MethodScores], reference: &str, seed: u64) -> Vec<Row> {
    let refs = scores.iter().find(|m| m.method == reference);
    scores
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let all = pooled(&m.runs);
            let s = seed ^ (i as u64) << 32;
            let ci = |f: fn(&[f64]) -> f64| {
                let (lo, hi) = bootstrap_ci(&[&m.runs], Resample::Runs, REPS, s, |d| f(&d[0]));
                (f(&all), lo, hi)
            };
            let mut sorted = all.clone();
            sorted.sort_by(f64::total_cmp);
            let median = super::rliable::quantile(&sorted, 0.5);
            let traps = all.iter().filter(|&&x| x > TRAP_FACTOR * median).count();
            let vs_reference = refs.filter(|r| r.method != m.method).map(|r| {
                let ra = pooled(&r.runs);
                let d = |d: &[Vec<f64>]| mean(&d[0]) - mean(&d[1]);
                let p = |d: &[Vec<f64>]| prob_improvement(&d[0], &d[1]);
                let both: [&[Vec<f64>]; 2] = [&r.runs, &m.runs];
                let (dl, dh) = bootstrap_ci(&both, Resample::Runs, REPS, s ^ 1, d);
                let (pl, ph) = bootstrap_ci(&both, Resample::Runs, REPS, s ^ 2, p);
                (
                    (mean(&ra) - mean(&all), dl, dh),
                    (prob_improvement(&ra, &all), pl, ph),
                )
            });
            Row {
                method: m.method.clone(),
                path: m.path,
                seeds: m.runs.len(),
                episodes: all.len(),
                mean: ci(mean),
                iqm: ci(iqm),
                traps,
                vs_reference,
            }
        })
        .collect()
}

/// The markdown table of a point.
pub fn markdown(point: &str, reference: &str, rows: &[Row]) -> String {
    let f = |(v, lo, hi): Estimate| format!("{v:.1} [{lo:.1}, {hi:.1}]");
    let p = |(v, lo, hi): Estimate| format!("{v:.2} [{lo:.2}, {hi:.2}]");
    let mut s = format!(
        "### {point}\n\n| method | path | seeds × episodes | mean P1 [95 % CI] | IQM P1 [95 % CI] \
         | traps (> {TRAP_FACTOR}× median) | {reference} − method, mean [95 % CI] \
         | P({reference} better) [95 % CI] |\n| --- | --- | --- | --- | --- | ---: | --- | --- |\n"
    );
    for r in rows {
        let (d, pi) = match r.vs_reference {
            Some((d, pi)) => (f(d), p(pi)),
            None => ("—".into(), "—".into()),
        };
        s.push_str(&format!(
            "| {} | {} | {} × {} | {} | {} | {} | {} | {} |\n",
            r.method,
            r.path,
            r.seeds,
            r.episodes / r.seeds.max(1),
            f(r.mean),
            f(r.iqm),
            r.traps,
            d,
            pi
        ));
    }
    s
}
