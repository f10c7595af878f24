#!/usr/bin/env bash
# Trains the shipped MA-HEAD-Net models with the full protocol (1000 episodes of 1000 steps,
# the trainer's default profile) for seeds 1..SEEDS (default 3) of the five shipped scenarios,
# JOBS at a time (default 2, each single-threaded), into runs/ma-head-net/<scenario>/seed<s>/.
# Seed 1 is shipped (models/<scenario>/ma-head-net/); the figures of every seed (manifest,
# metrics, validation) go to results/training/ma-head-net/<scenario>/seed<s>/.
# Resumable: rerun it after an interruption and every run continues from its last checkpoint;
# finished runs (manifest.json present) are skipped. PROFILE=paper trains the Table I protocol.
# FROM_JOBS=DIR (e.g. results/experiments-v2/jobs) takes a run from a finished experiment job
# DIR/<scenario>/ma-head-net/seed<s>/ with its policy instead of training it again: a job runs
# `trainer train` with the same flags and seed (scripts/headline.sh checks that byte for byte).
# TRAINER names the binary (default target/release/trainer, built first); SCENARIOS the
# scenarios (default all five). EXPORT=1 re-exports every finished run from its checkpoint
# instead (after a change of the quantizer or the evaluation: same policy, new policy.q8 and
# manifest), then copies as above.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${TRAINER:-}" ]; then
  cargo build --release -q -p trainer
  TRAINER=target/release/trainer
fi
export TRAINER
SEEDS="${SEEDS:-3}"
SCENARIOS="${SCENARIOS:-paper-k40-a1000 paper-k40-a1500 paper-k20-a1000 paper-k20-a1500 paper-k20-a2000}"
jobs=()
for seed in $(seq 1 "$SEEDS"); do
  for sc in $SCENARIOS; do jobs+=("$sc $seed"); done
done
printf '%s\n' "${jobs[@]}" | xargs -P "${JOBS:-2}" -L 1 bash -c '
  sc=$0 seed=$1 out=runs/ma-head-net/$0/seed$1
  job="${FROM_JOBS:-}/$sc/ma-head-net/seed$seed"
  if [ -n "${EXPORT:-}" ]; then
    "$TRAINER" export --scenario "$sc" --method ma-head-net \
      --episodes "${EPISODES:-1000}" --steps "${STEPS:-1000}" --seed "$seed" \
      --profile "${PROFILE:-default}" --threads 1 --out "$out" > "$out/export.log" 2>&1 \
      || { echo "FAILED: $out (see $out/export.log)"; exit 1; }
    tail -1 "$out/export.log"; exit 0
  fi
  if [ -f "$out/manifest.json" ]; then echo "done: $out"; exit 0; fi
  mkdir -p "$out"
  if [ -n "${FROM_JOBS:-}" ] && [ -f "$job/manifest.json" ] && [ -f "$job/policy.q8" ]; then
    cp "$job"/{policy.q8,policy.safetensors,metrics.csv,validation.csv,manifest.json} "$out/"
    echo "taken from the experiment job $job -> $out"; exit 0
  fi
  echo "training ma-head-net on $sc, seed $seed -> $out"
  "$TRAINER" train --scenario "$sc" --method ma-head-net \
    --episodes "${EPISODES:-1000}" --steps "${STEPS:-1000}" --seed "$seed" \
    --profile "${PROFILE:-default}" --threads 1 --out "$out" --resume --quiet > "$out/train.log" 2>&1 \
    || { echo "FAILED: $out (see $out/train.log)"; exit 1; }
  tail -1 "$out/train.log"'
for sc in $SCENARIOS; do
  for seed in $(seq 1 "$SEEDS"); do
    run="runs/ma-head-net/$sc/seed$seed"
    res="results/training/ma-head-net/$sc/seed$seed"
    mkdir -p "$res"
    cp "$run/manifest.json" "$run/metrics.csv" "$run/validation.csv" "$res/"
  done
  mkdir -p "models/$sc/ma-head-net"
  cp runs/ma-head-net/"$sc"/seed1/{policy.q8,policy.safetensors,manifest.json,metrics.csv,validation.csv} \
    "models/$sc/ma-head-net/"
done
