#!/usr/bin/env bash
# Fuzzing outside CI's time: the onboard blob view and the decision path on degraded views
# coverage-guided (libFuzzer through
# libfuzzer-sys, SanitizerCoverage flags on stable Rust) for RUNS inputs (default 10⁶), and the
# trainer's readers (manifest.json, metrics.csv, validation.csv, checkpoint.safetensors) on
# ~10⁶ mutated copies of real files. Prints the executions and findings of each.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${RUNS:-1000000}"
cargo build --release -q -p trainer
work=target/fuzz-work
rm -rf "$work" && mkdir -p "$work/seed" "$work/corpus"
# Seed: a real blob of the current format.
target/release/trainer init --scenario paper-k20-a1000 --set K=6 --hidden 16 --out "$work/m.safetensors" >/dev/null
target/release/trainer quantize --model "$work/m.safetensors" --scenario paper-k20-a1000 --set K=6 --out "$work/seed/m.q8" >/dev/null
flags="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4"
flags="$flags -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table"
flags="$flags -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
host=$(rustc -vV | sed -n 's/^host: //p')
(cd onboard/fuzz && RUSTFLAGS="$flags" cargo build -q --release --target "$host" --target-dir target/guided)
echo "== blob_view: $RUNS coverage-guided inputs"
onboard/fuzz/target/guided/"$host"/release/blob_view -runs="$RUNS" -max_len=8192 \
  -artifact_prefix="$work/" "$work/corpus" "$work/seed" 2>&1 | grep -E "^#[0-9]+.*(DONE|cov)|^Done|crash|panicked" | tail -3
ls "$work"/crash-* 2>/dev/null && { echo "findings: the crash inputs above"; exit 1; } || echo "findings: none"
echo "== degraded_view: $RUNS coverage-guided inputs"
mkdir -p "$work/corpus-views"
onboard/fuzz/target/guided/"$host"/release/degraded_view -runs="$RUNS" -max_len=1024 \
  -artifact_prefix="$work/" "$work/corpus-views" 2>&1 | grep -E "^#[0-9]+.*(DONE|cov)|^Done|crash|panicked" | tail -3
ls "$work"/crash-* 2>/dev/null && { echo "findings: the crash inputs above"; exit 1; } || echo "findings: none"
echo "== trainer readers: $((RUNS / 3 * 3)) mutated files + 2000 checkpoints"
FUZZ_ITERS=$((RUNS / 3)) cargo test -q --release -p trainer --test fuzz_readers -- --nocapture 2>&1 | grep -E "damaged|test result|panicked"
