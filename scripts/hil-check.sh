#!/usr/bin/env bash
# Hardware in the loop under QEMU: builds the HIL firmware (firmware/, feature `hil`) with a
# shipped model, flies `host-sim run --policy hil:qemu:FIRMWARE.elf@MODEL.q8` and checks that
# its trace is byte-identical to the native int8 path (`model:MODEL.q8`) on the same episodes,
# on the MPS2-AN386 and on the STM32F405 (`netduinoplus2`, the firmware built with
# `board-f405`: USART1 through stm32f4xx-hal);
# the same through `hil:serial` over a pseudo-terminal (QEMU's `-serial pty`); then the bad
# inputs: another model, another scenario, a dead QEMU, a missing port (exit 2, one line
# each), and damaged frames sent to the firmware (an error reply each, never silence).
#   scripts/hil-check.sh                 # CI: one 100-slot episode at K=20 (MLP) on each board,
#                                        # and at K=12 of a K_max = 20 GT-set network on random
#                                        # layouts
#   FULL=1 scripts/hil-check.sh          # 3 x 1000 slots at K=20 and K=40, with and without
#                                        # faults (MPS2), and 1000 slots at K=20 and K=40 (F405)
# Needs qemu-system-arm (installed by .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
out="$root/target/hil"
mkdir -p "$out"
cargo build --release -q -p host-sim
HS="$root/target/release/host-sim"
elf="$root/firmware/target/thumbv7em-none-eabihf/release/onboard-fw"

# build_fw MODEL TAG [FEATURES]: the HIL firmware with MODEL embedded (features `hil` and
# FEATURES, e.g. board-f405), copied to target/hil/<TAG>.elf
build_fw() {
  (cd firmware && ONBOARD_FW_MODEL="$root/$1" cargo build --release -q --features "hil${3:+,$3}")
  cp "$elf" "$out/$2.elf"
}

# equal SCENARIO MODEL [MACHINE:]ELF EPISODES SLOTS [--set ...]: traces of HIL and native, byte
# for byte.
equal() {
  local sc=$1 model=$2 fw=$3 eps=$4 slots=$5; shift 5
  local tag
  tag="$(basename "$fw" .elf)-$sc-$eps-$slots$(printf '%s' "$*" | tr -c 'a-z0-9' '_')"
  local t0 t1
  t0=$(date +%s.%N)
  "$HS" run --scenario "$sc" --set "T=$slots" "$@" --episodes "$eps" --seed 7 \
    --policy "hil:qemu:$fw@$model" --trace "$out/$tag.hil.jsonl" > "$out/$tag.hil.txt" 2>&1
  t1=$(date +%s.%N)
  "$HS" run --scenario "$sc" --set "T=$slots" "$@" --episodes "$eps" --seed 7 \
    --policy "model:$model" --trace "$out/$tag.native.jsonl" > "$out/$tag.native.txt" 2>&1
  if ! cmp -s "$out/$tag.hil.jsonl" "$out/$tag.native.jsonl"; then
    echo "error: $sc $*: the HIL trace differs from the native int8 path's" >&2; exit 1
  fi
  printf 'hil: %s, %s %s, %s x %s slots: traces byte-identical, sha256 %s, %.1f ms per slot (HIL run incl. QEMU start)\n' \
    "${fw/$root\//}" "$sc" "$*" "$eps" "$slots" "$(sha256sum < "$out/$tag.hil.jsonl" | cut -c1-16)" \
    "$(awk -v a="$t0" -v b="$t1" -v n="$((eps * slots))" 'BEGIN { print (b - a) * 1000 / n }')"
}

# refused EXPECTED-TEXT ARGS...: host-sim must exit 2 with one line containing the text.
refused() {
  local want=$1; shift
  set +e
  "$HS" run --episodes 1 --set T=5 "$@" > "$out/refused.out" 2> "$out/refused.err"
  local code=$?
  set -e
  if [ "$code" != 2 ] || ! grep -q "$want" "$out/refused.err" || [ "$(wc -l < "$out/refused.err")" != 1 ]; then
    echo "error: expected exit 2 and one line with '$want', got $code:" >&2; cat "$out/refused.err" >&2; exit 1
  fi
  echo "hil: refused as expected: $(cat "$out/refused.err")"
}

m20=models/paper-k20-a1000/ma-head-net/policy.q8
m40=models/paper-k40-a1000/ma-head-net/policy.q8
build_fw "$m20" k20
if [ "${FULL:-0}" = 1 ]; then
  build_fw "$m40" k40
  equal paper-k20-a1000 "$m20" "$out/k20.elf" 3 1000
  equal paper-k20-a1000 "$m20" "$out/k20.elf" 3 1000 --set sigma_gnss=10 --set p_report=0.5
  equal paper-k40-a1000 "$m40" "$out/k40.elf" 3 1000
  equal paper-k40-a1000 "$m40" "$out/k40.elf" 3 1000 --set sigma_gnss=10 --set p_report=0.5
else
  equal paper-k20-a1000 "$m20" "$out/k20.elf" 1 100
fi

# The STM32F405 (QEMU netduinoplus2): the same firmware for its memory map and USART1.
build_fw "$m20" f405-k20 board-f405
if [ "${FULL:-0}" = 1 ]; then
  build_fw "$m40" f405-k40 board-f405
  equal paper-k20-a1000 "$m20" "netduinoplus2:$out/f405-k20.elf" 1 1000
  equal paper-k40-a1000 "$m40" "netduinoplus2:$out/f405-k40.elf" 1 1000
