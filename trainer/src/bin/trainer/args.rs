//! The flags of every `trainer` subcommand, with their help text.

use anyhow::{anyhow, Result};
use clap::{Parser, Subcommand};
use host_sim::cli::ScenarioArgs;
use onboard::blob::Method;
use onboard::obs::ObsLayout;

#[derive(Parser)]
#[command(
    name = "trainer",
    version,
    about = "Build, quantize and check MA-HEAD-Net policies for the onboard runtime"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(clap::Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub policy: PolicyArgs,
    /// Episodes in total (paper: 1000).
    #[arg(long, default_value_t = 1000)]
    pub episodes: u64,
    /// Slots per episode (paper: 1000; overrides the scenario's `slots`).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Run seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory: metrics.csv, validation.csv, checkpoint.safetensors,
    /// policy.safetensors, policy.q8, manifest.json.
    #[arg(long)]
    pub out: String,
    /// Continue from the checkpoint in --out (no completed episode is lost).
    #[arg(long)]
    pub resume: bool,
    /// Environments stepped in parallel (each episode round runs this many episodes).
    #[arg(long, default_value_t = 2)]
    pub envs: usize,
    /// Threads for the environments and for each tensor operation of the update; results do
    /// not depend on it.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Evaluation episodes on held-out seeds at the end (greedy f32, greedy int8 and sampled
    /// f32, the same episodes for each).
    #[arg(long, default_value_t = 20)]
    pub eval_episodes: u64,
    /// Training protocol. `default`: κ₀ = 8 (κ = exp(s) trained), entropy bonus 0.01 on the
    /// learned logits only, critic on ln(1 + AoI/Δ_th) with its own learning rate 5e-4 and
    /// gradient clip 10, actor lr 1.5e-4 and gate lr 3e-4, bootstrap at the time limit T, and
    /// the exported policy the best of greedy validations every 50 episodes (4 episodes of
    /// their own seeds, the initial policy included). `paper`: Table I exactly (κ₀ = 1, entropy
    /// 0.05 on the fused policy, one global clip 0.5, critic on clipped AoI at lr 5e-5, T
    /// terminal, the last policy exported). Both apply alike to every method; ARCHITECTURE.md
    /// gives the reason for each departure.
    #[arg(long, default_value = "default")]
    pub profile: String,
    /// Initial prior strength κ₀ of the methods with priors (ma-head-net, fixed-gate);
    /// default: the profile's (8 or 1).
    #[arg(long)]
    pub kappa0: Option<f64>,
    /// Actor network: `mlp` (the paper's, over the whole observation, reading GT k by its
    /// index) or `set` (the GT-set network: one encoder shared by every GT, a pooled context,
    /// independent of GT order, any K up to the scenario's; needs --obs-layout 3; its
    /// policy.q8 is blob format 4). The set network's widths are `--hyper set_h1=24 --hyper
    /// set_embed=16`; its context width is --hidden. Recorded in the manifest as `hyper.net`.
    #[arg(long, default_value = "mlp", value_name = "mlp|set")]
    pub net: String,
    /// Override one protocol value of the profile (repeatable), by its manifest name under
    /// `hyper`: e.g. `--hyper entropy=0 --hyper critic_lr=1e-3 --hyper entropy_on=fused`.
    #[arg(long = "hyper", value_name = "KEY=VALUE")]
    pub hyper: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Subcommand)]
pub enum Command {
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
        /// Actor network: `mlp` (the paper's) or `set` (the GT-set network, K_max = the
        /// scenario's K, context width --hidden; needs --obs-layout 3).
        #[arg(long, default_value = "mlp", value_name = "mlp|set")]
        net: String,
        /// The GT-set network's encoder hidden width H₁ (with --net set).
        #[arg(long, default_value_t = 24)]
        set_h1: usize,
        /// The GT-set network's embedding width E (with --net set).
        #[arg(long, default_value_t = 16)]
        set_embed: usize,
        /// Output file (.safetensors).
        #[arg(long)]
        out: String,
    },
    /// Calibrate on host-sim rollouts of the float policy and write the quantized blob (.q8:
    /// int8 weights, int16 activations).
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
    /// Write golden vectors (views, expected decisions and digests of the quantized pass) for
    /// the firmware test.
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
    /// Every method's held-out P1 at sweep points of a jobs directory, with 95 % intervals over
    /// seeds (coverage checked by simulation, docs/results.md): the mean (Student t on seed
    /// means), the IQM over episodes and over seed means (jackknife over seeds), trap episodes
    /// (P1 > 3× the method's median), and the reference method against each other one: the
    /// difference of means (Welch) and the probability of improvement over pairs of episodes
    /// and over pairs of seeds, their intervals only with 10 seeds a side. Markdown on stdout
    /// or --out.
    Stats {
        /// Jobs directory (`<jobs>/<point>/<method>/seed<s>/`, as `experiment` writes it).
        #[arg(long)]
        jobs: String,
        /// A point (repeatable), e.g. `paper-k20-a1000`.
        #[arg(long = "point", required = true)]
        points: Vec<String>,
        /// The method compared against every other one.
        #[arg(long, default_value = "ma-head-net")]
        reference: String,
        /// Learned methods' f32 evaluation instead of int8 (LSTM-MAPPO is always f32).
        #[arg(long)]
        f32: bool,
        /// Write the markdown here instead of stdout.
        #[arg(long)]
        out: Option<String>,
    },
}

