#!/usr/bin/env bash
# Lists every call into the panic machinery that survives in the firmware, with its source
# location (inlined frames included). Diagnostic companion of the link-time panic check.
set -euo pipefail
cd "$(dirname "$0")/../firmware"
cargo build --release --features find-panics -q
bin=target/thumbv7em-none-eabihf/release/onboard-fw
arm-none-eabi-objdump -d --no-show-raw-insn -C "$bin" |
  awk '/^[0-9a-f]+ <.*>:$/ { fn = $0 } /\tb(l|\.w)?\t[0-9a-f]+ <(core::panicking|core::slice::index|core::slice::sort::shared::smallsort::panic|__rustc::rust_begin_unwind|core::option::unwrap_failed|core::result::unwrap_failed|core::panicking::panic)/ { if (fn !~ /core::(panicking|slice::index|option::unwrap_failed|result::unwrap_failed)|rust_begin_unwind|panic_on_ord/) print $1 }' |
  tr -d ':' | sort -u | while read -r addr; do
    echo "== 0x$addr"
    arm-none-eabi-addr2line -f -i -C -e "$bin" "0x$addr" | paste - - | grep -E "/(onboard|firmware)/src/" | head -1 | sed "s/^/   /" || true
  done
