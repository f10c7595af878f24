#!/usr/bin/env bash
# Builds the onboard test firmware for Cortex-M4F and checks it under QEMU (mps2-an386):
#   1. trainer writes a model (K=40, U=2, hidden 128, one shared actor), its blob (int8
#      weights, int16 activations) and golden vectors (expected decisions and digests
#      computed on the host);
#   2. the firmware links only if no panic path survives (see firmware/src/main.rs);
#   3. it must reproduce every golden vector bit for bit, and must fail on a corrupted one;
#   4. with ../shared/tools/qemu-insncount it reports instructions per decision, and it reports
#      flash and RAM;
#   5. steps 2-4 run twice: with the portable kernel and with the DSP kernel (`dsp`);
#   6. the integration guide's code (feature `integration-example`) links and decides a slot.
# Needs: qemu-system-arm, binutils-arm-none-eabi, gcc (installed by .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
fw="$root/target/fw"
mkdir -p "$fw"
K=${FW_K:-40}
HIDDEN=${FW_HIDDEN:-128}
# FW_NET=set: the GT-set network (blob format 4, K_max = FW_K, encoder FW_SET_H1 -> FW_SET_EMBED,
# context HIDDEN), checked against issue 42's budgets: the decision at K = 40 within 150 k
# instructions and at K = 128 within 400 k (DSP kernel), decide()'s stack plus the view within
# 32 KiB, flash with the model within 256 KiB.
NET=${FW_NET:-mlp}
SET_H1=${FW_SET_H1:-24}
SET_EMBED=${FW_SET_EMBED:-16}
# The MLP at the paper's scenarios (K = 20 or 40); the set network at any K from the K = 40 one.
if [ "$NET" = set ]; then scen=(--scenario paper-k40-a1000 --set "K=$K"); else scen=(--scenario "paper-k${K}-a1000"); fi

cargo build --release -q -p trainer
T="$root/target/release/trainer"
"$T" init "${scen[@]}" --hidden "$HIDDEN" --shared --seed 1 --net "$NET" --set-h1 "$SET_H1" --set-embed "$SET_EMBED" --out "$fw/model.safetensors" >/dev/null
"$T" quantize --model "$fw/model.safetensors" "${scen[@]}" --out "$fw/model.q8" >/dev/null
"$T" golden --model "$fw/model.q8" "${scen[@]}" --count 16 --out "$fw/golden.gld" >/dev/null
echo "firmware: network $NET, K = $K, hidden $HIDDEN$([ "$NET" = set ] && echo ", encoder 8 -> $SET_H1 -> $SET_EMBED")"

app="$root/firmware/target/thumbv7em-none-eabihf/release/onboard-fw"
# build GOLDEN [CARGO_FLAGS...]
build() {
  local golden=$1; shift
  (cd firmware && ONBOARD_FW_MODEL="$fw/model.q8" ONBOARD_FW_GOLDEN="$golden" cargo build --release -q "$@")
}
qemu() {
  timeout 300 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -display none -monitor none -serial none \
    -semihosting-config enable=on,target=native "$@" -kernel "$app"
}

# FW_QUICK=1 skips the checks that do not depend on the model (the negative control and the
# integration example), for the extra runs of one CI (the GT-set network's shapes).
QUICK=${FW_QUICK:-0}

# Negative control: one expected decision changed must make the firmware fail.
if [ "$QUICK" != 1 ]; then
python3 - "$fw/golden.gld" "$fw/golden-corrupt.gld" <<'PY'
import sys
b = bytearray(open(sys.argv[1], 'rb').read())
# The last vector's expected interval index (u16 at −8 from the end) gets another value.
b[-8] ^= 1
open(sys.argv[2], 'wb').write(b)
PY
build "$fw/golden-corrupt.gld"
if qemu > "$fw/negative.log" 2>&1; then
  echo "error: the firmware accepted a corrupted golden vector" >&2; cat "$fw/negative.log" >&2; exit 1
fi
grep -q "FAILED" "$fw/negative.log" || { echo "error: corrupted vector not reported" >&2; cat "$fw/negative.log" >&2; exit 1; }
echo "firmware: corrupted golden vector rejected (negative control ok)"
fi

plugin_src="$root/../shared/tools/qemu-insncount/insncount.c"
[ -f "$plugin_src" ] && gcc -shared -fPIC -O2 -o "$fw/libinsncount.so" "$plugin_src"
if [ "$NET" = set ]; then
  # Per GT 8 -> H1 -> E and the dot product; context (2E + G) -> C, query C -> E, head C -> 21
  # (G = 3 + 4 (U - 1) = 7 at U = 2).
  macs=$(( K * (8 * SET_H1 + SET_H1 * SET_EMBED + SET_EMBED) + HIDDEN * (2 * SET_EMBED + 7) + SET_EMBED * HIDDEN + 21 * HIDDEN ))