#[derive(clap::Args)]
pub struct ExperimentArgs {
    /// reward-convergence, aoi-psr-convergence, rule-reliance, vs-area, vs-burstiness,
    /// vs-bandwidth, vs-overhead, or all (the paper's seven); robustness-gnss,
    /// robustness-reports, robustness-loss, or robustness (the three: faults the paper does not
    /// model, learned methods trained without them).
    pub name: String,
    /// Output directory (jobs/ and one directory per experiment).
    #[arg(long)]
    pub out: String,
    /// Smoke protocol: 4 training episodes of 30 steps, 2 evaluation episodes per seed.
    /// Without it: the paper's protocol (1000 episodes of 1000 steps, 20 evaluation episodes),
    /// trained with the default profile of `trainer train`.
    #[arg(long)]
    pub quick: bool,
    /// Seeds per method at every point (1..=N). Default: the protocol's plan, 5 at the four
    /// headline scenarios wherever an experiment of the paper has them (reward convergence,
    /// vs area at K=40, d=1000 and 1500, the sweep points equal to K=20, d=1000), 3 elsewhere
    /// and in the robustness experiments.
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Jobs run in parallel (each single-threaded); default: the number of cores.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Write OUT/jobs-<name>.txt (one shell command per job) and OUT/jobs-<name>.slurm (a Slurm
    /// array running them) instead of running anything.
    #[arg(long, conflicts_with_all = ["collect", "job"])]
    pub emit_jobs: bool,
    /// Only merge the job results present in OUT into CSV and plots; run nothing.
    #[arg(long, conflicts_with = "job")]
    pub collect: bool,
    /// With --collect: gather the results that trainer version N made (each learned job's
    /// eval.json names its trainer) instead of this trainer's, e.g. the second round's jobs
    /// (version 4) with this version's statistics. Results of other versions still count as
    /// missing: versions are never mixed. Jobs are only ever trained at this version.
    #[arg(long, value_name = "N")]
    pub trainer_version: Option<u32>,
    /// Run this one job (`<point>/<method>/seed<s>`, as in the --emit-jobs list) and nothing
    /// else.
    #[arg(long)]
    pub job: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The policy's method and width, shared by `train`, `export` and `init`.
#[derive(clap::Args, Debug, Clone)]
pub struct PolicyArgs {
    /// Method: ma-head-net, mappo, fixed-gate, happo, lstm-mappo.
    #[arg(long, default_value = "ma-head-net")]
    pub method: String,
    /// Hidden width of actor and critic.
    #[arg(long, default_value_t = 128)]
    pub hidden: usize,
    /// Observation layout of the actor's input: 1 (the paper's: neighbours as relative
    /// positions, AoI / Δ_th clipped at 10), 2 (each neighbour also present/absent and the age
    /// of its report) or 3 (layout 2 with the AoI entries ln(1 + Δ/Δ_th), unclipped up to
    /// 1000 thresholds; the default). The exported blob records it; the runtime reads all three.
    #[arg(long, default_value_t = 3)]
    pub obs_layout: u16,
}

impl PolicyArgs {
    /// The method (the error names the flag and the known methods).
    pub fn method(&self) -> Result<Method> {
        Method::from_name(&self.method).ok_or_else(|| {
            anyhow!(
                "--method: unknown method `{}` (ma-head-net, mappo, fixed-gate, happo, lstm-mappo)",
                self.method
            )
        })
    }

    /// The observation layout (the error names the flag and the known layouts).
    pub fn layout(&self) -> Result<ObsLayout> {
        ObsLayout::from_version(self.obs_layout)
            .ok_or_else(|| anyhow!("--obs-layout: unknown layout {} (1, 2, 3)", self.obs_layout))
    }
}
