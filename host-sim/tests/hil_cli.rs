//! The HIL policies' bad input through the binary, without QEMU or a board: a missing
//! firmware, an unknown link, a missing serial port, a missing model file — one line, exit 2.
//! (The links themselves run in `scripts/hil-check.sh`, a CI step: they need QEMU.)

use std::process::Command;

fn refused(policy: &str, want: &str) {
    let out = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(["run", "--set", "T=5", "--episodes", "1", "--policy", policy])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{policy}: {err}");
    assert_eq!(err.lines().count(), 1, "{policy}: {err}");
    assert!(err.contains(want), "{policy}: {err}");
}

#[test]
fn hil_policies_refuse_bad_input_with_one_line() {
    refused(
        "hil:qemu:/nonexistent/fw.elf",
        "firmware /nonexistent/fw.elf: no such file",
    );
    refused(
        "hil:usb:x",
        "hil:qemu:FIRMWARE.elf[@MODEL.q8] or hil:serial:PORT",
    );
    refused(
        "hil:serial:/dev/hil-test-no-port@9600",
        "serial port /dev/hil-test-no-port",
    );
    let fw = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
    refused(
        &format!("hil:qemu:{fw}@/nonexistent.q8"),
        "model file /nonexistent.q8",
    );
}
