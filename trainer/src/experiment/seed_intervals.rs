//! 95 % intervals over seeds, the clusters of our scores, with coverage checked by simulation
//! (issue 39; `scripts/interval_coverage.py` is the prototype that chose them).
//!
//! A method's scores are `runs[s][e]`: episode e of seed s. Seeds differ by more than their
//! episodes do (the seed spread is 0.6–15 times the episode noise for the learned methods at
//! the headline points), so every interval treats the seed as the unit of replication; the
//! nested percentile bootstrap of [`super::rliable`] undercovers there (85 % at 5 seeds,
//! 77 % at 3 when the spread equals the noise).
//!
//! | figure | interval | covers ≥ 93 % at |
//! | --- | --- | --- |
//! | mean | Student t on the seed means, n − 1 df | 3, 5, 10 seeds |
//! | difference of two methods' means | Welch t on the seed means | 3, 5, 10 seeds |
//! | IQM over episodes, IQM over seed means | jackknife over seeds, t with n − 2⌊n/4⌋ − 1 df | 3, 5, 10 seeds |
//! | probability of improvement | two-sample jackknife over seeds on the logit of (U + ½)/(N + 1), t with min(n) − 1 df | 10 seeds (not 3 or 5: see [`improvement`]) |
//!
//! "Covers" is the test below: scores μ + τ Z_s + σ ε (Z_s, ε standard normal), 20 episodes
//! per seed, τ/σ from 0 to 15; the share of intervals that contain the true value.
//!
//! Written here: the t quantiles are a table (no statistics crate in the workspace for one
//! function), the jackknife a few lines.

use super::rliable::{iqm, mann_whitney, mean, Estimate};

/// t_{0.975, df} for df = 1…30 (the 97.5 % quantile of Student's t).
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// t_{0.975, df} for any df ≥ 1: the table at whole df, linear in 1/df between them and
/// beyond 30 (toward 1.960 at df = ∞). Never below the exact quantile: at most 0.06 above it
/// for df < 3 (3.63 for 3.57 at df = 2.5), 0.005 from df = 4 on. A df below 1 takes 1.
pub fn t975(df: f64) -> f64 {
    if !(df > 1.0) {
        return T975[0];
    }
    let lo = df.floor();
    if lo >= 30.0 {
        let w = 30.0 / df;
        return 1.960 + (T975[29] - 1.960) * w;
    }
    let (a, b) = (T975[lo as usize - 1], T975[lo as usize]);
    // Linear in 1/df between lo and lo + 1.
    let w = (1.0 / lo - 1.0 / df) / (1.0 / lo - 1.0 / (lo + 1.0));
    a + (b - a) * w
}

fn sample_var(x: &[f64]) -> f64 {
    let m = mean(x);
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() as f64 - 1.0)
}

fn seed_means(runs: &[Vec<f64>]) -> Vec<f64> {
    runs.iter()
        .filter(|r| !r.is_empty())
        .map(|r| mean(r))
        .collect()
}

fn nan3() -> Estimate {
    (f64::NAN, f64::NAN, f64::NAN)
}

/// The mean over seeds of the seed means, with its Student t interval (n − 1 df); NaN
/// bounds with fewer than two seeds. With equal episodes per seed the estimate is the mean
/// over every episode.
pub fn mean_ci(runs: &[Vec<f64>]) -> Estimate {
    let m = seed_means(runs);
    let n = m.len() as f64;
    if m.is_empty() {
        return nan3();
    }
    let est = mean(&m);
    if m.len() < 2 {
        return (est, f64::NAN, f64::NAN);
    }
    let h = t975(n - 1.0) * (sample_var(&m) / n).sqrt();
    (est, est - h, est + h)
}

/// mean(a) − mean(b) over seed means, with its Welch t interval (Welch–Satterthwaite df).
pub fn difference_ci(a: &[Vec<f64>], b: &[Vec<f64>]) -> Estimate {
    let (ma, mb) = (seed_means(a), seed_means(b));
    if ma.is_empty() || mb.is_empty() {
        return nan3();
    }
    let est = mean(&ma) - mean(&mb);
    if ma.len() < 2 || mb.len() < 2 {
        return (est, f64::NAN, f64::NAN);
    }
    let (na, nb) = (ma.len() as f64, mb.len() as f64);
    let (va, vb) = (sample_var(&ma) / na, sample_var(&mb) / nb);
    let se = (va + vb).sqrt();
    if se == 0.0 {
        return (est, est, est);
    }
    let df = (va + vb).powi(2) / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    let h = t975(df) * se;
    (est, est - h, est + h)
}

