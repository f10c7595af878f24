#!/usr/bin/env python3
"""Summarizes scripts/distribution-check.sh: per trainer (old, new) and method, the held-out
greedy f32 objective P1 (each run's mean over its evaluation episodes), the mean over runs
and a bootstrap 95 % interval of it (runs resampled with replacement, 10 000 resamples,
percentile interval: rliable's stratified bootstrap with this one task as the stratum),
whether each trainer's mean lies inside the other's interval, the narrower interval that
resamples only episodes within each seed, training times, and the learning curves overlaid
(SVG, no plotting package needed).

    python3 scripts/distribution_check.py RUNS_DIR OUT_DIR
"""
import csv, json, os, random, sys

RESAMPLES = 10_000


def runs(root):
    """(trainer, scenario, method, seed) -> manifest, metrics rows."""
    out = {}
    for t in ("old", "new"):
        base = os.path.join(root, t)
        if not os.path.isdir(base):
            continue
        for scenario in sorted(os.listdir(base)):
            for method in sorted(os.listdir(os.path.join(base, scenario))):
                d = os.path.join(base, scenario, method)
                for s in sorted(os.listdir(d)):
                    m = os.path.join(d, s, "manifest.json")
                    if not os.path.exists(m):
                        continue
                    with open(os.path.join(d, s, "metrics.csv")) as f:
                        rows = list(csv.DictReader(f))
                    out[(t, scenario, method, int(s[4:]))] = (json.load(open(m)), rows)
    return out


def run_bootstrap(scores, rng):
    """Percentile 95 % interval of the mean of `scores` (one per run), runs resampled."""
    k = len(scores)
    means = sorted(sum(scores[rng.randrange(k)] for _ in range(k)) / k for _ in range(RESAMPLES))
    return means[int(0.025 * RESAMPLES)], means[int(0.975 * RESAMPLES) - 1]


def stratified_bootstrap(strata, rng):
    """Percentile 95 % interval of the mean over all values, resampling within each stratum."""
    means = []
    n = sum(len(s) for s in strata)
    for _ in range(RESAMPLES):
        total = 0.0
        for s in strata:
            k = len(s)
            total += sum(s[rng.randrange(k)] for _ in range(k))
        means.append(total / n)
    means.sort()
    return means[int(0.025 * RESAMPLES)], means[int(0.975 * RESAMPLES) - 1]


def smooth(ys, w=50):
    out, acc = [], 0.0
    for i, y in enumerate(ys):
        acc += y
        if i >= w:
            acc -= ys[i - w]
        out.append(acc / min(i + 1, w))
    return out


def svg(curves, path, title, faint=None):
    """Line chart of {label: ys} (episodes on x, P1 on a log y axis), with {label: [ys]} drawn
    thin and pale under each line (its seeds)."""
    faint = faint or {}
    import math
    W, H, L, R, T, B = 760, 440, 70, 190, 40, 50
    xs_max = max(len(v) for v in curves.values())
    every = list(curves.values()) + [y for v in faint.values() for y in v]
    lo = min(min(v) for v in every)
    hi = max(max(v) for v in every)
    ly0, ly1 = math.log10(lo * 0.9), math.log10(hi * 1.1)
    X = lambda i: L + (W - L - R) * i / max(xs_max - 1, 1)
    Y = lambda y: T + (H - T - B) * (1 - (math.log10(y) - ly0) / (ly1 - ly0))
    colors = {"old": ["#1f77b4", "#2ca02c"], "new": ["#d62728", "#ff7f0e"]}
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
             f'<rect width="{W}" height="{H}" fill="white"/>',
             f'<text x="{W/2}" y="20" text-anchor="middle" font-size="14">{title}</text>',
             f'<line x1="{L}" y1="{H-B}" x2="{W-R}" y2="{H-B}" stroke="black"/>',
             f'<line x1="{L}" y1="{T}" x2="{L}" y2="{H-B}" stroke="black"/>',
             f'<text x="{(L+W-R)/2}" y="{H-12}" text-anchor="middle">training episode</text>',
             f'<text x="16" y="{(T+H-B)/2}" transform="rotate(-90 16 {(T+H-B)/2})" text-anchor="middle">objective P1 (50-episode moving mean; log)</text>']
    for e in range(0, xs_max + 1, 200):
        parts.append(f'<text x="{X(min(e, xs_max-1)):.1f}" y="{H-B+16}" text-anchor="middle">{e}</text>')
    d = 10 ** math.floor(ly0)
    while d <= 10 ** ly1:
        for m in (1, 2, 5):
            v = d * m
            if lo * 0.9 <= v <= hi * 1.1:
                parts.append(f'<line x1="{L-4}" y1="{Y(v):.1f}" x2="{W-R}" y2="{Y(v):.1f}" stroke="#ddd"/>')
                parts.append(f'<text x="{L-6}" y="{Y(v)+4:.1f}" text-anchor="end">{v:g}</text>')
        d *= 10
    for k, (label, ys) in enumerate(sorted(curves.items())):
        t = label.split()[0]
        c = colors[t][k % 2]
        dash = ' stroke-dasharray="6 3"' if t == "old" else ""
        line = lambda ys: " ".join(f"{X(i):.1f},{Y(y):.1f}" for i, y in enumerate(ys) if i % 5 == 0 or i == len(ys) - 1)
        for f in faint.get(label, []):
            parts.append(f'<polyline fill="none" stroke="{c}" stroke-opacity="0.25" stroke-width="0.8"{dash} points="{line(f)}"/>')
        parts.append(f'<polyline fill="none" stroke="{c}" stroke-width="2"{dash} points="{line(ys)}"/>')
        ly = T + 18 * k + 10
        parts.append(f'<line x1="{W-R+10}" y1="{ly}" x2="{W-R+34}" y2="{ly}" stroke="{c}" stroke-width="2"{dash}/>')
        parts.append(f'<text x="{W-R+40}" y="{ly+4}">{label}</text>')
    parts.append("</svg>")
    open(path, "w").write("\n".join(parts) + "\n")


