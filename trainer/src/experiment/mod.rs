//! The paper's experiments (SPEC §7) as independent jobs: definitions, the job tree, running
//! jobs in parallel with skip-if-done, and the cluster job list.
//!
//! A job is one (sweep point, method, seed). Its directory `OUT/jobs/<point>/<method>/seed<s>/`
//! holds, for a learned method, the training run of [`crate::train`] (metrics, checkpoint,
//! policies, manifest), and for every method `eval.json`: the greedy figures of the held-out
//! evaluation episodes. `eval.json` present means done. Experiments share jobs (the K=20,
//! d=1000 point is the base of three sweeps and a headline scenario), so `all` trains each once.
//! [`collect`] turns the job results into CSV, PNG and the claim figures.

pub mod collect;
pub mod lock;

use crate::ppo::Hyper;
use crate::train::{current_identity, eval_seed, train, trainer_identity, Manifest, TrainConfig};
use host_sim::policy::by_name;
use host_sim::run::run_episodes;
use host_sim::scenario::Scenario;
use onboard::blob::Method;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One experiment of SPEC §7.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// Training return per episode at the four headline scenarios (and the headline table).
    RewardConvergence,
    /// LP/SP AoI and PSR per training episode at K=20, d=2000.
    AoiPsrConvergence,
    /// MA-HEAD-Net's reliance on the rule priors during training.
    RuleReliance,
    /// Final figures vs the area side d at K=40.
    VsArea,
    /// Final figures vs the burstiness ρ_λ = λH/λL at K=20, d=1000.
    VsBurstiness,
    /// Final figures vs the bandwidth W at K=20, d=1000.
    VsBandwidth,
    /// Final figures vs the checkpoint overhead ρ_oh at K=20, d=1000.
    VsOverhead,
}

impl Experiment {
    /// Every experiment, in the order `all` runs them (the full-protocol priority order).
    pub const ALL: [Experiment; 7] = [
        Experiment::RewardConvergence,
        Experiment::VsArea,
        Experiment::AoiPsrConvergence,
        Experiment::RuleReliance,
        Experiment::VsOverhead,
        Experiment::VsBurstiness,
        Experiment::VsBandwidth,
    ];

    /// CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::RewardConvergence => "reward-convergence",
            Experiment::AoiPsrConvergence => "aoi-psr-convergence",
            Experiment::RuleReliance => "rule-reliance",
            Experiment::VsArea => "vs-area",
            Experiment::VsBurstiness => "vs-burstiness",
            Experiment::VsBandwidth => "vs-bandwidth",
            Experiment::VsOverhead => "vs-overhead",
        }
    }

    /// Parses a CLI name.
    pub fn from_name(name: &str) -> Option<Experiment> {
        Experiment::ALL.into_iter().find(|e| e.name() == name)
    }

    /// The sweep points.
    pub fn points(self) -> Vec<Point> {
        let base = |b: &str| Point::new(b, None);
        let sweep = |key: &'static str, values: &[f64]| {
            values
                .iter()
                .map(|&v| Point::new("paper-k20-a1000", Some((key, v))))
                .collect()
        };
        match self {
            Experiment::RewardConvergence => HEADLINE.iter().map(|b| base(b)).collect(),
            Experiment::AoiPsrConvergence => vec![base("paper-k20-a2000")],
            Experiment::RuleReliance => [
                "paper-k20-a1000",
                "paper-k20-a1500",
                "paper-k20-a2000",
                "paper-k40-a1000",
                "paper-k40-a1500",
            ]
            .iter()
            .map(|b| base(b))
            .collect(),
            Experiment::VsArea => [500, 1000, 1500, 2000]
                .iter()
                .map(|d| base(&format!("paper-k40-a{d}")))
                .collect(),
            Experiment::VsBurstiness => sweep("rho_lambda", &[2.0, 4.0, 6.0, 8.0, 10.0]),
            Experiment::VsBandwidth => sweep("W", &[0.5e6, 1e6, 2e6, 3e6, 5e6]),
            Experiment::VsOverhead => sweep("rho_oh", &[0.0, 0.02, 0.05, 0.10, 0.15]),
        }
    }

    /// The methods it runs: every method of SPEC §6, except rule reliance (MA-HEAD-Net only,
    /// the one method whose gates learn).
    pub fn methods(self) -> Vec<MethodId> {
        match self {
            Experiment::RuleReliance => vec![MethodId::Learned(Method::MaHeadNet)],
            _ => MethodId::ALL.to_vec(),
        }
    }

    /// The x axis of a sweep: (label with unit, value of a point).
    pub fn x_axis(self) -> (&'static str, fn(&Point) -> f64) {
        match self {
            Experiment::VsArea => ("area side d (m)", |p| p.area_m()),
            Experiment::VsBurstiness => ("burstiness ρ_λ = λH/λL", |p| p.sweep_value()),
            Experiment::VsBandwidth => ("bandwidth W (MHz)", |p| p.sweep_value() / 1e6),
            Experiment::VsOverhead => ("checkpoint overhead ρ_oh", |p| p.sweep_value()),
            _ => ("area side d (m)", |p| p.area_m()),
        }
    }

    /// The jobs, one per point × method × seed (seeds 1..=`seeds`).
    pub fn jobs(self, seeds: u64) -> Vec<Job> {
        let mut v = Vec::new();
        for point in self.points() {
            for &method in &self.methods() {
                for seed in 1..=seeds {
                    v.push(Job {
                        point: point.clone(),
                        method,
                        seed,
                    });
                }
            }
        }
        v
    }
}

