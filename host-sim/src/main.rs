//! `host-sim`: run the MA-HEAD-Net system model with a policy and print what it achieved.
//!
//! Every error ends with one line naming the field, file or flag at fault and exit code 2.

use anyhow::{anyhow, Context, Result};
use clap::{Args, Parser, Subcommand};
use host_sim::cli::ScenarioArgs;
use host_sim::policy::{by_name, ViewDump, POLICY_NAMES};
use host_sim::run::{run_episodes, table, RunSummary};
use host_sim::scenario::Scenario;
use host_sim::trace::TraceWriter;
use std::io::Write;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "host-sim",
    version,
    about = "Simulate the UAV emergency network of MA-HEAD-Net (paper Sections II-III) with a policy in the loop"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in paper scenarios (paper-k{K}-a{d}) and their main parameters.
    Scenarios,
    /// Run one policy for some episodes and print mean ± 95 % interval of every figure.
    Run(RunArgs),
    /// Run several policies on the same episode seeds and print one table.
    Compare(CompareArgs),
    /// Draw one episode of a trace (`run --trace FILE`) as a picture: the GT map (type by
    /// marker, colour by mean LP AoI), every UAV's path, collisions and near misses, monitor
    /// hand-overs and lost UAVs, and the GTs' LP AoI over time. Streams the trace with a
    /// progress bar; a file that is not a trace, a truncated one or a missing episode is
    /// refused with one line, and no partial output is left behind.
    View(ViewArgs),
    /// Print the header and sizes of a model file (`.q8` blob or `.safetensors` policy).
    InspectModel {
        /// The model file.
        file: String,
    },
}

#[derive(Args)]
struct ViewArgs {
    /// The trace (JSON Lines, as `host-sim run --trace` writes it).
    trace: String,
    /// Write the episode as a PNG picture here (1400 × 700): the GT map coloured by mean LP
    /// AoI, UAV paths, collisions, near misses, hand-overs, losses, AoI over time.
    #[arg(long)]
    png: Option<String>,
    /// Write a self-contained replay page here (one HTML file, no network): a timeline
    /// slider and play, UAV positions and serving links, GT ages as colour, and the selected
    /// UAV's masks, priors, gates and fused logits where the trace has decisions
    /// (`run --trace-decisions`).
    #[arg(long)]
    html: Option<String>,
    /// Write an MCAP file here for Foxglove: `/scene` (foxglove.SceneUpdate), `/uav/<id>`
    /// (foxglove.PoseInFrame), `/uav/<id>/state` and `/aoi` (JSON, for the Plot panel).
    #[arg(long)]
    mcap: Option<String>,
    /// The episode to draw (from 0, as the trace numbers them).
    #[arg(long, default_value_t = 0)]
    episode: u64,
}

/// The flags `run` and `compare` share.
#[derive(Args)]
struct CommonArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Number of episodes.
    #[arg(long, default_value_t = 5)]
    episodes: u64,
    /// Run seed; episode e uses a seed derived from it, so equal seeds give equal results.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print the result as JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// The onboard liveness monitor: `on`, as the shipped runtime flies (a UAV stalled for
    /// monitor.stall_slots slots hands control to the rule prior for monitor.handover_slots;
    /// a model's UAV whose partner is lost, gone from the view or silent for
    /// monitor.report_age_slots slots, flies the rule prior until it reports again, unless
    /// monitor.lost_partner=false), or `off`, the paper's protocol (training and the
    /// experiments fly without it).
    #[arg(long, value_enum, default_value_t = Switch::On)]
    monitor: Switch,
}

/// A feature on or off.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Switch {
    On,
    Off,
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Policy: random, rule-only, aoi-sto-lite, aoi-hungarian, wi-lyap, adversarial (the
    /// allowed move nearest a neighbour: a test of the collision-free mask), model:FILE.q8 (the int8
    /// onboard path), model-f32:FILE.safetensors (the f32 onboard path), or
    /// hil:qemu:[MACHINE:]FIRMWARE.elf[@MODEL.q8] (hardware in the loop: the HIL firmware on an
    /// emulated Cortex-M4 decides, over its serial port; MACHINE mps2-an386, the default, or
    /// netduinoplus2, an STM32F405, for a firmware built with board-f405) or
    /// hil:serial:PORT[@BAUD][@MODEL.q8] (the HIL
    /// firmware on a board, over a serial port, 115200 baud by default); @MODEL.q8 refuses a
    /// firmware flashed with another model.
    #[arg(long, default_value = "wi-lyap")]
    policy: String,
    /// Write a JSON Lines trace of every slot (format in ARCHITECTURE.md).
    #[arg(long, value_name = "FILE")]
    trace: Option<String>,
    /// Add each UAV's decision internals (observation, masks, priors, logits, gates) to the
    /// trace; needs --trace.
    #[arg(long)]
    trace_decisions: bool,
    /// Write every view the policy decides on, as the HIL link sends it (frames of
    /// `onboard::hil::Request::Decide`, one per flying UAV and slot): the input of the MAVLink
    /// companion bridge (`companion --views FILE`).
    #[arg(long, value_name = "FILE")]
    dump_views: Option<String>,
}

