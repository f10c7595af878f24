//! The training-curve figures: `curves.csv` with the convergence claims (claims 1 and 4) and
//! charts: per-episode rows, window summaries, first/last levels. The rule reliance
//! (claim 6) is in [`super::reliance`].

use super::define::{Experiment, MethodId};
use super::figures::REFERENCE;
use super::job_result::{episodes, FIGURES};
use super::load::{Curves, Metrics, Results, CURVES};
use super::rliable::{mean, seed_gap, seed_level};
use super::stats::{episodes_to_90, window, windows};
use super::table::{Align, Cell, Doc, Output, Section, Table};
use crate::plot::{Chart, Series};
use host_sim::run::mean_ci95;

/// Per-episode rows of each run, then the window summaries (`seed` = `all`), of `curves`
/// (one entry per run) into `t`, whose first columns are experiment, point, method, seed,
/// episode_from, episode_to; `extra` cells follow the first six; each curve gives a value and
/// an (empty per-episode) interval.
pub(super) fn curve_rows(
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
                row.push(match seed_level(&d) {
                    Some(e) => Cell::estimate(e, digits(k)),
                    None => Cell::Missing,
                });
            }
            change.push(row);
            let Some((_, r)) = reference.filter(|_| *m != REFERENCE) else {
                continue;
            };
            let mut row = vec![Cell::text(point), Cell::text(m.label())];
            for ((rf, rl), (f, l)) in r.iter().zip(per_curve).take(2) {
                for (a, b) in [(rf, f), (rl, l)] {
                    row.push(match seed_gap(a, b) {
                        Some(e) => Cell::estimate(e, 1),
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
                         Welch t 95 % interval over the seeds."
                            .into(),
                    ),
                    table: gaps,
                },
                Section {
                    heading: Some("Each method's change during training".into()),
                    text: Some(
                        "final − first 10, the mean over seeds and its Student t 95 % interval over\n\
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
                row.push(match seed_gap(&reference[k], &values[k]) {
                    Some(e) => Cell::estimate(e, 0),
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
                             to 90 %: negative = MA-HEAD-Net sooner) and its Welch t 95 % interval over\n\
                             the seeds."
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Episodes 1, 2, …, 20: the first 10 average 5.5, the last 10 % (2 episodes) 19.5; an
    /// empty run is no seed.
    #[test]
    fn levels_by_hand() {
        let run: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(levels(&[run, vec![]]), (vec![5.5], vec![19.5]));
        // Two seeds whose drops are 1 and 3: a change of 2, standard error 1, t(1 df) =
        // 12.706: [−10.706, 14.706].
        let (v, lo, hi) = seed_level(&[1.0, 3.0]).unwrap();
        assert!(
            (v - 2.0).abs() < 1e-12 && (lo + 10.706).abs() < 1e-9 && (hi - 14.706).abs() < 1e-9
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
