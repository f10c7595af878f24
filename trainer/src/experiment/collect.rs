//! Job results → tidy CSV, PNG figures, markdown tables and the figures behind the paper's
//! claims. Reads only the job tree; a missing job is reported, never invented.

use super::{eval_from_manifest, Experiment, Job, JobResult, MethodId, Point, Protocol};
use crate::plot::{render, Chart, Series};
use crate::train::{MetricsRow, HEADS};
use host_sim::run::mean_ci95;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What a collection wrote and what it could not find.
#[derive(Debug, Default)]
pub struct Collected {
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Jobs without results.
    pub missing: Vec<String>,
}

/// The evaluation columns, as (CSV name, label with unit, getter).
type Figure = (&'static str, &'static str, fn(&super::EvalEpisode) -> f64);
const FIGURES: [Figure; 6] = [
    ("objective", "objective P1", |e| e.objective),
    ("aoi_lp_s", "LP AoI (s)", |e| e.aoi_lp),
    ("aoi_sp_s", "SP AoI (s)", |e| e.aoi_sp),
    ("psr_lp", "LP PSR", |e| e.psr_lp),
    ("psr_sp", "SP PSR", |e| e.psr_sp),
    ("return", "return", |e| e.ret),
];

/// The per-episode training curve columns of `metrics.csv`, as (column, CSV name, label).
const CURVES: [(&str, &str, &str); 5] = [
    ("return", "return", "episode return"),
    ("aoi_lp", "aoi_lp_s", "LP AoI (s)"),
    ("aoi_sp", "aoi_sp_s", "SP AoI (s)"),
    ("psr_lp", "psr_lp", "LP PSR"),
    ("psr_sp", "psr_sp", "SP PSR"),
];

fn fmt(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else {
        format!("{v}")
    }
}

/// A job's result: `eval.json`, or for a finished training run its manifest; nothing while a
/// live process holds the job's lock (it is being written).
pub fn load_result(job: &Job, out: &Path) -> Option<JobResult> {
    let dir = job.dir(out);
    if super::lock::holder(&dir).is_some() {
        return None;
    }
    let path = dir.join("eval.json");
    if let Ok(t) = std::fs::read_to_string(&path) {
        return serde_json::from_str(&t)
            .map_err(|e| eprintln!("{}: {e} (left out)", path.display()))
            .ok();
    }
    let manifest = dir.join("manifest.json");
    if !manifest.exists() {
        return None;
    }
    eval_from_manifest(&manifest, job)
        .map_err(|e| eprintln!("{e} (left out)"))
        .ok()
}

/// A finished training run's `metrics.csv`, read through [`MetricsRow`].
pub struct Metrics {
    rows: Vec<MetricsRow>,
}

impl Metrics {
    /// Reads `metrics.csv` of a finished learned job (None if absent, empty, or the run is
    /// still in progress: a partial curve would misstate the final level). A corrupted file is
    /// reported on one line naming it and the field, and left out.
    pub fn load(job: &Job, out: &Path) -> Option<Metrics> {
        let dir = job.dir(out);
        if !dir.join("manifest.json").exists() || super::lock::holder(&dir).is_some() {
            return None;
        }
        let path = dir.join("metrics.csv");
        if !path.exists() {
            return None;
        }
        match MetricsRow::read_csv(&path) {
            Ok(rows) => (!rows.is_empty()).then_some(Metrics { rows }),
            Err(e) => {
                eprintln!("{e} (left out)");
                None
            }
        }
    }

    /// A column by its `metrics.csv` name.
    pub fn col(&self, name: &str) -> Option<Vec<f64>> {
        let pick: Box<dyn Fn(&MetricsRow) -> f64> = match name {
            "return" => Box::new(|r| r.ret),
            "aoi_lp" => Box::new(|r| r.aoi_lp),
            "aoi_sp" => Box::new(|r| r.aoi_sp),
            "objective" => Box::new(|r| r.objective),
            "psr_lp" => Box::new(|r| r.psr_lp),
            "psr_sp" => Box::new(|r| r.psr_sp),
            _ => {
                let (u, h) = name.strip_prefix("reliance_u")?.split_once('_')?;
                let u: usize = u.parse().ok()?;
                let h = HEADS.iter().position(|x| *x == h)?;
                if u >= self.uavs() {
                    return None;
                }
                Box::new(move |r| r.reliance[u][h])
            }
        };
        Some(self.rows.iter().map(pick).collect())
    }

