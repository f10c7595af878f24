//! The final figures of SPEC §7 as data: the results table, the headline table and the sweep
//! charts (the training curves and the rule reliance are in `curves`). Built from loaded results ([`super::load`]); rendered by
//! [`super::table`].

use super::define::{Experiment, MethodId, Point};
use super::job::{episodes, EvalEpisode, Figure, COLLISIONS, FIGURES};
use super::load::Results;
use super::table::{Align, Cell, Doc, Output, Section, Table};
use crate::plot::{Chart, Series};
use host_sim::run::mean_ci95;

/// The evaluation figures of `exp`: the paper's six, and for the robustness experiments the
/// collisions too.
fn all_figures(exp: Experiment) -> Vec<Figure> {
    let mut v = FIGURES.to_vec();
    if exp.is_robustness() {
        v.push(COLLISIONS);
    }
    v
}

/// The figures of the tables and charts: all but the return.
fn headline_figures(exp: Experiment) -> Vec<Figure> {
    all_figures(exp)
        .into_iter()
        .filter(|f| f.0 != "return")
        .collect()
}

const RESULT_HEADER: &str = "experiment,point,x,method,seed,episodes,objective,objective_ci95,\
aoi_lp_s,aoi_lp_s_ci95,aoi_sp_s,aoi_sp_s_ci95,psr_lp,psr_lp_ci95,psr_sp,psr_sp_ci95,return,return_ci95";

/// `results.csv`: one row per method × point × seed (interval over its evaluation episodes),
/// then one summary row per method × point (`seed` = `all`, every episode of every seed).
pub fn results_table(exp: Experiment, results: &Results) -> Table {
    let mut header = RESULT_HEADER.to_string();
    if exp.is_robustness() {
        header.push_str(",collisions,collisions_ci95");
    }
    let mut t = Table::with_header(&header);
    let figures = all_figures(exp);
    let (_, x) = exp.x_axis();
    let row = |point: &Point, m: MethodId, seed: Cell, eps: Vec<&EvalEpisode>| {
        let mut r = vec![
            Cell::text(exp.name()),
            Cell::text(&point.id),
            Cell::Num(x(point)),
            Cell::text(m.name()),
            seed,
            Cell::Int(eps.len() as u64),
        ];
        for (_, _, f) in &figures {
            let (mean, h) = mean_ci95(eps.iter().map(|e| f(e)));
            r.push(Cell::Num(mean));
            r.push(Cell::Num(h));
        }
        r
    };
    for (point, m, rs) in results {
        for r in rs {
            t.push(row(
                point,
                *m,
                Cell::Int(r.seed),
                r.episodes.iter().collect(),
            ));
        }
    }
    for (point, m, rs) in results {
        if !rs.is_empty() {
            t.push(row(point, *m, Cell::text("all"), episodes(rs)));
        }
    }
    t
}

/// `table.md`: per point, every method's five headline figures (mean ± 95 %).
pub fn summary(exp: Experiment, results: &Results) -> Doc {
    let mut sections: Vec<Section> = Vec::new();
    let figures = headline_figures(exp);
    for (point, m, rs) in results {
        if sections.last().and_then(|s| s.heading.as_deref()) != Some(point.id.as_str()) {
            let mut cols = vec![("method", Align::Left), ("seeds", Align::Right)];
            cols.extend(figures.iter().map(|(_, label, _)| (*label, Align::Right)));
            sections.push(Section {
                heading: Some(point.id.clone()),
                text: None,
                table: Table::new(&cols),
            });
        }
        let eps = episodes(rs);
        let mut row = vec![Cell::text(m.label()), Cell::Int(rs.len() as u64)];
        for (k, (_, _, f)) in figures.iter().enumerate() {
            let (mean, h) = mean_ci95(eps.iter().map(|e| f(e)));
            let p = if k == 3 || k == 4 { 3 } else { 2 };
            row.push(if eps.is_empty() {
                Cell::Missing
            } else {
                Cell::MeanCi(mean, h, p)
            });
        }
        if let Some(s) = sections.last_mut() {
            s.table.push(row);
        }
    }
    Doc {
        title: format!(
            "{} — greedy evaluation on held-out seeds (mean ± 95 % interval)",
            exp.name()
        ),
        sections,
    }
}

/// One chart per figure: every method's mean ± 95 % against the swept value.
pub fn sweep_charts(exp: Experiment, results: &Results) -> Vec<Output> {
    let (x_label, x) = exp.x_axis();
    // Methods sit side by side around each swept value, so their error bars do not overlap.
    let xs: Vec<f64> = exp.points().iter().map(x).collect();
    let span = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - xs.iter().cloned().fold(f64::INFINITY, f64::min);
    let n_m = exp.methods().len() as f64;
    let dodge = |m: MethodId| (m.index() as f64 - (n_m - 1.0) / 2.0) * 0.006 * span;
    let mut out = Vec::new();
    for (col, label, f) in &headline_figures(exp) {
        let mut series = Vec::new();
        for m in exp.methods() {
            let mut pts = Vec::new();
            let mut err = Vec::new();
            for (point, _, rs) in results.iter().filter(|r| r.1 == m) {
                let eps = episodes(rs);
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
            title: format!("{label} vs {x_label}{}", seeds_note(results)),
            x_label: x_label.into(),
            y_label: (*label).into(),
            x_categories: exp.x_categories(),
            series,
            // Objective and AoI span decades where a method breaks down (d = 500); ratios
            // stay linear.
            log_y: !col.starts_with("psr"),
        };
        out.push(Output::png(format!("{col}.png"), chart));
    }
    out
}

/// How many seeds the points of a chart hold (the most any method has there): " (1 seed)",
/// " (3 seeds)", or " (seeds per point: 1, 3, 3, 1)".
fn seeds_note(results: &Results) -> String {
    let mut per_point: Vec<(&str, usize)> = Vec::new();
    for (point, _, rs) in results {
        match per_point.iter_mut().find(|(id, _)| *id == point.id) {
            Some((_, n)) => *n = (*n).max(rs.len()),
            None => per_point.push((point.id.as_str(), rs.len())),
        }
    }
    let ns: Vec<usize> = per_point.iter().map(|&(_, n)| n).collect();
    match ns.as_slice() {
        [] => String::new(),
        [n, rest @ ..] if rest.iter().all(|m| m == n) => {
            format!(" ({n} seed{})", if *n == 1 { "" } else { "s" })
        }
        _ => format!(
            " (seeds per point: {})",
            ns.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}
