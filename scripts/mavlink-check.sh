#!/usr/bin/env bash
# The MAVLink companion bridge (companion/) against pymavlink, the reference implementation
# (from PyPI, into a venv: target/mavlink/venv), acting as the two autopilots of a K = 20
# swarm over UDP:
#   1. host-sim flies 30 slots with the shipped model and records its trace and every view
#      (--dump-views);
#   2. the bridge runs for UAV 0 (system id 1; UAV 1 is system id 2) with those views;
#   3. scripts/mavlink_check.py, as both autopilots (their clocks 7 h apart), reports each
#      slot's positions from the trace (LOCAL_POSITION_NED, and GLOBAL_POSITION_INT for UAV 1,
#      alone at slot 10), heartbeats and a TIMESYNC request, sends garbage, a message of no
#      known dialect and a CRC failure, then silences UAV 1 from slot 21 on; it decodes every
#      setpoint and checks it against the move host-sim flew (slots 1-20, both under the
#      liveness monitor), the positions in the bridge's views, the timesync reply, the
#      counters, and that the silent partner ages, then leaves the view after the loss
#      timeout (3 slots) with the rule prior deciding.
# Needs python3 with venv (Debian: python3-venv), network access to PyPI the first time.
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/mavlink
mkdir -p "$out"
if [ ! -x "$out/venv/bin/python" ] || ! "$out/venv/bin/python" -c 'import pymavlink' 2>/dev/null; then
  python3 -m venv "$out/venv"
  "$out/venv/bin/pip" install -q "pymavlink==2.4.50"
fi
cargo build --release -q -p host-sim -p companion
m=models/paper-k20-a1000/ma-head-net/policy.q8
target/release/host-sim run --scenario paper-k20-a1000 --set T=30 --episodes 1 --seed 7 \
  --policy "model:$m" --trace "$out/trace.jsonl" --dump-views "$out/views.bin" > /dev/null 2> "$out/host-sim.err"
port=$((20000 + RANDOM % 20000))
target/release/companion --scenario paper-k20-a1000 --set T=30 --model "$m" --views "$out/views.bin" \
  --uav 0 --sysids 1,2 --listen "127.0.0.1:$port" --loss-slots 3 --origin 47.0,8.0 --slots 30 --idle-s 20 \
  > "$out/decisions.jsonl" 2> "$out/companion.err" &
bridge=$!
MAVLINK20=1 "$out/venv/bin/python" scripts/mavlink_check.py "127.0.0.1:$port" "$out/trace.jsonl" \
  "$out/decisions.jsonl" || { kill "$bridge" 2>/dev/null; cat "$out/companion.err" >&2; exit 1; }
wait "$bridge"
tail -1 "$out/companion.err"
MAVLINK20=1 "$out/venv/bin/python" scripts/mavlink_check.py --counters "$out/companion.err"
