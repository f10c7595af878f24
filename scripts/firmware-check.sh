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

cargo build --release -q -p trainer
T="$root/target/release/trainer"
"$T" init --scenario "paper-k${K}-a1000" --hidden "$HIDDEN" --shared --seed 1 --out "$fw/model.safetensors" >/dev/null
"$T" quantize --model "$fw/model.safetensors" --scenario "paper-k${K}-a1000" --out "$fw/model.q8" >/dev/null
"$T" golden --model "$fw/model.q8" --scenario "paper-k${K}-a1000" --count 16 --out "$fw/golden.gld" >/dev/null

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

# Negative control: one expected decision changed must make the firmware fail.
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

plugin_src="$root/../shared/tools/qemu-insncount/insncount.c"
[ -f "$plugin_src" ] && gcc -shared -fPIC -O2 -o "$fw/libinsncount.so" "$plugin_src"
macs=$(( HIDDEN * (3 + 2 + 6 * K) + HIDDEN * HIDDEN + (K + 1 + 9 + 8 + 3) * HIDDEN ))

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
      }' "$log"
  fi
  golden=$(stat -c %s "$fw/golden.gld")
  model=$(stat -c %s "$fw/model.q8")
  arm-none-eabi-size -A "$app" | awk -v g="$golden" -v m="$model" '
    $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 }
    $1 == ".text" { text = $2 } $1 == ".bss" { bss = $2 } $1 == ".data" { data = $2 }
    END {
      printf "flash: %d bytes (.text %d + .rodata with the %d-byte model; golden vectors excluded) = %.1f KiB\n", flash - g, text, m, (flash - g) / 1024
      printf "static RAM of the test harness: .data %d + .bss %d bytes (onboard itself has no statics)\n", data, bss
    }'
}

# The portable reference kernel, then the DSP kernel (SXTB16/SMLAD): the same golden vectors
# must hold bit for bit with each.
check portable
check dsp --features dsp

# The integration guide's call sequence (onboard/examples/flight_controller/slot.rs) on the
# target: it links panic-free and decides one slot.
build "$fw/golden.gld" --features integration-example
qemu > "$fw/run-integration.log" 2>&1 || { cat "$fw/run-integration.log"; exit 1; }
grep "integration example:" "$fw/run-integration.log" || { echo "error: the integration example did not decide" >&2; cat "$fw/run-integration.log" >&2; exit 1; }