#[derive(Args)]
struct CompareArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Comma-separated policies to compare (default: every built-in policy).
    #[arg(long, value_delimiter = ',')]
    policies: Vec<String>,
    /// Also print every policy's objective P1 against this one, episode by episode: the
    /// geometric mean of the ratios and the episodes where it is worse. With
    /// `--set layout=random` every episode flies its own GT layout, so these are per-layout
    /// figures (e.g. `--baseline wi-lyap --baseline rule-only`). Repeatable; each must be one
    /// of --policies, as written there. Text output only.
    #[arg(long, value_name = "POLICY")]
    baseline: Vec<String>,
}

fn load_scenario(a: &CommonArgs) -> Result<Scenario> {
    let mut s = a.scenario.load()?;
    s.monitor.enabled = a.monitor == Switch::On;
    if a.episodes == 0 {
        return Err(anyhow!("--episodes must be at least 1"));
    }
    Ok(s)
}

fn print_runs(runs: &[RunSummary], json: bool) -> Result<()> {
    let mut out = std::io::stdout().lock();
    if json {
        let v = if runs.len() == 1 {
            serde_json::to_value(&runs[0])?
        } else {
            serde_json::to_value(runs)?
        };
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        write!(out, "{}", table(runs))?;
    }
    Ok(())
}