/// The jackknife standard error over leaving one seed out: `stat` on the other seeds'
/// episodes pooled.
fn jackknife_se(runs: &[Vec<f64>], stat: &dyn Fn(&[f64]) -> f64) -> f64 {
    let n = runs.len();
    let loo: Vec<f64> = (0..n)
        .map(|i| {
            let rest: Vec<f64> = runs
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .flat_map(|(_, r)| r.iter().copied())
                .collect();
            stat(&rest)
        })
        .collect();
    let m = mean(&loo);
    ((n as f64 - 1.0) / n as f64 * loo.iter().map(|v| (v - m) * (v - m)).sum::<f64>()).sqrt()
}

/// The degrees of freedom of a trimmed statistic over n seeds: n − 2⌊n/4⌋ − 1 (the trimmed
/// mean's), at least 1.
fn trimmed_df(n: usize) -> f64 {
    (n as f64 - 2.0 * (n / 4) as f64 - 1.0).max(1.0)
}

/// The IQM over every episode, with its jackknife-over-seeds t interval.
pub fn iqm_ci(runs: &[Vec<f64>]) -> Estimate {
    let runs: Vec<Vec<f64>> = runs.iter().filter(|r| !r.is_empty()).cloned().collect();
    if runs.is_empty() {
        return nan3();
    }
    let all: Vec<f64> = runs.iter().flatten().copied().collect();
    let est = iqm(&all);
    if runs.len() < 2 {
        return (est, f64::NAN, f64::NAN);
    }
    let h = t975(trimmed_df(runs.len())) * jackknife_se(&runs, &iqm);
    (est, est - h, est + h)
}

/// The run-level IQM: the IQM over the seed means (rliable's IQM, one score per run), with the
/// same jackknife interval.
pub fn run_iqm_ci(runs: &[Vec<f64>]) -> Estimate {
    let m: Vec<Vec<f64>> = seed_means(runs).into_iter().map(|v| vec![v]).collect();
    iqm_ci(&m)
}

/// The probability that an episode of `a` is better (lower) than one of `b` — every pair of
/// episodes, ties half — with a two-sample jackknife-over-seeds t interval on the logit of
/// (U + ½)/(N + 1), min(n_a, n_b) − 1 df.
///
/// Its coverage is ≥ 93 % with 10 seeds a side for P up to 0.86 (not near 1: 0.20 at P = 0.998
/// with seeds spread 15 times the episode noise); with 3 or 5 it is not (61 % and 87 % when the
/// seeds spread 15 times the episode noise and the true probability is 0.86: a few seeds
/// often separate completely, and then no spread of leave-one-out values shows the
/// uncertainty). Callers report its interval only at 10 seeds or more.
pub fn improvement(a: &[Vec<f64>], b: &[Vec<f64>]) -> Estimate {
    improvement_with_floor(a, b, false)
}

/// [`improvement`]; with `floor`, the logit's standard error is at least that of a proportion
/// over min(n_a, n_b) independent trials, 1/√(n p̃(1 − p̃)) (run-level: the seeds are the
/// trials, and two sets of seeds that separate completely leave the jackknife no spread).
fn improvement_with_floor(a: &[Vec<f64>], b: &[Vec<f64>], floor: bool) -> Estimate {
    let a: Vec<Vec<f64>> = a.iter().filter(|r| !r.is_empty()).cloned().collect();
    let b: Vec<Vec<f64>> = b.iter().filter(|r| !r.is_empty()).cloned().collect();
    if a.is_empty() || b.is_empty() {
        return nan3();
    }
    let flat = |r: &[Vec<f64>]| -> Vec<f64> { r.iter().flatten().copied().collect() };
    let (fa, fb) = (flat(&a), flat(&b));
    let (u, n) = mann_whitney(&fa, &fb);
    let est = u / n;
    if a.len() < 2 || b.len() < 2 {
        return (est, f64::NAN, f64::NAN);
    }
    let shrunk = |x: &[f64], y: &[f64]| {
        let (u, n) = mann_whitney(x, y);
        (u + 0.5) / (n + 1.0)
    };
    let logit = |p: f64| (p / (1.0 - p)).ln();
    let p0 = shrunk(&fa, &fb);
    let centre = logit(p0);
    // Near 0 or 1 a leave-one-seed-out value moves the logit far for a tiny change in p (one
    // seed of a nearly separated pair makes P = 1.00 read [0.34, 1.00]), and no interval
    // covers there (the coverage test): the docs show P's interval only inside [0.1, 0.9].
    let se_a = jackknife_se(&a, &|x: &[f64]| logit(shrunk(x, &fb)));
    let se_b = jackknife_se(&b, &|y: &[f64]| logit(shrunk(&fa, y)));
    let n_min = a.len().min(b.len());
    let mut se = (se_a * se_a + se_b * se_b).sqrt();
    if floor {
        se = se.max(1.0 / (n_min as f64 * p0 * (1.0 - p0)).sqrt());
    }
    let h = t975((n_min - 1) as f64) * se;
    let expit = |z: f64| 1.0 / (1.0 + (-z).exp());
    (est, expit(centre - h), expit(centre + h))
}

