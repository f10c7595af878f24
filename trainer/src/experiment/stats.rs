//! The statistics of the figures: smoothing windows of training curves, their pooled 95 %
//! intervals, and the episodes a curve takes to reach 90 % of its improvement.

use host_sim::run::mean_ci95;

/// Smoothing window of a curve of `n` episodes: 1 % of the run, at least one episode.
pub fn window(n: usize) -> usize {
    (n / 100).max(1)
}

/// Mean and 95 % interval of each consecutive window of `w` episodes over the given runs
/// (the interval pools the window's episodes of every run).
pub fn windows(runs: &[Vec<f64>], w: usize) -> Vec<(usize, usize, f64, f64)> {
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
