//! The final figures of SPEC §7 as data: the results table, the interval statistics, the
//! headline table, the sweep charts and the performance profiles (the training curves and the
//! rule reliance are in `curves`). Built from loaded results ([`super::load`]); rendered by
//! [`super::table`].
//!
//! The statistics (issue 39, [`super::seed_intervals`]: every interval treats the seed as the
//! unit of replication, and its coverage is checked by simulation): per method and point, the
//! mean over seed means with its Student t interval, the interquartile mean over every
//! episode (episode-level) and over the seed means (run-level, `rliable`'s IQM: Agarwal et
//! al., NeurIPS 2021), each with a jackknife-over-seeds t interval; against MA-HEAD-Net the
//! difference of means with its Welch interval, and the probability of improvement over
//! pairs of episodes (episode-level) and over pairs of seeds (run-level, `rliable`'s), whose
//! intervals are reported only with 10 seeds a side or more ([`MIN_SEEDS_FOR_P`]: below, no
//! interval for them reaches its coverage).

use super::define::{Experiment, MethodId, Point};
use super::job_result::{episodes, EvalEpisode, Figure, JobResult, COLLISIONS, FIGURES};
use super::load::Results;
use super::rliable::{pooled, Estimate};
use super::seed_intervals::{
    difference_ci, improvement as episode_improvement, iqm_ci, mean_ci, run_improvement, run_iqm_ci,
};
use super::table::{Align, Cell, Doc, Output, Section, Table};
use crate::plot::{Chart, Series};
use host_sim::run::mean_ci95;
use onboard::blob::Method;

/// The method every other is compared with (probability of improvement).
pub const REFERENCE: MethodId = MethodId::Learned(Method::MaHeadNet);

/// Whether a lower value of figure `col` is better (P1, AoI, collisions) or a higher one
/// (PSR, return).
pub fn lower_is_better(col: &str) -> bool {
    !(col.starts_with("psr") || col == "return")
}

/// Figure `f` of one (point, method): `runs[s][e]`, episode e of seed s.
fn runs_of(rs: &[JobResult], f: fn(&EvalEpisode) -> f64) -> Vec<Vec<f64>> {
    rs.iter()
        .map(|r| r.episodes.iter().map(f).collect())
        .filter(|v: &Vec<f64>| !v.is_empty())
        .collect()
}

/// Seeds a side from which the probability of improvement gets an interval (its coverage is
/// ≥ 93 % at 10 seeds, not at 3 or 5: [`super::seed_intervals::improvement`]).
pub const MIN_SEEDS_FOR_P: usize = 10;

/// The estimates of a probability of improvement that get an interval: near 0 and 1 no
/// interval for it keeps its coverage at 10 seeds (0.20 at P = 0.998 with seeds spread 15
/// times the episode noise, the simulation in [`super::seed_intervals`]).
pub const P_SHOWN: (f64, f64) = (0.1, 0.9);

/// Mean and IQMs of a method's runs, with their intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// The mean over seed means and its Student t 95 % interval.
    pub mean: Estimate,
    /// The interquartile mean over every episode and its jackknife 95 % interval.
    pub iqm: Estimate,
    /// The interquartile mean over the seed means (run-level) and its jackknife interval.
    pub run_iqm: Estimate,
}

/// The [`Stats`] of `runs` (NaN for none).
pub fn stats(runs: &[Vec<f64>]) -> Stats {
    Stats {
        mean: mean_ci(runs),
        iqm: iqm_ci(runs),
        run_iqm: run_iqm_ci(runs),
    }
}

