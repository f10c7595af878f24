#!/usr/bin/env python3
"""Liveness of the collision-free mask against density (issue 43): hover share (UAV-slots with
move 0, hover) and mean P1 for `random`, Rule-Only and WI-Lyap at U = 2-8 and areas from the
smallest the scenario accepts, faults off, monitor off, 5 episodes each (seed 4545, not the
held-out 424242), from `host-sim run --trace`. Writes the table to OUT (the shipped rule's
columns of results/safety/liveness.md, which adds the right-of-way trial and the reading).
Usage: python3 scripts/liveness.py HOST_SIM OUT"""
import json
import os
import subprocess
import sys
import tempfile

if len(sys.argv) != 3:
    sys.exit(__doc__)
HOST_SIM, OUT = sys.argv[1:]
SEED, EPISODES = 4545, 5
AREAS = [60, 80, 106, 150, 200, 300, 500, 1000]


def run(policy, u, d):
    with tempfile.TemporaryDirectory() as tmp:
        trace = os.path.join(tmp, "t.jsonl")
        cmd = [HOST_SIM, "run", "--policy", policy, "--monitor", "off", "--episodes", str(EPISODES),
               "--seed", str(SEED), "--set", f"U={u}", "--set", f"d={d}", "--trace", trace]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            return None  # the scenario refuses this density (starts inside d_safe)
        hovers = moves = 0
        p1, n, coll = 0.0, 0, 0
        with open(trace) as f:
            for line in f:
                rec = json.loads(line)
                if rec["kind"] == "slot":
                    for uav in rec["uavs"]:
                        moves += 1
                        hovers += uav["move"] == 0
                elif rec["kind"] == "episode":
                    p1 += rec["objective"]
                    n += 1
                    coll += rec["collisions"]
        return hovers / moves, p1 / n, coll


lines = ["# Liveness of the collision-free mask against density", "",
         f"`python3 scripts/liveness.py`: U UAVs in a d × d area (K = 20), faults and monitor off,",
         f"{EPISODES} episodes of 1000 slots each (seed {SEED}). Cells: hover share (UAV-slots that",
         "hovered) / mean P1; collisions were 0 in every cell. d below the smallest a scenario",
         "accepts for U (starts d_safe apart on the circle of radius d/4) is left out.", "",
         "| U | d (m) | random | Rule-Only | WI-Lyap |", "| ---: | ---: | ---: | ---: | ---: |"]
for u in [2, 4, 6, 8]:
    for d in AREAS:
        cells, total = [], 0
        for policy in ["random", "rule-only", "wi-lyap"]:
            r = run(policy, u, d)
            if r is None:
                break
            h, p1, coll = r
            total += coll
            cells.append(f"{h:.2f} / {p1:.0f}")
        if len(cells) < 3:
            continue
        assert total == 0, f"collisions at U={u} d={d}"
        lines.append(f"| {u} | {d} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
open(OUT, "w").write("\n".join(lines) + "\n")
