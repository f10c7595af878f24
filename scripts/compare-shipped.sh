#!/usr/bin/env bash
# Flies every shipped int8 model against the heuristics on its scenario, on the held-out
# evaluation seeds of its manifest (run seed 1 → host-sim --seed 14351337856032679470),
# 5 episodes each, and prints a Markdown table of objective P1, LP/SP AoI and LP/SP PSR.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p host-sim
seed=14351337856032679470
echo "| scenario | policy | objective P1 | LP AoI (s) | SP AoI (s) | LP PSR | SP PSR |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
for m in models/*/ma-head-net/policy.q8; do
  sc=$(basename "$(dirname "$(dirname "$m")")")
  target/release/host-sim compare --scenario "$sc" --episodes 5 --seed "$seed" --json \
    --policies "model:$m,rule-only,aoi-sto-lite,aoi-hungarian,wi-lyap" |
  python3 -c '
import json, sys
sc = sys.argv[1]
for r in json.load(sys.stdin):
    name = "ma-head-net (int8)" if r["policy"].startswith("model:") else r["policy"]
    cells = ["%.*f ± %.*f" % (p, r[k][0], p, r[k][1]) for k, p in (("objective", 1), ("aoi_lp", 1), ("aoi_sp", 2), ("psr_lp", 3), ("psr_sp", 3))]
    print("| %s | %s | %s |" % (sc, name, " | ".join(cells)))
' "$sc"
done