/// The four headline scenarios (the reward-convergence figure and the headline table).
pub const HEADLINE: [&str; 4] = [
    "paper-k20-a1000",
    "paper-k20-a1500",
    "paper-k40-a1000",
    "paper-k40-a1500",
];

/// A method of SPEC §6.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodId {
    /// Trained by `trainer`.
    Learned(Method),
    /// A host-sim heuristic, by its policy name.
    Heuristic(&'static str),
}

impl MethodId {
    /// Every method, in legend order (the index is its colour).
    pub const ALL: [MethodId; 9] = [
        MethodId::Learned(Method::MaHeadNet),
        MethodId::Learned(Method::Mappo),
        MethodId::Learned(Method::FixedGate),
        MethodId::Learned(Method::Happo),
        MethodId::Learned(Method::LstmMappo),
        MethodId::Heuristic("rule-only"),
        MethodId::Heuristic("aoi-sto-lite"),
        MethodId::Heuristic("aoi-hungarian"),
        MethodId::Heuristic("wi-lyap"),
    ];

    /// CLI and directory name.
    pub fn name(self) -> &'static str {
        match self {
            MethodId::Learned(m) => m.name(),
            MethodId::Heuristic(h) => h,
        }
    }

    /// The name the paper prints.
    pub fn label(self) -> &'static str {
        match self.name() {
            "ma-head-net" => "MA-HEAD-Net",
            "mappo" => "MAPPO",
            "fixed-gate" => "Fixed-Gate",
            "happo" => "HAPPO",
            "lstm-mappo" => "LSTM-MAPPO",
            "rule-only" => "Rule-Only",
            "aoi-sto-lite" => "AoI-STO-Lite",
            "aoi-hungarian" => "AoI-Hungarian",
            "wi-lyap" => "WI-Lyap",
            other => other,
        }
    }

    /// Position in [`MethodId::ALL`] (the palette index).
    pub fn index(self) -> usize {
        MethodId::ALL.iter().position(|&m| m == self).unwrap_or(0)
    }

    /// Whether it is trained.
    pub fn is_learned(self) -> bool {
        matches!(self, MethodId::Learned(_))
    }

    /// Parses a directory name.
    pub fn from_name(name: &str) -> Option<MethodId> {
        MethodId::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// A sweep point: a built-in scenario with at most one field overridden.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Directory name: the base name, or `<base>__<key>-<value>` when the override changes the
    /// scenario (an override equal to the base value is the base point itself).
    pub id: String,
    /// Built-in scenario name.
    pub base: String,
    /// The override (a `Scenario::set` alias and its value).
    pub set: Option<(&'static str, f64)>,
}

impl Point {
    fn new(base: &str, set: Option<(&'static str, f64)>) -> Point {
        let mut p = Point {
            id: base.to_string(),
            base: base.to_string(),
            set,
        };
        if let (Some((k, v)), Ok(s)) = (set, p.scenario(None)) {
            if Scenario::builtin(base).is_some_and(|b| b != s) {
                p.id = format!("{base}__{k}-{v}");
            }
        }
        p
    }

    /// The scenario, with `slots` overriding the episode length.
    pub fn scenario(&self, slots: Option<usize>) -> Result<Scenario, String> {
        let mut s = Scenario::builtin(&self.base)
            .ok_or_else(|| format!("{}: not a built-in scenario", self.base))?;
        if let Some((k, v)) = self.set {
            s.set(&format!("{k}={v}")).map_err(|e| e.to_string())?;
        }
        if let Some(t) = slots {
            s.slots = t;
        }
        s.validate().map_err(|e| e.to_string())?;
        Ok(s)
    }

    /// The swept value (NaN for a point without an override).
    pub fn sweep_value(&self) -> f64 {
        self.set.map_or(f64::NAN, |(_, v)| v)
    }

    /// The area side d, m.
    pub fn area_m(&self) -> f64 {
        Scenario::builtin(&self.base).map_or(f64::NAN, |s| s.area_m)
    }
}

/// Quick (CI smoke) or full (the paper's protocol) figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Protocol {
    /// Training episodes.
    pub episodes: u64,
    /// Slots per episode (training and evaluation).
    pub steps: usize,
    /// Greedy evaluation episodes per seed (held-out seeds).
    pub eval_episodes: u64,
}

impl Protocol {
    /// The paper's protocol: 1000 episodes of 1000 steps; 20 evaluation episodes per seed.
    pub const FULL: Protocol = Protocol {
        episodes: 1000,
        steps: 1000,
        eval_episodes: 20,
    };
    /// A smoke run that exercises every code path in CI time.
    pub const QUICK: Protocol = Protocol {
        episodes: 4,
        steps: 30,
        eval_episodes: 2,
    };
}

/// One (point, method, seed).
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Sweep point.
    pub point: Point,
    /// Method.
    pub method: MethodId,
    /// Seed (training run seed; the evaluation seeds derive from it).
    pub seed: u64,
}

