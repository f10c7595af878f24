//! One job's result: the schema of `eval.json` ([`JobResult`], [`EvalEpisode`]), the figures
//! read from it, the result of a training run read from its manifest, whether a result was
//! produced under a protocol, and writing it.

use super::define::{Job, MethodId, Protocol};
use crate::error::{At, Result};
use crate::train::{trainer_identity, Manifest};
use host_sim::scenario::{Collision, Masking};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The figures of one greedy evaluation episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalEpisode {
    /// Seed of the episode.
    pub seed: u64,
    /// Σ r_t.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Objective P1.
    pub objective: f64,
    /// Mean LP AoI, s.
    pub aoi_lp: f64,
    /// Mean SP AoI, s.
    pub aoi_sp: f64,
    /// LP PSR (NaN when no LP packet was generated).
    #[serde(with = "nan_as_null")]
    pub psr_lp: f64,
    /// SP PSR.
    #[serde(with = "nan_as_null")]
    pub psr_sp: f64,
    /// Collisions (UAV pairs closer than d_safe, summed over the slots). Required: a result
    /// without it (older than the field) is refused, so no table can mix in a missing count.
    #[serde(with = "nan_as_null")]
    pub collisions: f64,
}

impl From<&host_sim::run::EpisodeSummary> for EvalEpisode {
    fn from(e: &host_sim::run::EpisodeSummary) -> Self {
        EvalEpisode {
            seed: e.seed,
            ret: e.ret,
            objective: e.objective,
            aoi_lp: e.aoi_lp,
            aoi_sp: e.aoi_sp,
            psr_lp: e.psr_lp,
            psr_sp: e.psr_sp,
            collisions: e.collisions as f64,
        }
    }
}

/// One evaluation figure of an episode: (CSV name, label with unit, getter).
pub type Figure = (&'static str, &'static str, fn(&EvalEpisode) -> f64);
/// The evaluation figures, in table order (the first five are the headline figures).
pub const FIGURES: [Figure; 6] = [
    ("objective", "objective P1", |e| e.objective),
    ("aoi_lp_s", "LP AoI (s)", |e| e.aoi_lp),
    ("aoi_sp_s", "SP AoI (s)", |e| e.aoi_sp),
    ("psr_lp", "LP PSR", |e| e.psr_lp),
    ("psr_sp", "SP PSR", |e| e.psr_sp),
    ("return", "return", |e| e.ret),
];

/// The figure the robustness experiments add: collisions per episode.
pub const COLLISIONS: Figure = ("collisions", "collisions per episode", |e| e.collisions);

/// Every episode of every seed of one (point, method).
pub fn episodes(rs: &[JobResult]) -> Vec<&EvalEpisode> {
    rs.iter().flat_map(|r| r.episodes.iter()).collect()
}

/// `eval.json`: a finished job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobResult {
    /// Job id.
    pub job: String,
    /// Method name.
    pub method: String,
    /// Seed.
    pub seed: u64,
    /// Slots per episode.
    pub steps: usize,
    /// Training episodes (0 for a heuristic).
    pub train_episodes: u64,
    /// The trainer that made a learned method's policy ([`crate::train::trainer_identity`]);
    /// `None` for a heuristic (and in results older than the field).
    #[serde(default)]
    pub trainer: Option<String>,
    /// The trajectory mask's collision rule the episodes were flown with (`reachable`,
    /// `paper`); results older than the field were flown with the paper's mask.
    #[serde(default = "paper_mask")]
    pub mask: String,
    /// The evaluation episodes.
    pub episodes: Vec<EvalEpisode>,
}

fn paper_mask() -> String {
    Collision::Paper.name().into()
}

/// The collision rule every experiment runs with: the scenarios' default.
pub fn experiment_mask() -> &'static str {
    Masking::default().collision.name()
}

/// The collision rule of a manifest's scenario (the paper's where it has none).
fn manifest_mask(manifest: &serde_json::Value) -> String {
    manifest["scenario"]["mask"]["collision"]
        .as_str()
        .map_or_else(paper_mask, str::to_string)
}

mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// The result of a finished training run, from its `manifest.json` (greedy f32 evaluation),
/// read through [`Manifest`]. A manifest of another trainer is not read further: its result
/// carries that trainer's identity and no episodes, so [`Protocol::produced`] refuses it.
pub fn eval_from_manifest(path: &Path, job: &Job, trainer_version: u32) -> Result<JobResult> {
    let text = std::fs::read_to_string(path).at(path)?;
    let v: serde_json::Value = serde_json::from_str(&text).at(path)?;
    let trainer = trainer_identity(&v);
    let base = JobResult {
        job: job.id(),
        method: job.method.name().into(),
        seed: job.seed,
        steps: 0,
        train_episodes: 0,
        trainer: Some(trainer.clone()),
        mask: manifest_mask(&v),
        episodes: Vec::new(),
    };
    if Some(&trainer) != job.method.identity_at(trainer_version).as_ref() {
        return Ok(base);
    }
    let m: Manifest = serde_json::from_value(v).at(path)?;
    Ok(JobResult {
        steps: m.steps_per_episode,
        train_episodes: m.episodes,
        episodes: m
            .eval_f32
            .per_episode
            .iter()
            .map(EvalEpisode::from)
            .collect(),
        ..base
    })
}

