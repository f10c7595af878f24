//! The C ABI (`onboard-ffi`) from a C program built with the host's C compiler (gcc): it decides all 16
//! golden vectors of a trained-shape model through `mhn_decide` and digests them through
//! `mhn_forward_digest`, bit for bit against what the host recorded, and provokes every error
//! code it can reach from C (null pointers, an uninitialized model, corrupted, truncated and
//! wrong-version blobs, bad parameters, views beyond capacity or not fitting the model), for
//! an MLP (blob format 3) and a GT-set network (format 4); blobs wrong behind a valid CRC
//! (header, layout, kind, dimensions, K_max, a shift) each get their own code from C.

use cross_crate_tests::{model_in, scenario, set_model};
use onboard::blob::{Method, QModel};
use onboard::decide::{decide, GREEDY};
use onboard::obs::ObsLayout;
use std::path::{Path, PathBuf};
use std::process::Command;
use trainer::compare::rollout_views;
use trainer::golden::{onboard_digest, write_vectors};

fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"),
    }
}

/// Builds the static library and the C program once.
fn c_program(dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    // The static library, as a C build would link it.
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let st = Command::new(cargo)
        .args(["build", "-q", "-p", "onboard-ffi"])
        .current_dir(&root)
        .status()
        .unwrap();
    assert!(st.success(), "cargo build -p onboard-ffi");
    let lib = target_dir().join("debug/libonboard_ffi.a");
    let exe = dir.join("golden");
    // The C compiler Rust links with on this host (`cc`, gcc on Debian), or $CC.
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", "-I"])
        .arg(root.join("onboard-ffi/include"))
        .arg(root.join("onboard-ffi/tests/c/golden.c"))
        .arg(&lib)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("{cc}: {e}"));
    assert!(
        out.status.success(),
        "{cc}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// 16 golden vectors of `blob` on rollout views of `s`, as `trainer golden` writes them, run
/// through the C program: its report.
fn run_c(
    exe: &Path,
    dir: &Path,
    name: &str,
    s: &host_sim::scenario::Scenario,
    blob: &[u8],
    bad: &[(&str, Vec<u8>, i32)],
) -> String {
    let q = QModel::new(blob).unwrap();
    let params = s.onboard_params();
    let mut vectors = Vec::new();
    for v in rollout_views(s, "wi-lyap", 1, 8, 3)
        .unwrap()
        .into_iter()
        .take(16)
    {
        let actor = q.actor(usize::from(v.id));
        let d = decide(&actor, &v, &params, GREEDY).unwrap().decision;
        let dims = q.header().dims();
        let mut obs = vec![0.0f32; onboard::MAX_OBS];
        let n = onboard::obs::observe(&v, &params, dims.layout, dims.n_uav, &mut obs);
        vectors.push((v, d, onboard_digest(&actor, &obs[..n])));
    }
    assert_eq!(vectors.len(), 16);
    let (model, golden) = (
        dir.join(format!("{name}.q8")),
        dir.join(format!("{name}.gld")),
    );
    std::fs::write(&model, blob).unwrap();
    std::fs::write(&golden, write_vectors(&params, &vectors)).unwrap();
    let mut cmd = Command::new(exe);
    cmd.arg(&model).arg(&golden);
    for (what, bytes, code) in bad {
        let path = dir.join(format!("{name}-{what}.q8"));
        std::fs::write(&path, bytes).unwrap();
        cmd.arg(&path).arg(code.to_string());
    }
    let run = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "{name}: {stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("golden vectors: 16/16 bit for bit"),
        "{name}: {stdout}"
    );
    assert!(
        stdout.contains("error codes: 26 checked"),
        "{name}: {stdout}"
    );
    stdout
}

#[test]
fn a_c_program_reproduces_the_golden_vectors_and_every_error_code() {
    let dir = std::env::temp_dir().join(format!("c-abi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = c_program(&dir);
    // A K = 20 model of the shipped shape (layout 3, U = 2, per-UAV actors), blob format 3.
    let s = scenario("paper-k20-a1000", &[]);
    let (_, _, blob) = model_in(&s, Method::MaHeadNet, 32, false, 7, ObsLayout::V3);
    // The header's first field, the observation layout (a one-byte varint), made 9 behind a
    // recomputed CRC.
    let mut layout9 = blob.clone();
    assert_eq!(layout9[8], 3);
    layout9[8] = 9;
    let body = layout9.len() - 4;
    let crc = onboard::blob::crc32(&layout9[..body]);
    layout9[body..].copy_from_slice(&crc.to_le_bytes());
    let said = run_c(
        &exe,
        &dir,
        "mlp",
        &s,
        &blob,
        &[("layout", layout9, onboard_ffi::MHN_ERR_BLOB_LAYOUT)],
    );
    assert!(said.contains("network kind 0, n_gt 20"), "{said}");
    assert!(said.contains("bad blobs: 1 refused"), "{said}");
    // A GT-set network (format 4, K_max = 20): the same calls, and a view of fewer GTs decides.
    let (_, q, blob) = set_model(&s, Method::MaHeadNet, 32, 16, 8, 20, false, 7);
    let with = |f: &dyn Fn(&mut onboard::blob::SetHeader)| {
        let mut h = q.header();
        f(&mut h);
        q.to_blob_with(&h)
    };
    let mut shift = q.clone();
    shift.actors[0].layers[1].shift[0] = 31;
    let bad = [
        (
            "header",
            with(&|h| h.method = Method::LstmMappo),
            onboard_ffi::MHN_ERR_BLOB_HEADER,
        ),
        (
            "kind",
            with(&|h| h.net_kind = 2),
            onboard_ffi::MHN_ERR_BLOB_NET_KIND,
        ),
        ("dims", with(&|h| h.h1 = 33), onboard_ffi::MHN_ERR_BLOB_DIMS),
        (
            "kmax",
            with(&|h| h.k_max = 129),
            onboard_ffi::MHN_ERR_BLOB_DIMS,
        ),
        ("quant", shift.to_blob(), onboard_ffi::MHN_ERR_BLOB_QUANT),
    ];
    let said = run_c(&exe, &dir, "set", &s, &blob, &bad);
    assert!(said.contains("network kind 1, n_gt 20"), "{said}");
    assert!(said.contains("bad blobs: 5 refused"), "{said}");
    std::fs::remove_dir_all(&dir).ok();
}