/// The `--baseline` table: per policy, for each baseline, the geometric mean of the per-episode
/// P1 ratios and the episodes where the policy is worse.
fn against_table(runs: &[RunSummary], baselines: &[usize]) -> String {
    let mut header = vec!["policy".to_string()];
    for &b in baselines {
        header.push(format!("P1 / {} (geo. mean)", runs[b].policy));
        header.push(format!("worse than {}", runs[b].policy));
    }
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let mut row = vec![r.policy.clone()];
            for &b in baselines {
                match host_sim::run::against(r, &runs[b]) {
                    Some(x) => {
                        row.push(format!("{:.3}", x.ratio));
                        row.push(format!("{}/{}", x.worse, x.episodes));
                    }
                    None => row.extend(["-".to_string(), "-".to_string()]),
                }
            }
            row
        })
        .collect();
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in &rows {
        for (w, c) in width.iter_mut().zip(row) {
            *w = (*w).max(c.chars().count());
        }
    }
    let mut out = String::from("\nobjective P1 episode by episode against a baseline\n");
    for row in std::iter::once(&header).chain(&rows) {
        let cells: Vec<String> = row
            .iter()
            .zip(&width)
            .enumerate()
            .map(|(i, (c, &w))| {
                if i == 0 {
                    format!("{c:<w$}")
                } else {
                    format!("{c:>w$}")
                }
            })
            .collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// One stderr line with the liveness monitor on: how often it took over, per policy.
fn report_monitor(runs: &[RunSummary], s: &Scenario) {
    if !s.monitor.enabled {
        return;
    }
    let stalls: Vec<String> = runs
        .iter()
        .filter_map(|r| {
            let n: u64 = r.per_episode.iter().map(|e| e.monitor_stalls).sum();
            (n > 0).then(|| format!("{} {n} in {} episodes", r.policy, r.episodes))
        })
        .collect();
    let what = if stalls.is_empty() {
        "no stall".to_string()
    } else {
        format!("stalls handed to the rule prior: {}", stalls.join(", "))
    };
    eprintln!("liveness monitor on (--monitor off flies without it): {what}");
}

fn real_main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Scenarios => {
            println!(
                "{:<18} {:>3} {:>3} {:>8} {:>7} {:>6}",
                "name", "U", "K", "area m", "W MHz", "slots"
            );
            for n in Scenario::builtin_names() {
                let s = Scenario::builtin(&n).expect("built-in names are valid");
                println!(
                    "{:<18} {:>3} {:>3} {:>8} {:>7} {:>6}",
                    n,
                    s.num_uavs,
                    s.num_gts,
                    s.area_m,
                    s.bandwidth_hz / 1e6,
                    s.slots
                );
            }
        }
        Command::Run(a) => {
            let s = load_scenario(&a.common)?;
            let mut policy = by_name(&a.policy).map_err(|e| anyhow!("--policy: {e}"))?;
            if let Some(path) = &a.dump_views {
                let f =
                    std::fs::File::create(path).with_context(|| format!("--dump-views {path}"))?;
                policy = Box::new(ViewDump::new(policy, Box::new(std::io::BufWriter::new(f))));
            }
            if a.trace_decisions && a.trace.is_none() {
                return Err(anyhow!("--trace-decisions: needs --trace FILE"));
            }
            let mut trace = match &a.trace {
                Some(path) => {
                    let f =
                        std::fs::File::create(path).with_context(|| format!("--trace {path}"))?;
                    Some(
                        TraceWriter::new(Box::new(std::io::BufWriter::new(f)), &s)
                            .with_context(|| format!("--trace {path}"))?
                            .with_decisions(a.trace_decisions),
                    )
                }
                None => None,
            };
            let eps = run_episodes(
                &s,
                policy.as_mut(),
                a.common.episodes,
                a.common.seed,
                trace.as_mut(),
            )?;
            if let Some(t) = trace.as_mut() {
                t.flush().context("--trace")?;
            }
            let runs = [RunSummary::new(policy.name(), &s.name, eps)];
            print_runs(&runs, a.common.json)?;
            report_monitor(&runs, &s);
            if let Some(line) = policy.link_report() {
                eprintln!("{line}");
            }
        }
        Command::InspectModel { file } => inspect_model(&file)?,
        Command::View(a) => view(&a)?,
        Command::Compare(a) => {
            let s = load_scenario(&a.common)?;
            let names: Vec<String> = if a.policies.is_empty() {
                POLICY_NAMES.iter().map(|s| s.to_string()).collect()
            } else {
                a.policies.clone()
            };
            let baselines: Vec<usize> = a
                .baseline
                .iter()
                .map(|b| {
                    names.iter().position(|n| n == b).ok_or_else(|| {
                        anyhow!(
                            "--baseline {b}: not one of the compared policies ({})",
                            names.join(", ")
                        )
                    })
                })
                .collect::<Result<_>>()?;
            let mut runs = Vec::new();
            for n in &names {
                let mut policy = by_name(n).map_err(|e| anyhow!("--policies: {e}"))?;
                let eps =
                    run_episodes(&s, policy.as_mut(), a.common.episodes, a.common.seed, None)?;
                if let Some(line) = policy.link_report() {
                    eprintln!("{line}");
                }
                runs.push(RunSummary::new(policy.name(), &s.name, eps));
            }
            print_runs(&runs, a.common.json)?;
            if !a.common.json && !baselines.is_empty() {
                print!("{}", against_table(&runs, &baselines));
            }
            report_monitor(&runs, &s);
        }
    }
    Ok(())
}

