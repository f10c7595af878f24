#!/usr/bin/env bash
# The C ABI inside a C firmware on an emulated Cortex-M4F (issue 40): onboard-ffi's static
# library for thumbv7em-none-eabihf linked by arm-none-eabi-gcc with the C test program
# (onboard-ffi/tests/c/golden.c, the one the host test runs), newlib's semihosting start-up
# (rdimon) and our vector table and memory map for QEMU's mps2-an386
# (onboard-ffi/tests/c/mps2/). Under QEMU it reads a blob and golden vectors through
# semihosting and must reproduce all 16 vectors bit for bit (decision and digest) and every
# error code, for an MLP (blob format 3) and a GT-set network (format 4); a corrupted vector
# must make it fail. The link itself is the panic-freedom proof: the library's panic handler
# refers to a symbol that does not exist, so the link fails if any panic path survives.
# Needs: gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm (installed by .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
out="$root/target/cfw"
mkdir -p "$out"
cargo build -q -p onboard-ffi --target thumbv7em-none-eabihf --release
cargo build -q --release -p trainer
T="$root/target/release/trainer"
c=onboard-ffi/tests/c
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2 -std=c11 \
  -Wall -Wextra -Werror -ffunction-sections -fdata-sections --specs=rdimon.specs \
  -T "$c/mps2/mps2.ld" -I onboard-ffi/include "$c/mps2/startup.c" "$c/golden.c" \
  target/thumbv7em-none-eabihf/release/libonboard_ffi.a -lm -Wl,--gc-sections -Wl,--no-warn-execstack \
  -o "$out/golden.elf"
arm-none-eabi-size "$out/golden.elf" | awk 'NR == 2 { printf "c firmware: .text %d B, .data %d B, .bss %d B (newlib and the test program included)\n", $1, $2, $3 }'
run() { # MODEL GOLDEN
  timeout 120 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -display none -monitor none -serial none \
    -semihosting-config "enable=on,target=native,arg=golden,arg=$1,arg=$2" -kernel "$out/golden.elf"
}
for net in mlp set; do
  "$T" init --net "$net" --hidden 64 --seed 2 --out "$out/$net.safetensors" > /dev/null
  "$T" quantize --model "$out/$net.safetensors" --out "$out/$net.q8" > /dev/null
  "$T" golden --model "$out/$net.q8" --count 16 --out "$out/$net.gld" > /dev/null
  run "$out/$net.q8" "$out/$net.gld" > "$out/$net.log" 2>&1 || { cat "$out/$net.log" >&2; exit 1; }
  grep -q "golden vectors: 16/16 bit for bit" "$out/$net.log" && grep -q "error codes: 26 checked" "$out/$net.log" \
    || { cat "$out/$net.log" >&2; exit 1; }
  echo "c firmware ($net): $(tr '\n' ';' < "$out/$net.log" | sed 's/;$//; s/;/; /g')"
done
# Negative control: one expected interval changed must fail the run.
python3 - "$out/mlp.gld" "$out/corrupt.gld" <<'PY'
import sys
b = bytearray(open(sys.argv[1], 'rb').read())
b[-8] ^= 1
open(sys.argv[2], 'wb').write(b)
PY
if run "$out/mlp.q8" "$out/corrupt.gld" > "$out/corrupt.log" 2>&1; then
  echo "error: the C firmware accepted a corrupted golden vector" >&2; cat "$out/corrupt.log" >&2; exit 1
fi
echo "c firmware: corrupted golden vector rejected (negative control ok)"
