#!/usr/bin/env bash
# The tuning of issue 24, decided on validation episodes only: every learned method gets the
# same number of tried configurations of its own knobs (5), each trained with the full
# protocol (EPISODES=1000, default profile, observation layout 3) at SCENARIO for SEEDS, JOBS at
# a time, one thread each, into RUNS_DIR/<method>/<config>/seed<s>/. Three shared checks come
# beside them (MA-HEAD-Net without fault randomization, and with layouts 1 and 2). Then
# scripts/tune_summary.py reads only the runs' validation.csv (never the
# held-out evaluation in manifest.json) and writes results/tuning/{table.md,choice.json}.
# Resumable: finished runs (manifest.json present) are skipped, the others resume from their
# last checkpoint. About an hour on 2 cores; not in CI.
# Usage: scripts/tune.sh [RUNS_DIR]   (SEEDS="1 2 3", SCENARIO=paper-k20-a1000, EPISODES, JOBS)
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-runs/tune}"
SEEDS="${SEEDS:-1 2 3}"
SCENARIO="${SCENARIO:-paper-k20-a1000}"
EPISODES="${EPISODES:-1000}"
cargo build --release -q -p trainer
mkdir -p "$RUNS"
# Its own copy of the binary: a rebuild while the runs go on cannot change them.
[ -x "$RUNS/trainer" ] || cp target/release/trainer "$RUNS/trainer"

CONFIGS="$(grep -v '^#' scripts/tune-configs.txt)
${EXTRA_CONFIGS:-}"

jobs=()
for seed in $SEEDS; do
  while read -r method name flags; do
    [ -n "$method" ] && jobs+=("$seed $method $name $flags")
  done <<< "$CONFIGS"
done

run_one() {
  local seed=$1 method=$2 name=$3
  shift 3
  local out="$RUNS/$method/$name/seed$seed"
  [ -f "$out/manifest.json" ] && return 0
  mkdir -p "$out"
    "$RUNS/trainer" train --scenario "$SCENARIO" --method "$method" --seed "$seed" \
    --episodes "$EPISODES" --threads 1 --quiet --resume --out "$out" "$@" >"$out/stdout.txt" 2>&1 \
    || { echo "FAILED: $out (see $out/stdout.txt)"; return 1; }
  echo "done: $method $name seed $seed ($(tail -1 "$out/stdout.txt" | grep -o 'in [0-9]* s'))"
}
export -f run_one
export RUNS EPISODES SCENARIO
printf '%s\n' "${jobs[@]}" | xargs -P "${JOBS:-2}" -L 1 bash -c 'run_one "$@"' _

python3 scripts/tune_summary.py "$RUNS" results/tuning
