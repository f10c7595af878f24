//! The bridge's bad input through the binary: one line on stderr and exit 2, never a panic.

use std::process::Command;

fn refused(args: &[&str], want: &str) {
    let out = Command::new(env!("CARGO_BIN_EXE_companion"))
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(want), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_input_is_refused_with_one_line() {
    let dir = std::env::temp_dir().join(format!("companion-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/paper-k20-a1000/ma-head-net/policy.q8"
    );
    let not_views = dir.join("not-views.bin");
    std::fs::write(&not_views, b"\x05hello\x00").unwrap();
    let empty = dir.join("empty.bin");
    std::fs::write(&empty, b"").unwrap();
    let (nv, ev) = (not_views.to_str().unwrap(), empty.to_str().unwrap());
    refused(
        &["--model", "/nonexistent.q8", "--views", ev],
        "--model /nonexistent.q8",
    );
    refused(&["--model", ev, "--views", ev], "--model");
    refused(&["--model", model, "--views", nv], "is not a recorded view");
    refused(
        &["--model", model, "--views", ev, "--sysids", "1,2,3"],
        "--sysids: 3 system ids for the scenario's 2 UAVs",
    );
    refused(
        &["--model", model, "--views", ev, "--uav", "2"],
        "--uav 2: the swarm has UAVs 0 to 1",
    );
    refused(
        &["--model", model, "--views", ev, "--origin", "95,8"],
        "latitude within ±90°",
    );
    refused(
        &["--model", model, "--views", ev, "--origin", "x"],
        "--origin x",
    );
    refused(
        &[
            "--model",
            model,
            "--views",
            ev,
            "--listen",
            "not-an-address",
        ],
        "--listen not-an-address",
    );
    for ids in ["1,1", "0,2", "1,200"] {
        refused(
            &["--model", model, "--views", ev, "--sysids", ids],
            "distinct system ids from 1",
        );
    }
    refused(
        &["--model", model, "--views", ev, "--stream-hz=-1"],
        "--stream-hz -1: a rate ≥ 0",
    );
    let _ = std::fs::remove_dir_all(&dir);
}
