#!/usr/bin/env bash
# Issue 42: the equal-budget hyperparameter search of both actor networks on random layouts.
# Every configuration is trained for the MLP and the GT-set network alike (MA-HEAD-Net, K = 20,
# d = 1000 m, one core each), then compared on the 20 validation layouts (seed 7001) only: the
# held-out layouts decide nothing. Resumable: a finished run (manifest.json)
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
# 16 validation episodes, kappa0 = 1. Each line is a name, the seed, the episodes and the flags
# it adds; the first four are the 3000-episode round (docs/generalization.md, measurement 3),
# the rest configuration D (C for 10 000 episodes) with seeds 2 and 3, so that D's ranking
# rests on three seeds (seed 1 is runs/gen42/*-D-s1).
BASE=(--envs 8 --hyper buffer=2048 --hyper validation_episodes=16)
CONFIGS=(
  "C|1|$EPISODES|--kappa0 1"
  "lr3|1|$EPISODES|--kappa0 1 --hyper lr=3e-4 --hyper gate_lr=6e-4"
  "ent3|1|$EPISODES|--kappa0 1 --hyper entropy=0.03"
  "k03|1|$EPISODES|--kappa0 0.3"
  "D-s2|2|10000|--kappa0 1"
  "D-s3|3|10000|--kappa0 1"
)
train() { # name seed episodes flags net
  local dir="$OUT/$5-$1"
  [ -f "$dir/manifest.json" ] && return 0
  local resume=()
  [ -f "$dir/checkpoint.safetensors" ] && resume=(--resume)
  # shellcheck disable=SC2086
  "$TRAINER" train --scenario paper-k20-a1000 --set layout=random --net "$5" \
    --episodes "$3" --threads 1 --seed "$2" --quiet "${BASE[@]}" $4 --out "$dir" "${resume[@]}" \
    > "$dir.log" 2>&1
}
for c in "${CONFIGS[@]}"; do
  IFS='|' read -r name seed episodes flags <<< "$c"
  for net in set mlp; do
    mkdir -p "$OUT/$net-$name"
    echo "$(date -u +%H:%M) training $net-$name"
    train "$name" "$seed" "$episodes" "$flags" "$net"
  done
done
policies=rule-only,wi-lyap
for d in "$OUT"/*/; do
  [ -f "$d/policy.safetensors" ] && policies="$policies,model-f32:${d%/}/policy.safetensors"
done
"$HOST_SIM" compare --scenario paper-k20-a1000 --set layout=random --episodes 20 --seed 7001 \
  --policies "$policies" --baseline wi-lyap --baseline rule-only | tee "$OUT/validation-compare.txt"
