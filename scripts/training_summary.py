#!/usr/bin/env python3
"""Summarizes training runs: per run, mean return of the first 10 episodes, of the last 50,
and the greedy evaluation (f32 and int8) from its manifest. Usage:
    scripts/training_summary.py DIR [DIR ...]
"""
import csv, json, os, sys

def mean(xs):
    return sum(xs) / len(xs) if xs else float('nan')

print(f"{'run':48} {'first10 return':>15} {'last50 return':>14} {'eval obj f32':>13} {'eval obj int8':>14} {'LP AoI':>8} {'SP AoI':>8} {'LP PSR':>7} {'SP PSR':>7} {'train s':>8}")
for d in sys.argv[1:]:
    rows = list(csv.DictReader(open(os.path.join(d, 'metrics.csv'))))
    ret = [float(r['return']) for r in rows]
    m = json.load(open(os.path.join(d, 'manifest.json')))
    f = m['eval_f32']
    q = m.get('eval_int8')
    qo = f"{q['objective'][0]:14.1f}" if q else f"{'-':>14}"
    print(f"{d:48} {mean(ret[:10]):15.0f} {mean(ret[-50:]):14.0f} {f['objective'][0]:13.1f} {qo} {f['aoi_lp'][0]:8.1f} {f['aoi_sp'][0]:8.2f} {f['psr_lp'][0]:7.3f} {f['psr_sp'][0]:7.3f} {m['training_time_s']:8.0f}")