impl Protocol {
    /// Whether `r` was produced for `method` under this protocol (episode length, training
    /// episodes and evaluation episodes all agree) and, for a learned method, by this trainer
    /// (version [`Protocol::trainer_version`], profile and observation layout:
    /// [`MethodId::identity_at`]); every result flown
    /// with the experiments' mask ([`experiment_mask`]).
    pub fn produced(&self, r: &JobResult, method: MethodId) -> bool {
        let learned = method.is_learned();
        r.mask == experiment_mask()
            && r.steps == self.steps
            && r.train_episodes == if learned { self.episodes } else { 0 }
            && r.episodes.len() as u64 == self.eval_episodes
            && (!learned || r.trainer == method.identity_at(self.trainer_version))
    }
}

/// Writes `text` to `path` through a temporary file and a rename (no half-written file).
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).at(&tmp)?;
    std::fs::rename(&tmp, path).at(path)
}

/// The text of `eval.json`, as [`super::run_job`] writes it (and the retraining check compares
/// it).
pub fn eval_json(r: &JobResult) -> Result<String> {
    Ok(serde_json::to_string_pretty(r)? + "\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hyper::Hyper;
    use crate::train::{current_identity, ObsLayout};
    use onboard::blob::Method;

    #[test]
    fn results_of_another_trainer_are_refused() {
        let proto = Protocol::QUICK;
        let mut r = JobResult {
            job: "a/ma-head-net/seed1".into(),
            method: "ma-head-net".into(),
            seed: 1,
            steps: proto.steps,
            train_episodes: proto.episodes,
            trainer: Some(current_identity(&Hyper::default(), ObsLayout::V3)),
            mask: experiment_mask().into(),
            episodes: vec![
                EvalEpisode {
                    seed: 9,
                    ret: -1.0,
                    objective: 2.0,
                    aoi_lp: 3.0,
                    aoi_sp: 0.5,
                    psr_lp: 1.0,
                    psr_sp: 1.0,
                    collisions: 0.0,
                };
                proto.eval_episodes as usize
            ],
        };
        let mhn = MethodId::Learned(Method::MaHeadNet);
        let faults = MethodId::TrainedWithFaults(Method::MaHeadNet);
        // Every learned method reads layout 3, the fault-trained variant too.
        assert!(proto.produced(&r, mhn) && proto.produced(&r, faults));
        assert_eq!(r.trainer.as_deref(), Some("v5/default/obs3"));
        for other in [
            None,
            Some("v1/paper".to_string()),
            Some("v2/paper".to_string()),
            Some("v2/default".to_string()),
            Some("v3/default".to_string()),
            Some("v3/default/obs2".to_string()),
            Some("v4/default".to_string()),
            Some("v4/default/obs2".to_string()),
            Some("v4/default/obs3".to_string()),
        ] {
            r.trainer = other;
            assert!(!proto.produced(&r, mhn), "{:?}", r.trainer);
            assert!(!proto.produced(&r, faults), "{:?}", r.trainer);
        }
        // A heuristic has no trainer.
        r.train_episodes = 0;
        r.trainer = None;
        assert!(proto.produced(&r, MethodId::Heuristic("wi-lyap")));
        // Results flown with another mask are refused, and results older than the field
        // were flown with the paper's.
        assert_eq!(experiment_mask(), "reachable");
        r.mask = "paper".into();
        assert!(!proto.produced(&r, MethodId::Heuristic("wi-lyap")));
        let mut json = serde_json::to_value(&r).unwrap();
        json.as_object_mut().unwrap().remove("mask");
        let old: JobResult = serde_json::from_value(json).unwrap();
        assert_eq!(old.mask, "paper");
        assert_eq!(manifest_mask(&serde_json::json!({"scenario": {}})), "paper");
        let m = serde_json::json!({"scenario": {"mask": {"collision": "reachable"}}});
        assert_eq!(manifest_mask(&m), "reachable");
        // Manifests of the trainer before profiles are version 1.
        let old = serde_json::json!({"method": "ma-head-net", "episodes": 1000});
        assert_eq!(trainer_identity(&old), "v1/paper");
        let new = serde_json::json!({"profile": "default"});
        assert_eq!(trainer_identity(&new), "v2/default");
        let v3 = serde_json::json!({"profile": "paper", "trainer_version": 3});
        assert_eq!(trainer_identity(&v3), "v3/paper");
        let obs2 = serde_json::json!({"profile": "default", "trainer_version": 2, "obs_layout": 2});
        assert_eq!(trainer_identity(&obs2), "v2/default/obs2");
        let obs1 = serde_json::json!({"profile": "default", "trainer_version": 2, "obs_layout": 1});
        assert_eq!(trainer_identity(&obs1), "v2/default");
    }

    #[test]
    fn eval_json_round_trips_nan_as_null() {
        let r = JobResult {
            job: "a/b/seed1".into(),
            method: "b".into(),
            seed: 1,
            steps: 3,
            train_episodes: 0,
            trainer: None,
            mask: "reachable".into(),
            episodes: vec![EvalEpisode {
                seed: 9,
                ret: -1.0,
                objective: 2.0,
                aoi_lp: 3.0,
                aoi_sp: 0.5,
                psr_lp: f64::NAN,
                psr_sp: 1.0,
                collisions: f64::NAN,
            }],
        };
        let t = serde_json::to_string(&r).unwrap();
        assert!(t.contains("\"psr_lp\":null"));
        let back: JobResult = serde_json::from_str(&t).unwrap();
        assert!(back.episodes[0].psr_lp.is_nan());
        assert!(back.episodes[0].collisions.is_nan());
        // A result without the collisions field (older than it) is refused, naming it.
        let old = t.replace(",\"collisions\":null", "");
        assert_ne!(old, t);
        let e = serde_json::from_str::<JobResult>(&old).unwrap_err();
        assert!(e.to_string().contains("collisions"), "{e}");
    }
}