impl Job {
    /// `<point>/<method>/seed<s>`, also the job's directory under `OUT/jobs/`.
    pub fn id(&self) -> String {
        format!("{}/{}/seed{}", self.point.id, self.method.name(), self.seed)
    }

    /// The job's directory.
    pub fn dir(&self, out: &Path) -> PathBuf {
        out.join("jobs").join(self.id())
    }
}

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
        }
    }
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
    /// The evaluation episodes.
    pub episodes: Vec<EvalEpisode>,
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
pub fn eval_from_manifest(path: &Path, job: &Job) -> Result<JobResult, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let trainer = trainer_identity(&v);
    let base = JobResult {
        job: job.id(),
        method: job.method.name().into(),
        seed: job.seed,
        steps: 0,
        train_episodes: 0,
        trainer: Some(trainer.clone()),
        episodes: Vec::new(),
    };
    if trainer != current_identity(&Hyper::default()) {
        return Ok(base);
    }
    let m: Manifest = serde_json::from_value(v).map_err(|e| format!("{}: {e}", path.display()))?;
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
    /// Whether `r` was produced under this protocol (episode length, training episodes and
    /// evaluation episodes all agree) and, for a learned method, by this trainer (version and
    /// profile).
    pub fn produced(&self, r: &JobResult, learned: bool) -> bool {
        r.steps == self.steps
            && r.train_episodes == if learned { self.episodes } else { 0 }
            && r.episodes.len() as u64 == self.eval_episodes
            && (!learned
                || r.trainer.as_deref() == Some(current_identity(&Hyper::default()).as_str()))
    }
}

