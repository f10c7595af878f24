#!/usr/bin/env bash
# The liveness monitor measured: P1 with and without it (`--monitor on|off`) on the same
# held-out episodes, and how often it took over, for every shipped model and heuristic at its
# scenario, WI-Lyap where it parks (K=40, d=1500, 40 episodes), and any extra model given as
# SCENARIO=FILE.q8[@SET] arguments (e.g. a trapping policy). Writes results/safety/monitor.md.
set -euo pipefail
cd "$(dirname "$0")/.."
EPISODES="${EPISODES:-20}"
SEED="${SEED:-424242}"
OUT="${OUT:-results/safety}"
cargo build -q --release -p host-sim
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
run() { # name scenario episodes seed policies [--set KEY=VALUE ...]
  local name="$1" sc="$2" eps="$3" seed="$4" pols="$5"; shift 5
  for m in off on; do
    ./target/release/host-sim compare --scenario "$sc" --monitor "$m" --episodes "$eps" \
      --seed "$seed" --json --policies "$pols" "$@" > "$tmp/$name-$m.json"
  done
  local label="$sc"
  while [ $# -gt 0 ]; do label="$label,$2"; shift 2; done
  echo "$name $label $eps $seed" >> "$tmp/runs"
}
for sc in paper-k20-a1000 paper-k20-a1500 paper-k20-a2000 paper-k40-a1000 paper-k40-a1500; do
  run "$sc" "$sc" "$EPISODES" "$SEED" "model:models/$sc/ma-head-net/policy.q8,rule-only,aoi-sto-lite,aoi-hungarian,wi-lyap"
done
run wi-lyap-parking paper-k40-a1500 40 "$SEED" wi-lyap
i=0
for extra in "$@"; do
  sc="${extra%%=*}"; rest="${extra#*=}"; file="${rest%%@*}"; sets=()
  if [ "$rest" != "$file" ]; then IFS=, read -ra kv <<< "${rest#*@}"; for s in "${kv[@]}"; do sets+=(--set "$s"); done; fi
  i=$((i + 1))
  run "extra$i" "$sc" "$EPISODES" "${EXTRA_SEED:-$SEED}" "model:$file" "${sets[@]}"
done
mkdir -p "$OUT"
python3 scripts/monitor_check.py "$tmp" > "$OUT/monitor.md"
cat "$OUT/monitor.md"
