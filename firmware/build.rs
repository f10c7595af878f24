//! Copies the model blob and golden vectors into OUT_DIR for `include_bytes!`, and the linker
//! script into the link search path. Paths come from ONBOARD_FW_MODEL / ONBOARD_FW_GOLDEN
//! (written by `scripts/firmware-check.sh`).
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let here = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    std::fs::copy(here.join("memory.x"), out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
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
