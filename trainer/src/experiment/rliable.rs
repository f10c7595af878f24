//! Interval estimates for a few runs of RL (Agarwal et al., NeurIPS 2021, "Deep RL at the edge
//! of the statistical precipice", the `rliable` library), for scores where lower is better
//! (P1, AoI): the interquartile mean and the probability of improvement (their intervals over
//! seeds are in [`super::seed_intervals`]). Written here because `rliable` is a Python
//! library; each estimator names the `rliable` definition it follows and where it departs.
//!
//! Samples are per run (seed) lists of per-episode scores: `runs[s][e]`.

/// The mean of `x` (NaN for none).
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// The interquartile mean: the mean of the middle half, `rliable`'s `aggregate_iqm`, which is
/// `scipy.stats.trim_mean(x, 0.25)`: ⌊n/4⌋ values cut from each end of the sorted scores.
pub fn iqm(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let k = v.len() / 4;
    mean(&v[k..v.len() - k])
}

/// The probability that a score of `x` is better (lower) than one of `y`, ties counted half:
/// P(X < Y) + ½ P(X = Y) over every pair, the Mann–Whitney U statistic over |x||y|, as
/// `rliable`'s `probability_of_improvement` (there with higher = better, per task; here one
/// task, so no average over tasks).
pub fn prob_improvement(x: &[f64], y: &[f64]) -> f64 {
    let (u, n) = mann_whitney(x, y);
    u / n
}

/// (U, |x||y|) of [`prob_improvement`]: every pair with the `x` score lower counts 1, ties ½;
/// by sorting `y`, O((|x| + |y|) log |y|).
pub fn mann_whitney(x: &[f64], y: &[f64]) -> (f64, f64) {
    let mut ys = y.to_vec();
    ys.sort_by(f64::total_cmp);
    let mut u = 0.0;
    for &v in x {
        let below = ys.partition_point(|&w| w <= v);
        let strictly = ys.partition_point(|&w| w < v);
        // y > v counts 1, y == v counts ½.
        u += (ys.len() - below) as f64 + 0.5 * (below - strictly) as f64;
    }
    (u, (x.len() * ys.len()) as f64)
}

/// All runs' scores in one list.
pub fn pooled(runs: &[Vec<f64>]) -> Vec<f64> {
    runs.iter().flatten().copied().collect()
}

/// The q-quantile of sorted values, linear between order statistics (numpy's default).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// A point estimate with its 95 % interval: (value, low, high).
pub type Estimate = (f64, f64, f64);

/// mean(a) − mean(b) of two methods' per-seed values with its Welch t 95 % interval
/// ([`super::seed_intervals::difference_ci`]; NaN bounds below two seeds a side); `None` when
/// either has none.
pub fn seed_gap(a: &[f64], b: &[f64]) -> Option<Estimate> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let runs = |v: &[f64]| -> Vec<Vec<f64>> { v.iter().map(|&x| vec![x]).collect() };
    Some(super::seed_intervals::difference_ci(&runs(a), &runs(b)))
}

/// The mean of per-seed values with its Student t 95 % interval over the seeds
/// ([`super::seed_intervals::mean_ci`]); `None` without seeds.
pub fn seed_level(a: &[f64]) -> Option<Estimate> {
    if a.is_empty() {
        return None;
    }
    let runs: Vec<Vec<f64>> = a.iter().map(|&x| vec![x]).collect();
    Some(super::seed_intervals::mean_ci(&runs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_trims_a_quarter_from_each_end() {
        // n = 8: 2 cut from each end, mean(3, 4, 5, 6).
        assert_eq!(iqm(&[8.0, 1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0]), 4.5);
        // n = 5: ⌊5/4⌋ = 1 from each end, the outlier gone: mean(2, 3, 4).
        assert_eq!(iqm(&[100.0, 1.0, 2.0, 3.0, 4.0]), 3.0);
        // n = 3: nothing cut.
        assert_eq!(iqm(&[1.0, 2.0, 6.0]), 3.0);
    }

    #[test]
    fn probability_of_improvement_counts_pairs_and_halves_ties() {
        // Pairs (1,2) (1,3) (2,2) (2,3): 1 + 1 + ½ + 1 of 4.
        assert_eq!(prob_improvement(&[1.0, 2.0], &[2.0, 3.0]), 0.875);
        assert_eq!(prob_improvement(&[2.0, 3.0], &[1.0, 2.0]), 0.125);
        assert_eq!(prob_improvement(&[5.0], &[5.0]), 0.5);
    }

    #[test]
    fn quantile_interpolates_as_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert!((quantile(&v, 0.025) - 1.075).abs() < 1e-12);
    }

    /// Seeds {1, 3} against {0, 0}: the difference of means is 2; Welch: standard errors 1
    /// and 0, Welch–Satterthwaite df = 1, t = 12.706: [−10.706, 14.706].
    #[test]
    fn the_seed_gap_by_hand() {
        let (v, lo, hi) = seed_gap(&[1.0, 3.0], &[0.0, 0.0]).unwrap();
        assert!(
            (v - 2.0).abs() < 1e-12 && (lo + 10.706).abs() < 1e-9 && (hi - 14.706).abs() < 1e-9
        );
        assert_eq!(seed_gap(&[], &[1.0]), None);
        // One seed a side: the difference, no interval.
        let (v, lo, _) = seed_gap(&[2.0], &[1.0]).unwrap();
        assert!(v == 1.0 && lo.is_nan());
    }
}
