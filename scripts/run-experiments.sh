#!/usr/bin/env bash
# The paper's figures (then the robustness experiments) with the full protocol and the
# current trainer, resumable: the four
# headline scenarios (reward convergence, and the vs-area points they share) with 3 seeds,
# everything else with 1. Rerun it after an interruption: finished jobs are skipped, a job in
# training resumes from its checkpoint. JOBS (default: one per core) jobs run at once.
# The shipped models' runs are the MA-HEAD-Net jobs of the same (point, seed): copy
# runs/ma-head-net/<scenario>/seed<s>/ to results/experiments/jobs/<scenario>/ma-head-net/seed<s>/
# first to save their training (scripts/train-models.sh makes them).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p trainer
T=target/release/trainer
OUT="${OUT:-results/experiments}"
jobs=(); [ -n "${JOBS:-}" ] && jobs=(--jobs "$JOBS")
# Seed 1 of every headline job first (each figure gets all its methods soonest), then seeds 2-3.
"$T" experiment reward-convergence --seeds 1 --out "$OUT" "${jobs[@]}" || true
"$T" experiment reward-convergence --seeds 3 --out "$OUT" "${jobs[@]}"
"$T" experiment all --out "$OUT" "${jobs[@]}"
# Then the robustness experiments (not in the paper; their learned methods mostly reuse the
# K=20, d=1000 jobs above).
"$T" experiment robustness --out "$OUT" "${jobs[@]}"
