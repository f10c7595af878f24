//! One job (point, method, seed): its directory, its result file `eval.json`, and running it
//! (train if learned, then evaluate greedily on the held-out seeds).

use super::define::{Job, MethodId, Protocol};
use super::lock;
use crate::error::{At, Error, Result};
use crate::hyper::Hyper;
use crate::rollout::SnapshotPolicy;
use crate::train::{eval_seed, load_snapshot, train, trainer_identity, Manifest, TrainConfig};
use host_sim::policy::by_name;
use host_sim::run::run_episodes;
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
pub fn eval_from_manifest(path: &Path, job: &Job) -> Result<JobResult> {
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
    if Some(&trainer) != job.method.identity().as_ref() {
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
    /// (version, profile and observation layout: [`MethodId::identity`]); every result flown
    /// with the experiments' mask ([`experiment_mask`]).
    pub fn produced(&self, r: &JobResult, method: MethodId) -> bool {
        let learned = method.is_learned();
        r.mask == experiment_mask()
            && r.steps == self.steps
            && r.train_episodes == if learned { self.episodes } else { 0 }
            && r.episodes.len() as u64 == self.eval_episodes
            && (!learned || r.trainer == method.identity())
    }
}

fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).at(&tmp)?;
    std::fs::rename(&tmp, path).at(path)
}

/// Runs one job unless its `eval.json` exists: trains (resuming a checkpoint) if learned, then
/// evaluates greedily on the held-out seeds and writes `eval.json`.
pub fn run_job(job: &Job, proto: Protocol, out: &Path) -> Result<()> {
    let dir = job.dir(out);
    let done = dir.join("eval.json");
    if let Ok(t) = std::fs::read_to_string(&done) {
        let r: JobResult = serde_json::from_str(&t).at(&done)?;
        return if proto.produced(&r, job.method) {
            Ok(())
        } else {
            Err(Error::Job(format!(
                "{}: made with another protocol ({} steps, {} training episodes, {} evaluation episodes, trainer {}, mask {}); use another --out",
                done.display(),
                r.steps,
                r.train_episodes,
                r.episodes.len(),
                r.trainer.as_deref().unwrap_or("none"),
                r.mask
            )))
        };
    }
    std::fs::create_dir_all(&dir).at(&dir)?;
    let _lock = match lock::acquire(&dir)? {
        lock::Acquire::Taken(l) => l,
        lock::Acquire::Held(by) => {
            return Err(Error::Held { job: job.id(), by });
        }
    };
    // Another process may have finished it while we waited for nothing: look again.
    if done.exists() {
        return Ok(());
    }
    let scenario = job.point.scenario(Some(proto.steps))?;
    let result = match job.method {
        MethodId::Learned(method) | MethodId::TrainedWithFaults(method)
            if job.trained_by().is_some() =>
        {
            evaluate_under_faults(job, method, &scenario, proto, out)?
        }
        MethodId::Learned(method) | MethodId::TrainedWithFaults(method) => {
            let manifest = dir.join("manifest.json");
            if !manifest.exists() {
                train(&train_config(job, method, &scenario, proto, &dir))
                    .map_err(|e| e.context(job.id()))?;
            }
            eval_from_manifest(&manifest, job)?
        }
        MethodId::Heuristic(name) => {
            let mut p = by_name(name)?;
            let eps = run_episodes(
                &scenario,
                p.as_mut(),
                proto.eval_episodes,
                eval_seed(job.seed),
                None,
            )
            .map_err(|e| Error::from(e).context(job.id()))?;
            let eps = eps.iter().map(EvalEpisode::from).collect();
            JobResult {
                job: job.id(),
                method: job.method.name().into(),
                seed: job.seed,
                steps: proto.steps,
                train_episodes: 0,
                trainer: None,
                mask: scenario.mask.collision.name().into(),
                episodes: eps,
            }
        }
    };
    if !proto.produced(&result, job.method) {
        return Err(Error::Job(format!(
            "{}: the training run in it has another protocol ({} steps, {} episodes, trainer {}, mask {}); use another --out",
            job.id(),
            result.steps,
            result.train_episodes,
            result.trainer.as_deref().unwrap_or("none"),
            result.mask
        )));
    }
    write_atomic(&done, &eval_json(&result)?)
}

/// The text of `eval.json`, as [`run_job`] writes it (and [`regenerate_policy`] compares it).
fn eval_json(r: &JobResult) -> Result<String> {
    Ok(serde_json::to_string_pretty(r)? + "\n")
}

/// How long a job waits before looking again at a job another process holds.
const HELD_POLL: std::time::Duration = std::time::Duration::from_secs(10);

/// The training run of a learned job, written into `dir`: the experiments' fixed settings
/// (two environments, one thread, 128 hidden units, the method's default profile).
fn train_config(
    job: &Job,
    method: onboard::blob::Method,
    scenario: &host_sim::scenario::Scenario,
    proto: Protocol,
    dir: &Path,
) -> TrainConfig {
    TrainConfig {
        scenario: scenario.clone(),
        method,
        episodes: proto.episodes,
        seed: job.seed,
        out: dir.to_path_buf(),
        resume: true,
        envs: 2,
        threads: 1,
        hidden: 128,
        obs_layout: job.method.obs_layout(),
        hyper: Hyper::for_method(crate::hyper::Profile::Default, method),
        progress: false,
        eval_episodes: proto.eval_episodes,
        stop_after_rounds: None,
    }
}

