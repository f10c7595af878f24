//! The training-curve figures: `curves.csv` with the convergence claims and charts, and the
//! rule reliance with claim 6 (per-episode rows, window summaries, first/last levels).

use super::define::{Experiment, MethodId};
use super::figures::REFERENCE;
use super::intervals::{Estimate, REPS};
use super::job::{episodes, FIGURES};
use super::load::{Curves, Metrics, Results, CURVES};
use super::rliable::{bootstrap_ci, mean, Resample};
use super::stats::{episodes_to_90, window, windows};
use super::table::{Align, Cell, Doc, Output, Section, Table};
use crate::error::Result;
use crate::plot::{Chart, Series};
use crate::train::HEADS;
use host_sim::run::mean_ci95;

/// Per-episode rows of each run, then the window summaries (`seed` = `all`), of `curves`
/// (one entry per run) into `t`, whose first columns are experiment, point, method, seed,
/// episode_from, episode_to; `extra` cells follow the first six; each curve gives a value and
/// an (empty per-episode) interval.
fn curve_rows(
    t: &mut Table,
    lead: &[Cell],
    extra: &[Cell],
    runs: &[Vec<Vec<f64>>],
    w: usize,
) -> Vec<Vec<(usize, usize, f64, f64)>> {
    let n_runs = runs.first().map_or(0, Vec::len);
    for s in 0..n_runs {
        for e in 0..runs[0][s].len() {
            let mut r = lead.to_vec();
            r.push(Cell::Int(s as u64 + 1));
            r.push(Cell::Int(e as u64));
            r.push(Cell::Int(e as u64));
            r.extend_from_slice(extra);
            for col in runs {
                r.push(Cell::Num(col[s].get(e).copied().unwrap_or(f64::NAN)));
                r.push(Cell::Missing);
            }
            t.push(r);
        }
    }
    let per_col: Vec<_> = runs.iter().map(|c| windows(c, w)).collect();
    for k in 0..per_col.first().map_or(0, Vec::len) {
        let (a, b, _, _) = per_col[0][k];
        let mut r = lead.to_vec();
        r.push(Cell::text("all"));
        r.push(Cell::Int(a as u64));
        r.push(Cell::Int(b as u64));
        r.extend_from_slice(extra);
        for pc in &per_col {
            r.push(Cell::Num(pc[k].2));
            r.push(Cell::Num(pc[k].3));
        }
        t.push(r);
    }
    per_col
}

/// mean(a) − mean(b) of two methods' per-seed values with its percentile bootstrap 95 %
/// interval (each method's seeds resampled); `None` when either has none.
fn seed_gap(a: &[f64], b: &[f64], seed: u64) -> Option<Estimate> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let runs = |v: &[f64]| -> Vec<Vec<f64>> { v.iter().map(|&x| vec![x]).collect() };
    let (ra, rb) = (runs(a), runs(b));
    let (lo, hi) = bootstrap_ci(&[&ra, &rb], Resample::Runs, REPS, seed, |d| {
        mean(&d[0]) - mean(&d[1])
    });
    Some((mean(a) - mean(b), lo, hi))
}

/// Per seed of `runs` (one curve each, empty ones skipped): the mean of episodes 0–9 and of the
/// last 10 % of episodes (the first-10 and final levels of the claims).
fn levels(runs: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    runs.iter()
        .filter(|r| !r.is_empty())
        .map(|r| {
            let tail = (r.len() / 10).max(1);
            (
                mean_ci95(r.iter().take(10).copied()).0,
                mean_ci95(r[r.len() - tail..].iter().copied()).0,
            )
        })
        .unzip()
}

/// mean(a) − 0 of per-seed values with its percentile bootstrap 95 % interval over the seeds
/// (the one-sample case of [`seed_gap`]).
fn seed_level(a: &[f64], seed: u64) -> Option<Estimate> {
    seed_gap(a, &[0.0], seed)
}

/// Per learned method: each AoI/PSR curve's per-seed first-10 and final levels.
type PerMethodLevels = Vec<(MethodId, Vec<(Vec<f64>, Vec<f64>)>)>;

