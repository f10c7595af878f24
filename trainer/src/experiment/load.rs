//! Reading the job tree: a job's result (`eval.json`, or a finished run's manifest) and a
//! finished run's training curves (`metrics.csv`), each through its typed struct. A job being
//! written (its lock held by a live process) reads as absent; a damaged file is reported on
//! stderr, naming it, and left out.

use super::define::Job;
use super::define::{Experiment, MethodId, Point, Protocol, Seeds};
use super::job_result::{eval_from_manifest, JobResult};
use super::lock;
use crate::train::{MetricsRow, HEADS};
use std::collections::HashMap;
use std::path::Path;

/// A job's result: `eval.json`, or for a finished training run its manifest; nothing while a
/// live process holds the job's lock (it is being written).
pub fn load_result(job: &Job, out: &Path, trainer_version: u32) -> Option<JobResult> {
    let dir = job.dir(out);
    if lock::holder(&dir).is_some() {
        return None;
    }
    let path = dir.join("eval.json");
    if let Ok(t) = std::fs::read_to_string(&path) {
        return serde_json::from_str(&t)
            .map_err(|e| eprintln!("{}: {e} (left out)", path.display()))
            .ok();
    }
    let manifest = dir.join("manifest.json");
    if !manifest.exists() {
        return None;
    }
    eval_from_manifest(&manifest, job, trainer_version)
        .map_err(|e| eprintln!("{e} (left out)"))
        .ok()
}

/// The per-episode training curve columns of `metrics.csv`, as (column, CSV name, label), and
/// the evaluation figure a heuristic's level is drawn from.
pub const CURVES: [(&str, &str, &str, usize); 5] = [
    ("return", "return", "episode return", 5),
    ("aoi_lp", "aoi_lp_s", "LP AoI (s)", 1),
    ("aoi_sp", "aoi_sp_s", "SP AoI (s)", 2),
    ("psr_lp", "psr_lp", "LP PSR", 3),
    ("psr_sp", "psr_sp", "SP PSR", 4),
];

/// A finished training run's `metrics.csv`, read through [`MetricsRow`].
pub struct Metrics {
    rows: Vec<MetricsRow>,
}

impl Metrics {
    /// Reads `metrics.csv` of a finished learned job (None if absent, empty, or the run is
    /// still in progress: a partial curve would misstate the final level). A corrupted file is
    /// reported on one line naming it and the field, and left out.
    pub fn load(job: &Job, out: &Path) -> Option<Metrics> {
        let dir = job.dir(out);
        if !dir.join("manifest.json").exists() || lock::holder(&dir).is_some() {
            return None;
        }
        let path = dir.join("metrics.csv");
        if !path.exists() {
            return None;
        }
        match MetricsRow::read_csv(&path) {
            Ok(rows) => (!rows.is_empty()).then_some(Metrics { rows }),
            Err(e) => {
                eprintln!("{e} (left out)");
                None
            }
        }
    }

    /// A column by its `metrics.csv` name.
    pub fn col(&self, name: &str) -> Option<Vec<f64>> {
        let pick: Box<dyn Fn(&MetricsRow) -> f64> = match name {
            "return" => Box::new(|r| r.ret),
            "aoi_lp" => Box::new(|r| r.aoi_lp),
            "aoi_sp" => Box::new(|r| r.aoi_sp),
            "objective" => Box::new(|r| r.objective),
            "psr_lp" => Box::new(|r| r.psr_lp),
            "psr_sp" => Box::new(|r| r.psr_sp),
            _ => {
                let (u, h) = name.strip_prefix("reliance_u")?.split_once('_')?;
                let u: usize = u.parse().ok()?;
                let h = HEADS.iter().position(|x| *x == h)?;
                if u >= self.uavs() {
                    return None;
                }
                Box::new(move |r| r.reliance[u][h])
            }
        };
        Some(self.rows.iter().map(pick).collect())
    }

    /// Number of UAVs with reliance columns.
    pub fn uavs(&self) -> usize {
        self.rows.first().map_or(0, |r| r.reliance.len())
    }

    /// Number of episodes.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no episodes.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// Results of every job of an experiment present under `out`, by (point, method), seeds in
/// order.
pub type Results = Vec<(Point, MethodId, Vec<JobResult>)>;

/// The results of `exp`'s jobs made under `proto`; `missing` gets every job without one
/// (marked when a result of another protocol is there).
pub fn gather(
    exp: Experiment,
    out: &Path,
    seeds: Seeds,
    proto: Protocol,
    missing: &mut Vec<String>,
) -> Results {
    let mut v: Results = Vec::new();
    for point in exp.points() {
        for m in exp.methods() {
            let mut rs = Vec::new();
            for seed in 1..=seeds.at(exp, &point) {
                let job = Job {
                    point: point.clone(),
                    method: m,
                    seed,
                };
                match load_result(&job, out, proto.trainer_version) {
                    Some(r) if proto.produced(&r, m) => rs.push(r),
                    Some(_) => missing.push(format!("{} (another protocol)", job.id())),
                    None => missing.push(job.id()),
                }
            }
            v.push((point.clone(), m, rs));
        }
    }
    v
}

/// Training curves of the finished runs of every learned method of `exp`, by (point id,
/// method name), seeds in order.
pub type Curves = HashMap<(String, &'static str), Vec<Metrics>>;

/// The finished runs' `metrics.csv` of `exp`'s learned jobs under `out`.
pub fn gather_curves(exp: Experiment, out: &Path, seeds: Seeds) -> Curves {
    let mut got: Curves = HashMap::new();
    for point in exp.points() {
        for m in exp.methods().into_iter().filter(|m| m.is_learned()) {
            for seed in 1..=seeds.at(exp, &point) {
                let job = Job {
                    point: point.clone(),
                    method: m,
                    seed,
                };
                if let Some(mt) = Metrics::load(&job, out) {
                    got.entry((point.id.clone(), m.name()))
                        .or_default()
                        .push(mt);
                }
            }
        }
    }
    got
}
