#!/usr/bin/env bash
# The collision-free mask's cost: P1 and collisions of every heuristic, `random` and the
# shipped models that fit, under the paper's mask and the default one, on the same 20
# held-out episodes (seed 424242) at paper-k40-a500, paper-k40-a1000 and paper-k20-a1000;
# the liveness monitor off (the paper's protocol). Writes results/safety/mask-cost.md.
set -euo pipefail
cd "$(dirname "$0")/.."
EPISODES="${EPISODES:-20}"
SEED="${SEED:-424242}"
OUT="${OUT:-results/safety}"
cargo build -q --release -p host-sim
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for sc in paper-k40-a500 paper-k40-a1000 paper-k20-a1000; do
  case "$sc" in
    paper-k40-*) models="model:models/paper-k40-a1000/ma-head-net/policy.q8,model:models/paper-k40-a1500/ma-head-net/policy.q8" ;;
    *) models="model:models/paper-k20-a1000/ma-head-net/policy.q8" ;;
  esac
  for m in paper reachable; do
    ./target/release/host-sim compare --scenario "$sc" --set "mask.collision=$m" --monitor off \
      --episodes "$EPISODES" --seed "$SEED" --json \
      --policies "random,rule-only,aoi-sto-lite,aoi-hungarian,wi-lyap,$models" > "$tmp/$sc-$m.json"
  done
done
mkdir -p "$OUT"
python3 scripts/mask_cost.py "$tmp" "$EPISODES" "$SEED" > "$OUT/mask-cost.md"
cat "$OUT/mask-cost.md"
