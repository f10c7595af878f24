//! `trainer`: build, quantize and check MA-HEAD-Net policies.
//!
//! Every error ends with one line naming the flag or file at fault and exit code 2.

use anyhow::{anyhow, Context, Result};
use clap::Parser;

mod args;
use args::{Cli, Command, ExperimentArgs, TrainArgs};
use host_sim::model::FloatPolicy;
use onboard::blob::{Method, QModel};
use onboard::decide::{decide, Selection};
use onboard::mlp::Dims;
use std::process::ExitCode;
use trainer::compare::{agreement, rollout_views};
use trainer::golden::{onboard_digest, write_vectors};
use trainer::quantize::quantized_blob;

fn experiment(a: &ExperimentArgs) -> Result<()> {
    use trainer::experiment::{self as ex, Experiment, Protocol};
    let exps: Vec<Experiment> = match a.name.as_str() {
        "all" => Experiment::ALL.to_vec(),
        "robustness" => Experiment::ROBUSTNESS.to_vec(),
        name => vec![Experiment::from_name(name).ok_or_else(|| {
            anyhow!(
                "experiment: unknown name `{}` (known: {}, {}, all, robustness)",
                a.name,
                Experiment::ALL.map(Experiment::name).join(", "),
                Experiment::ROBUSTNESS.map(Experiment::name).join(", ")
            )
        })?],
    };
    let seeds = match a.seeds {
        Some(0) => return Err(anyhow!("--seeds must be at least 1")),
        Some(n) => ex::Seeds::Each(n),
        None => ex::Seeds::Protocol,
    };
    let mut proto = if a.quick {
        Protocol::QUICK
    } else {
        Protocol::FULL
    };
    if let Some(v) = a.trainer_version {
        let now = trainer::train::TRAINER_VERSION;
        if !a.collect {
            return Err(anyhow!(
                "--trainer-version: only with --collect (jobs are trained at version {now} only)"
            ));
        }
        if !(1..=now).contains(&v) {
            return Err(anyhow!(
                "--trainer-version: {v} is no trainer version (1 to {now}, this trainer's)"
            ));
        }
        proto.trainer_version = v;
    }
    let out = std::path::Path::new(&a.out);
    let jobs = ex::job_list(&exps, seeds);
    if a.emit_jobs {
        let (txt, slurm) = ex::emit_jobs(&a.name, &jobs, out, a.quick, seeds)
            .map_err(|e| anyhow!("--emit-jobs: {e}"))?;
        println!(
            "{} jobs: {} and {}",
            jobs.len(),
            txt.display(),
            slurm.display()
        );
        return Ok(());
    }
    if let Some(id) = &a.job {
        let job = jobs
            .iter()
            .find(|j| &j.id() == id)
            .ok_or_else(|| anyhow!("--job: `{id}` is not a job of {}", a.name))?;
        return ex::run_job(job, proto, out).map_err(|e| anyhow!("--job {id}: {e}"));
    }
    if !a.collect {
        let workers = a.jobs.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
        });
        if workers == 0 {
            return Err(anyhow!("--jobs must be at least 1"));
        }
        let failed = ex::run_jobs(&jobs, proto, out, workers, !a.quiet);
        if !failed.is_empty() {
            for (id, e) in failed.iter().take(5) {
                eprintln!("job {id}: {e}");
            }
            if failed.len() > 5 {
                eprintln!("… and {} more", failed.len() - 5);
            }
            return Err(anyhow!("{} of {} jobs failed", failed.len(), jobs.len()));
        }
    }
    let mut missing = 0;
    for e in exps {
        let c =
            ex::collect::collect(e, out, seeds, proto).map_err(|x| anyhow!("{}: {x}", e.name()))?;
        println!(
            "{}: {} files in {}{}",
            e.name(),
            c.files.len(),
            out.join(e.name()).display(),
            if c.missing.is_empty() {
                String::new()
            } else {
                format!("; {} jobs without results", c.missing.len())
            }
        );
        missing += c.missing.len();
    }
    if missing > 0 && !a.collect {
        return Err(anyhow!("{missing} jobs have no results"));
    }
    Ok(())
}

