//! Running one job (point, method, seed): train if learned, then evaluate greedily on the
//! held-out seeds and write its result ([`super::job_result`]); the retraining of a fault-free
//! policy that only its results kept, and the evaluation of a policy under faults.

use super::define::{Job, MethodId, Protocol};
use super::job_result::{eval_from_manifest, eval_json, write_atomic, EvalEpisode, JobResult};
use super::lock;
use crate::error::{At, Error, Result};
use crate::hyper::Hyper;
use crate::rollout::SnapshotPolicy;
use crate::train::{eval_seed, load_snapshot, train, TrainConfig, TRAINER_VERSION};
use host_sim::policy::by_name;
use host_sim::run::run_episodes;
use std::path::Path;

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
            eval_from_manifest(&manifest, job, proto.trainer_version)?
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
    let again = eval_json(&eval_from_manifest(
        &regen.join("manifest.json"),
        trained,
        TRAINER_VERSION,
    )?)?;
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
    let base = eval_from_manifest(&dir.join("manifest.json"), &trained, TRAINER_VERSION)?;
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