    /// Number of UAVs with reliance columns.
    pub fn uavs(&self) -> usize {
        self.rows.first().map_or(0, |r| r.reliance.len())
    }

    /// Number of episodes.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no episodes.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// Smoothing window of a curve of `n` episodes: 1 % of the run, at least one episode.
pub fn window(n: usize) -> usize {
    (n / 100).max(1)
}

/// Mean and 95 % interval of each consecutive window of `w` episodes over the given runs
/// (the interval pools the window's episodes of every run).
fn windows(runs: &[Vec<f64>], w: usize) -> Vec<(usize, usize, f64, f64)> {
    let n = runs.iter().map(Vec::len).min().unwrap_or(0);
    (0..n.div_ceil(w))
        .map(|k| {
            let (a, b) = (k * w, ((k + 1) * w).min(n));
            let (m, h) = mean_ci95(runs.iter().flat_map(|r| r[a..b].iter().copied()));
            (a, b - 1, m, h)
        })
        .collect()
}

/// Episodes to reach 90 % of the improvement from the first window to the final level (mean of
/// the last 10 % of episodes), on the moving average of `w` episodes; the first `w` episodes
/// count as reached when nothing improved.
pub fn episodes_to_90(curve: &[f64], w: usize) -> Option<usize> {
    let n = curve.len();
    if n < w.max(1) {
        return None;
    }
    let start = curve[..w].iter().sum::<f64>() / w as f64;
    let tail = (n / 10).max(1);
    let fin = curve[n - tail..].iter().sum::<f64>() / tail as f64;
    if fin <= start {
        return Some(w);
    }
    let goal = start + 0.9 * (fin - start);
    (w..=n).find(|&e| curve[e - w..e].iter().sum::<f64>() / w as f64 >= goal)
}

struct Table {
    path: PathBuf,
    text: String,
}

impl Table {
    fn new(path: PathBuf, header: &str) -> Table {
        Table {
            path,
            text: format!("{header}\n"),
        }
    }
    fn row(&mut self, cells: &[String]) {
        self.text.push_str(&cells.join(","));
        self.text.push('\n');
    }
    fn write(self, c: &mut Collected) -> Result<(), String> {
        std::fs::write(&self.path, &self.text)
            .map_err(|e| format!("{}: {e}", self.path.display()))?;
        c.files.push(self.path);
        Ok(())
    }
}

fn draw(dir: &Path, file: &str, chart: &Chart, c: &mut Collected) -> Result<(), String> {
    let path = dir.join(file);
    render(&path, chart, 900, 600)?;
    c.files.push(path);
    Ok(())
}

/// Results of every job of `exp` present under `out`, by (point id, method).
type Results = Vec<(Point, MethodId, Vec<JobResult>)>;

fn gather(exp: Experiment, out: &Path, seeds: u64, proto: Protocol, c: &mut Collected) -> Results {
    let mut v: Results = Vec::new();
    for point in exp.points() {
        for m in exp.methods() {
            let mut rs = Vec::new();
            for seed in 1..=seeds {
                let job = Job {
                    point: point.clone(),
                    method: m,
                    seed,
                };
                match load_result(&job, out) {
                    Some(r) if proto.produced(&r, m.is_learned()) => rs.push(r),
                    Some(_) => c.missing.push(format!("{} (another protocol)", job.id())),
                    None => c.missing.push(job.id()),
                }
            }
            v.push((point.clone(), m, rs));
        }
    }
    v
}

/// Writes every output of `exp` into `out/<exp>/` from the results made under `proto`.
pub fn collect(
    exp: Experiment,
    out: &Path,
    seeds: u64,
    proto: Protocol,
) -> Result<Collected, String> {
    let dir = out.join(exp.name());
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut c = Collected::default();
    let results = gather(exp, out, seeds, proto, &mut c);
    match exp {
        Experiment::RuleReliance => reliance(exp, out, &dir, seeds, &mut c)?,
        _ => {
            results_csv(exp, &results, &dir, &mut c)?;
            table_md(exp, &results, &dir, &mut c)?;
        }
    }
    match exp {
        Experiment::RewardConvergence | Experiment::AoiPsrConvergence => {
            curves(exp, out, &results, &dir, seeds, &mut c)?;
        }
        Experiment::VsArea
        | Experiment::VsBurstiness
        | Experiment::VsBandwidth
        | Experiment::VsOverhead => sweep_plots(exp, &results, &dir, &mut c)?,
        Experiment::RuleReliance => {}
    }
    Ok(c)
}

const RESULT_HEADER: &str = "experiment,point,x,method,seed,episodes,objective,objective_ci95,\
aoi_lp_s,aoi_lp_s_ci95,aoi_sp_s,aoi_sp_s_ci95,psr_lp,psr_lp_ci95,psr_sp,psr_sp_ci95,return,return_ci95";

/// `results.csv`: one row per method × point × seed (interval over its evaluation episodes),
/// then one summary row per method × point (`seed` = `all`, every episode of every seed).
fn results_csv(
    exp: Experiment,
    results: &Results,
    dir: &Path,
    c: &mut Collected,
) -> Result<(), String> {
    let mut t = Table::new(dir.join("results.csv"), RESULT_HEADER);
    let (_, x) = exp.x_axis();
    let row = |point: &Point, m: MethodId, seed: String, eps: Vec<&super::EvalEpisode>| {
        let mut r = vec![
            exp.name().to_string(),
            point.id.clone(),
            fmt(x(point)),
            m.name().to_string(),
            seed,
            eps.len().to_string(),
        ];
        for (_, _, f) in FIGURES {
            let (mean, h) = mean_ci95(eps.iter().map(|e| f(e)));
            r.push(fmt(mean));
            r.push(fmt(h));
        }
        r
    };
    for (point, m, rs) in results {
        for r in rs {
            t.row(&row(
                point,
                *m,
                r.seed.to_string(),
                r.episodes.iter().collect(),
            ));
        }
    }
    for (point, m, rs) in results {
        if !rs.is_empty() {
            let all = rs.iter().flat_map(|r| r.episodes.iter()).collect();
            t.row(&row(point, *m, "all".into(), all));
        }
    }
    t.write(c)
}

/// `table.md`: per point, every method's five headline figures (mean ± 95 %).
fn table_md(
    exp: Experiment,
    results: &Results,
    dir: &Path,
    c: &mut Collected,
) -> Result<(), String> {
    let mut s = format!(
        "# {} — greedy evaluation on held-out seeds (mean ± 95 % interval)\n",
        exp.name()
    );
    let mut last = String::new();
    for (point, m, rs) in results {
        if point.id != last {
            last = point.id.clone();
            let _ = write!(
                s,
                "\n## {}\n\n| method | objective P1 | LP AoI (s) | SP AoI (s) | LP PSR | SP PSR |\n\
                 | --- | ---: | ---: | ---: | ---: | ---: |\n",
                point.id
            );
        }
        let eps: Vec<_> = rs.iter().flat_map(|r| r.episodes.iter()).collect();
        let _ = write!(s, "| {} |", m.label());
        for (k, (_, _, f)) in FIGURES[..5].iter().enumerate() {
            let (mean, h) = mean_ci95(eps.iter().map(|e| f(e)));
            let p = if k >= 3 { 3 } else { 2 };
            if eps.is_empty() {
                s.push_str(" – |");
            } else {
                let _ = write!(s, " {mean:.p$} ± {h:.p$} |");
            }
        }
        s.push('\n');
    }
    let path = dir.join("table.md");
    std::fs::write(&path, s).map_err(|e| format!("{}: {e}", path.display()))?;
    c.files.push(path);
    Ok(())
}

/// One PNG per figure: every method's mean ± 95 % against the swept value.
fn sweep_plots(
    exp: Experiment,
    results: &Results,
    dir: &Path,
    c: &mut Collected,
) -> Result<(), String> {
    let (x_label, x) = exp.x_axis();
    // Methods sit side by side around each swept value, so their error bars do not overlap.
    let xs: Vec<f64> = exp.points().iter().map(x).collect();
    let span = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - xs.iter().cloned().fold(f64::INFINITY, f64::min);
    let n_m = exp.methods().len() as f64;
    let dodge = |m: MethodId| (m.index() as f64 - (n_m - 1.0) / 2.0) * 0.006 * span;
    for (col, label, f) in &FIGURES[..5] {
        let mut series = Vec::new();
        for m in exp.methods() {
            let mut pts = Vec::new();
            let mut err = Vec::new();
            for (point, _, rs) in results.iter().filter(|r| r.1 == m) {
                let eps: Vec<_> = rs.iter().flat_map(|r| r.episodes.iter()).collect();
                if eps.is_empty() {
                    continue;
                }
                let (mean, h) = mean_ci95(eps.iter().map(|e| f(e)));
                pts.push((x(point) + dodge(m), mean));
                err.push(h);
            }
            series.push(Series {
                name: m.label().into(),
                points: pts,
                err,
                dashed: !m.is_learned(),
                color: m.index(),
            });
        }
        let chart = Chart {
            title: format!("{label} vs {x_label}"),
            x_label: x_label.into(),
            y_label: (*label).into(),
            series,
        };
        draw(dir, &format!("{col}.png"), &chart, c)?;
    }
    Ok(())
}

/// `curves.csv` and one PNG per curve figure (reward convergence: the return at each point;
/// AoI/PSR convergence: LP/SP AoI and PSR at its point). Heuristics appear as dashed levels of
/// their evaluated figure. Also `claims.md` for the reward convergence.
fn curves(
    exp: Experiment,
    out: &Path,
    results: &Results,
    dir: &Path,
    seeds: u64,
    c: &mut Collected,
) -> Result<(), String> {
    let mut header = String::from("experiment,point,method,seed,episode_from,episode_to");
    for (_, name, _) in CURVES {
        let _ = write!(header, ",{name},{name}_ci95");
    }
    let mut t = Table::new(dir.join("curves.csv"), &header);
    let mut claims = String::from(
        "# reward convergence — the figures behind the paper's claims 1–3\n\n\
         first 10: mean training return of episodes 0–9; final: mean of the last 10 % of\n\
         episodes; to 90 %: first episode whose trailing moving average (window = 1 % of the run)\n\
         reaches start + 0.9 (final − start).\n\n\
         | point | method | first 10 | final | to 90 % (episodes) |\n| --- | --- | ---: | ---: | ---: |\n",
    );
    // (point, method) → per-seed curves of each column.
    let mut got: HashMap<(String, &'static str), Vec<Metrics>> = HashMap::new();
    for point in exp.points() {
        for m in exp.methods().into_iter().filter(|m| m.is_learned()) {
            for seed in 1..=seeds {
                let job = Job {
                    point: point.clone(),
                    method: m,
                    seed,
                };
                if let Some(mt) = Metrics::load(&job, out) {
                    got.entry((point.id.clone(), m.name()))
                        .or_default()
                        .push(mt);
                }
            }
        }
    }
    for point in exp.points() {
        for m in exp.methods().into_iter().filter(|m| m.is_learned()) {
            let Some(runs) = got.get(&(point.id.clone(), m.name())) else {
                continue;
            };
            let cols: Vec<Vec<Vec<f64>>> = CURVES
                .iter()
                .map(|(col, _, _)| {
                    runs.iter()
                        .map(|r| r.col(col).unwrap_or_default())
                        .collect()
                })
                .collect();
            for (s, _) in runs.iter().enumerate() {
                for e in 0..cols[0][s].len() {
                    let mut r = vec![
                        exp.name().to_string(),
                        point.id.clone(),
                        m.name().to_string(),
                        (s + 1).to_string(),
                        e.to_string(),
                        e.to_string(),
                    ];
                    for col in &cols {
                        r.push(fmt(col[s].get(e).copied().unwrap_or(f64::NAN)));
                        r.push(String::new());
                    }
                    t.row(&r);
                }
            }
            let w = window(cols[0].iter().map(Vec::len).min().unwrap_or(0));
            let per_col: Vec<_> = cols.iter().map(|runs| windows(runs, w)).collect();
            for k in 0..per_col[0].len() {
                let (a, b, _, _) = per_col[0][k];
                let mut r = vec![
                    exp.name().to_string(),
                    point.id.clone(),
                    m.name().to_string(),
                    "all".into(),
                    a.to_string(),
                    b.to_string(),
                ];
                for pc in &per_col {
                    r.push(fmt(pc[k].2));
                    r.push(fmt(pc[k].3));
                }
                t.row(&r);
            }
            if exp == Experiment::RewardConvergence {
                let ret = &cols[0][0];
                let first = mean_ci95(ret.iter().take(10).copied()).0;
                let tail = (ret.len() / 10).max(1);
                let fin = mean_ci95(ret[ret.len() - tail..].iter().copied()).0;
                let to90 = episodes_to_90(ret, w).map_or("–".to_string(), |e| e.to_string());
                let _ = writeln!(
                    claims,
                    "| {} | {} | {first:.0} | {fin:.0} | {to90} |",
                    point.id,
                    m.label()
                );
            }
        }
    }
    t.write(c)?;
    if exp == Experiment::RewardConvergence {
        let path = dir.join("claims.md");
        std::fs::write(&path, &claims).map_err(|e| format!("{}: {e}", path.display()))?;
        c.files.push(path);
    }
    // Figures: per point for the return, per column for the AoI/PSR convergence.
    let panels: Vec<(String, String, usize, String)> = match exp {
        Experiment::RewardConvergence => exp
            .points()
            .iter()
            .map(|p| {
                (
                    p.id.clone(),
                    format!("return_{}.png", p.id),
                    0,
                    format!("Training return, {}", p.id),
                )
            })
            .collect(),
        _ => {
            let p = exp.points()[0].id.clone();
            (1..CURVES.len())
                .map(|k| {
                    (
                        p.clone(),
                        format!("{}.png", CURVES[k].1),
                        k,
                        format!("{} during training, {p}", CURVES[k].2),
                    )
                })
                .collect()
        }
    };
    for (pid, file, k, title) in panels {
        let mut series = Vec::new();
        for m in exp.methods() {
            if m.is_learned() {
                let Some(runs) = got.get(&(pid.clone(), m.name())) else {
                    continue;
                };
                let col: Vec<Vec<f64>> = runs
                    .iter()
                    .map(|r| r.col(CURVES[k].0).unwrap_or_default())
                    .collect();
                let w = window(col.iter().map(Vec::len).min().unwrap_or(0));
                series.push(Series {
                    name: m.label().into(),
                    points: windows(&col, w)
                        .iter()
                        .map(|&(a, b, mean, _)| ((a + b) as f64 / 2.0, mean))
                        .collect(),
                    err: vec![],
                    dashed: false,
                    color: m.index(),
                });
            } else if let Some((_, _, rs)) =
                results.iter().find(|(p, mm, _)| p.id == pid && *mm == m)
            {
                // Heuristics: their greedy evaluated level, drawn across the training axis.
                let f = [5, 1, 2, 3, 4][k];
                let eps: Vec<_> = rs.iter().flat_map(|r| r.episodes.iter()).collect();
                if eps.is_empty() {
                    continue;
                }
                let level = mean_ci95(eps.iter().map(|e| FIGURES[f].2(e))).0;
                let n = got
                    .values()
                    .flat_map(|r| r.iter().map(|m| m.rows.len()))
                    .max()
                    .unwrap_or(1);
                series.push(Series {
                    name: format!("{} (eval)", m.label()),
                    points: vec![(0.0, level), (n.saturating_sub(1) as f64, level)],
                    err: vec![],
                    dashed: true,
                    color: m.index(),
                });
            }
        }
        let chart = Chart {
            title,
            x_label: "training episode".into(),
            y_label: CURVES[k].2.into(),
            series,
        };
        draw(dir, &file, &chart, c)?;
    }
    Ok(())
}

/// `reliance.csv` (per episode: the mean over UAVs and heads at every point; per UAV and head
/// at K=40, d=1500; then window summaries), two figures, and `claims.md` (claim 6).
fn reliance(
    exp: Experiment,
    out: &Path,
    dir: &Path,
    seeds: u64,
    c: &mut Collected,
) -> Result<(), String> {
    const DETAIL: &str = "paper-k40-a1500";
    let mut t = Table::new(
        dir.join("reliance.csv"),
        "experiment,point,method,seed,episode_from,episode_to,uav,head,reliance,reliance_ci95",
    );
    let mut claims = String::from(
        "# rule reliance — the figures behind claim 6\n\n\
         Reliance: the fusion weight on the rule prior, averaged over UAVs, heads and slots.\n\
         first/last: mean over the first/last 10 % of training episodes.\n\n\
         | point | K | d (m) | first | last | drop |\n| --- | ---: | ---: | ---: | ---: | ---: |\n",
    );
    let mut mean_series = Vec::new();
    let mut detail_series = Vec::new();
    for (pi, point) in exp.points().iter().enumerate() {
        let runs: Vec<Metrics> = (1..=seeds)
            .filter_map(|seed| {
                Metrics::load(
                    &Job {
                        point: point.clone(),
                        method: exp.methods()[0],
                        seed,
                    },
                    out,
                )
            })
            .collect();
        if runs.is_empty() {
            continue;
        }
        // (uav label, head label, per-run curves)
        let mut groups: Vec<(String, String, Vec<Vec<f64>>)> = Vec::new();
        let heads = HEADS;
        let mean: Vec<Vec<f64>> = runs
            .iter()
            .map(|r| {
                let cols: Vec<Vec<f64>> = (0..r.uavs())
                    .flat_map(|u| heads.map(|h| format!("reliance_u{u}_{h}")))
                    .filter_map(|n| r.col(&n))
                    .collect();
                (0..r.rows.len())
                    .map(|e| cols.iter().map(|c| c[e]).sum::<f64>() / cols.len().max(1) as f64)
                    .collect()
            })
            .collect();
        groups.push(("all".into(), "all".into(), mean));
        if point.id == DETAIL {
            for u in 0..runs[0].uavs() {
                for h in heads {
                    let col = runs
                        .iter()
                        .map(|r| r.col(&format!("reliance_u{u}_{h}")).unwrap_or_default())
                        .collect();
                    groups.push((u.to_string(), h.to_string(), col));
                }
            }
        }
        for (gi, (u, h, curves)) in groups.iter().enumerate() {
            for (s, curve) in curves.iter().enumerate() {
                for (e, v) in curve.iter().enumerate() {
                    t.row(&[
                        exp.name().into(),
                        point.id.clone(),
                        "ma-head-net".into(),
                        (s + 1).to_string(),
                        e.to_string(),
                        e.to_string(),
                        u.clone(),
                        h.clone(),
                        fmt(*v),
                        String::new(),
                    ]);
                }
            }
            let w = window(curves.iter().map(Vec::len).min().unwrap_or(0));
            let win = windows(curves, w);
            for &(a, b, m, ci) in &win {
                t.row(&[
                    exp.name().into(),
                    point.id.clone(),
                    "ma-head-net".into(),
                    "all".into(),
                    a.to_string(),
                    b.to_string(),
                    u.clone(),
                    h.clone(),
                    fmt(m),
                    fmt(ci),
                ]);
            }
            let pts: Vec<(f64, f64)> = win
                .iter()
                .map(|&(a, b, m, _)| ((a + b) as f64 / 2.0, m))
                .collect();
            if gi == 0 {
                let n = curves[0].len();
                let tail = (n / 10).max(1);
                let first = mean_ci95(curves.iter().flat_map(|c| c[..tail].iter().copied())).0;
                let last = mean_ci95(curves.iter().flat_map(|c| c[n - tail..].iter().copied())).0;
                let s = point.scenario(None)?;
                let _ = writeln!(
                    claims,
                    "| {} | {} | {} | {first:.3} | {last:.3} | {:.3} |",
                    point.id,
                    s.num_gts,
                    s.area_m,
                    first - last
                );
                mean_series.push(Series {
                    name: point.id.clone(),
                    points: pts,
                    err: vec![],
                    dashed: false,
                    color: pi,
                });
            } else {
                detail_series.push(Series {
                    name: format!("UAV {u}, {h} head"),
                    points: pts,
                    err: vec![],
                    dashed: u != "0",
                    color: gi - 1,
                });
            }
        }
    }
    t.write(c)?;
    let path = dir.join("claims.md");
    std::fs::write(&path, &claims).map_err(|e| format!("{}: {e}", path.display()))?;
    c.files.push(path);
    draw(
        dir,
        "mean_per_scenario.png",
        &Chart {
            title: "MA-HEAD-Net rule reliance during training".into(),
            x_label: "training episode".into(),
            y_label: "rule reliance (mean over UAVs and heads)".into(),
            series: mean_series,
        },
        c,
    )?;
    draw(
        dir,
        &format!("per_uav_head_{DETAIL}.png"),
        &Chart {
            title: format!("Rule reliance per UAV and head, {DETAIL}"),
            x_label: "training episode".into(),
            y_label: "rule reliance".into(),
            series: detail_series,
        },
        c,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episodes_to_90_finds_the_first_window_at_the_goal() {
        // 0 for 10 episodes, then a step to 10: the goal is 9, first reached when the window
        // of 2 holds the step fully (episode index 12 = 2 episodes past the step).
        let mut c = vec![0.0; 10];
        c.extend(vec![10.0; 90]);
        assert_eq!(episodes_to_90(&c, 2), Some(12));
        // No improvement: reached at once.
        assert_eq!(episodes_to_90(&[5.0, 4.0, 3.0], 1), Some(1));
    }

    #[test]
    fn windows_pool_runs() {
        let w = windows(&[vec![1.0, 3.0, 5.0], vec![3.0, 5.0, 7.0]], 2);
        assert_eq!(w.len(), 2);
        assert_eq!((w[0].0, w[0].1, w[0].2), (0, 1, 3.0));
        assert_eq!((w[1].0, w[1].1, w[1].2), (2, 2, 6.0));
    }
}
