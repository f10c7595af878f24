//! Bad input to `trainer` ends with one line naming the culprit and exit code 2.

use std::process::Command;

fn check_rejected(args: &[&str], needle: &str) {
    let out = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: `{err}` lacks `{needle}`");
}

#[test]
fn bad_flags_and_files() {
    let out = std::env::temp_dir().join(format!("trainer-cli-{}", std::process::id()));
    let o = out.to_str().unwrap();
    check_rejected(&["train", "--method", "magic", "--out", o], "--method");
    check_rejected(&["experiment", "vs-magic", "--out", o], "vs-magic");
    check_rejected(
        &["experiment", "vs-area", "--seeds", "0", "--out", o],
        "--seeds",
    );
    check_rejected(
        &[
            "experiment",
            "vs-area",
            "--job",
            "nowhere/mappo/seed1",
            "--out",
            o,
        ],
        "--job",
    );
    check_rejected(&["train", "--episodes", "0", "--out", o], "--episodes");
    check_rejected(&["train", "--set", "K=0", "--out", o], "num_gts");
    check_rejected(
        &["train", "--scenario", "nowhere.toml", "--out", o],
        "nowhere.toml",
    );
    check_rejected(
        &[
            "quantize",
            "--model",
            "/nonexistent.safetensors",
            "--out",
            o,
        ],
        "/nonexistent.safetensors",
    );
    check_rejected(
        &["export", "--out", "/nonexistent-run-dir"],
        "no checkpoint",
    );
    let bad = out.with_extension("txt");
    std::fs::write(&bad, b"not a model").unwrap();
    check_rejected(
        &[
            "agreement",
            "--model",
            bad.to_str().unwrap(),
            "--q8",
            bad.to_str().unwrap(),
        ],
        "not a safetensors file",
    );
}

#[test]
fn experiment_emits_a_job_list_and_collects_what_exists() {
    let out = std::env::temp_dir().join(format!("trainer-exp-cli-{}", std::process::id()));
    let o = out.to_str().unwrap();
    let run = |args: &[&str]| {
        let r = Command::new(env!("CARGO_BIN_EXE_trainer"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            r.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        String::from_utf8_lossy(&r.stdout).to_string()
    };
    let said = run(&[
        "experiment",
        "vs-area",
        "--emit-jobs",
        "--seeds",
        "2",
        "--out",
        o,
    ]);
    assert!(said.starts_with("72 jobs"), "{said}");
    let list = std::fs::read_to_string(out.join("jobs-vs-area.txt")).unwrap();
    assert_eq!(list.lines().count(), 72);
    assert!(list.contains("--job 'paper-k40-a500/ma-head-net/seed2'"));
    // Nothing has run: collecting writes the (empty) files and counts the missing jobs.
    let said = run(&[
        "experiment",
        "vs-area",
        "--collect",
        "--seeds",
        "2",
        "--out",
        o,
    ]);
    assert!(said.contains("72 jobs without results"), "{said}");
    assert!(out.join("vs-area").join("results.csv").exists());
    std::fs::remove_dir_all(&out).unwrap();
}
