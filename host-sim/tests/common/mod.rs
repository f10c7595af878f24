//! What the tests that run the `host-sim` binary share.

use std::process::Command;

/// Runs `host-sim` with `args`: (exit code, stdout, stderr).
pub fn host_sim(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `host-sim args` must exit 2 with one line on stderr that names `needle`, never a panic.
#[allow(dead_code)] // not every test binary checks a rejection
pub fn check_rejected(args: &[&str], needle: &str) {
    let (code, _, err) = host_sim(args);
    assert_eq!(code, 2, "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    assert!(
        err.contains(needle),
        "{args:?}: `{err}` does not name `{needle}`"
    );
}
