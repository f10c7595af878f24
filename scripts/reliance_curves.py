#!/usr/bin/env python3
"""Rule reliance 1 - zeta per UAV and head over training, for several configurations overlaid.

Reads RUN_DIR/metrics.csv (columns reliance_u<u>_<head>) of each run given as LABEL=DIR[,DIR...]
(one line per run, a configuration's runs in one colour) and writes one SVG of 2 x 3 panels
(UAV 0 and 1 x scheduling, trajectory, interval), 50-episode moving means.
Usage: scripts/reliance_curves.py OUT.svg TITLE LABEL=DIR[,DIR...] [LABEL=DIR...]
"""
import csv
import sys

from distribution_check import smooth  # the 50-episode moving mean

HEADS = ["sch", "tra", "int"]
NAMES = {"sch": "scheduling", "tra": "trajectory", "int": "interval"}
COLORS = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd"]


def load(d):
    with open(f"{d}/metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {(u, h): smooth([float(r[f"reliance_u{u}_{h}"]) for r in rows])
            for u in (0, 1) for h in HEADS}


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    out, title = sys.argv[1], sys.argv[2]
    configs = []
    for arg in sys.argv[3:]:
        label, dirs = arg.split("=", 1)
        configs.append((label, [load(d) for d in dirs.split(",")]))
    PW, PH, L, T, G = 300, 170, 50, 72, 40
    W, H = L + 3 * (PW + G), T + 2 * (PH + G) + 30
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="11">',
             f'<rect width="{W}" height="{H}" fill="white"/>',
             f'<text x="{W/2}" y="18" text-anchor="middle" font-size="14">{title}</text>']
    for k, (label, _) in enumerate(configs):
        x = L + 200 * k
        parts.append(f'<line x1="{x}" y1="40" x2="{x+24}" y2="40" stroke="{COLORS[k]}" stroke-width="2"/>')
        parts.append(f'<text x="{x+30}" y="44">{label}</text>')
    for u in (0, 1):
        for j, h in enumerate(HEADS):
            x0, y0 = L + j * (PW + G), T + u * (PH + G)
            X = lambda i, n: x0 + PW * i / max(n - 1, 1)
            Y = lambda v: y0 + PH * (1 - v)
            parts.append(f'<rect x="{x0}" y="{y0}" width="{PW}" height="{PH}" fill="none" stroke="black"/>')
            parts.append(f'<text x="{x0+PW/2}" y="{y0-4}" text-anchor="middle">UAV {u}, {NAMES[h]}</text>')
            for v in (0.0, 0.5, 1.0):
                parts.append(f'<line x1="{x0}" y1="{Y(v):.1f}" x2="{x0+PW}" y2="{Y(v):.1f}" stroke="#ddd"/>')
                parts.append(f'<text x="{x0-4}" y="{Y(v)+4:.1f}" text-anchor="end">{v:g}</text>')
            for k, (label, runs) in enumerate(configs):
                for r in runs:
                    ys = r[(u, h)]
                    pts = " ".join(f"{X(i, len(ys)):.1f},{Y(y):.1f}" for i, y in enumerate(ys) if i % 5 == 0)
                    parts.append(f'<polyline fill="none" stroke="{COLORS[k]}" stroke-width="1.3" stroke-opacity="0.8" points="{pts}"/>')
    parts.append(f'<text x="{W/2}" y="{H-8}" text-anchor="middle">training episode (0-1000); y: rule reliance 1 - zeta, 50-episode moving mean; one line per seed</text>')
    parts.append("</svg>")
    with open(out, "w") as f:
        f.write("\n".join(parts) + "\n")


if __name__ == "__main__":
    main()
