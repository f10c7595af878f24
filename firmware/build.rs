//! Copies the model blob and golden vectors into OUT_DIR for `include_bytes!`, and the board's
//! memory map (memory-mps2.x or memory-f405.x, as memory.x) into the link search path. Paths
//! come from ONBOARD_FW_MODEL / ONBOARD_FW_GOLDEN (written by `scripts/firmware-check.sh`).
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let here = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    // The board's memory map, as the `memory.x` cortex-m-rt's link.x includes: the
    // MPS2-AN386's, or the STM32F405's (feature `board-f405`). Neither file is named
    // memory.x in the crate: the linker looks in its working directory (this crate) before
    // the search path, so a memory.x here would win whatever the board.
    let memory = if std::env::var_os("CARGO_FEATURE_BOARD_F405").is_some() {
        "memory-f405.x"
    } else {
        "memory-mps2.x"
    };
    std::fs::copy(here.join(memory), out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory-mps2.x");
    println!("cargo:rerun-if-changed=memory-f405.x");
    for (var, name) in [
        ("ONBOARD_FW_MODEL", "model.q8"),
        ("ONBOARD_FW_GOLDEN", "golden.gld"),
    ] {
        println!("cargo:rerun-if-env-changed={var}");
        let src = std::env::var(var)
            .map(PathBuf::from)
            .unwrap_or_else(|_| here.join("../target/fw").join(name));
        println!("cargo:rerun-if-changed={}", src.display());
        if std::fs::copy(&src, out.join(name)).is_err() {
            // Lint and check builds need no model: embed nothing, and the program, if run,
            // reports "model blob rejected" and fails.
            println!(
                "cargo:warning={var}: {} not found; embedding an empty file (scripts/firmware-check.sh writes it)",
                src.display()
            );
            std::fs::write(out.join(name), []).unwrap();
        }
    }
}
