#!/usr/bin/env bash
# Did the hand-written PPO update change what the trainer learns? Trains MA-HEAD-Net and MAPPO
# at paper-k20-a1000 (full protocol, 1000 episodes, one thread per run) for 5 seeds with the
# trainer of OLD_REV (candle autodiff; default: the last commit before the hand-written update) and
# with this checkout's trainer, two runs at a time, then writes results/training-speed/:
# distribution.md (held-out greedy P1 per trainer and method: mean, stratified bootstrap 95 %
# interval, whether each mean lies inside the other's interval; training times),
# curves.svg (learning curves overlaid) and runs.csv (per run: seed, time, P1).
# Also times one K=40 MA-HEAD-Net run of each trainer. About 25 minutes on 2 cores; not in CI.
# Usage: scripts/distribution-check.sh [RUNS_DIR]   (OLD_REV=rev, SEEDS="1 2 3 4 5", EPISODES=1000)
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-runs/distribution-check}"
OLD_REV="${OLD_REV:-ea15fc3}"
SEEDS="${SEEDS:-1 2 3 4 5}"
EPISODES="${EPISODES:-1000}"
mkdir -p "$RUNS"
RUNS="$(cd "$RUNS" && pwd)"

cargo build --release -q -p trainer
cp target/release/trainer "$RUNS/trainer-new"
if [ ! -x "$RUNS/trainer-old" ]; then
  rm -rf "$RUNS/old-src"
  git worktree add -f --detach "$RUNS/old-src" "$OLD_REV" >/dev/null
  (cd "$RUNS/old-src" && cargo build --release -q -p trainer --target-dir "$RUNS/old-target")
  cp "$RUNS/old-target/release/trainer" "$RUNS/trainer-old"
  git worktree remove --force "$RUNS/old-src"
fi

# One line per run: trainer scenario method seed. Old and new interleaved, so that each
# trainer's runs share the machine alike.
jobs=()
for seed in $SEEDS; do
  for method in ma-head-net mappo; do
    for t in old new; do jobs+=("$t paper-k20-a1000 $method $seed"); done
  done
done
for t in old new; do jobs+=("$t paper-k40-a1000 ma-head-net 1"); done

run_one() {
  local t=$1 scenario=$2 method=$3 seed=$4
  local out="$RUNS/$t/$scenario/$method/seed$seed"
  [ -f "$out/manifest.json" ] && return 0
  rm -rf "$out" && mkdir -p "$out"
  "$RUNS/trainer-$t" train --scenario "$scenario" --method "$method" --seed "$seed" \
    --episodes "$EPISODES" --threads 1 --quiet --out "$out" >"$out/stdout.txt"
  echo "done: $t $scenario $method seed $seed ($(tail -1 "$out/stdout.txt" | grep -o 'in [0-9]* s'))"
}
export -f run_one
export RUNS EPISODES
printf '%s\n' "${jobs[@]}" | xargs -P 2 -L 1 bash -c 'run_one "$@"' _

python3 scripts/distribution_check.py "$RUNS" results/training-speed
