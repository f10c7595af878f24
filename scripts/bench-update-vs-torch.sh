#!/usr/bin/env bash
# The PPO update against PyTorch on the same networks, losses and steps, side by side: PAIRS
# alternating pairs (default 3) of `cargo bench -p trainer --bench ppo_update` (the
# hand-written update, `hand/…`) and `scripts/bench_ppo_torch.py`, one thread each, then the
# ratio per pair at K=20 and K=40. Needs PyTorch for the Python on PATH (or PYTHON=…):
# `pip install torch`. Not in CI (about 3 minutes a pair).
# Usage: scripts/bench-update-vs-torch.sh   (PAIRS=3, PYTHON=python3)
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3}"
"$PY" -c "import torch" 2>/dev/null || { echo "error: $PY has no torch (pip install torch)" >&2; exit 1; }
export RAYON_NUM_THREADS=1
cargo bench -q -p trainer --bench ppo_update --no-run >/dev/null 2>&1
ms() { # criterion's median of a benchmark id, in ms
  awk -v id="ppo_update/$1" '$0 == id {getline; for (i = 1; i <= NF; i++) if ($i == "time:") { v = $(i + 3); u = $(i + 4); break }
    if (u == "s") v *= 1000; if (u == "µs") v /= 1000; print v; exit}'
}
for p in $(seq "${PAIRS:-3}"); do
  ours=$(cargo bench -q -p trainer --bench ppo_update -- "hand/paper-k[24]0-a1000$" 2>&1)
  torch=$("$PY" scripts/bench_ppo_torch.py --updates 30)
  o20=$(echo "$ours" | ms "hand/paper-k20-a1000"); o40=$(echo "$ours" | ms "hand/paper-k40-a1000")
  t20=$(echo "$torch" | awk '/^K=20/ {print $2}'); t40=$(echo "$torch" | awk '/^K=40/ {print $2}')
  awk -v p="$p" -v a="$o20" -v b="$t20" -v c="$o40" -v d="$t40" 'BEGIN {
    printf "pair %d: K=20 ours %.1f ms, PyTorch %.1f ms, ratio %.2f; K=40 ours %.1f ms, PyTorch %.1f ms, ratio %.2f\n", p, a, b, a / b, c, d, c / d }'
done