else
  macs=$(( HIDDEN * (3 + 2 + 6 * K) + HIDDEN * HIDDEN + (K + 1 + 9 + 8 + 3) * HIDDEN ))
fi

# check LABEL [CARGO_FLAGS...]: build with the golden vectors, run them, report the figures.
check() {
  local label=$1; shift
  build "$fw/golden.gld" "$@"
  local log="$fw/run-$label.log"
  if [ -f "$plugin_src" ]; then
    marker=$(arm-none-eabi-readelf -sW "$app" | awk '$8=="bench_marker"{print "0x"$2}')
    qemu -plugin "$fw/libinsncount.so,marker=$marker" > "$log" 2>&1 || { cat "$log"; exit 1; }
  else
    echo "note: $plugin_src not found; running without the instruction counter"
    qemu > "$log" 2>&1 || { cat "$log"; exit 1; }
  fi
  echo "== $label kernel"
  grep "^firmware:" "$log"
  grep -q "golden vectors bit-exact" "$log"
  if grep -q "^insncount: marker" "$log"; then
    # Markers per vector: 1 → 2 the complete decision; 3 → 4 observation, 4 → 5 masks,
    # 5 → 6 priors, 6 → 7 the network.
    awk -v macs="$macs" '
      /^insncount: marker/ { n++; gsub(/[(+]/, "", $7); m = (n - 1) % 7; d[m] += $7; c[m]++ }
      END {
        printf "decision (observation to action): %.0f instructions, %.2f per MAC (%d MACs)\n", d[1]/c[1], d[1]/c[1]/macs, macs
        printf "  observation %.0f, masks %.0f, priors %.0f, network %.0f (%.2f per MAC)\n", d[3]/c[3], d[4]/c[4], d[5]/c[5], d[6]/c[6], d[6]/c[6]/macs
      }' "$log" | tee "$fw/insn-$label.txt"
  fi
  golden=$(stat -c %s "$fw/golden.gld")
  model=$(stat -c %s "$fw/model.q8")
  arm-none-eabi-size -A "$app" | awk -v g="$golden" -v m="$model" '
    $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 }
    $1 == ".text" { text = $2 } $1 == ".bss" { bss = $2 } $1 == ".data" { data = $2 }
    END {
      printf "flash: %d bytes (.text %d + .rodata with the %d-byte model; golden vectors excluded) = %.1f KiB\n", flash - g, text, m, (flash - g) / 1024
      printf "static RAM of the test harness: .data %d + .bss %d bytes (onboard itself has no statics)\n", data, bss
    }' | tee "$fw/flash-$label.txt"
  if [ "$NET" = set ] && [ "$label" = dsp ]; then
    budget=$(( K <= 40 ? 150000 : 400000 ))
    insn=$(awk '/^decision/ { print $5 }' "$fw/insn-$label.txt" 2>/dev/null || true)
    stack=$(sed -n 's/.*decide() \([0-9]*\) bytes.*the view \([0-9]*\) bytes.*/\1 \2/p' "$log" | awk '{ print $1 + $2 }')
    flash=$(awk '/^flash:/ { print $2 }' "$fw/flash-$label.txt")
    echo "budgets: decision ${insn:-unmeasured} <= $budget instructions, decide() stack + view $stack <= 32768 bytes, flash $flash <= 262144 bytes"
    # FW_BUDGETS=report prints the budgets without failing (for trying a change that is
    # over); CI enforces them. The stack and flash budgets always hold.
    if [ -n "$insn" ] && [ "$insn" -gt "$budget" ]; then
      if [ "${FW_BUDGETS:-enforce}" = report ]; then echo "note: over the instruction budget (reported, not enforced)"
      else echo "error: over the instruction budget" >&2; exit 1; fi
    fi
    [ "$stack" -le 32768 ] || { echo "error: over the stack budget" >&2; exit 1; }
    [ "$flash" -le 262144 ] || { echo "error: over the flash budget" >&2; exit 1; }
  fi
}

# The portable reference kernel, then the DSP kernel (SXTB16/SMLAD): the same golden vectors
# must hold bit for bit with each.
check portable
check dsp --features dsp

# The integration guide's call sequence (onboard/examples/flight_controller/slot.rs) on the
# target: it links panic-free and decides one slot.
[ "$QUICK" = 1 ] && exit 0
build "$fw/golden.gld" --features integration-example
qemu > "$fw/run-integration.log" 2>&1 || { cat "$fw/run-integration.log"; exit 1; }
grep "integration example:" "$fw/run-integration.log" || { echo "error: the integration example did not decide" >&2; cat "$fw/run-integration.log" >&2; exit 1; }
