#!/usr/bin/env python3
"""Regenerates the result tables of README.md, docs/results.md and claims.md from the
experiments' files.

Each table sits between `<!-- table:NAME -->` and `<!-- /table -->` (in any of them) and is
rewritten from `results/experiments/<experiment>/results.csv` (the `seed = all` summary rows
that `trainer experiment … --collect` writes), or for the second round (`headline-v2`,
`claims-v2`, `claims-v2-sweep`, `robustness-v2`, `loss-v2`) from
`results/experiments-v2/<experiment>/stats.csv` (the collisions from its results.csv) and the
`claims.md` of reward-convergence, aoi-psr-convergence and rule-reliance. `--check` rewrites nothing and fails when a
table differs from what the CSVs give (CI runs it).

    python3 scripts/readme_tables.py            # rewrite the tables
    python3 scripts/readme_tables.py --check    # exit 1 if a table is stale
"""
import csv, os, re, sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
RESULTS = os.path.join(ROOT, "results", "experiments")
EVAL_EPISODES = 20  # held-out episodes per job (SPEC §7)

LABEL = {
    "ma-head-net": "MA-HEAD-Net",
    "ma-head-net-faults": "MA-HEAD-Net (trained with faults)",
    "fixed-gate": "Fixed-Gate",
    "happo": "HAPPO",
    "mappo": "MAPPO",
    "lstm-mappo": "LSTM-MAPPO",
    "wi-lyap": "WI-Lyap",
    "aoi-hungarian": "AoI-Hungarian",
    "aoi-sto-lite": "AoI-STO-Lite",
    "rule-only": "Rule-Only",
}
PAPER = ["ma-head-net", "fixed-gate", "happo", "mappo", "lstm-mappo",
         "wi-lyap", "aoi-hungarian", "aoi-sto-lite", "rule-only"]
ROBUST = PAPER[:1] + ["ma-head-net-faults"] + PAPER[1:]


def summaries(experiment):
    """(point, method) -> the seed = all row of OUT/<experiment>/results.csv."""
    path = os.path.join(RESULTS, experiment, "results.csv")
    if not os.path.exists(path):
        return {}
    with open(path, newline="") as f:
        return {(r["point"], r["method"]): r for r in csv.DictReader(f) if r["seed"] == "all"}


POINTS = [("paper-k20-a1000", "K=20, d=1000"), ("paper-k20-a1500", "K=20, d=1500"),
          ("paper-k40-a1000", "K=40, d=1000"), ("paper-k40-a1500", "K=40, d=1500")]


def p1_cells(rows, value, cell, seeds, full):
    """One cell per method of PAPER from its row (or "–"): `cell(row)`, the lowest `value(row)`
    in bold, the seed count in parentheses where `seeds(row)` is below `full`."""
    done = [value(r) for r in rows.values() if r]
    best = min(done) if done else None
    cells = []
    for m in PAPER:
        r = rows[m]
        if not r:
            cells.append("–")
            continue
        c = cell(r)
        if value(r) == best:
            c = f"**{c}**"
        if seeds(r) < full:
            c += f" ({seeds(r)})"
        cells.append(c)
    return cells


