#!/usr/bin/env python3
"""Coverage of candidate 95 % interval methods under our variance structure (issue 39).

A prototype, to choose the method before it is written in Rust with a simulation test: each
method's nominal 95 % interval is computed on simulated runs and the share of intervals that
contain the true value is printed. Scores: seed s of a method gives episodes
mu + tau * Z_s + sigma * eps (Z_s, eps standard normal), sigma = 1, 20 episodes per seed;
two methods differ by delta * sqrt(tau^2 + sigma^2) in their means.

Methods (all over seeds, the clusters):
  mean        t-interval on the seed means, n - 1 degrees of freedom
  diff        Welch t-interval on the two methods' seed means
  iqm_ep      episode-level IQM, jackknife over seeds, t with n - 2*floor(n/4) - 1 df
  iqm_run     IQM over seed means (rliable's run-level IQM), the same jackknife
  p_ep        episode-level P(A better), two-sample jackknife over seeds on the logit of
              (U + 1/2) / (N + 1), t with min(n_a, n_b) - 1 df
  p_run       P(A better) over pairs of seed means, the same

Needs numpy and scipy (`python3 -m venv v && v/bin/pip install numpy scipy`):
    v/bin/python scripts/interval_coverage.py [--reps 1000] [--seed 1]
"""

import argparse

import numpy as np
from scipy import stats

EPISODES = 20


def iqm(x):
    return stats.trim_mean(x, 0.25)


def p_shrunk(x, y):
    x = np.asarray(x)[:, None]
    y = np.asarray(y)[None, :]
    u = ((x < y) + 0.5 * (x == y)).sum()
    return (u + 0.5) / (x.size * y.size + 1)


def t_interval(est, se, df):
    t = stats.t.ppf(0.975, df)
    return est - t * se, est + t * se


def jackknife(runs, f):
    """The statistic on all runs and its jackknife standard error over leaving one run out."""
    n = len(runs)
    full = f(np.concatenate(runs))
    loo = np.array([f(np.concatenate(runs[:i] + runs[i + 1:])) for i in range(n)])
    return full, np.sqrt((n - 1) / n * ((loo - loo.mean()) ** 2).sum())


def jackknife2(a, b, f):
    """A two-sample statistic and its jackknife standard error (each sample's runs left out)."""
    whole_a, whole_b = np.concatenate(a), np.concatenate(b)
    full = f(whole_a, whole_b)
    var = 0.0
    for runs, other, first in ((a, whole_b, True), (b, whole_a, False)):
        n = len(runs)
        loo = []
        for i in range(n):
            rest = np.concatenate(runs[:i] + runs[i + 1:])
            loo.append(f(rest, other) if first else f(other, rest))
        loo = np.array(loo)
        var += (n - 1) / n * ((loo - loo.mean()) ** 2).sum()
    return full, np.sqrt(var)


def logit(p):
    return np.log(p / (1 - p))


def expit(z):
    return 1 / (1 + np.exp(-z))


def trial(rng, n, tau, delta):
    sigma = 1.0
    total = np.hypot(tau, sigma)
    mu_b = delta * total
    a = [tau * rng.standard_normal() + sigma * rng.standard_normal(EPISODES) for _ in range(n)]
    b = [mu_b + tau * rng.standard_normal() + sigma * rng.standard_normal(EPISODES) for _ in range(n)]
    ma = np.array([r.mean() for r in a])
    mb = np.array([r.mean() for r in b])
    p_ep = stats.norm.cdf(delta / np.sqrt(2))
    p_run = stats.norm.cdf(mu_b / np.sqrt(2 * (tau**2 + sigma**2 / EPISODES)))
    df_trim = max(n - 2 * (n // 4) - 1, 1)
    hit = {}
    lo, hi = t_interval(ma.mean(), ma.std(ddof=1) / np.sqrt(n), n - 1)
    hit["mean"] = lo <= 0 <= hi
    va, vb = ma.var(ddof=1) / n, mb.var(ddof=1) / n
    df = (va + vb) ** 2 / (va**2 / (n - 1) + vb**2 / (n - 1))
    lo, hi = t_interval(ma.mean() - mb.mean(), np.sqrt(va + vb), df)
    hit["diff"] = lo <= -mu_b <= hi
    e, se = jackknife(a, iqm)
    lo, hi = t_interval(e, se, df_trim)
    hit["iqm_ep"] = lo <= 0 <= hi
    e, se = jackknife([np.array([m]) for m in ma], iqm)
    lo, hi = t_interval(e, se, df_trim)
    hit["iqm_run"] = lo <= 0 <= hi
    for name, (xa, xb, truth) in {
        "p_ep": (a, b, p_ep),
        "p_run": ([np.array([m]) for m in ma], [np.array([m]) for m in mb], p_run),
    }.items():
        e, se = jackknife2(xa, xb, lambda x, y: logit(p_shrunk(x, y)))
        lo, hi = t_interval(e, se, n - 1)
        hit[name] = expit(lo) <= truth <= expit(hi)
    return hit, p_ep, p_run


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=1000, help="simulated experiments per cell")
    ap.add_argument("--seed", type=int, default=1, help="seed of the simulation")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print("delta seeds tau/sigma P_ep P_run  " + " ".join(
        f"{k:>7}" for k in ["mean", "diff", "iqm_ep", "iqm_run", "p_ep", "p_run"]))
    for delta in (0.0, 0.5, 1.5):
        for n in (3, 5, 10):
            for tau in (0.0, 0.5, 1.0, 2.0, 5.0, 15.0):
                counts = {}
                for _ in range(args.reps):
                    hit, p_ep, p_run = trial(rng, n, tau, delta)
                    for k, v in hit.items():
                        counts[k] = counts.get(k, 0) + int(v)
                cells = " ".join(f"{counts[k] / args.reps:7.3f}" for k in counts)
                print(f"{delta:5.1f} {n:5d} {tau:9.1f} {p_ep:4.2f} {p_run:5.2f}  {cells}", flush=True)


if __name__ == "__main__":
    main()
