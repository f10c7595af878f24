//! The training run: parallel rollouts through `onboard`, PPO updates, `metrics.csv`,
//! crash-safe checkpoints with `--resume`, and the final export (safetensors, int8 blob,
//! manifest with evaluation figures).

use crate::compare::{agreement, rollout_views, Agreement};
use crate::net::{ActorVars, Adam, Critic, GateMode, LstmWeights};
use crate::ppo::{Hyper, Learner, Profile, ValueNorm};
use crate::quantize::quantize_policy;
use crate::rollout::{state_dim, Chunk, EnvSlot, Finished, Snapshot, SnapshotPolicy};
use candle_core::{Device, Tensor};
use host_sim::model::FloatPolicy;
use host_sim::policy::{F32Policy, Policy, Q8Policy, RuleOnly};
use host_sim::run::{run_episodes, RunSummary};
use host_sim::scenario::Scenario;
use onboard::blob::Method;
use onboard::mlp::Dims;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Everything a training run depends on.
#[derive(Debug, Clone)]
pub struct TrainConfig {
    /// Scenario (its `slots` is the episode length).
    pub scenario: Scenario,
    /// Method.
    pub method: Method,
    /// Episodes in total (over all environments).
    pub episodes: u64,
    /// Run seed.
    pub seed: u64,
    /// Output directory.
    pub out: PathBuf,
    /// Continue from the last checkpoint in `out`.
    pub resume: bool,
    /// Environments stepped in parallel (part of the algorithm: results depend on it).
    pub envs: usize,
    /// Threads for the environments (results do not depend on it).
    pub threads: usize,
    /// Hidden width.
    pub hidden: usize,
    /// PPO hyperparameters.
    pub hyper: Hyper,
    /// Show a progress bar.
    pub progress: bool,
    /// Evaluation episodes at the end (held-out seeds).
    pub eval_episodes: u64,
    /// Stop after this many episode rounds without exporting, as if interrupted (tests of
    /// `--resume`).
    pub stop_after_rounds: Option<u64>,
}

/// The version of the training algorithm: bumped whenever a change alters what a run of the
/// same configuration learns, so that results of different trainers are never mixed (the
/// experiment jobs compare it, with the profile, through [`trainer_identity`]). 1: the
/// trainer before profiles; 2: profiles, κ = exp(s), best-validation export, BPTT chunks.
pub const TRAINER_VERSION: u32 = 2;

/// `v<version>/<profile>`: what produced a run, from its manifest as JSON (a manifest without
/// `trainer_version` is version 2 if it records a profile, which version 2 introduced, else 1).
pub fn trainer_identity(manifest: &serde_json::Value) -> String {
    let profile = manifest["profile"].as_str();
    let version = manifest["trainer_version"]
        .as_u64()
        .unwrap_or(if profile.is_some() { 2 } else { 1 });
    format!("v{version}/{}", profile.unwrap_or("paper"))
}

/// The identity of runs made now with `hyper`'s profile.
pub fn current_identity(hyper: &Hyper) -> String {
    format!("v{TRAINER_VERSION}/{}", hyper.profile.name())
}

/// What a finished run reports (`manifest.json`, read back by [`Manifest::read`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Scenario, every field.
    pub scenario: Scenario,
    /// Method.
    pub method: String,
    /// Run seed.
    pub seed: u64,
    /// Episodes.
    pub episodes: u64,
    /// Slots per episode.
    pub steps_per_episode: usize,
    /// Parallel environments.
    pub envs: usize,
    /// Hidden width.
    pub hidden: usize,
    /// [`TRAINER_VERSION`] of the trainer that made it.
    pub trainer_version: u32,
    /// Training profile (`paper` or `default`).
    pub profile: Profile,
    /// Every hyperparameter and protocol choice of the run.
    pub hyper: Hyper,
    /// κ of each exported actor [κ_sch, κ_tra, κ_int].
    pub kappa: Vec<[f32; 3]>,
    /// Which policy was exported, and why.
    pub selection: Selection,
    /// Git revision of the code that trained it.
    pub git_revision: String,
    /// Wall time of training (all sessions), s.
    #[serde(deserialize_with = "host_sim::run::nullable::f64")]
    pub training_time_s: f64,
    /// Environment steps per second of wall time.
    #[serde(deserialize_with = "host_sim::run::nullable::f64")]
    pub env_steps_per_s: f64,
    /// Greedy evaluation of the f32 path on held-out seeds.
    pub eval_f32: RunSummary,
    /// Sampled (stochastic) evaluation of the f32 path on the same seeds: what PPO optimised.
    pub eval_sampled: RunSummary,
    /// Rule-Only (the argmax of the masked priors) on the same seeds, for comparison.
    pub eval_rule_only: RunSummary,
    /// Greedy evaluation of the int8 path on the same seeds (none for LSTM-MAPPO).
    pub eval_int8: Option<RunSummary>,
    /// f32 vs int8 on rollout observations (none for LSTM-MAPPO).
    pub agreement: Option<Agreement>,
}

