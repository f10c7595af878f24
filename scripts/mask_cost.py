"""The table of scripts/mask-cost.sh from its `host-sim compare --json` files."""
import json
import sys
from pathlib import Path

d, episodes, seed = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
print("# The collision-free mask's cost\n")
print(f"`scripts/mask-cost.sh`: {episodes} held-out episodes (seed {seed}), the same episodes")
print("under both masks, liveness monitor off. P1 as mean ± 95 % half-width; collisions as")
print("unordered pairs below d_safe summed over slots, and the episodes with any.\n")
print("| scenario | policy | P1, paper's mask | P1, collision-free | ratio | collisions (episodes), paper's | collision-free |")
print("| --- | --- | ---: | ---: | ---: | ---: | ---: |")
for sc in ["paper-k40-a500", "paper-k40-a1000", "paper-k20-a1000"]:
    a = json.loads((d / f"{sc}-paper.json").read_text())
    b = json.loads((d / f"{sc}-reachable.json").read_text())
    for x, y in zip(a, b):
        assert x["policy"] == y["policy"]
        name = x["policy"].replace("model:models/", "").replace("/ma-head-net/policy.q8", " model (int8)")
        ex = sum(1 for e in x["per_episode"] if e["collisions"] > 0)
        ey = sum(1 for e in y["per_episode"] if e["collisions"] > 0)
        px, py = x["objective"], y["objective"]
        print(f"| {sc} | {name} | {px[0]:.0f} ± {px[1]:.0f} | {py[0]:.0f} ± {py[1]:.0f} | "
              f"{py[0] / px[0]:.3f} | {x['collisions']} ({ex}) | {y['collisions']} ({ey}) |")
