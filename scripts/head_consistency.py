#!/usr/bin/env python3
"""Do a policy's scheduling and trajectory heads agree on the target? From a host-sim trace.

For every UAV and slot of a trace (`host-sim run --trace FILE`) where the UAV both schedules a
GT and moves (move 1-8 at (m-1)*45 degrees from +x), the move heads toward the scheduled GT
when it shortens the horizontal distance to it. Prints, per episode and overall: the share of
such slots heading toward the scheduled GT, the share of slots hovering, and the share without
a scheduled GT. A policy whose heads lock on different targets (issue 24's trap episodes: the
trajectory following the prior to one GT while scheduling serves another) shows a low share.
Usage: scripts/head_consistency.py TRACE.jsonl
"""
import json
import math
import sys


def main(path):
    gts, step = None, None
    per_ep, ep = [], {"toward": 0, "away": 0, "hover": 0, "none": 0, "objective": None}
    with open(path) as f:
        for line in f:
            r = json.loads(line)
            if r["kind"] == "header":
                gts = [(g["x"], g["y"]) for g in r["gts"]]
                step = None
            elif r["kind"] == "slot":
                for u in r["uavs"]:
                    if u["gt"] is None:
                        ep["none"] += 1
                    elif u["move"] == 0:
                        ep["hover"] += 1
                    else:
                        a = (u["move"] - 1) * math.pi / 4
                        gx, gy = gts[u["gt"]]
                        d0 = math.hypot(gx - u["x"], gy - u["y"])
                        d1 = math.hypot(gx - u["x"] - math.cos(a), gy - u["y"] - math.sin(a))
                        ep["toward" if d1 < d0 else "away"] += 1
            elif r["kind"] == "episode":
                ep["objective"] = r["objective"]
                per_ep.append(ep)
                ep = {"toward": 0, "away": 0, "hover": 0, "none": 0, "objective": None}
    print("| episode | P1 | moving toward the scheduled GT | hover | no GT |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    tot = {"toward": 0, "away": 0, "hover": 0, "none": 0}
    for i, e in enumerate(per_ep):
        n = e["toward"] + e["away"] + e["hover"] + e["none"]
        mv = max(e["toward"] + e["away"], 1)
        print(f"| {i} | {e['objective']:.1f} | {e['toward'] / mv:.2f} | {e['hover'] / n:.2f} | {e['none'] / n:.2f} |")
        for k in tot:
            tot[k] += e[k]
    n = sum(tot.values())
    mv = max(tot["toward"] + tot["away"], 1)
    print(f"| all | | {tot['toward'] / mv:.2f} | {tot['hover'] / n:.2f} | {tot['none'] / n:.2f} |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
