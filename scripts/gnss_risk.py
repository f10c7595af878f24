#!/usr/bin/env python3
"""The GNSS margins' stated risk, measured (issue 43): `random` at U = 8 in a 200 m area with
Gaussian GNSS errors (σ per axis), the margins sized for the per-pair, per-slot risk p
(`mask.gnss_risk`), faults otherwise off. For each (σ, p): the pair-slots whose bound failed
(the rate should be about p), the collisions of pairs within their bounds (the guarantee: 0)
and all collisions; then the P1 cost of p for WI-Lyap and Rule-Only at paper-k20-a1000 with
σ = 3 m. Writes results/safety/gnss-risk.md. Usage: python3 scripts/gnss_risk.py [HOST_SIM]"""
import json
import subprocess
import sys

HOST_SIM = sys.argv[1] if len(sys.argv) > 1 else "target/release/host-sim"
SEED = 4343  # not the held-out 424242


def run(policy, sets, episodes, scenario="paper-k20-a1000"):
    cmd = [HOST_SIM, "run", "--scenario", scenario, "--policy", policy, "--monitor", "off",
           "--episodes", str(episodes), "--seed", str(SEED), "--json"]
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def episodes_of(result):
    # `host-sim run --json`: {"per_episode": [EpisodeSummary, ...], ...}
    return result["per_episode"]


lines = ["# GNSS margins from a stated risk", "",
         "`python3 scripts/gnss_risk.py` (seed %d, not the held-out 424242). The margins are" % SEED,
         "k(p) √2 σ per neighbour (k(p) = √(−2 ln p)) and k(p) σ from the edge. *Misses*: pair-slots",
         "whose bound failed (true offset farther than the margin from the believed one), as a",
         "share of all pair-slots; *within*: collisions of pairs that started the slot d_safe apart",
         "with both bounds held (the guarantee: 0); *all*: every collision (pair-slots).", "",
         "`random`, U = 8, d = 200 m, 20 episodes of 1000 slots (560 000 pair-slots per row):", "",
         "| σ (m) | p | k(p) | misses | miss rate | within | all |",
         "| ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
for sigma in [1, 2, 3]:
    for p in ["1e-2", "1e-4", "1e-6", "1e-9"]:
        eps = episodes_of(run("random", ["U=8", "d=200", f"faults.gnss_sigma_m={sigma}",
                                         f"mask.gnss_risk={p}"], 20))
        slots = sum(e["slots"] for e in eps)
        pairs = slots * 28
        misses = sum(e.get("bound_misses", 0) for e in eps)
        within = sum(e.get("collisions_within_bounds", 0) for e in eps)
        coll = sum(e["collisions"] for e in eps)
        k = (-2 * __import__("math").log(float(p))) ** 0.5
        lines.append(f"| {sigma} | {p} | {k:.2f} | {misses} | {misses / pairs:.2e} | {within} | {coll} |")
lines += ["", "The P1 cost of p (paper-k20-a1000, σ = 3 m, 20 episodes, mean):", "",
          "| policy | p = 1e-4 | p = 1e-6 | p = 1e-9 |", "| --- | ---: | ---: | ---: |"]
for policy in ["wi-lyap", "rule-only"]:
    row = [policy]
    for p in ["1e-4", "1e-6", "1e-9"]:
        eps = episodes_of(run(policy, ["faults.gnss_sigma_m=3", f"mask.gnss_risk={p}"], 20))
        row.append(f"{sum(e['objective'] for e in eps) / len(eps):.1f}")
    lines.append("| " + " | ".join(row) + " |")
open("results/safety/gnss-risk.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
