//! The rule reliance figures (paper Fig. 6; claim 6): `reliance.csv` per episode and window,
//! its charts, and the claim's table of reliance drops.

use super::curves::curve_rows;
use super::define::Experiment;
use super::load::Curves;
use super::rliable::{mean, seed_gap, seed_level};
use super::stats::window;
use super::table::{Align, Cell, Doc, Output, Section, Table};
use crate::error::Result;
use crate::plot::{Chart, Series};
use crate::train::HEADS;
use host_sim::run::mean_ci95;

/// The drop at `b` minus the drop at `a` for every pair of points that differ in one of K and
/// d, `b` the larger.
fn drop_gaps(drops: &[(String, usize, f64, Vec<f64>)]) -> Table {
    let mut t = Table::new(&[
        ("from", Align::Left),
        ("to", Align::Left),
        ("larger", Align::Left),
        ("drop(to) − drop(from)", Align::Right),
    ]);
    for (a, ka, da, xa) in drops {
        for (b, kb, db, xb) in drops {
            let what = if ka == kb && db > da {
                "d"
            } else if da == db && kb > ka {
                "K"
            } else {
                continue;
            };
            t.push(vec![
                Cell::text(a),
                Cell::text(b),
                Cell::text(what),
                match seed_gap(xb, xa) {
                    Some(e) => Cell::estimate(e, 3),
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
                    match seed_level(&per_seed) {
                        Some(e) => Cell::estimate(e, 3),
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
                             drop = first − last, with its Student t 95 % interval over the seeds."
                                .into(),
                        ),
                        table: claims,
                    },
                    Section {
                        heading: Some("Larger and denser".into()),
                        text: Some(
                            "The drop at the larger (same K) or denser (same d) point minus the drop at the other,\n\
                             the difference of the seeds' means and its Welch t 95 % interval over the\n\
                             seeds; positive = reliance falls more there."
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
}
