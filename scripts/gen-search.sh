#!/usr/bin/env bash
# Issue 42: the equal-budget hyperparameter search of both actor networks on random layouts.
# Every configuration is trained for the MLP and the GT-set network alike (MA-HEAD-Net, K = 20,
# d = 1000 m, 3000 episodes, seed 1, one core each), then compared on the 20 validation layouts
# (seed 7001) only: the held-out layouts decide nothing. Resumable: a finished run (manifest.json)
# is skipped, a run in training resumes from its checkpoint. Not in CI (about 10 minutes per run
# per core). TRAINER and HOST_SIM select the binaries (default: this checkout's release builds).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-runs/gen-search}"
TRAINER="${TRAINER:-target/release/trainer}"
HOST_SIM="${HOST_SIM:-target/release/host-sim}"
EPISODES="${EPISODES:-3000}"
mkdir -p "$OUT"
# Configuration C of docs/generalization.md is the base: 8 environments per update, buffer 2048,
# 16 validation episodes, kappa0 = 1. Each line is a name and the flags it adds.
BASE=(--envs 8 --hyper buffer=2048 --hyper validation_episodes=16)
CONFIGS=(
  "C|--kappa0 1"
  "lr3|--kappa0 1 --hyper lr=3e-4 --hyper gate_lr=6e-4"
  "ent3|--kappa0 1 --hyper entropy=0.03"
  "k03|--kappa0 0.3"
)
train() { # name flags net
  local dir="$OUT/$3-$1"
  [ -f "$dir/manifest.json" ] && return 0
  local resume=()
  [ -f "$dir/checkpoint.safetensors" ] && resume=(--resume)
  # shellcheck disable=SC2086
  "$TRAINER" train --scenario paper-k20-a1000 --set layout=random --net "$3" \
    --episodes "$EPISODES" --threads 1 --seed 1 --quiet "${BASE[@]}" $2 --out "$dir" "${resume[@]}" \
    > "$dir.log" 2>&1
}
for c in "${CONFIGS[@]}"; do
  name="${c%%|*}"; flags="${c#*|}"
  for net in set mlp; do
    mkdir -p "$OUT/$net-$name"
    echo "$(date -u +%H:%M) training $net-$name"
    train "$name" "$flags" "$net"
  done
done
policies=rule-only,wi-lyap
for d in "$OUT"/*/; do
  [ -f "$d/policy.safetensors" ] && policies="$policies,model-f32:${d%/}/policy.safetensors"
done
"$HOST_SIM" compare --scenario paper-k20-a1000 --set layout=random --episodes 20 --seed 7001 \
  --policies "$policies" --baseline wi-lyap --baseline rule-only | tee "$OUT/validation-compare.txt"