/// The AoI/PSR convergence's `claims.md` (claim 4): per point and learned method each curve's
/// first-10 and final level, MA-HEAD-Net's gaps to each other method, and each method's
/// change.
fn aoi_psr_claims(points: &[(String, PerMethodLevels)]) -> Output {
    let curves = &CURVES[1..];
    let mut cols = vec![
        ("point", Align::Left),
        ("method", Align::Left),
        ("seeds", Align::Right),
    ];
    let names: Vec<String> = curves
        .iter()
        .flat_map(|c| [format!("{}: first 10", c.2), format!("{}: final", c.2)])
        .collect();
    cols.extend(names.iter().map(|n| (n.as_str(), Align::Right)));
    let mut levels_t = Table::new(&cols);
    let gap_names: Vec<String> = curves[..2]
        .iter()
        .flat_map(|c| {
            [
                format!("{}: first 10, MA-HEAD-Net − method", c.2),
                format!("{}: final, MA-HEAD-Net − method", c.2),
            ]
        })
        .collect();
    let mut gcols = vec![("point", Align::Left), ("method", Align::Left)];
    gcols.extend(gap_names.iter().map(|n| (n.as_str(), Align::Right)));
    let mut gaps = Table::new(&gcols);
    let change_names: Vec<String> = curves
        .iter()
        .map(|c| format!("{}: final − first 10", c.2))
        .collect();
    let mut ccols = vec![("point", Align::Left), ("method", Align::Left)];
    ccols.extend(change_names.iter().map(|n| (n.as_str(), Align::Right)));
    let mut change = Table::new(&ccols);
    let digits = |k: usize| if k < 2 { 1 } else { 3 };
    for (point, per_method) in points {
        let reference = per_method.iter().find(|(m, _)| *m == REFERENCE);
        for (m, per_curve) in per_method {
            let seeds = per_curve.first().map_or(0, |(f, _)| f.len());
            let mut row = vec![
                Cell::text(point),
                Cell::text(m.label()),
                Cell::Int(seeds as u64),
            ];
            for (k, (first, fin)) in per_curve.iter().enumerate() {
                row.push(Cell::Fixed(mean(first), digits(k)));
                row.push(Cell::Fixed(mean(fin), digits(k)));
            }
            levels_t.push(row);
            let mut row = vec![Cell::text(point), Cell::text(m.label())];
            for (k, (first, fin)) in per_curve.iter().enumerate() {
                let d: Vec<f64> = fin.iter().zip(first).map(|(b, a)| b - a).collect();
                let seed = (k as u64) << 40 ^ 1 << 32 ^ m.index() as u64;
                row.push(match seed_level(&d, seed) {
                    Some((v, lo, hi)) => Cell::Interval(v, lo, hi, digits(k)),
                    None => Cell::Missing,
                });
            }
            change.push(row);
            let Some((_, r)) = reference.filter(|_| *m != REFERENCE) else {
                continue;
            };
            let mut row = vec![Cell::text(point), Cell::text(m.label())];
            for (k, ((rf, rl), (f, l))) in r.iter().zip(per_curve).take(2).enumerate() {
                for (j, (a, b)) in [(rf, f), (rl, l)].into_iter().enumerate() {
                    let seed = ((2 * k + j) as u64) << 40 ^ m.index() as u64;
                    row.push(match seed_gap(a, b, seed) {
                        Some((v, lo, hi)) => Cell::Interval(v, lo, hi, 1),
                        None => Cell::Missing,
                    });
                }
            }
            gaps.push(row);
        }
    }
    Output::markdown(
        "claims.md",
        Doc {
            title: "AoI/PSR convergence — the figures behind the paper's claim 4".into(),
            sections: vec![
                Section {
                    heading: None,
                    text: Some(
                        "The training episodes' own LP/SP AoI and PSR (the policy as it samples), per seed, then\n\
                         the mean of the seeds. first 10: mean of episodes 0–9; final: mean of the last 10 % of\n\
                         episodes."
                            .into(),
                    ),
                    table: levels_t,
                },
                Section {
                    heading: Some("MA-HEAD-Net against each other learned method".into()),
                    text: Some(
                        "The difference of the seeds' means (negative = MA-HEAD-Net's AoI lower) and its\n\
                         percentile bootstrap 95 % interval, each method's seeds resampled."
                            .into(),
                    ),
                    table: gaps,
                },
                Section {
                    heading: Some("Each method's change during training".into()),
                    text: Some(
                        "final − first 10, the mean over seeds and its percentile bootstrap 95 % interval over\n\
                         the seeds (negative = AoI lowered; positive = PSR raised)."
                            .into(),
                    ),
                    table: change,
                },
            ],
        },
    )
}

