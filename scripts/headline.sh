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
# The tuning ran each method's chosen configuration at paper-k20-a1000 with the same flags,
# seeds and binary as these jobs: its runs are these jobs' training (TUNE_RUNS, default
# runs/tune; results/tuning/choice.json names the configurations), copied in, not trained
# again. MA-HEAD-Net's seed 1 is trained again anyway, and its metrics.csv (but the wall-clock
# column) and policy.q8 must equal the tuning run's byte for byte.
TUNE_RUNS="${TUNE_RUNS:-runs/tune}"
if [ -f results/tuning/choice.json ] && [ -d "$TUNE_RUNS" ]; then
  python3 - "$TUNE_RUNS" "$OUT/jobs/paper-k20-a1000" <<'PY'
import json, os, shutil, sys
runs, jobs = sys.argv[1:]
for method, c in json.load(open("results/tuning/choice.json")).items():
    for s in range(1, c["seeds"] + 1):
        src, dst = f"{runs}/{method}/{c['config']}/seed{s}", f"{jobs}/{method}/seed{s}"
        if (method, s) == ("ma-head-net", 1) or not os.path.exists(f"{src}/manifest.json"):
            continue
        if not os.path.exists(f"{dst}/manifest.json"):
            os.makedirs(dst, exist_ok=True)
            for f in os.listdir(src):
                if f.endswith((".json", ".csv", ".safetensors", ".q8")) and not f.startswith("checkpoint"):
                    shutil.copy(f"{src}/{f}", dst)
            print(f"reused {src} -> {dst}")
PY
fi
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
c=$(python3 -c 'import json; print(json.load(open("results/tuning/choice.json"))["ma-head-net"]["config"])' 2>/dev/null || true)
if [ -n "$c" ] && [ -f "$TUNE_RUNS/ma-head-net/$c/seed1/metrics.csv" ]; then
  # Every column but the last (wall_s, the wall clock), and the exported policy.
  diff <(rev "$TUNE_RUNS/ma-head-net/$c/seed1/metrics.csv" | cut -d, -f2- | rev) \
    <(rev "$OUT/jobs/paper-k20-a1000/ma-head-net/seed1/metrics.csv" | cut -d, -f2- | rev) >/dev/null \
    && cmp -s "$TUNE_RUNS/ma-head-net/$c/seed1/policy.q8" "$OUT/jobs/paper-k20-a1000/ma-head-net/seed1/policy.q8" \
    && echo "reproduced: the job's training and policy equal the tuning run's byte for byte" \
    || echo "NOT reproduced: the job's training differs from the tuning run's"
fi
"$TRAINER" experiment reward-convergence --seeds "$SEEDS" --out "$OUT" --collect --quiet
mkdir -p results/learning-v2
"$TRAINER" stats --jobs "$OUT/jobs" --point paper-k20-a1000 --point paper-k20-a1500 \
  --point paper-k40-a1000 --point paper-k40-a1500 --out results/learning-v2/headline.md
cat results/learning-v2/headline.md
