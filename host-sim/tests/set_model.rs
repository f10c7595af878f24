//! A GT-set model file (safetensors format version 2) through the binary: `inspect-model`
//! names the network and its widths, `run` flies it on scenarios with fewer GTs than its K_max
//! and on random layouts, and a scenario with more GTs is refused with one line.

mod common;
use common::{check_rejected, host_sim};
use host_sim::model::{FloatPolicy, FloatSetActor, FloatSetNet};
use onboard::blob::Method;
use onboard::mlp::Dims;
use onboard::obs::ObsLayout;
use onboard::setnet::SetDims;

fn write_set_model(path: &std::path::Path) {
    let s = host_sim::scenario::Scenario::builtin("paper-k20-a1000").unwrap();
    let dims = Dims {
        n_uav: s.num_uavs,
        n_gt: 12,
        n_int: s.intervals.len(),
        hidden: 16,
        layout: ObsLayout::V3,
    };
    let sd = SetDims {
        base: dims,
        h1: 8,
        embed: 4,
    };
    let actor = FloatSetActor {
        layers: sd.lengths().map(|(w, b)| {
            let v = |n: usize, k: usize| -> Vec<f32> {
                (0..n)
                    .map(|i| ((i * 13 + k) % 17) as f32 * 0.02 - 0.16)
                    .collect()
            };
            (v(w, 1), v(b, 2))
        }),
        kappa: [1.0; 3],
    };
    let p = FloatPolicy {
        dims,
        method: Method::MaHeadNet,
        intervals: s.intervals.clone(),
        scenario: "test".into(),
        actors: Vec::new(),
        set: Some(FloatSetNet {
            h1: 8,
            embed: 4,
            actors: vec![actor],
        }),
    };
    std::fs::write(path, p.to_safetensors()).unwrap();
}

#[test]
fn a_set_model_through_the_binary() {
    let dir = std::env::temp_dir().join(format!("host-sim-set-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("set.safetensors");
    write_set_model(&file);
    let f = file.to_str().unwrap();
    let (code, out, err) = host_sim(&["inspect-model", f]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("GT-set (any K <= K_max)"), "{out}");
    assert!(out.contains("UAVs, K_max     2, 12"), "{out}");
    assert!(
        out.contains("per GT 8 -> 8 -> 4; context 15 -> 16"),
        "{out}"
    );
    let policy = format!("model-f32:{f}");
    let run = |k: usize| -> Vec<String> {
        [
            "run",
            "--policy",
            &policy,
            "--episodes",
            "1",
            "--set",
            "T=20",
            "--set",
        ]
        .iter()
        .map(|a| a.to_string())
        .chain([format!("K={k}"), "--set".into(), "layout=random".into()])
        .collect()
    };
    for k in [5, 12] {
        let a = run(k);
        let (code, out, err) = host_sim(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(code, 0, "K = {k}: {err}");
        assert!(out.contains("model-f32"), "{out}");
    }
    let a = run(13);
    check_rejected(
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        "model serves up to K_max = 12 GTs, scenario has num_gts = 13",
    );
    std::fs::remove_dir_all(&dir).ok();
}