fn write_atomic(path: &Path, text: &str) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Runs one job unless its `eval.json` exists: trains (resuming a checkpoint) if learned, then
/// evaluates greedily on the held-out seeds and writes `eval.json`.
pub fn run_job(job: &Job, proto: Protocol, out: &Path) -> Result<(), String> {
    let dir = job.dir(out);
    let done = dir.join("eval.json");
    if let Ok(t) = std::fs::read_to_string(&done) {
        let r: JobResult =
            serde_json::from_str(&t).map_err(|e| format!("{}: {e}", done.display()))?;
        return if proto.produced(&r, job.method.is_learned()) {
            Ok(())
        } else {
            Err(format!(
                "{}: made with another protocol ({} steps, {} training episodes, {} evaluation episodes, trainer {}); use another --out",
                done.display(),
                r.steps,
                r.train_episodes,
                r.episodes.len(),
                r.trainer.as_deref().unwrap_or("none")
            ))
        };
    }
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let _lock = match lock::acquire(&dir)? {
        lock::Acquire::Taken(l) => l,
        lock::Acquire::Held(by) => {
            return Err(format!("{}: being run by `{by}`; left to it", job.id()));
        }
    };
    // Another process may have finished it while we waited for nothing: look again.
    if done.exists() {
        return Ok(());
    }
    let scenario = job.point.scenario(Some(proto.steps))?;
    let result = match job.method {
        MethodId::Learned(method) => {
            let manifest = dir.join("manifest.json");
            if !manifest.exists() {
                train(&TrainConfig {
                    scenario: scenario.clone(),
                    method,
                    episodes: proto.episodes,
                    seed: job.seed,
                    out: dir.clone(),
                    resume: true,
                    envs: 2,
                    threads: 1,
                    hidden: 128,
                    hyper: Hyper::default(),
                    progress: false,
                    eval_episodes: proto.eval_episodes,
                    stop_after_rounds: None,
                })
                .map_err(|e| format!("{}: {e}", job.id()))?;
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
            .map_err(|e| format!("{}: {e}", job.id()))?;
            let eps = eps.iter().map(EvalEpisode::from).collect();
            JobResult {
                job: job.id(),
                method: job.method.name().into(),
                seed: job.seed,
                steps: proto.steps,
                train_episodes: 0,
                trainer: None,
                episodes: eps,
            }
        }
    };
    if !proto.produced(&result, job.method.is_learned()) {
        return Err(format!(
            "{}: the training run in it has another protocol ({} steps, {} episodes, trainer {}); use another --out",
            job.id(),
            result.steps,
            result.train_episodes,
            result.trainer.as_deref().unwrap_or("none")
        ));
    }
    let text = serde_json::to_string_pretty(&result).map_err(|e| e.to_string())? + "\n";
    write_atomic(&done, &text)
}

/// The union of the jobs of `exps`, first occurrence first (heuristics, which take seconds,
/// before the learned jobs, which take minutes).
pub fn job_list(exps: &[Experiment], seeds: u64) -> Vec<Job> {
    let mut v: Vec<Job> = Vec::new();
    for e in exps {
        for j in e.jobs(seeds) {
            if !v.iter().any(|k| k.id() == j.id()) {
                v.push(j);
            }
        }
    }
    let (mut h, l): (Vec<Job>, Vec<Job>) = v.into_iter().partition(|j| !j.method.is_learned());
    h.extend(l);
    h
}

/// Runs `jobs` on `workers` threads (each training single-threaded); a failed job does not
/// stop the others. Returns the failures as (job id, message).
pub fn run_jobs(
    jobs: &[Job],
    proto: Protocol,
    out: &Path,
    workers: usize,
    progress: bool,
) -> Vec<(String, String)> {
    // Done = a result of this protocol; a result of another one goes to `run_job`, which
    // reports it instead of skipping it silently.
    let done = |j: &Job| {
        std::fs::read_to_string(j.dir(out).join("eval.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<JobResult>(&t).ok())
            .is_some_and(|r| proto.produced(&r, j.method.is_learned()))
    };
    let todo: Vec<&Job> = jobs.iter().filter(|j| !done(j)).collect();
    let bar = if progress {
        indicatif::ProgressBar::new(todo.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {pos}/{len} jobs  {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..workers.clamp(1, todo.len().max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = todo.get(i) else { break };
                let r = run_job(job, proto, out);
                bar.inc(1);
                match r {
                    Ok(()) => bar.set_message(format!("done {}", job.id())),
                    Err(e) => {
                        bar.println(format!("job {} failed: {e}", job.id()));
                        if let Ok(mut f) = failures.lock() {
                            f.push((job.id(), e));
                        }
                    }
                }
            });
        }
    });
    bar.finish();
    failures.into_inner().unwrap_or_default()
}

/// Writes `jobs-<name>.txt` (one shell command per job, each runnable anywhere the repository
/// is checked out) and `jobs-<name>.slurm` (a Slurm array whose task i runs line i) into `out`.
/// Returns the two paths.
pub fn emit_jobs(
    name: &str,
    jobs: &[Job],
    out: &Path,
    quick: bool,
    seeds: u64,
) -> Result<(PathBuf, PathBuf), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("--out {}: {e}", out.display()))?;
    let o = out.display().to_string();
    let q = if quick { " --quick" } else { "" };
    let mut lines = String::new();
    for j in jobs {
        lines.push_str(&format!(
            "\"${{TRAINER:-trainer}}\" experiment {name} --out '{o}' --seeds {seeds}{q} --job '{}'\n",
            j.id()
        ));
    }
    let txt = out.join(format!("jobs-{name}.txt"));
    std::fs::write(&txt, &lines).map_err(|e| format!("{}: {e}", txt.display()))?;
    let slurm = format!(
        "#!/bin/bash\n\
         # One array task per line of jobs-{name}.txt; each job trains single-threaded and\n\
         # skips itself if its eval.json exists, so resubmitting resumes an interrupted sweep.\n\
         # Submit from the repository root after `cargo build --release -p trainer`:\n\
         #   sbatch {o}/jobs-{name}.slurm\n\
         # then merge: target/release/trainer experiment {name} --out '{o}' --seeds {seeds}{q} --collect\n\
         #SBATCH --job-name=ma-head-net-{name}\n\
         #SBATCH --array=1-{n}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --mem=2G\n\
         #SBATCH --time=06:00:00\n\
         #SBATCH --output=slurm-%A_%a.out\n\
         set -euo pipefail\n\
         cd \"${{SLURM_SUBMIT_DIR:-.}}\"\n\
         export TRAINER=\"${{TRAINER:-target/release/trainer}}\"\n\
         sed -n \"${{SLURM_ARRAY_TASK_ID}}p\" '{o}/jobs-{name}.txt' | bash\n",
        n = jobs.len().max(1)
    );
    let sl = out.join(format!("jobs-{name}.slurm"));
    std::fs::write(&sl, slurm).map_err(|e| format!("{}: {e}", sl.display()))?;
    Ok((txt, sl))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_point_equal_to_its_base_shares_the_base_jobs() {
        let bw = Experiment::VsBandwidth.points();
        assert_eq!(
            bw[1].id, "paper-k20-a1000",
            "W = 1 MHz is the base scenario"
        );
        assert_eq!(bw[0].id, "paper-k20-a1000__W-500000");
        assert_eq!(bw[0].scenario(None).unwrap().bandwidth_hz, 0.5e6);
        let oh = Experiment::VsOverhead.points();
        assert_eq!(oh[0].id, "paper-k20-a1000");
        assert_eq!(oh[3].scenario(Some(7)).unwrap().overhead_rho, 0.10);
        assert_eq!(oh[3].scenario(Some(7)).unwrap().slots, 7);
        let b = Experiment::VsBurstiness.points();
        assert!(b.iter().all(|p| p.id.contains("rho_lambda")));
    }

    #[test]
    fn all_trains_each_job_once_heuristics_first() {
        let jobs = job_list(&Experiment::ALL, 2);
        let mut ids: Vec<String> = jobs.iter().map(Job::id).collect();
        let n = ids.len();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), n);
        let first_learned = jobs.iter().position(|j| j.method.is_learned()).unwrap();
        assert!(jobs[first_learned..].iter().all(|j| j.method.is_learned()));
        // 20 distinct points; rule reliance adds no point of its own beyond K=20, d=2000.
        let points: std::collections::BTreeSet<&str> =
            jobs.iter().map(|j| j.point.id.as_str()).collect();
        assert_eq!(points.len(), 20);
        assert_eq!(n, 20 * 9 * 2);
    }

    #[test]
    fn emitted_jobs_are_one_command_per_line_and_a_matching_array() {
        let dir = std::env::temp_dir().join(format!("emit-{}", std::process::id()));
        let jobs = Experiment::VsArea.jobs(1);
        let (txt, slurm) = emit_jobs("vs-area", &jobs, &dir, true, 1).unwrap();
        let lines: Vec<String> = std::fs::read_to_string(txt)
            .unwrap()
            .lines()
            .map(String::from)
            .collect();
        assert_eq!(lines.len(), 36);
        assert!(lines[0].contains("experiment vs-area") && lines[0].contains("--job"));
        assert!(lines[0].contains("--quick"));
        let s = std::fs::read_to_string(slurm).unwrap();
        assert!(s.contains("#SBATCH --array=1-36"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn results_of_another_trainer_are_refused() {
        let proto = Protocol::QUICK;
        let mut r = JobResult {
            job: "a/ma-head-net/seed1".into(),
            method: "ma-head-net".into(),
            seed: 1,
            steps: proto.steps,
            train_episodes: proto.episodes,
            trainer: Some(current_identity(&Hyper::default())),
            episodes: vec![
                EvalEpisode {
                    seed: 9,
                    ret: -1.0,
                    objective: 2.0,
                    aoi_lp: 3.0,
                    aoi_sp: 0.5,
                    psr_lp: 1.0,
                    psr_sp: 1.0,
                };
                proto.eval_episodes as usize
            ],
        };
        assert!(proto.produced(&r, true));
        for other in [
            None,
            Some("v1/paper".to_string()),
            Some("v2/paper".to_string()),
        ] {
            r.trainer = other;
            assert!(!proto.produced(&r, true), "{:?}", r.trainer);
        }
        // A heuristic has no trainer.
        r.train_episodes = 0;
        r.trainer = None;
        assert!(proto.produced(&r, false));
        // Manifests of the trainer before profiles are version 1.
        let old = serde_json::json!({"method": "ma-head-net", "episodes": 1000});
        assert_eq!(trainer_identity(&old), "v1/paper");
        let new = serde_json::json!({"profile": "default"});
        assert_eq!(trainer_identity(&new), "v2/default");
        let v3 = serde_json::json!({"profile": "paper", "trainer_version": 3});
        assert_eq!(trainer_identity(&v3), "v3/paper");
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
            episodes: vec![EvalEpisode {
                seed: 9,
                ret: -1.0,
                objective: 2.0,
                aoi_lp: 3.0,
                aoi_sp: 0.5,
                psr_lp: f64::NAN,
                psr_sp: 1.0,
            }],
        };
        let t = serde_json::to_string(&r).unwrap();
        assert!(t.contains("\"psr_lp\":null"));
        let back: JobResult = serde_json::from_str(&t).unwrap();
        assert!(back.episodes[0].psr_lp.is_nan());
        assert_eq!(back.episodes[0].psr_sp, 1.0);
    }
}
