//! The HIL policies' bad input through the binary, without QEMU or a board: a missing
//! firmware, an unknown link, a missing serial port, a missing model file — one line, exit 2.
//! (The links themselves run in `scripts/hil-check.sh`, a CI step: they need QEMU.)

mod common;
use common::check_rejected;

fn refused(policy: &str, want: &str) {
    check_rejected(
        &["run", "--set", "T=5", "--episodes", "1", "--policy", policy],
        want,
    );
}

#[test]
fn hil_policies_refuse_bad_input_with_one_line() {
    refused(
        "hil:qemu:/nonexistent/fw.elf",
        "firmware /nonexistent/fw.elf: no such file",
    );
    // The machine prefix is taken off before the firmware path.
    refused(
        "hil:qemu:netduinoplus2:/nonexistent/fw.elf",
        "firmware /nonexistent/fw.elf: no such file",
    );
    refused(
        "hil:qemu:mps2-an386:/nonexistent/fw.elf@x.q8",
        "firmware /nonexistent/fw.elf: no such file",
    );
    refused(
        "hil:usb:x",
        "hil:qemu:[MACHINE:]FIRMWARE.elf[@MODEL.q8] or hil:serial:PORT",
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