/// `reference` against `other`: the probability that an episode of `reference` is better
/// than one of `other` (lower when `lower_better`, else higher; ties half) and that a seed's
/// mean is, each with its interval where both have [`MIN_SEEDS_FOR_P`] seeds (else NaN
/// bounds), and mean(reference) − mean(other) with its Welch interval.
pub fn versus(reference: &[Vec<f64>], other: &[Vec<f64>], lower_better: bool) -> Versus {
    let sign = if lower_better { 1.0 } else { -1.0 };
    let flip = |runs: &[Vec<f64>]| -> Vec<Vec<f64>> {
        runs.iter()
            .map(|r| r.iter().map(|v| sign * v).collect())
            .collect()
    };
    let (a, b) = (flip(reference), flip(other));
    let enough = reference.len().min(other.len()) >= MIN_SEEDS_FOR_P;
    // An interval only where its coverage was simulated to hold: 10 seeds a side and an
    // estimate in [0.1, 0.9] (near 0 and 1 none keeps it, docs/results.md).
    let gate = |(v, lo, hi): Estimate| {
        if enough && (P_SHOWN.0..=P_SHOWN.1).contains(&v) {
            (v, lo, hi)
        } else {
            (v, f64::NAN, f64::NAN)
        }
    };
    Versus {
        p: gate(episode_improvement(&a, &b)),
        p_run: gate(run_improvement(&a, &b)),
        difference: difference_ci(reference, other),
    }
}

/// [`versus`]'s figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Versus {
    /// Episode-level probability of improvement.
    pub p: Estimate,
    /// Run-level probability of improvement (pairs of seeds).
    pub p_run: Estimate,
    /// mean(reference) − mean(other), Welch.
    pub difference: Estimate,
}

/// The runs of [`REFERENCE`] at `point`, if it has any.
fn reference_runs(
    results: &Results,
    point: &Point,
    f: fn(&EvalEpisode) -> f64,
) -> Option<Vec<Vec<f64>>> {
    results
        .iter()
        .find(|(p, m, rs)| p.id == point.id && *m == REFERENCE && !rs.is_empty())
        .map(|(_, _, rs)| runs_of(rs, f))
}

const STATS_HEADER: &str = "experiment,point,x,method,figure,seeds,episodes,mean,mean_lo,mean_hi,\
iqm,iqm_lo,iqm_hi,p_ma_head_net_better,p_lo,p_hi,run_iqm,run_iqm_lo,run_iqm_hi,\
p_run_ma_head_net_better,p_run_lo,p_run_hi,ma_head_net_minus,minus_lo,minus_hi";

/// `stats.csv`: one row per point × method × figure ([`Stats`], [`Versus`]; the module docs):
/// mean, episode-level IQM, the probability that MA-HEAD-Net is better (episode-level), the
/// run-level IQM and probability, and mean(MA-HEAD-Net) − mean(method), each with its 95 %
/// interval (the comparisons empty on MA-HEAD-Net's own rows, the probabilities' intervals
/// empty below [`MIN_SEEDS_FOR_P`] seeds).
pub fn stats_table(exp: Experiment, results: &Results) -> Table {
    let mut t = Table::with_header(STATS_HEADER);
    let (_, x) = exp.x_axis();
    for (point, m, rs) in results {
        for (col, _, f) in all_figures(exp) {
            let runs = runs_of(rs, f);
            if runs.is_empty() {
                continue;
            }
            let st = stats(&runs);
            let mut r = vec![
                Cell::text(exp.name()),
                Cell::text(&point.id),
                Cell::Num(x(point)),
                Cell::text(m.name()),
                Cell::text(col),
                Cell::Int(runs.len() as u64),
                Cell::Int(runs.iter().map(Vec::len).sum::<usize>() as u64),
            ];
            // NaN (no interval from one seed) is an empty field.
            let num = |v: f64| {
                if v.is_nan() {
                    Cell::Missing
                } else {
                    Cell::Num(v)
                }
            };
            for (v, lo, hi) in [st.mean, st.iqm] {
                r.extend([num(v), num(lo), num(hi)]);
            }
            let vs = reference_runs(results, point, f)
                .filter(|_| *m != REFERENCE)
                .map(|reference| versus(&reference, &runs, lower_is_better(col)));
            let three = |e: Option<Estimate>| match e {
                Some((v, lo, hi)) => [num(v), num(lo), num(hi)],
                None => [Cell::Missing, Cell::Missing, Cell::Missing],
            };
            r.extend(three(vs.map(|v| v.p)));
            r.extend([num(st.run_iqm.0), num(st.run_iqm.1), num(st.run_iqm.2)]);
            r.extend(three(vs.map(|v| v.p_run)));
            r.extend(three(vs.map(|v| v.difference)));
            t.push(r);
        }
    }
    t
}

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

