#!/usr/bin/env bash
# A learning regression is one command away: trains MA-HEAD-Net for 150 episodes at
# paper-k40-a1000 (default profile unless PROFILE=paper; extra `trainer train` flags after the
# output directory, e.g. `--hyper entropy=0`) and prints its greedy and sampled objective P1
# next to Rule-Only's (its own prior) on the same 20 held-out episodes, and the rule reliance
# 1 - zeta per UAV and head over the last 50 training episodes (a gate at 0 or 1 has
# saturated; the gate prior keeps them off the ends). Not part of CI (about 2 minutes here). Usage: scripts/learning-check.sh [OUT_DIR] [trainer train flags...]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-runs/learning-check}"
shift || true
cargo build --release -q -p trainer
rm -rf "$OUT"
target/release/trainer train --scenario paper-k40-a1000 --method ma-head-net \
  --episodes "${EPISODES:-150}" --seed "${SEED:-1}" --profile "${PROFILE:-default}" \
  --threads 1 --out "$OUT" --quiet "$@" >/dev/null
python3 - "$OUT/manifest.json" "$OUT/metrics.csv" <<'PY'
import csv, json, sys
m = json.load(open(sys.argv[1]))
rows_csv = list(csv.DictReader(open(sys.argv[2])))[-50:]
rows = [("ma-head-net greedy f32", m["eval_f32"]), ("ma-head-net greedy int8", m["eval_int8"]),
        ("ma-head-net sampled f32", m["eval_sampled"]), ("rule-only", m["eval_rule_only"])]
sel = m["selection"]
print(f"{m['scenario']['name']}, {m['episodes']} episodes, profile {m['profile']}, "
      f"exported: {sel['rule']} (episode {sel['episode']}), kappa {m['kappa'][0]}")
print(f"{'policy':<26} {'objective P1':>18} {'return':>12}")
for name, r in rows:
    if r is None:
        continue
    print(f"{name:<26} {r['objective'][0]:>10.1f} ± {r['objective'][1]:<6.1f} {r['return'][0]:>12.0f}")
for u in range(m["scenario"]["num_uavs"]):
    rel = [sum(float(r[f"reliance_u{u}_{h}"]) for r in rows_csv) / len(rows_csv) for h in ("sch", "tra", "int")]
    print(f"rule reliance UAV {u} (last {len(rows_csv)} episodes): sch {rel[0]:.2f}  tra {rel[1]:.2f}  int {rel[2]:.2f}"
          f"  (gate prior {m['hyper'].get('gate_prior', 0)})")
ratio = m["eval_int8"]["objective"][0] / m["eval_rule_only"]["objective"][0]
print(f"int8 greedy / rule-only = {ratio:.3f} ({'ok' if ratio <= 1.0 else 'WORSE than its prior'})")
PY
