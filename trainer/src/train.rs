//! The training run: parallel rollouts through `onboard`, PPO updates, `metrics.csv`,
//! crash-safe checkpoints with `--resume`, and the final export (safetensors, int8 blob,
//! manifest with evaluation figures).

use crate::compare::{agreement, rollout_views, Agreement};
use crate::net::{ActorVars, Adam, Critic, GateMode, LstmWeights};
use crate::ppo::{Hyper, Learner, ValueNorm};
use crate::quantize::quantize_policy;
use crate::rollout::{state_dim, Chunk, EnvSlot, Finished, Snapshot, SnapshotPolicy};
use candle_core::{Device, Tensor};
use host_sim::model::FloatPolicy;
use host_sim::policy::{F32Policy, Q8Policy};
use host_sim::run::{run_episodes, RunSummary};
use host_sim::scenario::Scenario;
use onboard::blob::Method;
use onboard::mlp::Dims;
use serde::Serialize;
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

/// What a finished run reports.
#[derive(Debug, Clone, Serialize)]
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
    /// Git revision of the code that trained it.
    pub git_revision: String,
    /// Wall time of training (all sessions), s.
    pub training_time_s: f64,
    /// Environment steps per second of wall time.
    pub env_steps_per_s: f64,
    /// Greedy evaluation of the f32 path on held-out seeds.
    pub eval_f32: RunSummary,
    /// Greedy evaluation of the int8 path on the same seeds (none for LSTM-MAPPO).
    pub eval_int8: Option<RunSummary>,
    /// f32 vs int8 on rollout observations (none for LSTM-MAPPO).
    pub agreement: Option<Agreement>,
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
            let v = ActorVars::from_float(a, fp.dims, dev)?;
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

/// Checkpoint: every variable, the Adam moments, and the counters, in one safetensors file
/// written to a temporary name and renamed (a crash mid-write leaves the previous one intact).
fn save_checkpoint(
    dir: &Path,
    l: &Learner,
    rounds: u64,
    updates: u64,
    elapsed: f64,
    fingerprint: &str,
) -> Result<(), String> {
    let mut t: HashMap<String, Tensor> = HashMap::new();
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
    let meta = [
        rounds as f64,
        updates as f64,
        l.adam.t as f64,
        l.vnorm.mean,
        l.vnorm.mean_sq,
        l.vnorm.debias,
        elapsed,
    ];
    t.insert(
        "meta".into(),
        Tensor::new(&meta, &Device::Cpu).map_err(err)?,
    );
    let fp: Vec<u8> = fingerprint.bytes().collect();
    t.insert(
        "fingerprint".into(),
        Tensor::new(fp.as_slice(), &Device::Cpu).map_err(err)?,
    );
    let tmp = dir.join("checkpoint.tmp.safetensors");
    candle_core::safetensors::save(&t, &tmp).map_err(err)?;
    std::fs::rename(&tmp, dir.join("checkpoint.safetensors")).map_err(err)
}

/// Restores a checkpoint into `l`; returns (rounds, updates, elapsed).
fn load_checkpoint(
    dir: &Path,
    l: &mut Learner,
    fingerprint: &str,
) -> Result<Option<(u64, u64, f64)>, String> {
    let path = dir.join("checkpoint.safetensors");
    if !path.exists() {
        return Ok(None);
    }
    let t = candle_core::safetensors::load(&path, &l.dev)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let get = |k: &str| {
        t.get(k)
            .cloned()
            .ok_or_else(|| format!("{}: tensor {k} missing", path.display()))
    };
    let fp: Vec<u8> = get("fingerprint")?.to_vec1().map_err(err)?;
    if fp != fingerprint.as_bytes() {
        return Err(format!(
            "{}: checkpoint of a different run ({}), not resuming",
            path.display(),
            String::from_utf8_lossy(&fp)
        ));
    }
    for (i, a) in l.actors.iter().enumerate() {
        for (n, v) in actor_vars(a) {
            v.set(&get(&format!("actor{i}.{n}"))?).map_err(err)?;
        }
    }
    for (i, (w, b)) in l.critic.layers.iter().enumerate() {
        w.set(&get(&format!("critic{i}.w"))?).map_err(err)?;
        b.set(&get(&format!("critic{i}.b"))?).map_err(err)?;
    }
    for i in 0..l.adam.m.len() {
        l.adam.m[i] = get(&format!("adam.m{i}"))?;
        l.adam.v[i] = get(&format!("adam.v{i}"))?;
    }
    let meta: Vec<f64> = get("meta")?.to_vec1().map_err(err)?;
    l.adam.t = meta[2] as u64;
    l.vnorm = ValueNorm {
        mean: meta[3],
        mean_sq: meta[4],
        debias: meta[5],
    };
    Ok(Some((meta[0] as u64, meta[1] as u64, meta[6])))
}

fn metrics_header(n_uav: usize) -> String {
    let mut h = String::from("episode,return,aoi_lp,aoi_sp,objective,psr_lp,psr_sp");
    for u in 0..n_uav {
        for head in ["sch", "tra", "int"] {
            h.push_str(&format!(",reliance_u{u}_{head}"));
        }
    }
    h.push_str(",collisions,boundary,energy_violation,wall_s\n");
    h
}