fn read(path: &str) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("model file {path}"))
}

fn write(path: &str, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("--out {path}"))
}

fn float_policy(path: &str) -> Result<FloatPolicy> {
    FloatPolicy::from_safetensors(&read(path)?).map_err(|e| anyhow!("model file {path}: {e}"))
}

fn train_config(a: &TrainArgs) -> Result<trainer::train::TrainConfig> {
    let mut s = a.scenario.load()?;
    if let Some(t) = a.steps {
        s.set(&format!("slots={t}"))
            .map_err(|e| anyhow!("--steps: {e}"))?;
        s.validate().map_err(|e| anyhow!("--steps: {e}"))?;
    }
    let method = a.policy.method()?;
    if a.episodes == 0 {
        return Err(anyhow!("--episodes must be at least 1"));
    }
    if a.envs == 0 || a.threads == 0 {
        return Err(anyhow!("--envs and --threads must be at least 1"));
    }
    let profile = trainer::ppo::Profile::from_name(&a.profile).ok_or_else(|| {
        anyhow!(
            "--profile: unknown profile `{}` (default, paper)",
            a.profile
        )
    })?;
    let mut hyper = trainer::ppo::Hyper::for_method(profile, method);
    if let Some(k) = a.kappa0 {
        if !(k.is_finite() && k > 0.0) {
            return Err(anyhow!("--kappa0 {k}: must be a positive number"));
        }
        hyper.kappa0 = k;
    }
    hyper.net = trainer::hyper::NetKind::from_name(&a.net)
        .ok_or_else(|| anyhow!("--net: unknown network `{}` (mlp, set)", a.net))?;
    for kv in &a.hyper {
        hyper = trainer::ppo::Hyper::with_override(&hyper, kv)
            .map_err(|e| anyhow!("--hyper {kv}: {e}"))?;
    }
    if hyper.train_layouts > 0 && s.layout == host_sim::scenario::Layout::Fixed {
        return Err(anyhow!(
            "--hyper train_layouts={}: a pool of training layouts needs a scenario with random \
             layouts (--set layout=random)",
            hyper.train_layouts
        ));
    }
    Ok(trainer::train::TrainConfig {
        scenario: s,
        method,
        episodes: a.episodes,
        seed: a.seed,
        out: a.out.clone().into(),
        resume: a.resume,
        envs: a.envs,
        threads: a.threads,
        hidden: a.policy.hidden,
        obs_layout: a.policy.layout()?,
        hyper,
        progress: !a.quiet,
        eval_episodes: a.eval_episodes.max(1),
        stop_after_rounds: None,
    })
}

fn summary_line(what: &str, m: &trainer::train::Manifest) -> String {
    let mut line = format!(
        "{what} {} ({} profile) on {} in {:.0} s ({:.0} env steps/s); exported the {} policy \
         (episode {}); eval objective P1 greedy f32 {:.2}, sampled f32 {:.2}",
        m.method,
        m.profile.name(),
        m.scenario.name,
        m.training_time_s,
        m.env_steps_per_s,
        m.selection.rule,
        m.selection.episode,
        m.eval_f32.objective.0,
        m.eval_sampled.objective.0
    );
    if let (Some(v), Some(r)) = (
        m.selection.validation_objective,
        m.selection.rule_only_validation_objective,
    ) {
        line.push_str(&format!(" (validation {v:.2}, rule-only {r:.2})"));
    }
    if let (Some(q), Some(a)) = (&m.eval_int8, &m.agreement) {
        line.push_str(&format!(
            ", int8: {:.2}; int8 agreement sch {:.4} tra {:.4} int {:.4}",
            q.objective.0, a.argmax_agreement[0], a.argmax_agreement[1], a.argmax_agreement[2]
        ));
    }
    line
}

