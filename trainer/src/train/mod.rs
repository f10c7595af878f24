//! The training run: parallel rollouts through `onboard`, PPO updates, `metrics.csv`,
//! crash-safe checkpoints with `--resume`, and the final export (safetensors, int8 blob,
//! manifest with evaluation figures).

use crate::batch::ValueNorm;
use crate::compare::{agreement, rollout_views, Agreement};
use crate::envs::{Chunk, EnvSlot, Finished};
use crate::error::{At, Error, Result};
use crate::fast::Acting;
use crate::hyper::{Hyper, NetKind, Profile};
use crate::net::{ActorVars, Critic, LstmWeights};
use crate::ppo::Learner;
use crate::quantize::quantized_blob;
use crate::rollout::{state_dim, Snapshot, SnapshotPolicy};
use crate::set_net::SetActorVars;
use candle_core::{Device, Tensor};
use host_sim::model::FloatPolicy;
use host_sim::policy::{F32Policy, Policy, Q8Policy, RuleOnly};
use host_sim::run::{run_episodes, RunSummary};
use host_sim::scenario::Scenario;
use onboard::blob::Method;
pub use onboard::obs::ObsLayout;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

mod checkpoint;
mod export;
mod files;
mod select;

use checkpoint::{load_checkpoint, save_checkpoint, Progress};
pub use export::{eval_seed, export, load_snapshot};
use files::{append, restart_csv, VALIDATION_HEADER};
pub use files::{Manifest, MetricsRow, Selection, ValidationRow, HEADS};
pub use select::validation_seed;
use select::{choose_export, validate_into};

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
    /// Observation layout of the actors (1, the paper's, unless training with faults).
    pub obs_layout: ObsLayout,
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
/// trainer before profiles; 2: profiles, κ = exp(s), best-validation export, BPTT chunks;
/// 3: the feed-forward update by hand ([`crate::handgrad`]: the same losses and schedule in
/// another floating-point order); 4: the gate prior ([`Hyper::gate_prior`]), observation
/// layout 3 by default and fault randomization in training ([`Hyper::fault_randomization`]);
/// 5: safety v2 in the simulator it trains in (the mask's rounding allowance ε, GNSS margins
/// k(p) √2 σ for the risk p = 10⁻⁶, a lost UAV heard going silent and landing after the loss
/// timeout), and layout 3's AoI entries through the fast logarithm
/// (`onboard::obs::log1p_fast`, within 5 · 10⁻⁷ of `log1pf`).
pub const TRAINER_VERSION: u32 = 5;

/// `v<version>/<profile>`, and `/obs<n>` for an observation layout other than 1: what
/// produced a run, from its manifest as JSON (a manifest without `trainer_version` is version 2
/// if it records a profile, which version 2 introduced, else 1; one without `obs_layout` has
/// layout 1).
pub fn trainer_identity(manifest: &serde_json::Value) -> String {
    let profile = manifest["profile"].as_str();
    let version = manifest["trainer_version"]
        .as_u64()
        .unwrap_or(if profile.is_some() { 2 } else { 1 });
    let id = format!("v{version}/{}", profile.unwrap_or("paper"));
    match manifest["obs_layout"].as_u64() {
        Some(l) if l != 1 => format!("{id}/obs{l}"),
        _ => id,
    }
}

/// The identity of runs made now with `hyper`'s profile and observation `layout`.
pub fn current_identity(hyper: &Hyper, layout: ObsLayout) -> String {
    identity_at(TRAINER_VERSION, hyper, layout)
}

/// The identity of runs that trainer `version` made with `hyper`'s profile and observation
/// `layout` (to collect the results of an earlier trainer, never to train).
pub fn identity_at(version: u32, hyper: &Hyper, layout: ObsLayout) -> String {
    let id = format!("v{version}/{}", hyper.profile.name());
    match layout {
        ObsLayout::V1 => id,
        l => format!("{id}/obs{}", l.version()),
    }
}

fn learner_from(fp: &FloatPolicy, cfg: &TrainConfig, dev: &Device) -> Result<Learner> {
    let sdim = state_dim(cfg.scenario.num_uavs, cfg.scenario.num_gts);
    if let (Some(set), Some(sd)) = (&fp.set, fp.set_dims()) {
        let actors = set
            .actors
            .iter()
            .map(|a| SetActorVars::from_weights(a, sd, cfg.hyper.log_kappa, dev))
            .collect::<candle_core::Result<Vec<_>>>()?;
        let critic = Critic::init(sdim, cfg.hidden, cfg.seed, dev)?;
        return Ok(Learner::new_set(
            actors, critic, cfg.method, cfg.hyper, dev,
        )?);
    }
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
        .collect::<candle_core::Result<Vec<_>>>()?;
    let critic = Critic::init(sdim, cfg.hidden, cfg.seed, dev)?;
    Ok(Learner::new(actors, critic, cfg.method, cfg.hyper, dev)?)
}