def main():
    root, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    rs = runs(root)
    rng = random.Random(424242)
    lines = ["# Did the hand-written update change what the trainer learns?", "",
             "`scripts/distribution-check.sh`: MA-HEAD-Net and MAPPO at paper-k20-a1000, 1000 episodes,",
             "`--threads 1`, two runs at a time on this 2-core machine, 5 seeds each, trained by the",
             "trainer before the fused update (old: candle autodiff) and by this one (new). P1 is the",
             "greedy f32 objective, each run's mean over its 20 held-out evaluation episodes; the",
             "interval is a bootstrap 95 % interval of the mean over the 5 runs (runs resampled,",
             "10 000 resamples, percentile: rliable's stratified bootstrap with this one task as",
             "the stratum; `scripts/distribution_check.py`). The last interval resamples only the",
             "episodes within each seed: it holds the evaluation noise of these five runs, not the",
             "seed-to-seed spread, and a seed of the new trainer is not the same run as that seed",
             "of the old one (every trajectory changes with the update's floating-point order).", "",
             "| method | trainer | P1 per seed 1–5 | mean | 95 % interval (runs) | other trainer's mean inside? | interval, episodes within seeds | training time per run (s) |",
             "| --- | --- | --- | ---: | --- | --- | --- | --- |"]
    table = []
    with open(os.path.join(out, "runs.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trainer", "scenario", "method", "seed", "training_time_s", "p1_mean", "trainer_version"])
        for (t, sc, me, s), (m, _) in sorted(rs.items()):
            w.writerow([t, sc, me, s, f"{m['training_time_s']:.1f}", f"{m['eval_f32']['objective'][0]:.3f}", m.get("trainer_version", 2)])
    cells = {}
    for (t, sc, me, s), (m, rows) in rs.items():
        if sc != "paper-k20-a1000":
            continue
        c = cells.setdefault((me, t), {"strata": [], "times": [], "curves": [], "runs": []})
        c["strata"].append([e["objective"] for e in m["eval_f32"]["per_episode"]])
        c["runs"].append((s, m["eval_f32"]["objective"][0]))
        c["times"].append(m["training_time_s"])
        c["curves"].append([float(r["objective"]) for r in rows])
    stats = {}
    for key, c in cells.items():
        scores = [v for _, v in sorted(c["runs"])]
        stats[key] = (sum(scores) / len(scores), run_bootstrap(scores, rng),
                      stratified_bootstrap(c["strata"], rng), scores)
    for me in ("ma-head-net", "mappo"):
        for t in ("old", "new"):
            if (me, t) not in stats:
                continue
            mean, (a, b), (ea, eb), scores = stats[(me, t)]
            other = stats.get((me, "new" if t == "old" else "old"))
            inside = "—" if other is None else ("yes" if a <= other[0] <= b else "**no**")
            times = cells[(me, t)]["times"]
            per = " / ".join(f"{v:.0f}" for v in scores)
            lines.append(f"| {me} | {t} | {per} | {mean:.1f} | [{a:.1f}, {b:.1f}] | {inside} | [{ea:.1f}, {eb:.1f}] | "
                         f"{min(times):.0f}–{max(times):.0f} (median {sorted(times)[len(times)//2]:.0f}) |")
    k40 = [(t, m["training_time_s"]) for (t, sc, me, s), (m, _) in sorted(rs.items()) if sc == "paper-k40-a1000"]
    if k40:
        lines += ["", "paper-k40-a1000, MA-HEAD-Net seed 1 (same conditions): " +
                  ", ".join(f"{t} {s:.0f} s" for t, s in k40) + "."]
    curves, seeds = {}, {}
    for (me, t), c in cells.items():
        n = min(len(x) for x in c["curves"])
        mean = [sum(x[i] for x in c["curves"]) / len(c["curves"]) for i in range(n)]
        curves[f"{t} {me}"] = smooth(mean)
        seeds[f"{t} {me}"] = [smooth(x[:n]) for x in c["curves"]]
    if curves:
        svg(curves, os.path.join(out, "curves.svg"),
            "paper-k20-a1000: old (dashed) and new trainer, mean over 5 seeds (pale: each seed)", seeds)
        lines += ["", "![learning curves](curves.svg)"]
    open(os.path.join(out, "distribution.md"), "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
