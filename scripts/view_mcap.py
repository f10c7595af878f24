#!/usr/bin/env python3
"""An MCAP file of `host-sim view --mcap`, read back with the `mcap` package (PyPI, the
format's reference reader): every topic has one message per slot (per UAV for the UAV
topics), schemas are JSON Schema, message times are (t - 1) tau, and every value equals the
trace's: UAV positions, energy, served GT and move, the P1 term and each GT's LP AoI.

    python3 scripts/view_mcap.py FILE.mcap TRACE.jsonl [--episode N]

Exit 0 when every check holds, 1 with the first failed check otherwise."""
import argparse
import json
import sys
from collections import Counter

from mcap.reader import make_reader


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mcap", help="the file host-sim view --mcap wrote")
    ap.add_argument("trace", help="the trace it was written from")
    ap.add_argument("--episode", type=int, default=0, help="the episode it holds")
    a = ap.parse_args()
    header, slots = None, []
    with open(a.trace) as f:
        for line in f:
            rec = json.loads(line)
            if rec["kind"] == "header":
                header = rec
            elif rec["kind"] == "slot" and rec["episode"] == a.episode:
                slots.append(rec)
    tau = header["scenario"]["tau_s"]
    n_uav = len(slots[0]["uavs"])
    counts, problems = Counter(), []
    with open(a.mcap, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            counts[topic] += 1
            if schema.encoding != "jsonschema" or channel.message_encoding != "json":
                problems.append(f"{topic}: encodings {schema.encoding}/{channel.message_encoding}")
            body = json.loads(message.data)
            if topic == "/aoi":
                s = slots[body["t"] - 1]
                want = [g["aoi_lp"] for g in s["gts"]]
                if body["lp"] != want or body["objective"] != s["objective"]:
                    problems.append(f"/aoi at t = {body['t']}: not the trace's")
                if message.log_time != round((s["t"] - 1) * tau * 1e9):
                    problems.append(f"/aoi at t = {body['t']}: log time {message.log_time}")
            elif topic.endswith("/state"):
                u = int(topic.split("/")[2])
                tr = slots[body["t"] - 1]["uavs"][u]
                got = (body["x"], body["y"], body["energy_j"], body["gt"], body["move"])
                want = (tr["x"], tr["y"], tr["energy_j"], -1 if tr["gt"] is None else tr["gt"], tr["move"])
                if got != want:
                    problems.append(f"{topic} at t = {body['t']}: {got} != {want}")
            elif topic.startswith("/uav/"):
                u = int(topic.split("/")[2])
                t = message.log_time // round(tau * 1e9) + 1
                p = body["pose"]["position"]
                tr = slots[t - 1]["uavs"][u]
                if (p["x"], p["y"]) != (tr["x"], tr["y"]):
                    problems.append(f"{topic} at t = {t}: ({p['x']}, {p['y']})")
            elif topic == "/scene":
                uavs = [e for e in body["entities"] if e["id"] == "uavs"][0]
                if len(uavs["spheres"]) != n_uav:
                    problems.append("/scene: not one sphere per UAV")
    want = {"/scene": len(slots), "/aoi": len(slots)}
    for u in range(n_uav):
        want[f"/uav/{u}"] = want[f"/uav/{u}/state"] = len(slots)
    print(f"{sum(counts.values())} messages: " + ", ".join(f"{t} {n}" for t, n in sorted(counts.items())))
    if dict(counts) != want:
        sys.exit(f"message counts {dict(counts)} != {want}")
    if problems:
        sys.exit(f"{len(problems)} mismatches, first: {problems[0]}")
    print("every message equals the trace")


if __name__ == "__main__":
    main()
