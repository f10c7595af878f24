//! Interval estimates for a few runs of RL (Agarwal et al., NeurIPS 2021, "Deep RL at the edge
//! of the statistical precipice", the `rliable` library), for scores where lower is better
//! (P1, AoI): the interquartile mean, the probability of improvement and bootstrap 95 %
//! intervals. Written here because `rliable` is a Python library; each estimator names the
//! `rliable` definition it follows and where it departs.
//!
//! Samples are per run (seed) lists of per-episode scores: `runs[s][e]`.

use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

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
    let mut u = 0.0;
    for a in x {
        for b in y {
            u += if a < b {
                1.0
            } else if a == b {
                0.5
            } else {
                0.0
            };
        }
    }
    u / (x.len() * y.len()) as f64
}

/// All runs' scores in one list.
pub fn pooled(runs: &[Vec<f64>]) -> Vec<f64> {
    runs.iter().flatten().copied().collect()
}

/// How a bootstrap resamples a method's runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resample {
    /// Runs (seeds) with replacement, and inside each drawn run its episodes with replacement:
    /// `rliable`'s stratified bootstrap resamples runs within each task (the strata); with one
    /// task per point that is the runs, and the nested episode draw keeps the episode noise
    /// that the run's own mean would hide. Seeds decide more than methods here, so this is
    /// the interval that ranks methods.
    Runs,
    /// Episodes with replacement within each run, runs kept (strata = seeds): the spread of
    /// these seeds' evaluation only, narrower, blind to the seed-to-seed spread.
    EpisodesWithinRuns,
}

/// The percentile bootstrap 95 % interval (`rliable`'s default, 'percentile') of a statistic
/// of several methods' samples: each of `reps` replicates resamples every method
/// independently as `how` says, pools each method's draw, and evaluates `stat` on the pooled
/// draws (one list per method, in the order of `methods`). Seeded: the same inputs and seed
/// give the same interval.
pub fn bootstrap_ci(
    methods: &[&[Vec<f64>]],
    how: Resample,
    reps: usize,
    seed: u64,
    stat: impl Fn(&[Vec<f64>]) -> f64,
) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pick = |n: usize| host_sim::rng::below(&mut rng, n as u32) as usize;
    let mut values = Vec::with_capacity(reps);
    let mut draw: Vec<Vec<f64>> = vec![Vec::new(); methods.len()];
    for _ in 0..reps {
        for (m, runs) in methods.iter().enumerate() {
            let d = &mut draw[m];
            d.clear();
            for s in 0..runs.len() {
                let run = match how {
                    Resample::Runs => &runs[pick(runs.len())],
                    Resample::EpisodesWithinRuns => &runs[s],
                };
                for _ in 0..run.len() {
                    d.push(run[pick(run.len())]);
                }
            }
        }
        values.push(stat(&draw));
    }
    values.sort_by(f64::total_cmp);
    (quantile(&values, 0.025), quantile(&values, 0.975))
}

/// The q-quantile of sorted values, linear between order statistics (numpy's default).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Bootstrap replicates of every interval.
pub const REPS: usize = 2000;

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

    /// One run of episodes {0, 1}: the resampled mean is 0, ½ or 1 with probabilities ¼, ½,
    /// ¼, so the 2.5 % and 97.5 % percentiles are 0 and 1. Runs that are constant give a
    /// point interval, and resampling runs spreads what episodes within runs cannot see.
    #[test]
    fn bootstrap_intervals_by_hand() {
        let mean_of = |d: &[Vec<f64>]| mean(&d[0]);
        let one = vec![vec![0.0, 1.0]];
        assert_eq!(
            bootstrap_ci(&[&one], Resample::EpisodesWithinRuns, 2000, 1, mean_of),
            (0.0, 1.0)
        );
        let flat = vec![vec![3.0; 5], vec![7.0; 5]];
        assert_eq!(
            bootstrap_ci(&[&flat], Resample::EpisodesWithinRuns, 500, 2, mean_of),
            (5.0, 5.0)
        );
        let (lo, hi) = bootstrap_ci(&[&flat], Resample::Runs, 2000, 2, mean_of);
        assert_eq!(
            (lo, hi),
            (3.0, 7.0),
            "both runs drawn twice with probability ¼ each"
        );
        // Seeded: the same interval again.
        assert_eq!(
            bootstrap_ci(&[&flat], Resample::Runs, 2000, 2, mean_of),
            (lo, hi)
        );
        // Two methods: the interval of P(X better than Y) for X always 1 and Y always 2.
        let (x, y) = (vec![vec![1.0; 4]; 3], vec![vec![2.0; 4]; 3]);
        let poi = |d: &[Vec<f64>]| prob_improvement(&d[0], &d[1]);
        assert_eq!(
            bootstrap_ci(&[&x, &y], Resample::Runs, 200, 3, poi),
            (1.0, 1.0)
        );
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