/// `table.md`: per point, every method's five headline figures: the mean with its t 95 %
/// interval, P1's IQM with its interval, and the probability that MA-HEAD-Net's P1 is lower
/// (better), with its interval at [`MIN_SEEDS_FOR_P`] seeds or more. The other figures' IQMs
/// and the run-level ones are in `stats.csv`.
pub fn summary(exp: Experiment, results: &Results) -> Doc {
    let mut sections: Vec<Section> = Vec::new();
    let figures = headline_figures(exp);
    for (point, m, rs) in results {
        if sections.last().and_then(|s| s.heading.as_deref()) != Some(point.id.as_str()) {
            let mut cols = vec![("method", Align::Left), ("seeds", Align::Right)];
            for (k, (_, label, _)) in figures.iter().enumerate() {
                cols.push((label, Align::Right));
                if k == 0 {
                    cols.push(("IQM P1", Align::Right));
                }
            }
            cols.push(("P(MA-HEAD-Net better P1)", Align::Right));
            sections.push(Section {
                heading: Some(point.id.clone()),
                text: None,
                table: Table::new(&cols),
            });
        }
        let mut row = vec![Cell::text(m.label()), Cell::Int(rs.len() as u64)];
        let interval = |(v, lo, hi): Estimate, p: usize| {
            if v.is_nan() {
                Cell::Missing
            } else if lo.is_nan() || hi.is_nan() {
                Cell::Fixed(v, p)
            } else {
                Cell::Interval(v, lo, hi, p)
            }
        };
        for (k, (col, _, f)) in figures.iter().enumerate() {
            let st = stats(&runs_of(rs, *f));
            let p = if col.starts_with("psr") { 3 } else { 1 };
            row.push(interval(st.mean, p));
            if k == 0 {
                row.push(interval(st.iqm, p));
            }
        }
        let (_, _, f) = figures[0];
        row.push(
            match reference_runs(results, point, f).filter(|_| *m != REFERENCE && !rs.is_empty()) {
                Some(reference) => interval(versus(&reference, &runs_of(rs, f), true).p, 2),
                None => Cell::Missing,
            },
        );
        if let Some(s) = sections.last_mut() {
            s.table.push(row);
        }
    }
    Doc {
        title: format!(
            "{} — greedy evaluation on held-out seeds (estimate [95 % interval over seeds]: \
             mean t, IQM jackknife; P(better) with an interval from 10 seeds a side)",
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
                let runs = runs_of(rs, *f);
                if runs.is_empty() {
                    continue;
                }
                let (mean, lo, hi) = mean_ci(&runs);
                pts.push((x(point) + dodge(m), mean));
                err.push((lo, hi));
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
            log_x: false,
        };
        out.push(Output::png(format!("{col}.png"), chart));
    }
    out
}

/// One performance profile per point (`rliable`'s score distribution, here of P1 where lower
/// is better): for every method, the fraction of its evaluation episodes (all seeds) with
/// P1 ≤ x, against x on a logarithmic axis.
pub fn profiles(exp: Experiment, results: &Results) -> Vec<Output> {
    let (_, label, f) = FIGURES[0];
    let mut out = Vec::new();
    for point in exp.points() {
        let mut series = Vec::new();
        for (_, m, rs) in results.iter().filter(|r| r.0.id == point.id) {
            let mut v = pooled(&runs_of(rs, f));
            if v.is_empty() {
                continue;
            }
            v.sort_by(f64::total_cmp);
            series.push(Series {
                name: m.label().into(),
                points: profile_steps(&v),
                err: vec![],
                dashed: !m.is_learned(),
                color: m.index(),
            });
        }
        let here: Results = results
            .iter()
            .filter(|r| r.0.id == point.id)
            .cloned()
            .collect();
        out.push(Output::png(
            format!("profile_{}.png", point.id),
            Chart {
                title: format!(
                    "{} {label}: performance profile{}",
                    point.id,
                    seeds_note(&here)
                ),
                x_label: format!("{label}: x"),
                y_label: "fraction of episodes with P1 ≤ x".into(),
                x_categories: vec![],
                series,
                log_y: false,
                log_x: true,
            },
        ));
    }
    out
}