/// Directory (inside a job's) where a finished job whose float policy is gone is trained again
/// to evaluate it under faults; removed once the new run matches the committed results.
pub const REGEN_DIR: &str = "policy-regen.tmp";

/// The float policy of a finished learned job whose `policy.safetensors` is gone (the
/// committed results keep only `eval.json`, the manifest, the metrics and, at the headline
/// points, `policy.q8`): trains the job again in [`REGEN_DIR`], and moves the policy in only if
/// the new run's evaluation is the committed `eval.json` byte for byte (and its `policy.q8`
/// the committed one, where kept). Training is deterministic, so a mismatch means another
/// build or platform: it is refused, the new run left for inspection. Holds the job's lock;
/// waits while another process holds it.
fn regenerate_policy(trained: &Job, proto: Protocol, out: &Path) -> Result<()> {
    let dir = trained.dir(out);
    let _lock = loop {
        match lock::acquire(&dir)? {
            lock::Acquire::Taken(l) => break l,
            lock::Acquire::Held(_) => std::thread::sleep(HELD_POLL),
        }
    };
    if dir.join("policy.safetensors").exists() {
        return Ok(());
    }
    let (MethodId::Learned(method) | MethodId::TrainedWithFaults(method)) = trained.method else {
        return Err(Error::Job(format!("{}: not a learned job", trained.id())));
    };
    eprintln!(
        "{}: no policy.safetensors; training it again (deterministic) to evaluate it under faults",
        trained.id()
    );
    let regen = dir.join(REGEN_DIR);
    let scenario = trained.point.scenario(Some(proto.steps))?;
    if !regen.join("manifest.json").exists() {
        train(&train_config(trained, method, &scenario, proto, &regen))
            .map_err(|e| e.context(trained.id()))?;
    }
    let done = dir.join("eval.json");
    let committed = std::fs::read_to_string(&done).at(&done)?;
    let again = eval_json(&eval_from_manifest(&regen.join("manifest.json"), trained)?)?;
    let q8 = |d: &Path| std::fs::read(d.join("policy.q8")).ok();
    let kept_q8 = q8(&dir);
    if again != committed || (kept_q8.is_some() && kept_q8 != q8(&regen)) {
        return Err(Error::Job(format!(
            "{}: training it again gave another result than its eval.json{} (another build or platform?); the new run is in {}",
            trained.id(),
            if kept_q8.is_some() { " or policy.q8" } else { "" },
            regen.display()
        )));
    }
    for f in ["policy.safetensors", "policy.lstm.safetensors"] {
        let from = regen.join(f);
        if from.exists() {
            let to = dir.join(f);
            std::fs::rename(&from, &to).at(&to)?;
        }
    }
    std::fs::remove_dir_all(&regen).at(&regen)
}

/// A learned job that does not train ([`Job::trained_by`]): the exported policy of the job that
/// trained it (run first if needed, waiting while another process holds it; trained again by
/// [`regenerate_policy`] if only its results are kept), evaluated greedily on this point's
/// scenario over the held-out seeds.
fn evaluate_under_faults(
    job: &Job,
    method: onboard::blob::Method,
    scenario: &host_sim::scenario::Scenario,
    proto: Protocol,
    out: &Path,
) -> Result<JobResult> {
    let trained = job.trained_by().unwrap_or_else(|| job.clone());
    loop {
        match run_job(&trained, proto, out) {
            Err(Error::Held { .. }) => std::thread::sleep(HELD_POLL),
            r => break r.map_err(|e| e.context(job.id()))?,
        }
    }
    let dir = trained.dir(out);
    if !dir.join("policy.safetensors").exists() {
        regenerate_policy(&trained, proto, out).map_err(|e| e.context(job.id()))?;
    }
    let base = eval_from_manifest(&dir.join("manifest.json"), &trained)?;
    let snap = load_snapshot(&dir).map_err(|e| {
        e.context(format!(
            "{}: the policy of {} (re-create it with `trainer export` from its checkpoint)",
            job.id(),
            trained.id()
        ))
    })?;
    let mut p = SnapshotPolicy::new(method.name().into(), &snap, true);
    let eps = run_episodes(
        scenario,
        &mut p,
        proto.eval_episodes,
        eval_seed(job.seed),
        None,
    )
    .map_err(|e| Error::from(e).context(job.id()))?;
    Ok(JobResult {
        job: job.id(),
        method: job.method.name().into(),
        seed: job.seed,
        steps: proto.steps,
        train_episodes: base.train_episodes,
        trainer: base.trainer,
        mask: scenario.mask.collision.name().into(),
        episodes: eps.iter().map(EvalEpisode::from).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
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
        assert_eq!(r.trainer.as_deref(), Some("v4/default/obs3"));
        for other in [
            None,
            Some("v1/paper".to_string()),
            Some("v2/paper".to_string()),
            Some("v2/default".to_string()),
            Some("v3/default".to_string()),
            Some("v3/default/obs2".to_string()),
            Some("v4/default".to_string()),
            Some("v4/default/obs2".to_string()),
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