/// Threads candle may spread one tensor operation over: the job's own thread budget. The
/// trainer already runs an environment group per thread and an experiment job per worker, so
/// more per-op threads only contend with those (a 10-episode K = 20 run with the other core
/// busy: 1.33× the wall time with candle's default of one per core). Results do not depend on
/// it (matrix products split over output tiles, never over the summed dimension). Set
/// before any thread exists; `RAYON_NUM_THREADS` or `CANDLE_NUM_THREADS` given by the user win.
fn limit_op_threads(n: usize) {
    let given = ["RAYON_NUM_THREADS", "CANDLE_NUM_THREADS"]
        .iter()
        .any(|v| std::env::var_os(v).is_some());
    if !given {
        std::env::set_var("RAYON_NUM_THREADS", n.max(1).to_string());
    }
}

fn real_main() -> Result<()> {
    let cli = Cli::parse();
    limit_op_threads(match &cli.command {
        Command::Train(a) => a.threads,
        _ => 1,
    });
    match cli.command {
        Command::Experiment(a) => experiment(&a)?,
        Command::Stats {
            jobs,
            points,
            reference,
            f32,
            out,
        } => {
            use trainer::experiment::intervals::{load_point, markdown, rows};
            let mut md = String::new();
            for p in &points {
                let scores = load_point(std::path::Path::new(&jobs), p, f32)
                    .map_err(|e| anyhow!("stats: {e}"))?;
                if !scores.iter().any(|m| m.method == reference) {
                    return Err(anyhow!("stats: {p}: no results of --reference {reference}"));
                }
                md.push_str(&markdown(p, &reference, &rows(&scores, &reference)));
                md.push('\n');
            }
            match out {
                Some(path) => std::fs::write(&path, &md).map_err(|e| anyhow!("{path}: {e}"))?,
                None => print!("{md}"),
            }
        }
        Command::Train(a) => {
            let cfg = train_config(&a)?;
            let m = trainer::train::train(&cfg).map_err(|e| anyhow!("train: {e}"))?;
            println!("{}", summary_line("trained", &m));
        }
        Command::Export(a) => {
            let cfg = train_config(&a)?;
            let (p, sel, elapsed) =
                trainer::train::policy_from_checkpoint(&cfg).map_err(|e| anyhow!("export: {e}"))?;
            let steps = (cfg.episodes * cfg.scenario.slots as u64) as f64;
            let m = trainer::train::export(&cfg, &p, sel, elapsed, steps / elapsed.max(1e-9))
                .map_err(|e| anyhow!("export: {e}"))?;
            println!("{}", summary_line("exported", &m));
        }
        Command::Init {
            scenario: sc,
            policy,
            shared,
            seed,
            net,
            set_h1,
            set_embed,
            out,
        } => {
            let s = sc.load()?;
            let m = policy.method()?;
            let hidden = policy.hidden;
            if m == Method::LstmMappo {
                return Err(anyhow!(
                    "--method: lstm-mappo has a recurrent actor; train it with `trainer train`"
                ));
            }
            let mut dims = s.dims(hidden);
            dims.layout = policy.layout()?;
            let n_actors = if shared { 1 } else { s.num_uavs };
            let kind = trainer::hyper::NetKind::from_name(&net)
                .ok_or_else(|| anyhow!("--net: unknown network `{net}` (mlp, set)"))?;
            let mut p = match kind {
                trainer::hyper::NetKind::Mlp => {
                    trainer::init::float_policy(dims, m, s.intervals.clone(), n_actors, seed)
                        .map_err(|e| anyhow!("--hidden: {e}"))?
                }
                trainer::hyper::NetKind::Set => {
                    if dims.layout != onboard::obs::ObsLayout::V3 {
                        return Err(anyhow!("--net set reads observation layout 3 only"));
                    }
                    trainer::init::float_set_policy(
                        dims,
                        set_h1,
                        set_embed,
                        m,
                        s.intervals.clone(),
                        n_actors,
                        seed,
                    )
                    .map_err(|e| anyhow!("--hidden, --set-h1, --set-embed: {e}"))?
                }
            };
            p.scenario = s.name.clone();
            write(&out, &p.to_safetensors())?;
            match p.set_dims() {
                Some(sd) => println!(
                    "wrote {out}: {n_actors} GT-set actor(s), per GT {} -> {set_h1} -> {set_embed}, context {} -> {hidden}, K_max {}",
                    onboard::setnet::SET_GT_INPUTS,
                    sd.context_in(),
                    dims.n_gt
                ),
                None => println!(
                    "wrote {out}: {} actor(s), {} -> {hidden} -> {hidden} -> {}",
                    n_actors,
                    dims.obs(),
                    dims.out()
                ),
            }
        }
        Command::Quantize {
            model,
            scenario: sc,
            episodes,
            slots,
            seed,
            out,
        } => {
            let s = sc.load()?;
            let fp = float_policy(&model)?;
            let blob = quantized_blob(&fp, &s, episodes, slots, seed)
                .map_err(|e| anyhow!("--model {model}: {e}"))?;
            QModel::new(&blob)
                .map_err(|e| anyhow!("internal: the written blob does not validate: {e}"))?;
            write(&out, &blob)?;
            println!("wrote {out}: {} bytes", blob.len());
        }
        Command::Golden {
            model,
            scenario: sc,
            count,
            seed,
            out,
        } => {
            let s = sc.load()?;
            let bytes = read(&model)?;
            let q = QModel::new(&bytes).map_err(|e| anyhow!("model file {model}: {e}"))?;
            let params = s.onboard_params();
            let views = rollout_views(&s, "wi-lyap", 1, count.div_ceil(s.num_uavs).max(1), seed)
                .map_err(|e| anyhow!(e))?;
            let mut vectors = Vec::new();
            for v in views.into_iter().take(count) {
                let actor = q.actor(usize::from(v.id));
                let o =
                    decide::<_, rand_chacha::ChaCha8Rng>(&actor, &v, &params, Selection::Greedy)
                        .map_err(|e| anyhow!("--scenario does not fit the model: {e}"))?;
                let mut obs = vec![0.0f32; onboard::MAX_OBS];
                let dims = actor_dims(&q);
                let n = onboard::obs::observe(&v, &params, dims.layout, dims.n_uav, &mut obs);
                let dig = onboard_digest(&actor, &obs[..n]);
                vectors.push((v, o.decision, dig));
            }
            write(&out, &write_vectors(&params, &vectors))?;
            println!("wrote {out}: {} vectors", vectors.len());
        }
        Command::Agreement {
            model,
            q8,
            scenario: sc,
            rollout_policy,
            episodes,
            slots,
            seed,
        } => {
            let s = sc.load()?;
            let fp = float_policy(&model)?;
            let bytes = read(&q8)?;
            let q = QModel::new(&bytes).map_err(|e| anyhow!("model file {q8}: {e}"))?;
            let views = rollout_views(&s, &rollout_policy, episodes, slots, seed)
                .map_err(|e| anyhow!("--rollout-policy: {e}"))?;
            let a = agreement(&fp, &q, &s.onboard_params(), &views);
            println!("{}", serde_json::to_string_pretty(&a)?);
        }
    }
    Ok(())
}

fn actor_dims(q: &QModel<impl AsRef<[u8]>>) -> Dims {
    q.header().dims()
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let msg: Vec<String> = e
                .chain()
                .map(|c| c.to_string().replace('\n', " "))
                .collect();
            eprintln!("error: {}", msg.join(": "));
            ExitCode::from(2)
        }
    }
}
