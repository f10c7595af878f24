//! `trainer`: build, quantize and check MA-HEAD-Net policies.
//!
//! Every error ends with one line naming the flag or file at fault and exit code 2.

use anyhow::{anyhow, Context, Result};
use clap::{Parser, Subcommand};
use host_sim::cli::ScenarioArgs;
use host_sim::model::FloatPolicy;
use onboard::blob::{Method, QModel};
use onboard::decide::{decide, Selection};
use onboard::mlp::Dims;
use std::process::ExitCode;
use trainer::compare::{agreement, rollout_views};
use trainer::golden::{onboard_digest, write_vectors};
use trainer::quantize::quantize_policy;

#[derive(Parser)]
#[command(
    name = "trainer",
    version,
    about = "Build, quantize and check MA-HEAD-Net policies for the onboard runtime"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct TrainArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    policy: PolicyArgs,
    /// Episodes in total (paper: 1000).
    #[arg(long, default_value_t = 1000)]
    episodes: u64,
    /// Slots per episode (paper: 1000; overrides the scenario's `slots`).
    #[arg(long)]
    steps: Option<usize>,
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory: metrics.csv, validation.csv, checkpoint.safetensors,
    /// policy.safetensors, policy.q8, manifest.json.
    #[arg(long)]
    out: String,
    /// Continue from the checkpoint in --out (no completed episode is lost).
    #[arg(long)]
    resume: bool,
    /// Environments stepped in parallel (each episode round runs this many episodes).
    #[arg(long, default_value_t = 2)]
    envs: usize,
    /// Threads for the environments and for each tensor operation of the update; results do
    /// not depend on it.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Evaluation episodes on held-out seeds at the end (greedy f32, greedy int8 and sampled
    /// f32, the same episodes for each).
    #[arg(long, default_value_t = 20)]
    eval_episodes: u64,
    /// Training protocol. `default`: κ₀ = 8 (κ = exp(s) trained), entropy bonus 0.01 on the
    /// learned logits only, critic on ln(1 + AoI/Δ_th) with its own learning rate 5e-4 and
    /// gradient clip 10, actor lr 1.5e-4 and gate lr 3e-4, bootstrap at the time limit T, and
    /// the exported policy the best of greedy validations every 50 episodes (4 episodes of
    /// their own seeds, the initial policy included). `paper`: Table I exactly (κ₀ = 1, entropy
    /// 0.05 on the fused policy, one global clip 0.5, critic on clipped AoI at lr 5e-5, T
    /// terminal, the last policy exported). Both apply alike to every method; ARCHITECTURE.md
    /// gives the reason for each departure.
    #[arg(long, default_value = "default")]
    profile: String,
    /// Initial prior strength κ₀ of the methods with priors (ma-head-net, fixed-gate);
    /// default: the profile's (8 or 1).
    #[arg(long)]
    kappa0: Option<f64>,
    /// Override one protocol value of the profile (repeatable), by its manifest name under
    /// `hyper`: e.g. `--hyper entropy=0 --hyper critic_lr=1e-3 --hyper entropy_on=fused`.
    #[arg(long = "hyper", value_name = "KEY=VALUE")]
    hyper: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Train a policy with MAPPO (ma-head-net, mappo, fixed-gate) or HAPPO (happo), acting
    /// through the onboard f32 path; writes metrics, checkpoints and the exported models.
    Train(TrainArgs),
    /// Re-export a run directory (policy.safetensors, policy.q8, manifest.json) from its last
    /// checkpoint; takes the same flags as `train`.
    Export(TrainArgs),
    /// Write a freshly initialized float policy (orthogonal init) as safetensors.
    Init {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        policy: PolicyArgs,
        /// One actor shared by every UAV instead of one per UAV.
        #[arg(long)]
        shared: bool,
        /// Seed of the initialization.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output file (.safetensors).
        #[arg(long)]
        out: String,
    },
    /// Calibrate on host-sim rollouts of the float policy and write the int8 blob (.q8).
    Quantize {
        /// The float policy (.safetensors).
        #[arg(long)]
        model: String,
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Calibration episodes.
        #[arg(long, default_value_t = 4)]
        episodes: u64,
        /// Slots per calibration episode.
        #[arg(long, default_value_t = 250)]
        slots: usize,
        /// Seed of the calibration rollouts.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output blob (.q8).
        #[arg(long)]
        out: String,
    },
    /// Write golden vectors (views, expected decisions and int8 digests) for the firmware test.
    Golden {
        /// The int8 blob (.q8).
        #[arg(long)]
        model: String,
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Number of vectors.
        #[arg(long, default_value_t = 64)]
        count: usize,
        /// Seed of the rollouts.
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Output file (.gld).
        #[arg(long)]
        out: String,
    },
    /// Compare the f32 and int8 paths of a policy on rollout views: greedy agreement per head
    /// and fused-logit error.
    Agreement {
        /// The float policy (.safetensors).
        #[arg(long)]
        model: String,
        /// Its int8 blob (.q8).
        #[arg(long)]
        q8: String,
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Policy that flies the rollouts (any host-sim policy name).
        #[arg(long, default_value = "wi-lyap")]
        rollout_policy: String,
        /// Rollout episodes.
        #[arg(long, default_value_t = 5)]
        episodes: u64,
        /// Slots per episode.
        #[arg(long, default_value_t = 1000)]
        slots: usize,
        /// Seed of the rollouts.
        #[arg(long, default_value_t = 3)]
        seed: u64,
    },
    /// Reproduce a figure of the paper (SPEC §7): train what must be trained, evaluate every
    /// method greedily on held-out seeds, write tidy CSV, PNG plots and markdown tables into
    /// OUT/<experiment>/. Jobs (point × method × seed) live in OUT/jobs/ and are skipped when
    /// done, so an interrupted run resumes where it stopped.
    Experiment(ExperimentArgs),
}