fn view(a: &ViewArgs) -> Result<()> {
    use host_sim::view;
    if a.png.is_none() && a.html.is_none() && a.mcap.is_none() {
        return Err(anyhow!(
            "view: name an output (--png FILE, --html FILE or --mcap FILE)"
        ));
    }
    let trace = std::path::Path::new(&a.trace);
    let size = std::fs::metadata(trace)
        .with_context(|| format!("view: {}", a.trace))?
        .len();
    let bar = indicatif::ProgressBar::new(size).with_style(
        indicatif::ProgressStyle::with_template("reading {bytes}/{total_bytes} {wide_bar} {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let ep = view::load(trace, a.episode, |b| bar.set_position(b));
    bar.finish_and_clear();
    let ep = ep.context("view")?;
    let what = format!(
        "view: episode {} ({} slots) of {}",
        a.episode,
        ep.slots.len(),
        a.trace
    );
    if let Some(png) = &a.png {
        view::write_png(&ep, std::path::Path::new(png)).context("view")?;
        eprintln!("{what} drawn into {png}");
    }
    if let Some(html) = &a.html {
        view::write_html(&ep, std::path::Path::new(html)).context("view")?;
        eprintln!("{what} written as a replay page into {html}");
    }
    if let Some(mcap) = &a.mcap {
        let counts = view::write_mcap(&ep, std::path::Path::new(mcap)).context("view")?;
        let total: u64 = counts.0.values().sum();
        eprintln!(
            "{what} written into {mcap}: {total} messages on {} topics",
            counts.0.len()
        );
    }
    Ok(())
}

fn inspect_model(path: &str) -> Result<()> {
    let bytes = std::fs::read(path).with_context(|| format!("model file {path}"))?;
    if bytes.starts_with(&onboard::blob::MAGIC) {
        let m =
            onboard::blob::QModel::new(&bytes).map_err(|e| anyhow!("model file {path}: {e}"))?;
        let h = m.header();
        let d = h.dims();
        let version = u16::from_le_bytes([bytes[4], bytes[5]]);
        println!(
            "{path}: quantized blob, format version {version} (int8 weights, int16 activations)"
        );
        println!("method          {}", h.method.name());
        println!("obs layout      {}", h.obs_layout);
        match m.net() {
            onboard::blob::NetLayout::Set(sd, _) => {
                println!("network         GT-set (any K <= K_max)");
                println!("UAVs, K_max     {}, {}", h.n_uav, h.n_gt);
                println!("intervals       {:?}", &h.intervals[..usize::from(h.n_int)]);
                println!(
                    "layers          per GT {} -> {} -> {}; context {} -> {}; query {} -> {}; head {} -> {}",
                    onboard::setnet::SET_GT_INPUTS,
                    sd.h1,
                    sd.embed,
                    sd.context_in(),
                    d.hidden,
                    d.hidden,
                    sd.embed,
                    d.hidden,
                    sd.head_out()
                );
                let per_gt = onboard::setnet::SET_GT_INPUTS * sd.h1 + sd.h1 * sd.embed + sd.embed;
                let rest = d.hidden * (sd.context_in() + sd.embed + sd.head_out());
                println!(
                    "MACs/decision   {} + {per_gt} per GT ({} at K_max)",
                    rest,
                    rest + per_gt * d.n_gt
                );
            }
            onboard::blob::NetLayout::Mlp(_) => {
                println!("UAVs, GTs       {}, {}", h.n_uav, h.n_gt);
                println!("intervals       {:?}", &h.intervals[..usize::from(h.n_int)]);
                println!(
                    "layers          {} -> {} -> {} -> {} (sch {} | tra {} | int {} | gates 3)",
                    d.obs(),
                    d.hidden,
                    d.hidden,
                    d.out(),
                    d.n_sch(),
                    onboard::N_MOVES,
                    d.n_int
                );
                println!(
                    "MACs/decision   {}",
                    d.hidden * d.obs() + d.hidden * d.hidden + d.out() * d.hidden
                );
            }
        }
        println!(
            "actors          {} ({} bytes each)",
            h.n_actors,
            m.actor_len()
        );
        for a in 0..usize::from(h.n_actors) {
            let k = m.actor(a).kappa_values();
            println!(
                "actor {a} kappa   sch {:.4}, tra {:.4}, int {:.4}",
                k[0], k[1], k[2]
            );
        }
        println!("file size       {} bytes (CRC ok)", bytes.len());
    } else {
        let p = host_sim::model::FloatPolicy::from_safetensors(&bytes)
            .map_err(|e| anyhow!("model file {path}: {e}"))?;
        let d = p.dims;
        println!("{path}: safetensors float policy");
        println!("method          {}", p.method.name());
        println!("scenario        {}", p.scenario);
        match p.set_dims() {
            Some(sd) => {
                println!("network         GT-set (any K <= K_max)");
                println!("UAVs, K_max     {}, {}", d.n_uav, d.n_gt);
                println!("intervals       {:?}", p.intervals);
                println!(
                    "layers          per GT {} -> {} -> {}; context {} -> {}",
                    onboard::setnet::SET_GT_INPUTS,
                    sd.h1,
                    sd.embed,
                    sd.context_in(),
                    d.hidden
                );
            }
            None => {
                println!("UAVs, GTs       {}, {}", d.n_uav, d.n_gt);
                println!("intervals       {:?}", p.intervals);
                println!(
                    "layers          {} -> {} -> {} -> {}",
                    d.obs(),
                    d.hidden,
                    d.hidden,
                    d.out()
                );
            }
        }
        println!("actors          {}", p.n_actors());
        for (a, k) in p.kappas().iter().enumerate() {
            println!(
                "actor {a} kappa   sch {:.4}, tra {:.4}, int {:.4}",
                k[0], k[1], k[2]
            );
        }
        println!("file size       {} bytes", bytes.len());
    }
    Ok(())
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the context chain joined, no backtrace.
            let msg: Vec<String> = e
                .chain()
                .map(|c| c.to_string().replace('\n', " "))
                .collect();
            eprintln!("error: {}", msg.join(": "));
            ExitCode::from(2)
        }
    }
}