fn metrics_row(f: &Finished, wall: f64) -> String {
    let s = &f.summary;
    let mut r = format!(
        "{},{},{},{},{},{},{}",
        s.episode, s.ret, s.aoi_lp, s.aoi_sp, s.objective, s.psr_lp, s.psr_sp
    );
    for u in &f.reliance {
        for v in u {
            r.push_str(&format!(",{v}"));
        }
    }
    r.push_str(&format!(
        ",{},{},{},{wall:.3}\n",
        s.collisions,
        s.boundary,
        u8::from(s.energy_violation)
    ));
    r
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

/// The initial policy (also the shape template of every snapshot), its learner, and the run's
/// fingerprint (what a checkpoint must match to be resumed).
fn setup(cfg: &TrainConfig, dev: &Device) -> Result<(FloatPolicy, Learner, String), String> {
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
    let learner = learner_from(&template, cfg, dev)?;
    let fingerprint = format!(
        "{}|{}|{}|{}|{}|{}|{}",
        s.name,
        cfg.method.name(),
        cfg.seed,
        cfg.episodes,
        s.slots,
        cfg.envs,
        cfg.hidden
    );
    Ok((template, learner, fingerprint))
}

/// Runs (or resumes) a training run and writes every output into `cfg.out`.
pub fn train(cfg: &TrainConfig) -> Result<Manifest, String> {
    let s = &cfg.scenario;
    s.validate().map_err(err)?;
    std::fs::create_dir_all(&cfg.out).map_err(|e| format!("--out {}: {e}", cfg.out.display()))?;
    let dev = Device::Cpu;
    let (template, mut learner, fingerprint) = setup(cfg, &dev)?;
    let envs = cfg.envs.max(1) as u64;
    let rounds_total = cfg.episodes.div_ceil(envs);
    let (mut rounds_done, mut updates, mut elapsed_before) = (0u64, 0u64, 0.0f64);
    let metrics_path = cfg.out.join("metrics.csv");
    if cfg.resume {
        if let Some((r, u, e)) = load_checkpoint(&cfg.out, &mut learner, &fingerprint)? {
            (rounds_done, updates, elapsed_before) = (r, u, e);
        }
    }
    // metrics.csv: keep exactly the rows of completed rounds.
    let keep_below = rounds_done * envs;
    let mut metrics = metrics_header(s.num_uavs);
    if rounds_done > 0 {
        if let Ok(old) = std::fs::read_to_string(&metrics_path) {
            for line in old.lines().skip(1) {
                if line
                    .split(',')
                    .next()
                    .and_then(|e| e.parse::<u64>().ok())
                    .is_some_and(|e| e < keep_below)
                {
                    metrics.push_str(line);
                    metrics.push('\n');
                }
            }
        }
    }
    std::fs::write(&metrics_path, &metrics)
        .map_err(|e| format!("{}: {e}", metrics_path.display()))?;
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
    let mut env_steps = 0u64;
    let mut policy = snapshot(&learner, &template)?;
    for round in rounds_done..rounds_total {
        let mut slots: Vec<EnvSlot> = (0..envs)
            .map(|e| round * envs + e)
            .filter(|&ep| ep < cfg.episodes)
            .map(|ep| EnvSlot::new(s, cfg.seed, ep))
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
                    host_sim::rng::mix(cfg.seed ^ updates.wrapping_mul(0x9E37)),
                )
                .map_err(err)?;
            updates += 1;
            policy = snapshot(&learner, &template)?;
        }
        finished.sort_by_key(|f| f.summary.episode);
        let wall = elapsed_before + start.elapsed().as_secs_f64();
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&metrics_path)
            .map_err(err)?;
        for fin in &finished {
            f.write_all(metrics_row(fin, wall).as_bytes())
                .map_err(err)?;
        }
        save_checkpoint(&cfg.out, &learner, round + 1, updates, wall, &fingerprint)?;
        if let Some(last) = finished.last() {
            let sps = env_steps as f64 / start.elapsed().as_secs_f64().max(1e-9);
            bar.set_message(format!(
                "return {:.0}  AoI LP {:.1} s SP {:.2} s  {:.0} steps/s",
                last.summary.ret, last.summary.aoi_lp, last.summary.aoi_sp, sps
            ));
        }
        bar.inc(finished.len() as u64);
        if cfg.stop_after_rounds.is_some_and(|n| round + 1 >= n) {
            return Err(format!("stopped after {} rounds (as asked)", round + 1));
        }
    }
    bar.finish();
    let training_time = elapsed_before + start.elapsed().as_secs_f64();
    let env_steps_per_s = (cfg.episodes * s.slots as u64) as f64 / training_time.max(1e-9);
    export(cfg, &policy, training_time, env_steps_per_s)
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
    training_time_s: f64,
    env_steps_per_s: f64,
) -> Result<Manifest, String> {
    let s = &cfg.scenario;
    let policy = &snap.policy;
    std::fs::write(cfg.out.join("policy.safetensors"), policy.to_safetensors()).map_err(err)?;
    let eval_seed = eval_seed(cfg.seed);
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
        git_revision: git_revision(),
        training_time_s,
        env_steps_per_s,
        eval_f32,
        eval_int8,
        agreement: agreement_figures,
    };
    let text = serde_json::to_string_pretty(&manifest).map_err(err)?;
    std::fs::write(cfg.out.join("manifest.json"), text + "\n").map_err(err)?;
    Ok(manifest)
}

/// The policy of a run directory's checkpoint (for `trainer export`).
pub fn policy_from_checkpoint(cfg: &TrainConfig) -> Result<Snapshot, String> {
    let (template, mut learner, fingerprint) = setup(cfg, &Device::Cpu)?;
    load_checkpoint(&cfg.out, &mut learner, &fingerprint)?
        .ok_or_else(|| format!("{}: no checkpoint", cfg.out.display()))?;
    snapshot(&learner, &template)
}