impl Manifest {
    /// Reads a `manifest.json` back; a missing, renamed or mistyped field is an error naming
    /// the file and the field.
    pub fn read(path: &Path) -> Result<Manifest, String> {
        let text = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Parses the bytes of a `manifest.json`.
    pub fn parse(bytes: &[u8]) -> Result<Manifest, String> {
        serde_json::from_slice(bytes).map_err(|e| e.to_string())
    }
}

/// Which policy of the run was exported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// `last` (the policy after the final update) or `best-validation` (the lowest mean greedy
    /// objective P1 on the validation episodes among the checkpoints validated, the initial
    /// policy included).
    pub rule: String,
    /// Training episodes behind the exported policy.
    pub episode: u64,
    /// Its mean greedy validation objective P1 (`None` when nothing was validated).
    pub validation_objective: Option<f64>,
    /// Rule-Only's mean objective P1 on the same validation episodes.
    pub rule_only_validation_objective: Option<f64>,
}

/// One greedy validation during training (a row of `validation.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValidationRow {
    /// Training episodes completed when the policy was validated.
    pub episode: u64,
    /// Mean greedy objective P1 over the validation episodes.
    pub objective: f64,
    /// Mean greedy return.
    pub ret: f64,
    /// Whether this policy became the best so far.
    pub best: bool,
}

impl ValidationRow {
    /// Reads `validation.csv` (header `episode,objective,return,best`) back into rows; a
    /// malformed line is an error naming the file, the line and the field.
    pub fn read_csv(path: &Path) -> Result<Vec<ValidationRow>, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lines = text.lines();
        if lines.next() != Some(VALIDATION_HEADER.trim_end()) {
            return Err(format!("{}: not a validation.csv header", path.display()));
        }
        lines
            .enumerate()
            .map(|(i, line)| {
                let bad = |f: &str| format!("{}: line {}: field `{f}`", path.display(), i + 2);
                let mut it = line.split(',');
                let mut next = |f: &str| it.next().ok_or_else(|| bad(f));
                let row = ValidationRow {
                    episode: next("episode")?.parse().map_err(|_| bad("episode"))?,
                    objective: next("objective")?.parse().map_err(|_| bad("objective"))?,
                    ret: next("return")?.parse().map_err(|_| bad("return"))?,
                    best: match next("best")? {
                        "1" => true,
                        "0" => false,
                        _ => return Err(bad("best")),
                    },
                };
                if it.next().is_some() || !row.objective.is_finite() || !row.ret.is_finite() {
                    return Err(bad("objective"));
                }
                Ok(row)
            })
            .collect()
    }

    fn to_csv_line(self) -> String {
        format!(
            "{},{},{},{}\n",
            self.episode,
            self.objective,
            self.ret,
            u8::from(self.best)
        )
    }
}

/// The validation episodes' seed stream of a run seed: apart from the training episodes
/// (`episode_seed(seed, e)`) and the held-out evaluation ([`eval_seed`]).
pub fn validation_seed(seed: u64) -> u64 {
    host_sim::rng::mix(seed ^ 0x0A11_DA7E)
}

/// Mean greedy (objective, return) of a policy on the validation episodes.
fn validate(snap: &Snapshot, cfg: &TrainConfig) -> Result<(f64, f64), String> {
    let mut p: Box<dyn Policy> = if snap.lstm.is_some() {
        Box::new(SnapshotPolicy::new("validation".into(), snap.clone(), true))
    } else {
        Box::new(F32Policy::new("validation".into(), snap.policy.clone()))
    };
    mean_objective(cfg, p.as_mut())
}