else
  equal paper-k20-a1000 "$m20" "netduinoplus2:$out/f405-k20.elf" 1 100
fi
arm-none-eabi-size -A "$out/f405-k20.elf" | awk -v m="$(stat -c %s "$m20")" '
  $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 } $1 == ".data" || $1 == ".bss" { ram += $2 }
  END { printf "hil: STM32F405 firmware (K=20 MLP, %d-byte model): flash %d bytes (%.1f %% of the F405'"'"'s 1 MiB, %.1f %% of an H743'"'"'s 2 MiB), static RAM %d bytes (the frame buffers) + the stack\n", m, flash, flash / 10485.76, flash / 20971.52, ram }'

# The GT-set network (blob format 4, K_max = 20, a fresh `trainer init --net set` model) flies
# K = 12 on random layouts in the loop, byte-identical to its native int8 path; K = 21 is
# refused at the hello.
cargo build --release -q -p trainer
"$root/target/release/trainer" init --net set --set layout=random --shared --seed 3 --out "$out/set.safetensors" > /dev/null
"$root/target/release/trainer" quantize --model "$out/set.safetensors" --set layout=random --out "$out/set.q8" > /dev/null
build_fw target/hil/set.q8 set
equal paper-k20-a1000 "$out/set.q8" "$out/set.elf" 1 100 --set K=12 --set layout=random
refused "K_max=20" --scenario paper-k20-a1000 --set K=21 --policy "hil:qemu:$out/set.elf"
build_fw "$m20" k20

# The serial path (hil:serial, what a real board uses) through a real tty: QEMU's UART0 on a
# pseudo-terminal.
qemu-system-arm -M mps2-an386 -cpu cortex-m4 -display none -monitor none -serial pty \
  -kernel "$out/k20.elf" > "$out/pty.log" 2>&1 &
qpid=$!
for _ in $(seq 50); do grep -q '/dev/pts/' "$out/pty.log" && break; sleep 0.1; done
pty=$(grep -o '/dev/pts/[0-9]*' "$out/pty.log" | head -1)
"$HS" run --scenario paper-k20-a1000 --set T=100 --episodes 1 --seed 7 \
  --policy "hil:serial:$pty@115200@$m20" --trace "$out/serial.jsonl" > /dev/null 2>&1
kill "$qpid" 2>/dev/null || true
"$HS" run --scenario paper-k20-a1000 --set T=100 --episodes 1 --seed 7 \
  --policy "model:$m20" --trace "$out/serial-native.jsonl" > /dev/null 2>&1
cmp -s "$out/serial.jsonl" "$out/serial-native.jsonl" \
  || { echo "error: the hil:serial trace differs from the native int8 path's" >&2; exit 1; }
echo "hil: hil:serial over a pseudo-terminal, 1 x 100 slots: traces byte-identical"
refused "serial port /dev/hil-no-such-port" --scenario paper-k20-a1000 --policy "hil:serial:/dev/hil-no-such-port"

refused "flashed with the model of CRC" --scenario paper-k20-a1000 --policy "hil:qemu:$out/k20.elf@$m40"
refused "the scenario has U=2, K=40" --scenario paper-k40-a1000 --policy "hil:qemu:$out/k20.elf"
printf 'not an ELF' > "$out/broken.elf"
refused "serial link closed" --scenario paper-k20-a1000 --policy "hil:qemu:$out/broken.elf"

# Damaged frames straight to the firmware: each must get an error reply (Frame).
python3 - "$out/k20.elf" <<'PY'
import subprocess, sys, zlib

def cobs(data):
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block; block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += bytes([255]) + block; block = bytearray()
    return bytes(out + bytes([len(block) + 1]) + block)

def frame(payload):
    return cobs(payload + zlib.crc32(payload).to_bytes(4, "little")) + b"\0"

q = subprocess.Popen(["qemu-system-arm", "-M", "mps2-an386", "-cpu", "cortex-m4", "-display", "none",
                      "-monitor", "none", "-serial", "stdio", "-kernel", sys.argv[1]],
                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
def reply():
    buf = bytearray()
    while True:
        b = q.stdout.read(1)
        if not b:
            sys.exit("error: the firmware went silent")
        if b == b"\0":
            return bytes(buf)
        buf += b
# First, unasked, the boot announcement: Reply::Ready { version: 4 } (variant 3).
ready = reply()
if ready != frame(bytes([3, 4]))[:-1]:
    sys.exit(f"error: the first frame {ready.hex()} is not the ready frame")
print("hil: the firmware announced itself (ready frame, protocol 4)")
# Reply::Error { code: ErrorCode::Frame } in postcard: variant 2, code 0.
want = frame(bytes([2, 0]))[:-1]
good = frame(bytes([1, 1]))  # Request::Decide with a truncated body: not a Request
cases = {
    "a corrupted CRC": frame(bytes([0, 1]))[:-2] + bytes([0x55]) + b"\0",
    "a truncated frame": good[:3] + b"\0",
    "an oversized frame": b"\x01" * 5000 + b"\0",
    "not COBS": b"\x09\x01\x02\0",
    "not a request": good,
}
for what, data in cases.items():
    q.stdin.write(data); q.stdin.flush()
    got = reply()
    if got != want:
        sys.exit(f"error: {what}: reply {got.hex()} is not the Frame error reply {want.hex()}")
    print(f"hil: {what}: error reply (Frame), as it must")
q.kill()
PY