fn snapshot(l: &Learner, template: &FloatPolicy) -> Result<Snapshot> {
    let mut fp = template.clone();
    fp.actors = l
        .actors
        .iter()
        .map(|a| a.to_float())
        .collect::<candle_core::Result<_>>()?;
    if let Some(set) = &mut fp.set {
        set.actors = l
            .set_actors
            .iter()
            .map(|a| a.to_float())
            .collect::<candle_core::Result<_>>()?;
    }
    let cells: Vec<LstmWeights> = l
        .actors
        .iter()
        .filter_map(|a| a.lstm_weights().transpose())
        .collect::<candle_core::Result<_>>()?;
    Ok(Snapshot {
        policy: fp,
        lstm: (!cells.is_empty()).then_some(cells),
    })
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

/// The freshly initialized policy of a run: orthogonal init ([`crate::init::float_policy`]) with every
/// actor's κ at the profile's κ₀ for the methods with priors.
pub fn initial_policy(cfg: &TrainConfig) -> Result<FloatPolicy> {
    let s = &cfg.scenario;
    let mut dims = s.dims(cfg.hidden);
    dims.layout = cfg.obs_layout;
    cfg.hyper
        .check()
        .map_err(|e| e.context("hyperparameters"))?;
    let mut template = match cfg.hyper.net {
        NetKind::Mlp => {
            crate::init::float_policy(dims, cfg.method, s.intervals.clone(), s.num_uavs, cfg.seed)?
        }
        NetKind::Set => {
            if cfg.method == Method::LstmMappo {
                return Err(Error::Config(
                    "the GT-set network has no recurrent cell: lstm-mappo trains the MLP only"
                        .into(),
                ));
            }
            if cfg.obs_layout != ObsLayout::V3 {
                return Err(Error::Config(format!(
                    "the GT-set network reads observation layout 3, not {}",
                    cfg.obs_layout.version()
                )));
            }
            crate::init::float_set_policy(
                dims,
                cfg.hyper.set_h1,
                cfg.hyper.set_embed,
                cfg.method,
                s.intervals.clone(),
                s.num_uavs,
                cfg.seed,
            )?
        }
    };
    template.scenario = s.name.clone();
    if cfg.method.uses_priors() {
        let k0 = cfg.hyper.kappa0 as f32;
        template.actors.iter_mut().for_each(|a| a.kappa = [k0; 3]);
        template
            .set
            .iter_mut()
            .flat_map(|s| &mut s.actors)
            .for_each(|a| a.kappa = [k0; 3]);
    }
    Ok(template)
}

/// The initial policy (also the shape template of every snapshot), its learner, and the run's
/// fingerprint (what a checkpoint must match to be resumed).
fn setup(cfg: &TrainConfig, dev: &Device) -> Result<(FloatPolicy, Learner, String)> {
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
    // Layout 1 keeps the fingerprint of the trainer before layouts existed.
    if cfg.obs_layout != ObsLayout::V1 {
        fingerprint.push_str(&format!("|obs{}", cfg.obs_layout.version()));
    }
    // The paper's mask keeps the fingerprint of the trainer before the collision-free mask.
    if s.mask.collision != host_sim::scenario::Collision::Paper {
        fingerprint.push_str(&format!("|mask-{}", s.mask.collision.name()));
    }
    // The paper profile keeps the fingerprint of the trainer before profiles existed.
    if cfg.hyper != Hyper::paper() {
        fingerprint.push('|');
        fingerprint.push_str(&serde_json::to_string(&cfg.hyper)?);
    }
    Ok((template, learner, fingerprint))
}

/// Runs (or resumes) a training run and writes every output into `cfg.out`.
pub fn train(cfg: &TrainConfig) -> Result<Manifest> {
    let s = &cfg.scenario;
    s.validate()?;
    cfg.hyper
        .check()
        .map_err(|e| e.context("hyperparameters"))?;
    std::fs::create_dir_all(&cfg.out)
        .at(&cfg.out)
        .map_err(|e| e.context("--out"))?;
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
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {pos}/{len} episodes  {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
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
            .collect::<Result<_>>()?;
        let mut finished: Vec<Finished> = Vec::new();
        let mut active: Vec<bool> = vec![true; slots.len()];
        while active.iter().any(|&a| a) {
            let per_env = (cfg.hyper.buffer / slots.len()).max(1);
            let threads = cfg.threads.clamp(1, slots.len());
            let chunk = slots.len().div_ceil(threads);
            let acting = Acting::new(&policy);
            let results: Vec<Chunk> = std::thread::scope(|sc| {
                let pol = &acting;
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
            let batch = learner.prepare(&data, s.num_uavs)?;
            learner.update(
                &batch,
                s.num_uavs,
                host_sim::rng::mix(cfg.seed ^ progress.updates.wrapping_mul(0x9E37)),
            )?;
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
            return Err(Error::Stopped { rounds: round + 1 });
        }
    }
    bar.finish();
    let (policy, selection) = choose_export(cfg, policy, &mut progress)?;
    let training_time = elapsed_before + start.elapsed().as_secs_f64();
    let env_steps_per_s = (cfg.episodes * s.slots as u64) as f64 / training_time.max(1e-9);
    export(cfg, &policy, selection, training_time, env_steps_per_s)
}

/// Episode rounds done according to a run directory's checkpoint (`None` without one); a
/// checkpoint of another run or a damaged one is an error naming the file.
pub fn checkpoint_rounds(cfg: &TrainConfig) -> Result<Option<u64>> {
    let (template, mut learner, fingerprint) = setup(cfg, &Device::Cpu)?;
    let initial = snapshot(&learner, &template)?;
    Ok(load_checkpoint(&cfg.out, &mut learner, &initial, &fingerprint)?.map(|p| p.rounds))
}

/// The policy a run directory's checkpoint exports, why, and the run's training time in
/// seconds (for `trainer export`).
pub fn policy_from_checkpoint(cfg: &TrainConfig) -> Result<(Snapshot, Selection, f64)> {
    let (template, mut learner, fingerprint) = setup(cfg, &Device::Cpu)?;
    let initial = snapshot(&learner, &template)?;
    let mut progress = load_checkpoint(&cfg.out, &mut learner, &initial, &fingerprint)?
        .ok_or_else(|| Error::parse(&cfg.out, "no checkpoint"))?;
    let last = snapshot(&learner, &template)?;
    let elapsed = progress.elapsed;
    let (snap, selection) = choose_export(cfg, last, &mut progress)?;
    Ok((snap, selection, elapsed))
}
