#!/usr/bin/env bash
# Issue 39: 5 seeds (was 3) at every sweep point whose verdict lies within an interval's edge.
# With three seeds that is every point of the four sweeps that is not a headline scenario
# (vs area at d = 500 and 2000, the burstiness, bandwidth and overhead sweeps: a comparison
# of each has an interval end within a tenth of its width of 0). Trains seeds 4 and 5 of every
# method there with trainer version 4, the second round's (runs/headline-trainer, the copy
# scripts/headline.sh keeps; built from the version-4 commit if missing), JOBS at a time
# (default 2), resumable (finished jobs are skipped, a job in training resumes from its
# checkpoint). It only trains: collect afterwards with this version's statistics,
#   trainer experiment <name> --out results/experiments-v2 --collect --trainer-version 4
# then `python3 scripts/readme_tables.py`. About 6 hours on 2 cores; not in CI.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-results/experiments-v2}"
T=runs/headline-trainer
export TRAINER="$PWD/$T"
[ -x "$T" ] || { echo "error: $T (trainer version 4) is missing: build commit 3020460 and copy its release trainer there" >&2; exit 1; }
for e in vs-area vs-burstiness vs-bandwidth vs-overhead; do
  "$T" experiment "$e" --seeds 5 --out "$OUT" --emit-jobs >/dev/null
  # Seeds 4 and 5 only, heuristics first (seconds each), then the learned methods.
  grep -E "/seed[45]'" "$OUT/jobs-$e.txt" | grep -vE "/(ma-head-net|fixed-gate|mappo|happo|lstm-mappo)/" || true
  grep -E "/seed[45]'" "$OUT/jobs-$e.txt" | grep -E "/(ma-head-net|fixed-gate|mappo|happo|lstm-mappo)/" || true
done > "$OUT/jobs-edge-seeds.txt"
echo "$(wc -l < "$OUT/jobs-edge-seeds.txt") jobs (finished ones are skipped)"
xargs -P "${JOBS:-2}" -d '\n' -I{} bash -c '{} --quiet' < "$OUT/jobs-edge-seeds.txt"
