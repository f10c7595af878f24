#!/usr/bin/env python3
"""The tuning table of scripts/tune.sh, from validation episodes only.

Reads RUNS/<method>/<config>/seed<s>/validation.csv (greedy validation every 50 episodes, on
the run's validation seed stream, never the held-out evaluation one) and writes OUT/table.md
and OUT/choice.json. A configuration's score is the mean over its seeds of the mean validation
objective P1 of the last five validations (episodes 800-1000: 20 episodes per seed, and a
configuration that learns and then collapses, as a saturating gate does, is not rescued by one
lucky early validation); the best single validation (what the export picks) is shown beside
it. Per method the candidate with the lowest score among those with every seed is chosen;
`check-` configurations are reported, never chosen. manifest.json is not read: it holds the held-out evaluation.
Usage: scripts/tune_summary.py RUNS OUT
"""
import csv
import json
import os
import sys

LAST = 5


def validation(path):
    with open(path, newline="") as f:
        rows = [(int(r["episode"]), float(r["objective"])) for r in csv.DictReader(f)]
    rows.sort()
    return [o for _, o in rows]


def main(runs, out):
    configs = {}
    order = []
    with open(os.path.join(os.path.dirname(__file__), "tune-configs.txt")) as f:
        for line in f:
            if line.strip() and not line.startswith("#"):
                method, name, *flags = line.split()
                configs[(method, name)] = " ".join(flags)
                order.append((method, name))
    # Each method's candidates together (in file order), the shared checks last.
    methods = list(dict.fromkeys(m for m, _ in order))
    order = sorted(order, key=lambda k: (k[1].startswith("check-"), methods.index(k[0])))
    table, choice = [], {}
    for method, name in order:
        d = os.path.join(runs, method, name)
        seeds = sorted(s for s in os.listdir(d) if s.startswith("seed")) if os.path.isdir(d) else []
        last, best, n = [], [], 0
        for s in seeds:
            p = os.path.join(d, s, "validation.csv")
            if not os.path.exists(os.path.join(d, s, "manifest.json")) or not os.path.exists(p):
                continue  # unfinished
            v = validation(p)
            last.append(sum(v[-LAST:]) / len(v[-LAST:]))
            best.append(min(v))
            n += 1
        if not n:
            table.append((method, name, 0, None, None, [], configs[(method, name)]))
            continue
        score = sum(last) / n
        table.append((method, name, n, score, sum(best) / n, last, configs[(method, name)]))
    # Per method, the best of the candidates with every seed (an unfinished one is not chosen).
    for method, name, n, score, _, _, flags in table:
        full = max((t[2] for t in table if t[0] == method and not t[1].startswith("check-")),
                   default=0)
        if name.startswith("check-") or score is None or n < full:
            continue
        c = choice.get(method)
        if c is None or score < c["score"]:
            choice[method] = {"config": name, "flags": flags, "score": score, "seeds": n}
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "choice.json"), "w") as f:
        json.dump(choice, f, indent=2, sort_keys=True)
        f.write("\n")
    lines = [
        "# Tuning on validation episodes (`scripts/tune.sh`, `scripts/tune_summary.py`)",
        "",
        f"Score: mean over seeds of the mean validation P1 of the last {LAST} validations "
        "(episodes 800-1000, 4 greedy episodes each, the run's validation seed stream). "
        "Best: mean over seeds of the best single validation (what the export picks). "
        "Lower is better; **bold** is each method's choice; `check-` rows are shared checks, "
        "never chosen. No held-out evaluation episode is read.",
        "",
        "| method | config | flags | seeds | score | best | per seed (last 5) |",
        "| --- | --- | --- | ---: | ---: | ---: | --- |",
    ]
    for method, name, n, score, best, last, flags in table:
        chosen = choice.get(method, {}).get("config") == name
        nm = f"**{name}**" if chosen else name
        if score is None:
            lines.append(f"| {method} | {nm} | `{flags}` | 0 | | | not finished |")
        else:
            per = ", ".join(f"{x:.1f}" for x in last)
            lines.append(f"| {method} | {nm} | `{flags}` | {n} | {score:.1f} | {best:.1f} | {per} |")
    with open(os.path.join(out, "table.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
