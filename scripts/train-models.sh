#!/usr/bin/env bash
# Trains the shipped MA-HEAD-Net models with the paper's full protocol (1000 episodes of 1000
# steps, seed 1) into models/<scenario>/ma-head-net/, and the learned baselines at K=20, d=1000
# into runs/k20-a1000/<method>/. Resumable: rerun it after an interruption and every run
# continues from its last checkpoint; finished runs (manifest.json present) are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p trainer
T=target/release/trainer
run() { # scenario method outdir
  if [ -f "$3/manifest.json" ]; then echo "done: $3"; return; fi
  echo "training $2 on $1 -> $3"
  "$T" train --scenario "$1" --method "$2" --episodes "${EPISODES:-1000}" --steps "${STEPS:-1000}" --seed 1 --out "$3" --resume --quiet
}
for sc in paper-k20-a1000 paper-k20-a1500 paper-k40-a1000 paper-k40-a1500 paper-k20-a2000; do
  run "$sc" ma-head-net "models/$sc/ma-head-net"
done
for m in mappo fixed-gate happo lstm-mappo; do
  run paper-k20-a1000 "$m" "runs/k20-a1000/$m"
done
