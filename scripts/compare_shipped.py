#!/usr/bin/env python3
"""Backs scripts/compare-shipped.sh (see there); the third table is int8 against f32 per run."""
import json, os, subprocess, sys

from seeds import eval_seed, mix  # the trainer's seed streams


HEURISTICS = ["aoi-sto-lite", "aoi-hungarian", "wi-lyap"]
KEYS = ["objective", "aoi_lp", "aoi_sp", "psr_lp", "psr_sp"]
root = sys.argv[1]
tables = []
runs = []  # (scenario, manifest) of every run, in table order
for sc in sorted(os.listdir(root)):
    per = {}  # method -> list of per-seed summaries
    for sd in sorted(os.listdir(os.path.join(root, sc))):
        with open(os.path.join(root, sc, sd, "manifest.json")) as f:
            m = json.load(f)
        runs.append((sc, m))
        n = m["eval_f32"]["episodes"]
        es = eval_seed(m["seed"])
        first = m["eval_f32"]["per_episode"][0]["seed"]
        assert first == mix(es ^ mix(0)), f"{sc}/{sd}: evaluation seeds differ"
        per.setdefault("ma-head-net int8", []).append(m["eval_int8"])
        per.setdefault("ma-head-net f32", []).append(m["eval_f32"])
        per.setdefault("ma-head-net f32 sampled", []).append(m["eval_sampled"])
        per.setdefault("rule-only", []).append(m["eval_rule_only"])
        out = subprocess.run(
            ["target/release/host-sim", "compare", "--scenario", sc, "--episodes", str(n),
             "--seed", str(es), "--json", "--policies", ",".join(HEURISTICS)],
            check=True, capture_output=True, text=True).stdout
        for r in json.loads(out):
            per.setdefault(r["policy"], []).append(r)
    tables.append((sc, per))

print("Objective P1 (lower is better): mean of the seeds' 20-episode means [per seed]; "
      "ratio = MA-HEAD-Net int8 / the best of Rule-Only and the heuristics.\n")
print("| scenario | MA-HEAD-Net int8 | f32 greedy | f32 sampled | Rule-Only | AoI-STO-Lite | AoI-Hungarian | WI-Lyap | ratio |")
print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
for sc, per in tables:
    mean = {k: sum(r["objective"][0] for r in v) / len(v) for k, v in per.items()}
    cells = []
    for k in ["ma-head-net int8", "ma-head-net f32", "ma-head-net f32 sampled", "rule-only"] + HEURISTICS:
        seeds = "/".join(f"{r['objective'][0]:.0f}" for r in per[k])
        cells.append(f"{mean[k]:.0f} [{seeds}]")
    best = min(mean[k] for k in ["rule-only"] + HEURISTICS)
    print(f"| {sc} | " + " | ".join(cells) + f" | {mean['ma-head-net int8'] / best:.2f} |")
print("\nAoI (s) and PSR, mean over the seeds:\n")
print("| scenario | policy | LP AoI | SP AoI | LP PSR | SP PSR |")
print("| --- | --- | ---: | ---: | ---: | ---: |")
for sc, per in tables:
    for k in ["ma-head-net int8", "rule-only"] + HEURISTICS:
        v = per[k]
        f = {key: sum(r[key][0] for r in v) / len(v) for key in KEYS}
        print(f"| {sc} | {k} | {f['aoi_lp']:.1f} | {f['aoi_sp']:.1f} | {f['psr_lp']:.3f} | {f['psr_sp']:.3f} |")
print("\nint8 against f32 per run (the manifests): greedy argmax agreement per head on 10 000 "
      "rollout decisions, and the objective P1 on the 20 evaluation episodes (int8 − f32, and "
      "the 95 % half-width of the f32 mean for scale):\n")
print("| scenario | seed | agreement sch / tra / int | P1 f32 | P1 int8 | int8 − f32 | ± f32 |")
print("| --- | ---: | --- | ---: | ---: | ---: | ---: |")
for sc, m in runs:
    a = " / ".join(f"{x:.4f}" for x in m["agreement"]["argmax_agreement"])
    f, q = m["eval_f32"]["objective"], m["eval_int8"]["objective"]
    d = 100 * (q[0] - f[0]) / f[0]
    print(f"| {sc} | {m['seed']} | {a} | {f[0]:.1f} | {q[0]:.1f} | {d:+.1f} % | {100 * f[1] / f[0]:.1f} % |")