/// `curves.csv` and one chart per curve figure (reward convergence: the return at each point;
/// AoI/PSR convergence: LP/SP AoI and PSR at its point). Heuristics appear as dashed levels of
/// their evaluated figure. Also `claims.md` for the reward convergence.
pub fn training_curves(exp: Experiment, results: &Results, got: &Curves) -> Vec<Output> {
    let mut header = String::from("experiment,point,method,seed,episode_from,episode_to");
    for (_, name, _, _) in CURVES {
        header.push_str(&format!(",{name},{name}_ci95"));
    }
    let mut t = Table::with_header(&header);
    let mut claims = Table::new(&[
        ("point", Align::Left),
        ("method", Align::Left),
        ("seeds", Align::Right),
        ("first 10", Align::Right),
        ("final", Align::Right),
        ("to 90 % (episodes, per seed)", Align::Right),
    ]);
    let mut gaps = Table::new(&[
        ("point", Align::Left),
        ("method", Align::Left),
        ("first 10: MA-HEAD-Net − method", Align::Right),
        ("final: MA-HEAD-Net − method", Align::Right),
        ("to 90 %: MA-HEAD-Net − method", Align::Right),
    ]);
    let mut aoi_psr = Vec::new();
    for point in exp.points() {
        // Per method of this point: the per-seed first-10, final and to-90 % values.
        let mut per_seed: Vec<(MethodId, [Vec<f64>; 3])> = Vec::new();
        let mut per_method: PerMethodLevels = Vec::new();
        for m in exp.methods().into_iter().filter(|m| m.is_learned()) {
            let Some(runs) = got.get(&(point.id.clone(), m.name())) else {
                continue;
            };
            let cols: Vec<Vec<Vec<f64>>> = CURVES
                .iter()
                .map(|(col, _, _, _)| {
                    runs.iter()
                        .map(|r| r.col(col).unwrap_or_default())
                        .collect()
                })
                .collect();
            let w = window(cols[0].iter().map(Vec::len).min().unwrap_or(0));
            let lead = [
                Cell::text(exp.name()),
                Cell::text(&point.id),
                Cell::text(m.name()),
            ];
            curve_rows(&mut t, &lead, &[], &cols, w);
            if exp == Experiment::AoiPsrConvergence {
                per_method.push((m, cols[1..].iter().map(|c| levels(c)).collect()));
            }
            if exp == Experiment::RewardConvergence {
                // Per seed, then the mean over the seeds (the episodes to 90 % listed).
                let (first, fin) = levels(&cols[0]);
                let to90: Vec<String> = cols[0]
                    .iter()
                    .filter(|r| !r.is_empty())
                    .map(|ret| {
                        episodes_to_90(ret, w).map_or_else(|| "–".to_string(), |e| e.to_string())
                    })
                    .collect();
                if !first.is_empty() {
                    let to90_n: Vec<f64> = to90.iter().filter_map(|e| e.parse().ok()).collect();
                    claims.push(vec![
                        Cell::text(&point.id),
                        Cell::text(m.label()),
                        Cell::Int(first.len() as u64),
                        Cell::Fixed(mean_ci95(first.iter().copied()).0, 0),
                        Cell::Fixed(mean_ci95(fin.iter().copied()).0, 0),
                        Cell::text(to90.join(" / ")),
                    ]);
                    per_seed.push((m, [first, fin, to90_n]));
                }
            }
        }
        if !per_method.is_empty() {
            aoi_psr.push((point.id.clone(), per_method));
        }
        let Some((_, reference)) = per_seed.iter().find(|(m, _)| *m == REFERENCE) else {
            continue;
        };
        for (m, values) in per_seed.iter().filter(|(m, _)| *m != REFERENCE) {
            let mut row = vec![Cell::text(&point.id), Cell::text(m.label())];
            for k in 0..3 {
                let seed = (k as u64) << 40 ^ m.index() as u64;
                row.push(match seed_gap(&reference[k], &values[k], seed) {
                    Some((d, lo, hi)) => Cell::Interval(d, lo, hi, 0),
                    None => Cell::Missing,
                });
            }
            gaps.push(row);
        }
    }
    let mut out = vec![Output::csv("curves.csv", t)];
    if exp == Experiment::AoiPsrConvergence {
        out.push(aoi_psr_claims(&aoi_psr));
    }
    if exp == Experiment::RewardConvergence {
        out.push(Output::markdown(
            "claims.md",
            Doc {
                title: "reward convergence — the figures behind the paper's claims 1–3".into(),
                sections: vec![
                    Section {
                        heading: None,
                        text: Some(
                            "first 10: mean training return of episodes 0–9; final: mean of the last 10 % of\n\
                             episodes; to 90 %: first episode whose trailing moving average (window = 1 % of the run)\n\
                             reaches start + 0.9 (final − start)."
                                .into(),
                        ),
                        table: claims,
                    },
                    Section {
                        heading: Some("MA-HEAD-Net against each other learned method".into()),
                        text: Some(
                            "The difference of the seeds' means (returns: positive = MA-HEAD-Net higher; episodes\n\
                             to 90 %: negative = MA-HEAD-Net sooner) and its percentile bootstrap 95 % interval,\n\
                             each method's seeds resampled."
                                .into(),
                        ),
                        table: gaps,
                    },
                ],
            },
        ));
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
    // Heuristic levels span the longest training run.
    let longest = got
        .values()
        .flat_map(|r| r.iter().map(Metrics::len))
        .max()
        .unwrap_or(1);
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
                let eps = episodes(rs);
                if eps.is_empty() {
                    continue;
                }
                let level = mean_ci95(eps.iter().map(|e| FIGURES[CURVES[k].3].2(e))).0;
                series.push(Series {
                    name: format!("{} (eval)", m.label()),
                    points: vec![(0.0, level), (longest.saturating_sub(1) as f64, level)],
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
            x_categories: vec![],
            series,
            log_y: false,
            log_x: false,
        };
        out.push(Output::png(file, chart));
    }
    out
}

/// The drop at `b` minus the drop at `a` for every pair of points that differ in one of K and
/// d, `b` the larger.
fn drop_gaps(drops: &[(String, usize, f64, Vec<f64>)]) -> Table {
    let mut t = Table::new(&[
        ("from", Align::Left),
        ("to", Align::Left),
        ("larger", Align::Left),
        ("drop(to) − drop(from)", Align::Right),
    ]);
    for (i, (a, ka, da, xa)) in drops.iter().enumerate() {
        for (j, (b, kb, db, xb)) in drops.iter().enumerate() {
            let what = if ka == kb && db > da {
                "d"
            } else if da == db && kb > ka {
                "K"
            } else {
                continue;
            };
            let seed = (i as u64) << 20 ^ j as u64;
            t.push(vec![
                Cell::text(a),
                Cell::text(b),
                Cell::text(what),
                match seed_gap(xb, xa, seed) {
                    Some((v, lo, hi)) => Cell::Interval(v, lo, hi, 3),
                    None => Cell::Missing,
                },
            ]);
        }
    }
    t
}

/// `reliance.csv` (per episode: the mean over UAVs and heads at every point; per UAV and head
/// at the experiment's detail point; then window summaries), two charts, and `claims.md`
/// (claim 6).
pub fn reliance(exp: Experiment, got: &Curves) -> Result<Vec<Output>> {
    let detail = exp.detail_point().unwrap_or_default();
    let method = exp.methods()[0];
    let mut t = Table::with_header(
        "experiment,point,method,seed,episode_from,episode_to,uav,head,reliance,reliance_ci95",
    );
    let mut claims = Table::new(&[
        ("point", Align::Left),
        ("K", Align::Right),
        ("d (m)", Align::Right),
        ("seeds", Align::Right),
        ("first", Align::Right),
        ("last", Align::Right),
        ("drop", Align::Right),
        ("drop [95 % over seeds]", Align::Right),
    ]);
    // Per point: (id, K, d, the per-seed drops), for the comparisons between points.
    let mut drops: Vec<(String, usize, f64, Vec<f64>)> = Vec::new();
    let mut mean_series = Vec::new();
    let mut detail_series = Vec::new();
    let detail_runs = got
        .get(&(detail.to_string(), method.name()))
        .map_or(0, Vec::len);
    for (pi, point) in exp.points().iter().enumerate() {
        let Some(runs) = got.get(&(point.id.clone(), method.name())) else {
            continue;
        };
        // (uav label, head label, per-run curves)
        let mut groups: Vec<(String, String, Vec<Vec<f64>>)> = Vec::new();
        let over_uavs: Vec<Vec<f64>> = runs
            .iter()
            .map(|r| {
                let cols: Vec<Vec<f64>> = (0..r.uavs())
                    .flat_map(|u| HEADS.map(|h| format!("reliance_u{u}_{h}")))
                    .filter_map(|n| r.col(&n))
                    .collect();
                (0..r.len())
                    .map(|e| cols.iter().map(|c| c[e]).sum::<f64>() / cols.len().max(1) as f64)
                    .collect()
            })
            .collect();
        groups.push(("all".into(), "all".into(), over_uavs));
        if point.id == detail {
            for u in 0..runs[0].uavs() {
                for h in HEADS {
                    let col = runs
                        .iter()
                        .map(|r| r.col(&format!("reliance_u{u}_{h}")).unwrap_or_default())
                        .collect();
                    groups.push((u.to_string(), h.to_string(), col));
                }
            }
        }
        for (gi, (u, h, curves)) in groups.iter().enumerate() {
            let w = window(curves.iter().map(Vec::len).min().unwrap_or(0));
            let lead = [
                Cell::text(exp.name()),
                Cell::text(&point.id),
                Cell::text(method.name()),
            ];
            let win = curve_rows(
                &mut t,
                &lead,
                &[Cell::text(u), Cell::text(h)],
                std::slice::from_ref(curves),
                w,
            )
            .remove(0);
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
                let per_seed: Vec<f64> = curves
                    .iter()
                    .map(|c| mean(&c[..tail]) - mean(&c[n - tail..]))
                    .collect();
                claims.push(vec![
                    Cell::text(&point.id),
                    Cell::Int(s.num_gts as u64),
                    Cell::Num(s.area_m),
                    Cell::Int(curves.len() as u64),
                    Cell::Fixed(first, 3),
                    Cell::Fixed(last, 3),
                    Cell::Fixed(first - last, 3),
                    match seed_level(&per_seed, pi as u64) {
                        Some((v, lo, hi)) => Cell::Interval(v, lo, hi, 3),
                        None => Cell::Missing,
                    },
                ]);
                drops.push((point.id.clone(), s.num_gts, s.area_m, per_seed));
                mean_series.push(Series {
                    name: match curves.len() {
                        1 => format!("{} (1 seed)", point.id),
                        n => format!("{} (mean of {n} seeds)", point.id),
                    },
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
    Ok(vec![
        Output::csv("reliance.csv", t),
        Output::markdown(
            "claims.md",
            Doc {
                title: "rule reliance — the figures behind claim 6".into(),
                sections: vec![
                    Section {
                        heading: None,
                        text: Some(
                            "Reliance: the fusion weight on the rule prior, averaged over UAVs, heads and slots.\n\
                             first/last: mean over the first/last 10 % of training episodes (and over the seeds);\n\
                             drop = first − last, with its percentile bootstrap 95 % interval over the seeds."
                                .into(),
                        ),
                        table: claims,
                    },
                    Section {
                        heading: Some("Larger and denser".into()),
                        text: Some(
                            "The drop at the larger (same K) or denser (same d) point minus the drop at the other,\n\
                             the difference of the seeds' means and its percentile bootstrap 95 % interval (each\n\
                             point's seeds resampled); positive = reliance falls more there."
                                .into(),
                        ),
                        table: drop_gaps(&drops),
                    },
                ],
            },
        ),
        Output::png(
            "mean_per_scenario.png",
            Chart {
                title: "MA-HEAD-Net rule reliance during training".into(),
                x_label: "training episode".into(),
                y_label: "rule reliance (mean over UAVs and heads)".into(),
                x_categories: vec![],
                series: mean_series,
                log_y: false,
                log_x: false,
            },
        ),
        Output::png(
            format!("per_uav_head_{detail}.png"),
            Chart {
                title: match detail_runs {
                    1 => format!("Rule reliance per UAV and head, {detail} (1 seed)"),
                    n => format!("Rule reliance per UAV and head, {detail} (mean of {n} seeds)"),
                },
                x_label: "training episode".into(),
                y_label: "rule reliance".into(),
                x_categories: vec![],
                series: detail_series,
                log_y: false,
                log_x: false,
            },
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seeds {1, 3} against {0, 0}: the difference of means is 2; a replicate draws the first
    /// method's two seeds as (1, 1), (1, 3), (3, 1) or (3, 3), means 1, 2, 2, 3, so the 2.5 %
    /// and 97.5 % percentiles are 1 and 3.
    #[test]
    fn the_seed_gap_by_hand() {
        assert_eq!(seed_gap(&[1.0, 3.0], &[0.0, 0.0], 5), Some((2.0, 1.0, 3.0)));
        assert_eq!(seed_gap(&[], &[1.0], 5), None);
    }

    /// Episodes 1, 2, …, 20: the first 10 average 5.5, the last 10 % (2 episodes) 19.5; an
    /// empty run is no seed.
    #[test]
    fn levels_by_hand() {
        let run: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(levels(&[run, vec![]]), (vec![5.5], vec![19.5]));
        // Two seeds whose drops are 1 and 3: a change of 2 with the interval [1, 3] (as the
        // seed gap's hand case, against a level of 0).
        assert_eq!(seed_level(&[1.0, 3.0], 5), Some((2.0, 1.0, 3.0)));
    }

    /// Drops 0.2 (K=20, d=1000), 0.3 (K=20, d=1500), 0.5 (K=40, d=1000), each over two
    /// identical seeds: the larger area gains 0.1, the denser scenario 0.3, and the two
    /// points that differ in both K and d are not compared.
    #[test]
    fn drop_gaps_compare_one_dimension_at_a_time() {
        let p = |id: &str, k, d, x| (id.to_string(), k, d, vec![x, x]);
        let t = drop_gaps(&[
            p("a", 20, 1000.0, 0.2),
            p("b", 20, 1500.0, 0.3),
            p("c", 40, 1000.0, 0.5),
        ]);
        let md = t.to_markdown();
        let rows: Vec<&str> = md.lines().skip(2).collect();
        assert_eq!(
            rows,
            [
                "| a | b | d | 0.100 [0.100, 0.100] |",
                "| a | c | K | 0.300 [0.300, 0.300] |"
            ],
            "{md}"
        );
    }

    /// MA-HEAD-Net's LP AoI falls from 10 to 5 s in both seeds, MAPPO's stays at 40 s: the
    /// gap at the start is −30, at the end −35, MA-HEAD-Net's change −5, MAPPO's 0.
    #[test]
    fn aoi_psr_claims_by_hand() {
        let flat = |v: f64| vec![vec![v; 20], vec![v; 20]];
        let falling: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..20).map(|e| if e < 10 { 10.0 } else { 5.0 }).collect())
            .collect();
        let lv = |runs: &[Vec<f64>]| levels(runs);
        let mhn = vec![lv(&falling), lv(&flat(3.0)), lv(&flat(0.5)), lv(&flat(0.6))];
        let mappo = vec![
            lv(&flat(40.0)),
            lv(&flat(3.0)),
            lv(&flat(0.5)),
            lv(&flat(0.6)),
        ];
        let out = aoi_psr_claims(&[(
            "p".into(),
            vec![
                (REFERENCE, mhn),
                (MethodId::Learned(onboard::blob::Method::Mappo), mappo),
            ],
        )]);
        let super::super::table::Content::Markdown(doc) = out.content else {
            panic!("markdown");
        };
        let md = doc.to_markdown();
        assert!(
            md.contains(
                "| p | MA-HEAD-Net | 2 | 10.0 | 5.0 | 3.0 | 3.0 | 0.500 | 0.500 | 0.600 | 0.600 |"
            ),
            "{md}"
        );
        assert!(
            md.contains("| p | MAPPO | -30.0 [-30.0, -30.0] | -35.0 [-35.0, -35.0] | 0.0 [0.0, 0.0] | 0.0 [0.0, 0.0] |"),
            "{md}"
        );
        assert!(
            md.contains("| p | MA-HEAD-Net | -5.0 [-5.0, -5.0] | 0.0 [0.0, 0.0] | 0.000 [0.000, 0.000] | 0.000 [0.000, 0.000] |"),
            "{md}"
        );
        assert!(md.contains("| p | MAPPO | 0.0 [0.0, 0.0] |"), "{md}");
        assert!(!md.contains("\n "), "no line starts indented: {md}");
    }
}