def headline():
    """P1 at the four headline points, mean ± 95 % over every episode of every seed done."""
    s = summaries("reward-convergence")
    out = ["| point | " + " | ".join(LABEL[m] for m in PAPER) + " |",
           "| --- |" + " ---: |" * len(PAPER)]
    for p, name in POINTS:
        rows = {m: s.get((p, m)) for m in PAPER}
        cells = p1_cells(rows, lambda r: float(r["objective"]),
                         lambda r: f"{float(r['objective']):.0f} ± {float(r['objective_ci95']):.0f}",
                         lambda r: int(r["episodes"]) // EVAL_EPISODES, 3)
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    return out


def robustness():
    """P1 versus GNSS error σ and report delivery probability p (seed 1)."""
    g, rp = summaries("robustness-gnss"), summaries("robustness-reports")
    sig = ["0", "2", "5", "10", "20"]
    ps = ["0.8", "0.5", "0.2"]
    out = ["| method | σ = 0 | " + " | ".join(f"{x} m" for x in sig[1:]) + " | "
           + " | ".join(("p = " if i == 0 else "") + x for i, x in enumerate(ps)) + " |",
           "| --- |" + " ---: |" * (len(sig) + len(ps))]

    def cell(table, point, m):
        r = table.get((point, m))
        return f"{float(r['objective']):.0f}" if r else "–"

    for m in ROBUST:
        cells = [cell(g, "paper-k20-a1000" if x == "0" else f"paper-k20-a1000__sigma_gnss-{x}", m)
                 for x in sig]
        cells += [cell(rp, f"paper-k20-a1000__p_report-{x}", m) for x in ps]
        out.append(f"| {LABEL[m]} | " + " | ".join(cells) + " |")
    return out


def loss():
    """U = 3, with and without a UAV lost at mid-mission: P1, LP/SP AoI and collisions."""
    s = summaries("robustness-loss")
    pts = ["paper-k20-a1000__U-3", "paper-k20-a1000__U-3__loss-0.5"]
    out = ["| method | P1, 3 UAVs | P1, one lost at slot 500 | change | LP AoI (s), lost | SP AoI (s), lost | collisions / episode, lost |",
           "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for m in ROBUST:
        a, b = s.get((pts[0], m)), s.get((pts[1], m))
        fa = f"{float(a['objective']):.0f}" if a else "–"
        if b:
            fb = f"{float(b['objective']):.0f}"
            ch = f"{float(b['objective']) / float(a['objective']):.2f}×" if a else "–"
            rest = [f"{float(b['aoi_lp_s']):.1f}", f"{float(b['aoi_sp_s']):.1f}",
                    f"{float(b['collisions']):.2f}"]
        else:
            fb, ch, rest = "–", "–", ["–"] * 3
        out.append(f"| {LABEL[m]} | {fa} | {fb} | {ch} | " + " | ".join(rest) + " |")
    return out


RESULTS_V2 = os.path.join(ROOT, "results", "experiments-v2")


def stats_v2(experiment):
    """(point, method) -> the objective row of results/experiments-v2/<experiment>/stats.csv."""
    path = os.path.join(RESULTS_V2, experiment, "stats.csv")
    if not os.path.exists(path):
        return {}
    with open(path, newline="") as f:
        return {(r["point"], r["method"]): r for r in csv.DictReader(f) if r["figure"] == "objective"}


def headline_v2():
    """P1 at the four headline points from the second round (trainer version 4, the
    collision-free mask): mean [Student t 95 % on the seed means] over every episode of every
    seed, the best mean in bold, seeds in parentheses where fewer than the plan's; then the
    episode-level P(MA-HEAD-Net better) with its interval where both sides have the seeds for
    one (`MIN_SEEDS_FOR_P`, 10) and the estimate lies in [0.1, 0.9] (where its coverage was
    simulated to hold), the point estimate alone otherwise."""
    s = stats_v2("reward-convergence")
    out = ["| point | " + " | ".join(LABEL[m] for m in PAPER) + " |",
           "| --- |" + " ---: |" * len(PAPER)]
    poi = ["| P(MA-HEAD-Net better) | " + " | ".join(LABEL[m] for m in PAPER[1:]) + " |",
           "| --- |" + " ---: |" * (len(PAPER) - 1)]
    for p, name in POINTS:
        rows = {m: s.get((p, m)) for m in PAPER}
        cells = p1_cells(rows, lambda r: float(r["mean"]),
                         lambda r: f"{float(r['mean']):.0f} [{float(r['mean_lo']):.0f}, "
                                   f"{float(r['mean_hi']):.0f}]",
                         lambda r: int(r["seeds"]), HEADLINE_SEEDS)
        out.append(f"| {name} | " + " | ".join(cells) + " |")
        pc = []
        for m in PAPER[1:]:
            r = rows[m]
            if not (r and rows["ma-head-net"] and r["p_ma_head_net_better"]):
                pc.append("–")
            elif r["p_lo"]:  # the trainer writes bounds only where they are valid
                pc.append(f"{float(r['p_ma_head_net_better']):.2f} [{float(r['p_lo']):.2f}, "
                          f"{float(r['p_hi']):.2f}]")
            else:
                pc.append(f"{float(r['p_ma_head_net_better']):.2f}")
        poi.append(f"| {name} | " + " | ".join(pc) + " |")
    return out + [""] + poi


def gaps_v2():
    """(point, method label) -> the three [value, lo, hi] cells of the 'MA-HEAD-Net against
    each other learned method' table of results/experiments-v2/reward-convergence/claims.md
    (first 10, final, to 90 %)."""
    path = os.path.join(RESULTS_V2, "reward-convergence", "claims.md")
    out, on = {}, False
    if not os.path.exists(path):
        return out
    for line in open(path):
        if line.startswith("## MA-HEAD-Net against"):
            on = True
        m = re.match(r"\| (paper-\S+) \| ([^|]+) \|(.*)\|\s*$", line) if on else None
        if m:
            out[(m.group(1), m.group(2).strip())] = [interval(c) for c in m.group(3).split("|")]
    return out


def verdict(signs):
    """A claim's verdict from one sign per point (+1 yes, -1 no, 0 inconclusive)."""
    yes, no, unsure = (sum(1 for x in signs if x == v) for v in (1, -1, 0))
    if yes == len(signs):
        return "agrees"
    if no == len(signs):
        return "does not"
    if unsure == len(signs):
        return "inconclusive"
    parts = [f"{n} at {k} of {len(signs)}" for n, k in
             (("agrees", yes), ("does not", no), ("inconclusive", unsure)) if k]
    return ", ".join(parts)


def point_sign(signs):
    """A point's verdict on a claim "better than each of a set" from one sign per comparison
    (+1 its interval is on the claim's side, -1 on the other, 0 it includes no difference,
    None missing): +1 where every one says so, -1 where any says the opposite (one method
    clearly ahead refutes "better than each"), 0 otherwise, None while any is missing."""
    if not signs or any(x is None for x in signs):
        return None
    return 1 if all(x == 1 for x in signs) else -1 if any(x == -1 for x in signs) else 0


def p_sign(row):
    """+1 / -1 / 0 for "MA-HEAD-Net better" from a stats.csv row: the Welch interval of
    mean(MA-HEAD-Net) − mean(method) over seed means against 0 (lower is better but for PSR
    and the return), whose coverage holds at every seed spread and effect simulated; the
    interval of P(MA-HEAD-Net better) does not near 0 and 1 (docs/results.md), so it only
    describes. None without one."""
    if not row:
        return None
    if row.get("minus_lo"):
        lo, hi = float(row["minus_lo"]), float(row["minus_hi"])
        lower_better = not (row["figure"].startswith("psr") or row["figure"] == "return")
        better, worse = (hi < 0, lo > 0) if lower_better else (lo > 0, hi < 0)
        return 1 if better else -1 if worse else 0
    return None


WORDS = {1: "yes", -1: "no", 0: "inconclusive", None: "–"}


def claims_v2():
    """Claims 1-3 judged on the second round at the four headline points: a point counts for a
    claim only where every interval says so (95 %, seeds as the unit: Welch on the seed means,
    for the training-curve gaps and claim 3's P1 alike)."""
    g, s = gaps_v2(), stats_v2("reward-convergence")
    base = ["MAPPO", "HAPPO", "LSTM-MAPPO"]

    def sign(cell, better):  # better: +1 when a positive gap supports the claim
        if cell is None:
            return None
        _, lo, hi = cell
        return better if lo > 0 else -better if hi < 0 else 0

    claims = [
        ("1", "head start: higher first-10 training return than MAPPO, HAPPO, LSTM-MAPPO",
         lambda p: point_sign([sign(g.get((p, m), [None])[0], 1) for m in base])),
        ("2", "faster to the stable region: fewer episodes to 90 % than MAPPO, HAPPO, LSTM-MAPPO",
         lambda p: point_sign([sign(g.get((p, m), [None] * 3)[2], -1) for m in base])),
        ("3", "learned gates beat fixed ones: MA-HEAD-Net's mean P1 below Fixed-Gate's",
         lambda p: p_sign(s.get((p, "fixed-gate")))),
    ]
    out = ["| # | claim | " + " | ".join(n for _, n in POINTS) + " | verdict |",
           "| --- | --- |" + " ---: |" * len(POINTS) + " --- |"]
    for k, text, f in claims:
        signs = [f(p) for p, _ in POINTS]
        v = verdict([x for x in signs if x is not None]) if all(x is not None for x in signs) else "pending"
        out.append(f"| {k} | {text} | " + " | ".join(WORDS[x] for x in signs) + f" | {v} |")
    return out


HEADLINE_POINTS = {p for p, _ in POINTS}
HEADLINE_SEEDS, OTHER_SEEDS = 10, 3  # the protocol's seed plan (`trainer experiment --help`)


def stats_rows(experiment):
    """(point, method, figure) -> row, and point -> x, of results/experiments-v2/<experiment>/
    stats.csv."""
    path = os.path.join(RESULTS_V2, experiment, "stats.csv")
    rows, xs = {}, {}
    if os.path.exists(path):
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                rows[(r["point"], r["method"], r["figure"])] = r
                xs[r["point"]] = r["x"]
    return rows, xs


def x_label(x):
    """A sweep value as the tables print it: 1000 not 1000.0, a bandwidth 2e6 as 2 MHz."""
    v = float(x)
    return f"{v:g}" if abs(v) < 1e5 else f"{v / 1e6:g} MHz"


LEARNED_BASE = ["mappo", "happo", "lstm-mappo"]
OTHERS = [m for m in PAPER if m != "ma-head-net"]
SWEEP_CLAIMS = [
    # (claim, what, experiment, methods compared with, figures): each comparison is the
    # difference of seed means on one figure against one method (`p_sign`).
    ("5", "lower LP AoI than MAPPO, HAPPO, LSTM-MAPPO", "vs-area", LEARNED_BASE, ["aoi_lp_s"]),
    ("5", "lower SP AoI than MAPPO, HAPPO, LSTM-MAPPO", "vs-area", LEARNED_BASE, ["aoi_sp_s"]),
    ("5", "higher LP and SP PSR than MAPPO, HAPPO, LSTM-MAPPO", "vs-area", LEARNED_BASE,
     ["psr_lp", "psr_sp"]),
    ("5", "better LP-SP balance: LP and SP AoI both lower than Rule-Only and Fixed-Gate",
     "vs-area", ["rule-only", "fixed-gate"], ["aoi_lp_s", "aoi_sp_s"]),
] + [
    (k, what, e, OTHERS, figs)
    for e in ["vs-burstiness", "vs-bandwidth", "vs-overhead"]
    for k, what, figs in [("7", "lowest LP AoI of all methods", ["aoi_lp_s"]),
                          ("7", "highest LP and SP PSR of all methods", ["psr_lp", "psr_sp"])]
]


def md_tables(path):
    """heading (None before the first `##`) -> the rows of the section's table, each a list of
    cell strings (header and alignment rows left out), of a collected markdown file."""
    out, heading, seen = {}, None, set()
    if not os.path.exists(path):
        return out
    for line in open(path):
        if line.startswith("## "):
            heading = line[3:].strip()
        elif line.startswith("| "):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if heading not in seen:  # the header row
                seen.add(heading)
                continue
            if not cells[0].startswith("---"):
                out.setdefault(heading, []).append(cells)
    return out


def interval(cell):
    """(value, lo, hi) of a `v [lo, hi]` cell, or None."""
    m = re.match(r"\s*(-?[\d.]+) \[(-?[\d.]+), (-?[\d.]+)\]", cell or "")
    return tuple(float(x) for x in m.groups()) if m else None


def lower(cell):
    """+1 where an interval is below 0 (the claim's side for a gap or a change in AoI), -1
    above, 0 across, None without one."""
    v = interval(cell)
    return None if v is None else 1 if v[2] < 0 else -1 if v[1] > 0 else 0


def point_label(p):
    """paper-k20-a2000 -> K=20, d=2000."""
    m = re.match(r"paper-k(\d+)-a(\d+)$", p)
    return f"K={m.group(1)}, d={m.group(2)}" if m else p


def full_seeds(p):
    return HEADLINE_SEEDS if p in HEADLINE_POINTS else OTHER_SEEDS


def curve_claims():
    """Claims 4 and 6 from the second round's training curves: (claim, what, experiment,
    [(label, sign)]), sign None while the point lacks seeds."""
    aoi = md_tables(os.path.join(RESULTS_V2, "aoi-psr-convergence", "claims.md"))
    seeds = {(r[0], r[1]): int(r[2]) for r in aoi.get(None, [])}
    gaps = {(r[0], r[1]): r[2:] for r in aoi.get("MA-HEAD-Net against each other learned method", [])}
    change = {(r[0], r[1]): r[2:] for r in aoi.get("Each method's change during training", [])}
    base = [LABEL[m] for m in LEARNED_BASE]
    pts = sorted({p for p, _ in seeds})

    def complete(p):
        return all(seeds.get((p, m), 0) >= full_seeds(p) for m in ["MA-HEAD-Net"] + base)

    start = [(point_label(p), point_sign([lower(gaps.get((p, m), [None] * 4)[j])
                                          for m in base for j in (0, 2)])
              if complete(p) else None) for p in pts]
    lowers = [(point_label(p), point_sign([lower(change.get((p, "MA-HEAD-Net"), [None] * 2)[j])
                                           for j in (0, 1)])
               if complete(p) else None) for p in pts]
    rel = md_tables(os.path.join(RESULTS_V2, "rule-reliance", "claims.md"))
    rseeds = {r[0]: int(r[3]) for r in rel.get(None, [])}
    falls = [(point_label(r[0]), -lower(r[7]) if rseeds[r[0]] >= full_seeds(r[0]) and
              lower(r[7]) is not None else None) for r in rel.get(None, [])]
    more = [(f"{point_label(a)} → {point_label(b)}",
             -lower(c) if all(rseeds.get(x, 0) >= full_seeds(x) for x in (a, b))
             and lower(c) is not None else None)
            for a, b, _, c in rel.get("Larger and denser", [])]
    return [
        ("4", "starts with lower LP and SP AoI than MAPPO, HAPPO, LSTM-MAPPO (first 10 training "
              "episodes)", "aoi-psr-convergence", start),
        ("4", "lowers LP and SP AoI further (final 10 % of training below the first 10 episodes)",
         "aoi-psr-convergence", lowers),
        ("6", "rule reliance falls during training (first 10 % above the last)", "rule-reliance",
         falls),
        ("6", "… and falls more in larger and denser scenarios (the drop at the larger d or K "
              "minus the other)", "rule-reliance", more),
    ]


def claims_v2_sweep():
    """Claims 4-7 on the second round: per point, "yes" where every comparison's interval is
    on the claim's side (claims 5 and 7: MA-HEAD-Net's seed means better on each figure than
    each method's, Welch 95 %; 4 and 6: the training-curve gaps and changes of `claims.md`), "no" where any
    is on the other, "inconclusive" otherwise; a point is pending until every method compared
    has the protocol's seeds there."""
    out = ["| # | claim | experiment | yes at | no at | inconclusive at | pending | verdict |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    judged = []
    for k, what, e, methods, figs in SWEEP_CLAIMS:
        rows, xs = stats_rows(e)
        signs = []
        for p in sorted(xs, key=lambda p: float(xs[p])):
            seeds = [int(rows[(p, m, "objective")]["seeds"]) if (p, m, "objective") in rows else 0
                     for m in ["ma-head-net"] + methods]
            sign = point_sign([p_sign(rows.get((p, m, f))) for m in methods for f in figs]) \
                if min(seeds) >= full_seeds(p) else None
            signs.append((x_label(xs[p]), sign))
        judged.append((k, what, e, signs))
    for k, what, e, signs in sorted(curve_claims() + judged, key=lambda c: c[0]):
        by = {1: [], -1: [], 0: [], None: []}
        for label, sign in signs:
            by[sign].append(label)
        n = len(signs)
        cells = ["; ".join(by[v]) or "–" for v in (1, -1, 0, None)]
        if not n:
            v = "pending (not collected)"
        elif by[None]:
            v = f"pending ({n - len(by[None])} of {n} points complete)"
        else:
            v = verdict([x for x in (1, -1, 0) for _ in by[x]])
        out.append(f"| {k} | {what} | {e} | " + " | ".join(cells) + f" | {v} |")
    return out


def ci_cell(r, p=0):
    """`mean [lo, hi]` of a stats.csv row with p decimals, or "–"."""
    return f"{float(r['mean']):.{p}f} [{float(r['mean_lo']):.{p}f}, {float(r['mean_hi']):.{p}f}]" \
        if r else "–"


def with_seeds(r, cell):
    """A cell with the row's seed count in parentheses while below the protocol's 3."""
    return cell if not r or int(r["seeds"]) >= OTHER_SEEDS else f"{cell} ({r['seeds']})"


def robustness_v2():
    """Second round: P1 versus GNSS error σ and report delivery probability p, mean
    [bootstrap 95 %] over every episode of every seed (seeds in parentheses while fewer than 3)."""
    g, _ = stats_rows("robustness-gnss")
    rp, _ = stats_rows("robustness-reports")
    sig = ["0", "2", "5", "10", "20"]
    ps = ["0.8", "0.5", "0.2"]
    out = ["| method | σ = 0 | " + " | ".join(f"{x} m" for x in sig[1:]) + " | "
           + " | ".join(("p = " if i == 0 else "") + x for i, x in enumerate(ps)) + " |",
           "| --- |" + " ---: |" * (len(sig) + len(ps))]
    for m in ROBUST:
        rows = [g.get(("paper-k20-a1000" if x == "0" else f"paper-k20-a1000__sigma_gnss-{x}", m,
                       "objective")) for x in sig]
        rows += [rp.get((f"paper-k20-a1000__p_report-{x}", m, "objective")) for x in ps]
        out.append(f"| {LABEL[m]} | " + " | ".join(with_seeds(r, ci_cell(r)) for r in rows) + " |")
    return out


def loss_v2():
    """Second round: U = 3, with and without a UAV lost at mid-mission: P1 mean [bootstrap
    95 %], the ratio of the means, LP/SP AoI means with a UAV lost, and the collisions per
    episode where results.csv has them."""
    s, _ = stats_rows("robustness-loss")
    path = os.path.join(RESULTS_V2, "robustness-loss", "results.csv")
    coll = {}
    if os.path.exists(path):
        with open(path, newline="") as f:
            coll = {(r["point"], r["method"]): r.get("collisions") for r in csv.DictReader(f)
                    if r["seed"] == "all"}
    pts = ["paper-k20-a1000__U-3", "paper-k20-a1000__U-3__loss-0.5"]
    out = ["| method | P1, 3 UAVs | P1, one lost at slot 500 | change | LP AoI (s), lost | SP AoI (s), lost | collisions / episode, lost |",
           "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for m in ROBUST:
        a, b = (s.get((p, m, "objective")) for p in pts)
        lp, sp = (s.get((pts[1], m, f)) for f in ("aoi_lp_s", "aoi_sp_s"))
        ch = f"{float(b['mean']) / float(a['mean']):.2f}×" if a and b else "–"
        c = coll.get((pts[1], m))
        cells = [with_seeds(a, ci_cell(a)), with_seeds(b, ci_cell(b)), ch,
                 f"{float(lp['mean']):.1f}" if lp else "–", f"{float(sp['mean']):.1f}" if sp else "–",
                 f"{float(c):.2f}" if c else "–"]
        out.append(f"| {LABEL[m]} | " + " | ".join(cells) + " |")
    return out


TABLES = {"headline": headline, "headline-v2": headline_v2, "claims-v2": claims_v2,
          "claims-v2-sweep": claims_v2_sweep, "robustness": robustness, "loss": loss,
          "robustness-v2": robustness_v2, "loss-v2": loss_v2}
FILES = ["README.md", os.path.join("docs", "results.md"), "claims.md"]


def main():
    check = "--check" in sys.argv[1:]
    found = set()
    stale = []
    for rel in FILES:
        path = os.path.join(ROOT, rel)
        with open(path) as f:
            text = f.read()
        new = text
        for name, make in TABLES.items():
            pat = re.compile(r"(<!-- table:%s -->\n)(.*?)(<!-- /table -->)" % name, re.S)
            if pat.search(new):
                found.add(name)
                new = pat.sub(lambda m: m.group(1) + "\n".join(make()) + "\n" + m.group(3), new)
        if new != text:
            stale.append(rel)
            if not check:
                with open(path, "w") as f:
                    f.write(new)
    missing = sorted(set(TABLES) - found)
    if missing:
        sys.exit(f"no `<!-- table:NAME -->` … `<!-- /table -->` block for {', '.join(missing)} "
                 f"in {' or '.join(FILES)}")
    if check:
        if stale:
            sys.exit(f"{', '.join(stale)}: result tables differ from results/experiments/*/results.csv; "
                     "run `python3 scripts/readme_tables.py`")
        print(f"{', '.join(FILES)}: result tables match results/experiments")
    elif stale:
        print(f"{', '.join(stale)}: result tables rewritten")


if __name__ == "__main__":
    main()
