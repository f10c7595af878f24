#!/usr/bin/env bash
# The paper's figures (then the robustness experiments) with the full protocol and the
# current trainer, resumable, into OUT (default results/experiments-v2): the four headline
# scenarios (reward convergence, and the sweep points equal to them) with 5 seeds, every other
# point with 3 (the protocol's seed plan, `trainer experiment --help`). One experiment is
# finished, every seed, before the next starts: a claim is judged only on a point with all its
# seeds (claims.md), so a finished figure is worth more than a first seed everywhere. Rerun
# it after an interruption: finished jobs are skipped, a job in training resumes from its
# checkpoint.
# JOBS (default: one per core) jobs run at once. scripts/headline.sh runs the headline
# scenarios first (and reuses the tuning's runs there); this script skips what it finished.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p trainer
# Its own copy of the binary: a rebuild while the jobs go on cannot change them.
T=runs/experiments-trainer
mkdir -p runs
[ -x "$T" ] || cp target/release/trainer "$T"
OUT="${OUT:-results/experiments-v2}"
jobs=(); [ -n "${JOBS:-}" ] && jobs=(--jobs "$JOBS")
"$T" experiment reward-convergence --out "$OUT" "${jobs[@]}"
# In the order `all` runs them (the full-protocol priority order), each collected when done.
for e in vs-area aoi-psr-convergence rule-reliance vs-overhead vs-burstiness vs-bandwidth; do
  "$T" experiment "$e" --out "$OUT" "${jobs[@]}"
done
# Then the robustness experiments (not in the paper; their learned methods mostly reuse the
# K=20, d=1000 jobs above).
"$T" experiment robustness --out "$OUT" "${jobs[@]}"