/// The run-level probability of improvement: the share of pairs of seeds whose mean is
/// better, with [`improvement`]'s interval and its standard error floored as a proportion's
/// over min(n_a, n_b) seeds; reported at 10 seeds or more, as [`improvement`].
pub fn run_improvement(a: &[Vec<f64>], b: &[Vec<f64>]) -> Estimate {
    let m =
        |r: &[Vec<f64>]| -> Vec<Vec<f64>> { seed_means(r).into_iter().map(|v| vec![v]).collect() };
    improvement_with_floor(&m(a), &m(b), true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;
    use rand_core::{RngCore, SeedableRng};

    /// The t table at whole df and between them (exact values from the t distribution).
    #[test]
    fn t_quantiles() {
        assert_eq!(t975(2.0), 4.303);
        assert_eq!(t975(9.0), 2.262);
        // df = 2.5: 3.5747 exactly; the 1/df interpolation is a little wider, 3.630. df = 4.5:
        // 2.6589 exactly.
        assert!((t975(2.5) - 3.630).abs() < 1e-3, "{}", t975(2.5));
        assert!((t975(4.5) - 2.6589).abs() < 0.005, "{}", t975(4.5));
        // df = 60: 2.000; df = ∞: 1.960.
        assert!((t975(60.0) - 2.000).abs() < 0.002, "{}", t975(60.0));
        assert!((t975(1e9) - 1.960).abs() < 1e-6);
        assert_eq!(t975(0.3), 12.706);
    }

    /// Three seeds with means 1, 2, 3 (two episodes each): mean 2, s = 1, half-width
    /// 4.303 / √3 = 2.484; against seeds 0, 0, 0 the Welch df are 2 and the difference 2 with
    /// the same half-width.
    #[test]
    fn mean_and_difference_by_hand() {
        let runs = vec![vec![0.5, 1.5], vec![2.0, 2.0], vec![3.0, 3.0]];
        let (m, lo, hi) = mean_ci(&runs);
        assert_eq!(m, 2.0);
        assert!((hi - m - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        assert!((m - lo - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        let zero = vec![vec![0.0, 0.0]; 3];
        let (d, lo, hi) = difference_ci(&runs, &zero);
        assert_eq!(d, 2.0);
        assert!((hi - lo - 2.0 * 4.303 / 3f64.sqrt()).abs() < 1e-9);
        assert!(mean_ci(&runs[..1]).1.is_nan(), "one seed: no interval");
    }

    /// x = {1, 2}, y = {2, 3}: pairs (1,2) (1,3) (2,3) lower, (2,2) a tie: U = 3.5 of 4.
    #[test]
    fn improvement_counts_pairs_and_ties() {
        assert_eq!(mann_whitney(&[1.0, 2.0], &[2.0, 3.0]), (3.5, 4.0));
        let (p, lo, hi) = improvement(&[vec![1.0], vec![2.0]], &[vec![2.0], vec![3.0]]);
        assert_eq!(p, 0.875);
        assert!(lo < p && p < hi, "{lo} {p} {hi}");
    }

    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        // Box–Muller from two uniforms in (0, 1].
        let u = |r: &mut ChaCha8Rng| ((r.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
        let (a, b) = (u(rng), u(rng));
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }

    fn method(rng: &mut ChaCha8Rng, n: usize, mu: f64, tau: f64) -> Vec<Vec<f64>> {
        (0..n)
            .map(|_| {
                let seed = mu + tau * normal(rng);
                (0..20).map(|_| seed + normal(rng)).collect()
            })
            .collect()
    }

    /// Φ(x), by the erfc series of Abramowitz–Stegun 7.1.26 (error < 1.5e-7).
    fn phi(x: f64) -> f64 {
        let z = x.abs() / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.327_591_1 * z);
        let poly = t
            * (0.254_829_592
                + t * (-0.284_496_736
                    + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
        let erfc = poly * (-z * z).exp();
        if x >= 0.0 {
            1.0 - 0.5 * erfc
        } else {
            0.5 * erfc
        }
    }

    /// The share of nominal 95 % intervals containing the truth, over the grid: 3, 5
    /// and 10 seeds, τ/σ = 0, 0.5, 1, 2, 5, 15, 20 episodes per seed, the second method
    /// 0.5 (τ² + σ²)^½ worse (and, at 10 seeds, 1.5 and 4 times: probabilities of
    /// improvement of 0.86 and 0.998 between episodes); ≥ 93 % for every interval the docs use
    /// at these seed counts (the probability of improvement at 10 seeds only, and not near 1:
    /// see the exclusion below). Deterministic (one seeded stream).
    #[test]
    fn intervals_cover_at_least_93_percent_in_simulation() {
        let reps = 600;
        let mut rng = ChaCha8Rng::seed_from_u64(39);
        let mut worst: Vec<(&str, usize, f64, f64, f64)> = Vec::new();
        let cells = [3usize, 5, 10]
            .into_iter()
            .map(|n| (n, 0.5))
            .chain([(10, 1.5), (10, 4.0)]);
        for (n, effect) in cells {
            for tau in [0.0, 0.5, 1.0, 2.0, 5.0, 15.0] {
                let total = (tau * tau + 1.0f64).sqrt();
                let delta = effect * total;
                let p_ep = phi(effect / std::f64::consts::SQRT_2);
                let p_run = phi(delta / (2.0 * (tau * tau + 1.0 / 20.0)).sqrt());
                let mut hits = [0usize; 6];
                for _ in 0..reps {
                    let a = method(&mut rng, n, 0.0, tau);
                    let b = method(&mut rng, n, delta, tau);
                    let within = |(_, lo, hi): Estimate, t: f64| lo <= t && t <= hi;
                    hits[0] += usize::from(within(mean_ci(&a), 0.0));
                    hits[1] += usize::from(within(difference_ci(&a, &b), -delta));
                    hits[2] += usize::from(within(iqm_ci(&a), 0.0));
                    hits[3] += usize::from(within(run_iqm_ci(&a), 0.0));
                    if n >= 10 {
                        hits[4] += usize::from(within(improvement(&a, &b), p_ep));
                        hits[5] += usize::from(within(run_improvement(&a, &b), p_run));
                    }
                }
                let names = ["mean", "difference", "iqm", "run iqm", "P", "run P"];
                for (k, &h) in hits.iter().enumerate() {
                    if k >= 4 && n < 10 {
                        continue;
                    }
                    worst.push((names[k], n, effect, tau, h as f64 / reps as f64));
                }
            }
        }
        // The table docs/results.md shows (`cargo test -p trainer --lib seed_intervals --
        // --nocapture`).
        for w in &worst {
            eprintln!(
                "coverage {:<10} seeds {:>2} effect {} tau/sigma {:>4}: {:.3}",
                w.0, w.1, w.2, w.3, w.4
            );
        }
        // Near P = 1 (effect 4: P = 0.998 between episodes) with seeds that differ, ten seeds
        // a side often separate completely and no interval for P keeps its coverage (0.20 at
        // τ/σ = 15; the run-level one is floored and covers, but says nothing): the docs show
        // P's interval only for estimates in [0.1, 0.9] and judge claims on the difference
        // of seed means, whose coverage holds there too.
        let bad: Vec<_> = worst
            .iter()
            .filter(|w| w.4 < 0.93 && !(w.0.ends_with('P') && w.2 > 2.0))
            .collect();
        eprintln!(
            "lowest coverage: {:?}",
            worst.iter().map(|w| w.4).fold(1.0, f64::min)
        );
        assert!(bad.is_empty(), "below 93 %: {bad:?}");
    }
}