fn mean_objective(cfg: &TrainConfig, p: &mut dyn Policy) -> Result<(f64, f64), String> {
    let n = cfg.hyper.validation_episodes.max(1);
    let eps = run_episodes(&cfg.scenario, p, n, validation_seed(cfg.seed), None).map_err(err)?;
    let k = eps.len().max(1) as f64;
    Ok((
        eps.iter().map(|e| e.objective).sum::<f64>() / k,
        eps.iter().map(|e| e.ret).sum::<f64>() / k,
    ))
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// The gate behaviour, trained groups and update style of a method.
fn method_setup(m: Method) -> (GateMode, bool, bool, bool) {
    match m {
        Method::MaHeadNet => (GateMode::Learned, true, true, false),
        Method::FixedGate => (GateMode::Learned, false, true, false),
        Method::Mappo => (GateMode::NoPriors, false, false, false),
        Method::Happo => (GateMode::NoPriors, false, false, true),
        Method::LstmMappo => (GateMode::NoPriors, false, false, false),
    }
}

fn learner_from(fp: &FloatPolicy, cfg: &TrainConfig, dev: &Device) -> Result<Learner, String> {
    let (gates, train_gates, train_kappa, sequential) = method_setup(cfg.method);
    let actors = fp
        .actors
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let v = ActorVars::from_float(a, fp.dims, cfg.hyper.log_kappa, dev)?;
            if cfg.method == Method::LstmMappo {
                v.with_lstm(&LstmWeights::init(fp.dims.hidden, cfg.seed, i as u64), dev)
            } else {
                Ok(v)
            }
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(err)?;
    let sdim = state_dim(cfg.scenario.num_uavs, cfg.scenario.num_gts);
    let critic = Critic::init(sdim, cfg.hidden, cfg.seed, dev).map_err(err)?;
    let mut l = Learner {
        actors,
        critic,
        adam: Adam {
            m: Vec::new(),
            v: Vec::new(),
            t: 0,
        },
        vnorm: ValueNorm::default(),
        gates,
        train_gates,
        train_kappa,
        sequential,
        hyper: cfg.hyper,
        dev: dev.clone(),
    };
    let (p, _) = l.params();
    l.adam = Adam::new(&p).map_err(err)?;
    Ok(l)
}

fn snapshot(l: &Learner, template: &FloatPolicy) -> Result<Snapshot, String> {
    let mut fp = template.clone();
    fp.actors = l
        .actors
        .iter()
        .map(|a| a.to_float())
        .collect::<Result<_, _>>()
        .map_err(err)?;
    let cells: Vec<LstmWeights> = l
        .actors
        .iter()
        .filter_map(|a| a.lstm_weights().transpose())
        .collect::<Result<_, _>>()
        .map_err(err)?;
    Ok(Snapshot {
        policy: fp,
        lstm: (!cells.is_empty()).then_some(cells),
    })
}

/// Checkpoint names of an actor's variables.
fn actor_vars(a: &ActorVars) -> Vec<(&'static str, &candle_core::Var)> {
    let mut v = vec![
        ("w1", &a.w1),
        ("b1", &a.b1),
        ("w2", &a.w2),
        ("b2", &a.b2),
        ("wh", &a.wh),
        ("bh", &a.bh),
        ("wg", &a.wg),
        ("bg", &a.bg),
        ("kappa", &a.kappa),
    ];
    if let Some(l) = &a.lstm {
        v.extend([("lstm_ih", &l.w_ih), ("lstm_hh", &l.w_hh), ("lstm_b", &l.b)]);
    }
    v
}

/// The named counters of a checkpoint.
fn checkpoint_counters(l: &Learner, p: &Progress) -> [(&'static str, f64); 7] {
    [
        ("rounds", p.rounds as f64),
        ("updates", p.updates as f64),
        ("adam_steps", l.adam.t as f64),
        ("vnorm_mean", l.vnorm.mean),
        ("vnorm_mean_sq", l.vnorm.mean_sq),
        ("vnorm_debias", l.vnorm.debias),
        ("elapsed_s", p.elapsed),
    ]
}

/// Checkpoint: every variable, the Adam moments, and the counters, in one safetensors file
/// written to a temporary name and renamed (a crash mid-write leaves the previous one intact).
fn save_checkpoint(
    dir: &Path,
    l: &Learner,
    progress: &Progress,
    fingerprint: &str,
) -> Result<(), String> {
    let mut t: HashMap<String, Tensor> = HashMap::new();
    if let Some(b) = &progress.best {
        save_best(&mut t, b)?;
    }
    for (i, a) in l.actors.iter().enumerate() {
        for (n, v) in actor_vars(a) {
            t.insert(format!("actor{i}.{n}"), v.as_tensor().clone());
        }
    }
    for (i, (w, b)) in l.critic.layers.iter().enumerate() {
        t.insert(format!("critic{i}.w"), w.as_tensor().clone());
        t.insert(format!("critic{i}.b"), b.as_tensor().clone());
    }
    for (i, (m, v)) in l.adam.m.iter().zip(&l.adam.v).enumerate() {
        t.insert(format!("adam.m{i}"), m.clone());
        t.insert(format!("adam.v{i}"), v.clone());
    }
    // Counters, one named scalar each (f64; every count is far below 2^53).
    for (name, v) in checkpoint_counters(l, progress) {
        t.insert(
            format!("meta.{name}"),
            Tensor::new(&[v], &Device::Cpu).map_err(err)?,
        );
    }
    let fp: Vec<u8> = fingerprint.bytes().collect();
    t.insert(
        "fingerprint".into(),
        Tensor::new(fp.as_slice(), &Device::Cpu).map_err(err)?,
    );
    let tmp = dir.join("checkpoint.tmp.safetensors");
    candle_core::safetensors::save(&t, &tmp).map_err(err)?;
    std::fs::rename(&tmp, dir.join("checkpoint.safetensors")).map_err(err)
}

/// Where a run stands: episode rounds and updates done, wall time so far, the best validated
/// policy.
#[derive(Debug, Clone, Default)]
struct Progress {
    rounds: u64,
    updates: u64,
    elapsed: f64,
    best: Option<Best>,
}

/// The best validated policy so far.
#[derive(Debug, Clone)]
struct Best {
    snap: Snapshot,
    episode: u64,
    objective: f64,
}

fn save_best(t: &mut HashMap<String, Tensor>, b: &Best) -> Result<(), String> {
    let cpu = &Device::Cpu;
    let vec = |v: &[f32]| Tensor::new(v, cpu).map_err(err);
    for (i, a) in b.snap.policy.actors.iter().enumerate() {
        for (n, v) in [
            ("w1", &a.w1),
            ("b1", &a.b1),
            ("w2", &a.w2),
            ("b2", &a.b2),
            ("w3", &a.w3),
            ("b3", &a.b3),
        ] {
            t.insert(format!("best.actor{i}.{n}"), vec(v)?);
        }
        t.insert(format!("best.actor{i}.kappa"), vec(&a.kappa)?);
    }
    for (i, c) in b.snap.lstm.iter().flatten().enumerate() {
        for (n, v) in [("w_ih", &c.w_ih), ("w_hh", &c.w_hh), ("b", &c.b)] {
            t.insert(format!("best.lstm{i}.{n}"), vec(v)?);
        }
    }
    t.insert(
        "best.meta".into(),
        Tensor::new(&[b.episode as f64, b.objective], cpu).map_err(err)?,
    );
    Ok(())
}

/// The best policy stored in a checkpoint, shaped like `template` (the initial snapshot).
fn load_best(
    t: &HashMap<String, Tensor>,
    template: &Snapshot,
    path: &Path,
) -> Result<Option<Best>, String> {
    let Some(meta) = t.get("best.meta") else {
        return Ok(None);
    };
    let bad = |k: &str| {
        format!(
            "{}: tensor {k} missing or of the wrong size",
            path.display()
        )
    };
    let get = |k: String, len: usize| -> Result<Vec<f32>, String> {
        t.get(&k)
            .and_then(|x| x.to_vec1::<f32>().ok())
            .filter(|v| v.len() == len)
            .ok_or_else(|| bad(&k))
    };
    let meta: Vec<f64> = meta.to_vec1().map_err(|_| bad("best.meta"))?;
    let [episode, objective] = meta[..] else {
        return Err(bad("best.meta"));
    };
    let mut snap = template.clone();
    for (i, a) in snap.policy.actors.iter_mut().enumerate() {
        for (n, v) in [
            ("w1", &mut a.w1),
            ("b1", &mut a.b1),
            ("w2", &mut a.w2),
            ("b2", &mut a.b2),
            ("w3", &mut a.w3),
            ("b3", &mut a.b3),
        ] {
            *v = get(format!("best.actor{i}.{n}"), v.len())?;
        }
        let k = get(format!("best.actor{i}.kappa"), 3)?;
        a.kappa = [k[0], k[1], k[2]];
    }
    for (i, c) in snap.lstm.iter_mut().flatten().enumerate() {
        for (n, v) in [
            ("w_ih", &mut c.w_ih),
            ("w_hh", &mut c.w_hh),
            ("b", &mut c.b),
        ] {
            *v = get(format!("best.lstm{i}.{n}"), v.len())?;
        }
    }
    Ok(Some(Best {
        snap,
        episode: episode as u64,
        objective,
    }))
}

/// Restores a checkpoint into `l`; returns where the run stands.
fn load_checkpoint(
    dir: &Path,
    l: &mut Learner,
    template: &Snapshot,
    fingerprint: &str,
) -> Result<Option<Progress>, String> {
    let path = dir.join("checkpoint.safetensors");
    if !path.exists() {
        return Ok(None);
    }
    let t = candle_core::safetensors::load(&path, &l.dev)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let at = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let get = |k: &str| {
        t.get(k)
            .cloned()
            .ok_or_else(|| format!("{}: tensor {k} missing", path.display()))
    };
    // A tensor that must have the shape and dtype of `like`.
    let shaped = |k: &str, like: &Tensor| {
        let x = get(k)?;
        if x.dims() != like.dims() || x.dtype() != like.dtype() {
            return Err(format!(
                "{}: tensor {k} is {:?} {:?}, want {:?} {:?}",
                path.display(),
                x.dtype(),
                x.dims(),
                like.dtype(),
                like.dims()
            ));
        }
        Ok(x)
    };
    let fp: Vec<u8> = get("fingerprint")?.to_vec1().map_err(|e| at(&e))?;
    if fp != fingerprint.as_bytes() {
        return Err(format!(
            "{}: checkpoint of a different run ({}), not resuming",
            path.display(),
            String::from_utf8_lossy(&fp)
        ));
    }
    for (i, a) in l.actors.iter().enumerate() {
        for (n, v) in actor_vars(a) {
            v.set(&shaped(&format!("actor{i}.{n}"), v.as_tensor())?)
                .map_err(|e| at(&e))?;
        }
    }
    for (i, (w, b)) in l.critic.layers.iter().enumerate() {
        w.set(&shaped(&format!("critic{i}.w"), w.as_tensor())?)
            .map_err(|e| at(&e))?;
        b.set(&shaped(&format!("critic{i}.b"), b.as_tensor())?)
            .map_err(|e| at(&e))?;
    }
    for i in 0..l.adam.m.len() {
        l.adam.m[i] = shaped(&format!("adam.m{i}"), &l.adam.m[i])?;
        l.adam.v[i] = shaped(&format!("adam.v{i}"), &l.adam.v[i])?;
    }
    let meta: Vec<f64> = if t.contains_key("meta") {
        // Checkpoints before named counters: one positional tensor in the same order.
        get("meta")?.to_vec1().map_err(|e| at(&e))?
    } else {
        checkpoint_counters(l, &Progress::default())
            .iter()
            .map(|(name, _)| {
                let k = format!("meta.{name}");
                get(&k)?
                    .to_vec1::<f64>()
                    .ok()
                    .filter(|v| v.len() == 1)
                    .map(|v| v[0])
                    .ok_or_else(|| format!("{}: tensor {k} is not one f64", path.display()))
            })
            .collect::<Result<_, String>>()?
    };
    let [rounds, updates, adam_t, mean, mean_sq, debias, elapsed] = meta[..] else {
        return Err(format!(
            "{}: tensor meta has {} entries, want 7",
            path.display(),
            meta.len()
        ));
    };
    l.adam.t = adam_t as u64;
    l.vnorm = ValueNorm {
        mean,
        mean_sq,
        debias,
    };
    Ok(Some(Progress {
        rounds: rounds as u64,
        updates: updates as u64,
        elapsed,
        best: load_best(&t, template, &path)?,
    }))
}

/// One row of `metrics.csv`: one training episode.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricsRow {
    /// Global episode index.
    pub episode: u64,
    /// Σ r_t.
    pub ret: f64,
    /// Mean LP AoI, s.
    pub aoi_lp: f64,
    /// Mean SP AoI, s.
    pub aoi_sp: f64,
    /// Objective P1.
    pub objective: f64,
    /// LP PSR (NaN when no LP was generated).
    pub psr_lp: f64,
    /// SP PSR.
    pub psr_sp: f64,
    /// Mean rule reliance 1 − ζ per UAV and head (sch, tra, int).
    pub reliance: Vec<[f64; 3]>,
    /// Collisions.
    pub collisions: u64,
    /// Boundary violations.
    pub boundary: u64,
    /// Whether the episode ended on energy.
    pub energy_violation: bool,
    /// Wall time of the run when the episode's round ended, s.
    pub wall_s: f64,
}

const METRICS_FIELDS: [&str; 7] = [
    "episode",
    "return",
    "aoi_lp",
    "aoi_sp",
    "objective",
    "psr_lp",
    "psr_sp",
];
const METRICS_TAIL: [&str; 4] = ["collisions", "boundary", "energy_violation", "wall_s"];
const HEADS: [&str; 3] = ["sch", "tra", "int"];

impl MetricsRow {
    /// The CSV header for `n_uav` UAVs (with its newline).
    pub fn header(n_uav: usize) -> String {
        let mut h: Vec<String> = METRICS_FIELDS.iter().map(|s| s.to_string()).collect();
        for u in 0..n_uav {
            h.extend(HEADS.map(|head| format!("reliance_u{u}_{head}")));
        }
        h.extend(METRICS_TAIL.iter().map(|s| s.to_string()));
        h.join(",") + "\n"
    }

    fn from_finished(f: &Finished, wall_s: f64) -> Self {
        let s = &f.summary;
        MetricsRow {
            episode: s.episode,
            ret: s.ret,
            aoi_lp: s.aoi_lp,
            aoi_sp: s.aoi_sp,
            objective: s.objective,
            psr_lp: s.psr_lp,
            psr_sp: s.psr_sp,
            reliance: f.reliance.clone(),
            collisions: s.collisions,
            boundary: s.boundary,
            energy_violation: s.energy_violation,
            wall_s,
        }
    }

    /// The row as a CSV line (with its newline).
    pub fn to_csv_line(&self) -> String {
        let mut r = format!(
            "{},{},{},{},{},{},{}",
            self.episode,
            self.ret,
            self.aoi_lp,
            self.aoi_sp,
            self.objective,
            self.psr_lp,
            self.psr_sp
        );
        for u in &self.reliance {
            for v in u {
                r.push_str(&format!(",{v}"));
            }
        }
        r.push_str(&format!(
            ",{},{},{},{:.3}\n",
            self.collisions,
            self.boundary,
            u8::from(self.energy_violation),
            self.wall_s
        ));
        r
    }

    /// Reads `metrics.csv` back: the header must be the one [`MetricsRow::header`] writes for
    /// some number of UAVs, and every row must parse; otherwise an error names the file, the
    /// line and the field.
    pub fn read_csv(path: &Path) -> Result<Vec<MetricsRow>, String> {
        let at = |line: usize, f: &str| format!("{}: line {line}: field `{f}`", path.display());
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lines = text.lines();
        let head = lines.next().unwrap_or_default();
        let cols = head.split(',').count();
        let n_uav = cols.saturating_sub(METRICS_FIELDS.len() + METRICS_TAIL.len()) / 3;
        if format!("{head}\n") != Self::header(n_uav) {
            return Err(format!("{}: not a metrics.csv header", path.display()));
        }
        let names: Vec<&str> = head.split(',').collect();
        lines
            .enumerate()
            .map(|(i, line)| {
                let vals: Vec<&str> = line.split(',').collect();
                if vals.len() != cols {
                    return Err(at(i + 2, names.get(vals.len()).unwrap_or(&"(extra)")));
                }
                let num = |c: usize| -> Result<f64, String> {
                    vals[c].parse::<f64>().map_err(|_| at(i + 2, names[c]))
                };
                let int = |c: usize| -> Result<u64, String> {
                    vals[c].parse::<u64>().map_err(|_| at(i + 2, names[c]))
                };
                let r = 7 + 3 * n_uav;
                Ok(MetricsRow {
                    episode: int(0)?,
                    ret: num(1)?,
                    aoi_lp: num(2)?,
                    aoi_sp: num(3)?,
                    objective: num(4)?,
                    psr_lp: num(5)?,
                    psr_sp: num(6)?,
                    reliance: (0..n_uav)
                        .map(|u| Ok([num(7 + 3 * u)?, num(8 + 3 * u)?, num(9 + 3 * u)?]))
                        .collect::<Result<_, String>>()?,
                    collisions: int(r)?,
                    boundary: int(r + 1)?,
                    energy_violation: match vals[r + 2] {
                        "0" => false,
                        "1" => true,
                        _ => return Err(at(i + 2, names[r + 2])),
                    },
                    wall_s: num(r + 3)?,
                })
            })
            .collect()
    }
}

/// The git revision of the working tree, `unknown` outside a checkout.
pub fn git_revision() -> String {
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match run(&["rev-parse", "--short=12", "HEAD"]) {
        Some(rev) => {
            let dirty = run(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{rev}-dirty")
            } else {
                rev
            }
        }
        None => "unknown".into(),
    }
}

/// The freshly initialized policy of a run: orthogonal init ([`FloatPolicy::init`]) with every
/// actor's κ at the profile's κ₀ for the methods with priors.
pub fn initial_policy(cfg: &TrainConfig) -> Result<FloatPolicy, String> {
    let s = &cfg.scenario;
    let dims = Dims {
        n_uav: s.num_uavs,
        n_gt: s.num_gts,
        n_int: s.intervals.len(),
        hidden: cfg.hidden,
    };
    let mut template =
        FloatPolicy::init(dims, cfg.method, s.intervals.clone(), s.num_uavs, cfg.seed)
            .map_err(err)?;
    template.scenario = s.name.clone();
    if cfg.method.uses_priors() {
        let k0 = cfg.hyper.kappa0 as f32;
        if !(k0.is_finite() && k0 > 0.0) {
            return Err(format!(
                "--kappa0 {}: must be a positive number",
                cfg.hyper.kappa0
            ));
        }
        template.actors.iter_mut().for_each(|a| a.kappa = [k0; 3]);
    }
    Ok(template)
}

/// The initial policy (also the shape template of every snapshot), its learner, and the run's
/// fingerprint (what a checkpoint must match to be resumed).
fn setup(cfg: &TrainConfig, dev: &Device) -> Result<(FloatPolicy, Learner, String), String> {
    let s = &cfg.scenario;
    let template = initial_policy(cfg)?;
    let learner = learner_from(&template, cfg, dev)?;
    let mut fingerprint = format!(
        "{}|{}|{}|{}|{}|{}|{}",
        s.name,
        cfg.method.name(),
        cfg.seed,
        cfg.episodes,
        s.slots,
        cfg.envs,
        cfg.hidden
    );
    // The paper profile keeps the fingerprint of the trainer before profiles existed.
    if cfg.hyper != Hyper::paper() {
        fingerprint.push('|');
        fingerprint.push_str(&serde_json::to_string(&cfg.hyper).map_err(err)?);
    }
    Ok((template, learner, fingerprint))
}

/// Keeps the rows of a CSV file (header `header`) whose first column, an episode count, passes
/// `keep`; rewrites the file with them.
fn restart_csv(path: &Path, header: &str, keep: impl Fn(u64) -> bool) -> Result<(), String> {
    let mut text = String::from(header);
    if let Ok(old) = std::fs::read_to_string(path) {
        for line in old.lines().skip(1) {
            if line
                .split(',')
                .next()
                .and_then(|e| e.parse::<u64>().ok())
                .is_some_and(&keep)
            {
                text.push_str(line);
                text.push('\n');
            }
        }
    }
    std::fs::write(path, &text).map_err(|e| format!("{}: {e}", path.display()))
}

fn append(path: &Path, text: &str) -> Result<(), String> {
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    f.write_all(text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}

const VALIDATION_HEADER: &str = "episode,objective,return,best\n";

/// Validates `snap` after `episode` training episodes, appends the row to `validation.csv`
/// and keeps it in `progress.best` if it is the best so far.
fn validate_into(
    cfg: &TrainConfig,
    snap: &Snapshot,
    episode: u64,
    progress: &mut Progress,
) -> Result<(), String> {
    let (objective, ret) = validate(snap, cfg)?;
    let best = progress
        .best
        .as_ref()
        .is_none_or(|b| objective < b.objective);
    if best {
        progress.best = Some(Best {
            snap: snap.clone(),
            episode,
            objective,
        });
    }
    let row = ValidationRow {
        episode,
        objective,
        ret,
        best,
    };
    append(&cfg.out.join("validation.csv"), &row.to_csv_line())
}

/// Runs (or resumes) a training run and writes every output into `cfg.out`.
pub fn train(cfg: &TrainConfig) -> Result<Manifest, String> {
    let s = &cfg.scenario;
    s.validate().map_err(err)?;
    std::fs::create_dir_all(&cfg.out).map_err(|e| format!("--out {}: {e}", cfg.out.display()))?;
    let dev = Device::Cpu;
    let (template, mut learner, fingerprint) = setup(cfg, &dev)?;
    let initial = snapshot(&learner, &template)?;
    let envs = cfg.envs.max(1) as u64;
    let rounds_total = cfg.episodes.div_ceil(envs);
    let mut progress = Progress::default();
    if cfg.resume {
        if let Some(p) = load_checkpoint(&cfg.out, &mut learner, &initial, &fingerprint)? {
            progress = p;
        }
    }
    // metrics.csv and validation.csv: keep exactly the rows of completed rounds.
    let keep_below = progress.rounds * envs;
    let metrics_path = cfg.out.join("metrics.csv");
    restart_csv(&metrics_path, &MetricsRow::header(s.num_uavs), |e| {
        progress.rounds > 0 && e < keep_below
    })?;
    let select = cfg.hyper.select_best;
    let every = cfg.hyper.validate_every.max(1);
    if select {
        restart_csv(&cfg.out.join("validation.csv"), VALIDATION_HEADER, |e| {
            progress.rounds > 0 && e < keep_below
        })?;
    }
    let bar = if cfg.progress {
        indicatif::ProgressBar::new(cfg.episodes)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} episodes  {msg}",
        )
        .map_err(err)?
        .progress_chars("=> "),
    );
    bar.set_position(keep_below.min(cfg.episodes));
    let start = Instant::now();
    let elapsed_before = progress.elapsed;
    let mut env_steps = 0u64;
    let mut policy = snapshot(&learner, &template)?;
    let mut next_validation = keep_below.div_ceil(every) * every;
    for round in progress.rounds..rounds_total {
        let episodes_done = round * envs;
        if select && episodes_done >= next_validation {
            validate_into(cfg, &policy, episodes_done, &mut progress)?;
            next_validation = (episodes_done / every + 1) * every;
        }
        let mut slots: Vec<EnvSlot> = (0..envs)
            .map(|e| round * envs + e)
            .filter(|&ep| ep < cfg.episodes)
            .map(|ep| EnvSlot::new(s, cfg.seed, ep, &cfg.hyper))
            .collect::<Result<_, _>>()?;
        let mut finished: Vec<Finished> = Vec::new();
        let mut active: Vec<bool> = vec![true; slots.len()];
        while active.iter().any(|&a| a) {
            let per_env = (cfg.hyper.buffer / slots.len()).max(1);
            let threads = cfg.threads.clamp(1, slots.len());
            let chunk = slots.len().div_ceil(threads);
            let results: Vec<Chunk> = std::thread::scope(|sc| {
                let pol = &policy;
                let handles: Vec<_> = slots
                    .chunks_mut(chunk)
                    .zip(active.chunks(chunk))
                    .map(|(group, act)| {
                        sc.spawn(move || {
                            group
                                .iter_mut()
                                .zip(act)
                                .map(|(e, &a)| {
                                    if a {
                                        e.collect(pol, per_env, cfg.seed)
                                    } else {
                                        (Vec::new(), None, None)
                                    }
                                })
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .flat_map(|h| h.join().expect("rollout thread"))
                    .collect()
            });
            let mut data = Vec::new();
            for (i, (steps, boot, fin)) in results.into_iter().enumerate() {
                env_steps += steps.len() as u64;
                if let Some(f) = fin {
                    active[i] = false;
                    finished.push(f);
                }
                if !steps.is_empty() {
                    data.push((steps, boot));
                }
            }
            if data.is_empty() {
                break;
            }
            let batch = learner.prepare(&data, s.num_uavs).map_err(err)?;
            learner
                .update(
                    &batch,
                    s.num_uavs,
                    host_sim::rng::mix(cfg.seed ^ progress.updates.wrapping_mul(0x9E37)),
                )
                .map_err(err)?;
            progress.updates += 1;
            policy = snapshot(&learner, &template)?;
        }
        finished.sort_by_key(|f| f.summary.episode);
        let wall = elapsed_before + start.elapsed().as_secs_f64();
        let rows: String = finished
            .iter()
            .map(|f| MetricsRow::from_finished(f, wall).to_csv_line())
            .collect();
        append(&metrics_path, &rows)?;
        progress.rounds = round + 1;
        progress.elapsed = wall;
        save_checkpoint(&cfg.out, &learner, &progress, &fingerprint)?;
        if let Some(last) = finished.last() {
            let sps = env_steps as f64 / start.elapsed().as_secs_f64().max(1e-9);
            let best = progress
                .best
                .as_ref()
                .map(|b| format!("  best P1 {:.0} @{}", b.objective, b.episode))
                .unwrap_or_default();
            bar.set_message(format!(
                "return {:.0}  AoI LP {:.1} s SP {:.2} s  {:.0} steps/s{best}",
                last.summary.ret, last.summary.aoi_lp, last.summary.aoi_sp, sps
            ));
        }
        bar.inc(finished.len() as u64);
        if cfg.stop_after_rounds.is_some_and(|n| round + 1 >= n) {
            return Err(format!("stopped after {} rounds (as asked)", round + 1));
        }
    }
    bar.finish();
    let (policy, selection) = choose_export(cfg, policy, &mut progress)?;
    let training_time = elapsed_before + start.elapsed().as_secs_f64();
    let env_steps_per_s = (cfg.episodes * s.slots as u64) as f64 / training_time.max(1e-9);
    export(cfg, &policy, selection, training_time, env_steps_per_s)
}

/// The policy to export after the last round (`last` the policy it left) and why: with
/// `select_best`, the final policy is validated (the loop validates at the start of rounds) and
/// the best validated one is exported; otherwise the last one.
fn choose_export(
    cfg: &TrainConfig,
    last: Snapshot,
    progress: &mut Progress,
) -> Result<(Snapshot, Selection), String> {
    let trained = progress.rounds * cfg.envs.max(1) as u64;
    if !cfg.hyper.select_best {
        return Ok((
            last,
            Selection {
                rule: "last".into(),
                episode: trained,
                validation_objective: None,
                rule_only_validation_objective: None,
            },
        ));
    }
    let path = cfg.out.join("validation.csv");
    restart_csv(&path, VALIDATION_HEADER, |e| e < trained)?;
    validate_into(cfg, &last, trained, progress)?;
    let (rule, _) = mean_objective(cfg, &mut RuleOnly::default())?;
    let b = progress.best.clone().ok_or("no policy was validated")?;
    Ok((
        b.snap,
        Selection {
            rule: "best-validation".into(),
            episode: b.episode,
            validation_objective: Some(b.objective),
            rule_only_validation_objective: Some(rule),
        },
    ))
}

/// The held-out evaluation seed stream of a run seed, disjoint from the training episodes'
/// stream; the experiments evaluate the heuristics on it too, so every method meets the same
/// episodes.
pub fn eval_seed(seed: u64) -> u64 {
    host_sim::rng::mix(seed ^ 0xE7A1_5EED)
}

/// Writes `policy.safetensors`, `policy.q8` and `manifest.json` for a trained policy.
pub fn export(
    cfg: &TrainConfig,
    snap: &Snapshot,
    selection: Selection,
    training_time_s: f64,
    env_steps_per_s: f64,
) -> Result<Manifest, String> {
    let s = &cfg.scenario;
    let policy = &snap.policy;
    std::fs::write(cfg.out.join("policy.safetensors"), policy.to_safetensors()).map_err(err)?;
    let eval_seed = eval_seed(cfg.seed);
    let mut sampled = SnapshotPolicy::new(
        format!("{}-sampled", cfg.method.name()),
        snap.clone(),
        false,
    );
    let eval_sampled = RunSummary::new(
        "f32-sampled",
        &s.name,
        run_episodes(s, &mut sampled, cfg.eval_episodes, eval_seed, None).map_err(err)?,
    );
    let eval_rule_only = RunSummary::new(
        "rule-only",
        &s.name,
        run_episodes(
            s,
            &mut RuleOnly::default(),
            cfg.eval_episodes,
            eval_seed,
            None,
        )
        .map_err(err)?,
    );
    let (eval_f32, eval_int8, agreement_figures) = if let Some(cells) = &snap.lstm {
        // The recurrent cells go beside the feed-forward parts; onboard cannot fly them.
        let mut t: HashMap<String, Tensor> = HashMap::new();
        let h = policy.dims.hidden;
        for (i, c) in cells.iter().enumerate() {
            t.insert(
                format!("actor{i}.lstm.w_ih"),
                Tensor::from_slice(&c.w_ih, (4 * h, h), &Device::Cpu).map_err(err)?,
            );
            t.insert(
                format!("actor{i}.lstm.w_hh"),
                Tensor::from_slice(&c.w_hh, (4 * h, h), &Device::Cpu).map_err(err)?,
            );
            t.insert(
                format!("actor{i}.lstm.b"),
                Tensor::from_slice(&c.b, 4 * h, &Device::Cpu).map_err(err)?,
            );
        }
        candle_core::safetensors::save(&t, cfg.out.join("policy.lstm.safetensors")).map_err(err)?;
        let mut p = SnapshotPolicy::new(cfg.method.name().into(), snap.clone(), true);
        let eval = RunSummary::new(
            "f32",
            &s.name,
            run_episodes(s, &mut p, cfg.eval_episodes, eval_seed, None).map_err(err)?,
        );
        (eval, None, None)
    } else {
        let q = quantize_policy(policy, s, 4, 250, cfg.seed ^ 0xCA11).map_err(err)?;
        let blob = q.to_blob();
        std::fs::write(cfg.out.join("policy.q8"), &blob).map_err(err)?;
        let mut f32p = F32Policy::new(format!("{}-f32", cfg.method.name()), policy.clone());
        let eval_f32 = RunSummary::new(
            "f32",
            &s.name,
            run_episodes(s, &mut f32p, cfg.eval_episodes, eval_seed, None).map_err(err)?,
        );
        let mut q8p = Q8Policy::new(format!("{}-int8", cfg.method.name()), blob.clone())?;
        let eval_int8 = RunSummary::new(
            "int8",
            &s.name,
            run_episodes(s, &mut q8p, cfg.eval_episodes, eval_seed, None).map_err(err)?,
        );
        let views = rollout_views(
            s,
            &format!("model-f32:{}", cfg.out.join("policy.safetensors").display()),
            5,
            1000,
            eval_seed ^ 1,
        )?;
        let qm = onboard::blob::QModel::new(&blob).map_err(err)?;
        let a = agreement(policy, &qm, &s.onboard_params(), &views);
        (eval_f32, Some(eval_int8), Some(a))
    };
    let manifest = Manifest {
        scenario: s.clone(),
        method: cfg.method.name().into(),
        seed: cfg.seed,
        episodes: cfg.episodes,
        steps_per_episode: s.slots,
        envs: cfg.envs,
        hidden: cfg.hidden,
        trainer_version: TRAINER_VERSION,
        profile: cfg.hyper.profile,
        hyper: cfg.hyper,
        kappa: policy.actors.iter().map(|a| a.kappa).collect(),
        selection,
        git_revision: git_revision(),
        training_time_s,
        env_steps_per_s,
        eval_f32,
        eval_sampled,
        eval_rule_only,
        eval_int8,
        agreement: agreement_figures,
    };
    let text = serde_json::to_string_pretty(&manifest).map_err(err)?;
    std::fs::write(cfg.out.join("manifest.json"), text + "\n").map_err(err)?;
    Ok(manifest)
}

/// Episode rounds done according to a run directory's checkpoint (`None` without one); a
/// checkpoint of another run or a damaged one is an error naming the file.
pub fn checkpoint_rounds(cfg: &TrainConfig) -> Result<Option<u64>, String> {
    let (template, mut learner, fingerprint) = setup(cfg, &Device::Cpu)?;
    let initial = snapshot(&learner, &template)?;
    Ok(load_checkpoint(&cfg.out, &mut learner, &initial, &fingerprint)?.map(|p| p.rounds))
}

/// The policy a run directory's checkpoint exports, why, and the run's training time in
/// seconds (for `trainer export`).
pub fn policy_from_checkpoint(cfg: &TrainConfig) -> Result<(Snapshot, Selection, f64), String> {
    let (template, mut learner, fingerprint) = setup(cfg, &Device::Cpu)?;
    let initial = snapshot(&learner, &template)?;
    let mut progress = load_checkpoint(&cfg.out, &mut learner, &initial, &fingerprint)?
        .ok_or_else(|| format!("{}: no checkpoint", cfg.out.display()))?;
    let last = snapshot(&learner, &template)?;
    let elapsed = progress.elapsed;
    let (snap, selection) = choose_export(cfg, last, &mut progress)?;
    Ok((snap, selection, elapsed))
}