#[derive(clap::Args)]
struct ExperimentArgs {
    /// reward-convergence, aoi-psr-convergence, rule-reliance, vs-area, vs-burstiness,
    /// vs-bandwidth, vs-overhead, or all.
    name: String,
    /// Output directory (jobs/ and one directory per experiment).
    #[arg(long)]
    out: String,
    /// Smoke protocol: 4 training episodes of 30 steps, 2 evaluation episodes per seed.
    /// Without it: the paper's protocol (1000 episodes of 1000 steps, 20 evaluation episodes),
    /// trained with the default profile of `trainer train`.
    #[arg(long)]
    quick: bool,
    /// Seeds per method and point (1..=N).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// Jobs run in parallel (each single-threaded); default: the number of cores.
    #[arg(long)]
    jobs: Option<usize>,
    /// Write OUT/jobs-<name>.txt (one shell command per job) and OUT/jobs-<name>.slurm (a Slurm
    /// array running them) instead of running anything.
    #[arg(long, conflicts_with_all = ["collect", "job"])]
    emit_jobs: bool,
    /// Only merge the job results present in OUT into CSV and plots; run nothing.
    #[arg(long, conflicts_with = "job")]
    collect: bool,
    /// Run this one job (`<point>/<method>/seed<s>`, as in the --emit-jobs list) and nothing
    /// else.
    #[arg(long)]
    job: Option<String>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn experiment(a: &ExperimentArgs) -> Result<()> {
    use trainer::experiment::{self as ex, Experiment, Protocol};
    let exps: Vec<Experiment> = if a.name == "all" {
        Experiment::ALL.to_vec()
    } else {
        vec![Experiment::from_name(&a.name).ok_or_else(|| {
            anyhow!(
                "experiment: unknown name `{}` (known: {}, all)",
                a.name,
                Experiment::ALL.map(Experiment::name).join(", ")
            )
        })?]
    };
    if a.seeds == 0 {
        return Err(anyhow!("--seeds must be at least 1"));
    }
    let proto = if a.quick {
        Protocol::QUICK
    } else {
        Protocol::FULL
    };
    let out = std::path::Path::new(&a.out);
    let jobs = ex::job_list(&exps, a.seeds);
    if a.emit_jobs {
        let (txt, slurm) = ex::emit_jobs(&a.name, &jobs, out, a.quick, a.seeds)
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
        let c = ex::collect::collect(e, out, a.seeds, proto)
            .map_err(|x| anyhow!("{}: {x}", e.name()))?;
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

/// The policy's method and width, shared by `train`, `export` and `init`.
#[derive(clap::Args, Debug, Clone)]
struct PolicyArgs {
    /// Method: ma-head-net, mappo, fixed-gate, happo, lstm-mappo.
    #[arg(long, default_value = "ma-head-net")]
    method: String,
    /// Hidden width of actor and critic.
    #[arg(long, default_value_t = 128)]
    hidden: usize,
}

impl PolicyArgs {
    /// The method (the error names the flag and the known methods).
    fn method(&self) -> Result<Method> {
        Method::from_name(&self.method).ok_or_else(|| {
            anyhow!(
                "--method: unknown method `{}` (ma-head-net, mappo, fixed-gate, happo, lstm-mappo)",
                self.method
            )
        })
    }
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
    let mut hyper = trainer::ppo::Hyper::of(profile);
    if let Some(k) = a.kappa0 {
        if !(k.is_finite() && k > 0.0) {
            return Err(anyhow!("--kappa0 {k}: must be a positive number"));
        }
        hyper.kappa0 = k;
    }
    for kv in &a.hyper {
        hyper = trainer::ppo::Hyper::with_override(&hyper, kv)
            .map_err(|e| anyhow!("--hyper {kv}: {e}"))?;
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
            let dims = s.dims(hidden);
            let n_actors = if shared { 1 } else { s.num_uavs };
            let mut p = trainer::init::float_policy(dims, m, s.intervals.clone(), n_actors, seed)
                .map_err(|e| anyhow!("--hidden: {e}"))?;
            p.scenario = s.name.clone();
            write(&out, &p.to_safetensors())?;
            println!(
                "wrote {out}: {} actor(s), {} -> {hidden} -> {hidden} -> {}",
                n_actors,
                dims.obs(),
                dims.out()
            );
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
            let q = quantize_policy(&fp, &s, episodes, slots, seed)
                .map_err(|e| anyhow!("--model {model}: {e}"))?;
            let blob = q.to_blob();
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
                let n = onboard::obs::observe(&v, &params, actor_dims(&q).n_uav, &mut obs);
                let dig = onboard_digest(&actor, &actor_dims(&q), &obs[..n]);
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
