#!/usr/bin/env bash
# The four headline points with the final recipe (issue 24's judgement, the first part of the
# experiments' re-run): every method, SEEDS seeds (default 5), the full protocol, into
# OUT/jobs/ (default results/experiments-v2), JOBS at a time (default 2), one thread each.
# MA-HEAD-Net and Fixed-Gate first, seed by seed, then the other methods. Each learned job
# trains with its method's default-profile values (`Hyper::for_method`, the tuning's choices).
# Resumable: finished jobs are skipped, a job in training resumes from its checkpoint. Then
# collects the figures and writes results/learning-v2/headline.md with `trainer stats`.
# About 2 hours on 2 cores; not in CI.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-results/experiments-v2}"
SEEDS="${SEEDS:-5}"
cargo build --release -q -p trainer
mkdir -p "$OUT" runs
# Its own copy of the binary: a rebuild while the jobs go on cannot change them.
[ -x runs/headline-trainer ] || cp target/release/trainer runs/headline-trainer
export TRAINER="$PWD/runs/headline-trainer"
"$TRAINER" experiment reward-convergence --seeds "$SEEDS" --out "$OUT" --emit-jobs
list="$OUT/jobs-reward-convergence.txt"
{
  for s in $(seq 1 "$SEEDS"); do
    grep -E "/(ma-head-net|fixed-gate)/seed$s'" "$list" || true
  done
  for s in $(seq 1 "$SEEDS"); do
    grep -vE "/(ma-head-net|fixed-gate)/" "$list" | grep "/seed$s'" || true
  done
} > "$OUT/jobs-ordered.txt"
xargs -P "${JOBS:-2}" -d '\n' -I{} bash -c '{} --quiet' < "$OUT/jobs-ordered.txt"
"$TRAINER" experiment reward-convergence --seeds "$SEEDS" --out "$OUT" --collect --quiet
mkdir -p results/learning-v2
"$TRAINER" stats --jobs "$OUT/jobs" --point paper-k20-a1000 --point paper-k20-a1500 \
  --point paper-k40-a1000 --point paper-k40-a1500 --out results/learning-v2/headline.md
cat results/learning-v2/headline.md
