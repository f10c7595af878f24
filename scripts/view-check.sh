#!/usr/bin/env bash
# `host-sim view` where its users meet it: the replay page in a real browser (Debian's
# Chromium, driven by Playwright from PyPI: no console error, no network request, the slider
# and play, UAV positions equal to the trace's) and the MCAP file read back by the `mcap`
# package from PyPI (counts and values equal to the trace's). A two-UAV K=20 flight of the
# shipped model with decisions, a UAV lost at slot 150 and the monitor on. Installs Chromium
# (apt) and a venv (target/view/venv) when missing. SCREENSHOT=FILE keeps the page's picture
# (docs/view-replay.png was taken so).
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/view
mkdir -p "$out"
if ! command -v chromium >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null \
    || { echo "error: cannot install Debian's chromium" >&2; exit 1; }
fi
if [ ! -x "$out/venv/bin/python" ] || ! "$out/venv/bin/python" -c 'import playwright, mcap' 2>/dev/null; then
  python3 -m venv "$out/venv"
  "$out/venv/bin/pip" install -q "playwright==1.66.1" "mcap==1.6.0" \
    || { echo "error: cannot install playwright and mcap from PyPI" >&2; exit 1; }
fi
cargo build -q --release -p host-sim
sim=target/release/host-sim
"$sim" run --scenario paper-k20-a1000 --policy model:models/paper-k20-a1000/ma-head-net/policy.q8 \
  --episodes 1 --seed 3 --set T=300 --set faults.loss_uav=1 --set faults.loss_slot=150 \
  --trace "$out/flight.jsonl" --trace-decisions >/dev/null
"$sim" view "$out/flight.jsonl" --html "$out/flight.html" --mcap "$out/flight.mcap" --png "$out/flight.png"
"$out/venv/bin/python" scripts/view_browser.py "$out/flight.html" "$out/flight.jsonl" \
  --screenshot "${SCREENSHOT:-$out/replay.png}"
"$out/venv/bin/python" scripts/view_mcap.py "$out/flight.mcap" "$out/flight.jsonl"
