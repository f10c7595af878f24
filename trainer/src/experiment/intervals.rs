//! `trainer stats`: every method's held-out P1 at a point, with interval estimates over seeds
//! ([`super::seed_intervals`], coverage checked by simulation): the mean (t), the IQM over
//! episodes and over seed means (run-level; jackknife), the trap episodes, and for the
//! reference method (MA-HEAD-Net) against each other the difference of means (Welch) and the
//! probability of improvement over episode pairs and over seed pairs (run-level), their
//! intervals from 10 seeds a side ([`super::figures::MIN_SEEDS_FOR_P`]).
//!
//! Reads a jobs directory (`<jobs>/<point>/<method>/seed<s>/`): a learned job's
//! `manifest.json` (its int8 evaluation, or f32 where there is none or when asked), else its
//! `eval.json` (the heuristics, evaluated on the same held-out episodes).

use super::figures::{stats, versus, Versus};
use super::job_result::{EvalEpisode, JobResult};
use super::rliable::{pooled, Estimate};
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
    /// IQM of P1 over every episode and its interval.
    pub iqm: Estimate,
    /// IQM of the seeds' mean P1 (run-level) and its interval.
    pub run_iqm: Estimate,
    /// Episodes above [`TRAP_FACTOR`] × the method's median.
    pub traps: usize,
    /// Against the reference: mean(reference) − mean(this) (negative: the reference is
    /// better) and P(reference better than this), episode- and run-level; `None` on the
    /// reference's own row.
    pub vs_reference: Option<Versus>,
}

/// The rows of a point: every method's estimates, and each against `reference`
/// (deterministic: no resampling).
pub fn rows(scores: &[MethodScores], reference: &str) -> Vec<Row> {
    let refs = scores.iter().find(|m| m.method == reference);
    scores
        .iter()
        .map(|m| {
            let all = pooled(&m.runs);
            let st = stats(&m.runs);
            let mut sorted = all.clone();
            sorted.sort_by(f64::total_cmp);
            let median = super::rliable::quantile(&sorted, 0.5);
            let traps = all.iter().filter(|&&x| x > TRAP_FACTOR * median).count();
            let vs_reference = refs
                .filter(|r| r.method != m.method)
                .map(|r| versus(&r.runs, &m.runs, true));
            Row {
                method: m.method.clone(),
                path: m.path,
                seeds: m.runs.len(),
                episodes: all.len(),
                mean: st.mean,
                iqm: st.iqm,
                run_iqm: st.run_iqm,
                traps,
                vs_reference,
            }
        })
        .collect()
}

/// The markdown table of a point.
pub fn markdown(point: &str, reference: &str, rows: &[Row]) -> String {
    let f = |(v, lo, hi): Estimate| {
        if lo.is_nan() {
            format!("{v:.1}")
        } else {
            format!("{v:.1} [{lo:.1}, {hi:.1}]")
        }
    };
    // A probability's interval only from 10 seeds a side (NaN bounds below).
    let p = |(v, lo, hi): Estimate| {
        if lo.is_nan() {
            format!("{v:.2}")
        } else {
            format!("{v:.2} [{lo:.2}, {hi:.2}]")
        }
    };
    let mut s = format!(
        "### {point}\n\n| method | path | seeds × episodes | mean P1 [95 % CI] | IQM P1, episodes \
         [95 % CI] | IQM P1, seed means [95 % CI] | traps (> {TRAP_FACTOR}× median) \
         | {reference} − method, mean [95 % CI] | P({reference} better), episodes \
         | P({reference} better), seeds |\n| --- | --- | --- | --- | --- | --- | ---: | --- | --- | --- |\n"
    );
    for r in rows {
        let (d, pi, pr) = match r.vs_reference {
            Some(v) => (f(v.difference), p(v.p), p(v.p_run)),
            None => ("—".into(), "—".into(), "—".into()),
        };
        s.push_str(&format!(
            "| {} | {} | {} × {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.method,
            r.path,
            r.seeds,
            r.episodes / r.seeds.max(1),
            f(r.mean),
            f(r.iqm),
            f(r.run_iqm),
            r.traps,
            d,
            pi,
            pr
        ));
    }
    s
}
