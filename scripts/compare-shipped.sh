#!/usr/bin/env bash
# The shipped MA-HEAD-Net (3 training seeds, full protocol) against its own prior and the
# heuristics, each seed on its own 20 held-out evaluation episodes (the manifest's): the
# model's figures (int8 greedy, f32 greedy, f32 sampled) and Rule-Only's come from the
# manifests in results/training/ma-head-net/<scenario>/seed<s>/, the heuristics are flown by
# host-sim on the same episodes. Prints Markdown tables (objective P1 and the ratio to the
# best other method; then AoI and PSR; then int8 against f32 per run: agreement per head and
# the P1 difference). Usage: scripts/compare-shipped.sh [RESULTS_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p host-sim
exec python3 scripts/compare_shipped.py "${1:-results/training/ma-head-net}"
