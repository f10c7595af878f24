#!/usr/bin/env python3
"""The shipped models against a lost partner, and their trap episodes (issues 24 and 26).

For every models/<scenario>/ma-head-net/ (policy.q8 and manifest.json) flies, with host-sim on
held-out episodes of the model's own evaluation stream (trainer::train::eval_seed of its run
seed; EPISODES, default 20), greedy int8 (`model:`) and Rule-Only:
- fault-free;
- UAV 1 lost at slot 1 (the other flies alone), 250, 500 and 750;
and prints a Markdown table of mean P1 (model / Rule-Only and their ratio), then, fault-free on
TRAP_EPISODES (default 200) episodes, the trap episodes (P1 above 3x the model's median).
SETS (comma-separated KEY=VALUE) adds `--set`s to every run, e.g.
SETS=monitor.lost_partner=false flies the models without the monitor's lost-partner fallback.
Usage: scripts/shipped_faults.py [MODELS_DIR]   (run from the repository root after
`cargo build --release -p host-sim`)
"""
import json
import os
import statistics
import subprocess
import sys

from seeds import eval_seed  # the trainer's seed streams


def run(scenario, policy, seed, episodes, sets):
    args = ["target/release/host-sim", "run", "--scenario", scenario, "--policy", policy,
            "--episodes", str(episodes), "--seed", str(seed), "--json"]
    extra = [x for x in os.environ.get("SETS", "").split(",") if x]
    for s in list(sets) + extra:
        args += ["--set", s]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main(models):
    n = int(os.environ.get("EPISODES", "20"))
    n_trap = int(os.environ.get("TRAP_EPISODES", "200"))
    cases = [("fault-free", [])] + [
        (f"UAV 1 lost at slot {s}", [f"faults.loss_uav=1", f"faults.loss_slot={s}"])
        for s in (1, 250, 500, 750)]
    print(f"Objective P1, mean of {n} held-out episodes (the model's evaluation stream), "
          "greedy int8 against Rule-Only under the same faults:\n")
    print("| scenario | case | model | Rule-Only | model / Rule-Only |")
    print("| --- | --- | ---: | ---: | ---: |")
    traps = []
    for sc in sorted(os.listdir(models)):
        d = os.path.join(models, sc, "ma-head-net")
        if not os.path.exists(os.path.join(d, "policy.q8")):
            continue
        m = json.load(open(os.path.join(d, "manifest.json")))
        es = eval_seed(m["seed"])
        for name, sets in cases:
            q = run(sc, f"model:{d}/policy.q8", es, n, sets)["objective"][0]
            r = run(sc, "rule-only", es, n, sets)["objective"][0]
            print(f"| {sc} | {name} | {q:.0f} | {r:.0f} | {q / r:.2f} |")
        eps = [e["objective"] for e in run(sc, f"model:{d}/policy.q8", es, n_trap, [])["per_episode"]]
        med = statistics.median(eps)
        traps.append((sc, len(eps), med, sum(1 for e in eps if e > 3 * med), max(eps)))
    print(f"\nTrap episodes (P1 > 3x the model's median), fault-free, greedy int8:\n")
    print("| scenario | episodes | median P1 | traps | worst P1 |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for sc, k, med, t, worst in traps:
        print(f"| {sc} | {k} | {med:.0f} | {t} | {worst:.0f} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "models")