/// The empirical distribution function of sorted `v` as a staircase: (v₀, 0), (v₀, 1/n),
/// (v₁, 1/n), (v₁, 2/n), … (v_{n−1}, 1).
pub fn profile_steps(v: &[f64]) -> Vec<(f64, f64)> {
    let n = v.len() as f64;
    let mut pts = Vec::with_capacity(2 * v.len());
    for (i, &x) in v.iter().enumerate() {
        pts.push((x, i as f64 / n));
        pts.push((x, (i + 1) as f64 / n));
    }
    pts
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed: two seeds of constant episodes 1 and 3. Seed means 1 and 3: mean 2,
    /// standard error √2/√2 = 1, t(1 df) = 12.706, so [−10.706, 14.706]; the IQM over the eight
    /// episodes keeps 1, 1, 3, 3 = 2, and leaving either seed out gives 3 or 1: jackknife
    /// standard error √(½ · 2) = 1 with 2 − 0 − 1 = 1 df, the same interval. A reference always
    /// 0 is better than every episode (P = 1, no interval with 2 seeds), worse on a
    /// higher-is-better figure (0); mean(0) − mean = −2, Welch standard error 1 with 1 df.
    #[test]
    fn statistics_by_hand() {
        let runs = vec![vec![1.0; 4], vec![3.0; 4]];
        let s = stats(&runs);
        let close = |a: Estimate, b: Estimate| {
            (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12 && (a.2 - b.2).abs() < 1e-12
        };
        assert!(close(s.mean, (2.0, -10.706, 14.706)), "{:?}", s.mean);
        assert!(close(s.iqm, (2.0, -10.706, 14.706)), "{:?}", s.iqm);
        assert!(close(s.run_iqm, (2.0, -10.706, 14.706)), "{:?}", s.run_iqm);
        let zero = vec![vec![0.0; 4]; 2];
        let v = versus(&zero, &runs, true);
        assert_eq!(v.p.0, 1.0);
        assert!(v.p.1.is_nan() && v.p.2.is_nan() && v.p_run.1.is_nan());
        assert!(
            close(v.difference, (-2.0, -14.706, 10.706)),
            "{:?}",
            v.difference
        );
        assert_eq!(versus(&zero, &runs, false).p.0, 0.0);
        // A method against itself: every pair of equal scores counts half, pairs 1 < 3 and
        // 3 > 1 balance, so the point estimate is exactly ½.
        assert_eq!(versus(&runs, &runs, true).p.0, 0.5);
        // With 10 seeds a side the probability gets its interval.
        let ten: Vec<Vec<f64>> = (0..10).map(|s| vec![f64::from(s); 3]).collect();
        let shifted: Vec<Vec<f64>> = (0..10).map(|s| vec![f64::from(s) + 5.0; 3]).collect();
        let v = versus(&ten, &shifted, true);
        assert!(v.p.1 < v.p.0 && v.p.0 < v.p.2, "{:?}", v.p);
        assert!(
            v.p_run.1 < v.p_run.0 && v.p_run.0 < v.p_run.2,
            "{:?}",
            v.p_run
        );
        assert!(stats(&[]).mean.0.is_nan());
        assert!(lower_is_better("objective") && lower_is_better("aoi_sp_s"));
        assert!(!lower_is_better("psr_lp") && !lower_is_better("return"));
    }

    #[test]
    fn a_profile_is_the_empirical_distribution_as_a_staircase() {
        assert_eq!(
            profile_steps(&[1.0, 2.0]),
            vec![(1.0, 0.0), (1.0, 0.5), (2.0, 0.5), (2.0, 1.0)]
        );
        assert!(profile_steps(&[]).is_empty());
    }
}
