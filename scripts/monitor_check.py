"""The table of scripts/monitor-check.sh from its `host-sim compare --json` files."""
import json
import sys
from pathlib import Path

d = Path(sys.argv[1])
print("# The liveness monitor, with and without\n")
print("`scripts/monitor-check.sh`: the same held-out episodes with `--monitor off` and `on`")
print("(N = 50, M = 30, 40 m, a stale GT: LP AoI above 150 s with an LP waiting; safety v2).")
print("P1 as mean ± 95 % half-width and median; stalls =")
print("times the monitor handed a UAV to the rule prior, and the episodes with any; traps =")
print("episodes with P1 > 3x the policy's own median without the monitor.\n")
print("| scenario | policy | episodes (seed) | P1 off | P1 on | median off / on | stalls (episodes) | traps off / on |")
print("| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |")


def median(v):
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2


for line in (d / "runs").read_text().split("\n"):
    if not line:
        continue
    name, sc, eps, seed = line.split()
    sc = sc.replace(",", " + ", 1).replace(",", ", ")
    # `host-sim compare --json` writes one object for one policy, a list for several.
    off, on = ([r] if isinstance(r, dict) else r
               for r in (json.loads((d / f"{name}-{m}.json").read_text()) for m in ("off", "on")))
    for a, b in zip(off, on):
        assert a["policy"] == b["policy"]
        pa = [e["objective"] for e in a["per_episode"]]
        pb = [e["objective"] for e in b["per_episode"]]
        med = median(pa)
        traps = lambda v: sum(1 for x in v if x > 3 * med)
        stalls = sum(e["monitor_stalls"] for e in b["per_episode"])
        with_stall = sum(1 for e in b["per_episode"] if e["monitor_stalls"] > 0)
        pol = a["policy"]
        if pol.startswith("model:"):
            pol = pol.split("/")[-3] + " model (int8)" if pol.startswith("model:models/") else "model " + pol[len("model:"):]
        print(f"| {sc} | {pol} | {eps} ({seed}) | {a['objective'][0]:.0f} ± {a['objective'][1]:.0f} | "
              f"{b['objective'][0]:.0f} ± {b['objective'][1]:.0f} | {med:.0f} / {median(pb):.0f} | "
              f"{stalls} ({with_stall}) | {traps(pa)} / {traps(pb)} |")
