//! What the trace says is what happened, read back from the file the binary wrote: `sinr_db`
//! is the SINR the service used (slot-start positions), `--trace-decisions` writes a decision
//! object per UAV per slot, and masked `fused` entries are null (SPEC §5).

use host_sim::scenario::Scenario;
use onboard::channel::{horizontal_distance, linear_to_db};
use serde_json::Value;
use std::process::Command;

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn lines(path: &std::path::Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn the_trace_reports_what_the_service_used() {
    let dir = std::env::temp_dir().join(format!("host-sim-trace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The shipped f32 model of the scenario.
    let mut s = Scenario::builtin("paper-k20-a1500").unwrap();
    s.set("T=150").unwrap();
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models/paper-k20-a1500/ma-head-net/policy.safetensors");
    let ch = s.channel::<f64>();
    let mut checked_links = 0;
    for policy in [
        "wi-lyap",
        "rule-only",
        &format!("model-f32:{}", model.display()),
    ] {
        let trace = dir.join("t.jsonl");
        let t = trace.to_str().unwrap();
        let (code, err) = run(&[
            "run",
            "--scenario",
            "paper-k20-a1500",
            "--set",
            "T=150",
            "--episodes",
            "1",
            "--policy",
            policy,
            "--trace",
            t,
            "--trace-decisions",
        ]);
        assert_eq!(code, 0, "{err}");
        let l = lines(&trace);
        let gts: Vec<(f64, f64)> = l[0]["gts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| (f(&g["x"]), f(&g["y"])))
            .collect();
        let slots: Vec<&Value> = l.iter().filter(|x| x["kind"] == "slot").collect();
        assert_eq!(slots.len(), 150);
        let records = policy != "wi-lyap";
        for slot in slots {
            let uavs = slot["uavs"].as_array().unwrap();
            for (u, a) in uavs.iter().enumerate() {
                // The SINR of the scheduled link from the slot-start positions of this line.
                if let Some(k) = a["gt"].as_u64() {
                    let (gx, gy) = gts[k as usize];
                    let gain =
                        |b: &Value| ch.gain(horizontal_distance(f(&b["x"]), f(&b["y"]), gx, gy));
                    let interference: f64 = uavs
                        .iter()
                        .enumerate()
                        .filter(|(j, b)| *j != u && !b["gt"].is_null())
                        .map(|(_, b)| ch.tx_power_w * gain(b))
                        .sum();
                    let want = linear_to_db(ch.sinr(ch.tx_power_w * gain(a), interference));
                    let got = f(&a["sinr_db"]);
                    assert!(
                        (got - want).abs() < 1e-9,
                        "slot {} UAV {u}: {got} vs {want}",
                        slot["t"]
                    );
                    checked_links += 1;
                } else {
                    assert!(a["sinr_db"].is_null());
                }
                // Heuristics without a decision pipeline write none; the others one per UAV.
                let d = &a["decision"];
                assert_eq!(d.is_object(), records, "{policy}: decision object");
                if !records {
                    continue;
                }
                for head in ["sch", "tra"] {
                    let mask = d["masks"][head].as_array().unwrap();
                    let fused = d["fused"][head].as_array().unwrap();
                    assert_eq!(mask.len(), fused.len());
                    for (m, z) in mask.iter().zip(fused) {
                        assert_eq!(
                            m.as_bool().unwrap(),
                            !z.is_null(),
                            "{policy} {head}: {m} {z}"
                        );
                    }
                }
                assert_eq!(
                    d["chosen"]["sch"],
                    a["gt"].as_u64().unwrap_or(s.num_gts as u64)
                );
            }
        }
    }
    assert!(checked_links > 100, "only {checked_links} links scheduled");
    let (code, err) = run(&["run", "--episodes", "1", "--trace-decisions"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--trace-decisions") && err.trim_end().lines().count() == 1,
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--dump-views`: the views the policy decided on, read back as HIL frames: one per UAV and
/// slot, in order, each at the trace's slot-start position, and the trace unchanged by the
/// dump; an unwritable path is refused with one line.
#[test]
fn dumped_views_are_the_views_decided_on() {
    let dir = std::env::temp_dir().join(format!("host-sim-dump-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (dump, trace, plain) = (
        dir.join("v.bin"),
        dir.join("t.jsonl"),
        dir.join("plain.jsonl"),
    );
    let base = [
        "run",
        "--scenario",
        "paper-k20-a1000",
        "--set",
        "T=12",
        "--episodes",
        "1",
        "--seed",
        "5",
        "--monitor",
        "off",
        "--policy",
        "wi-lyap",
        "--trace",
    ];
    let mut args: Vec<&str> = base.to_vec();
    args.extend([
        trace.to_str().unwrap(),
        "--dump-views",
        dump.to_str().unwrap(),
    ]);
    let (code, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    let mut args: Vec<&str> = base.to_vec();
    args.push(plain.to_str().unwrap());
    assert_eq!(run(&args).0, 0);
    assert_eq!(
        std::fs::read(&trace).unwrap(),
        std::fs::read(&plain).unwrap(),
        "the dump changes nothing the run does"
    );
    let bytes = std::fs::read(&dump).unwrap();
    let mut views = Vec::new();
    for f in bytes.split(|&b| b == 0).filter(|f| !f.is_empty()) {
        let mut f = f.to_vec();
        match onboard::hil::decode::<onboard::hil::Request>(&mut f).unwrap() {
            onboard::hil::Request::Decide { slot, view } => views.push((slot, view)),
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(views.len(), 12 * 2);
    let slots: Vec<_> = lines(&trace)
        .into_iter()
        .filter(|l| l["kind"] == "slot")
        .collect();
    for (i, (slot, view)) in views.iter().enumerate() {
        assert_eq!(*slot as usize, i / 2 + 1);
        assert_eq!(usize::from(view.id), i % 2);
        assert_eq!(view.gts.len(), 20);
        let u = &slots[i / 2]["uavs"][i % 2];
        assert!(
            (f(&u["x"]) - f64::from(view.x)).abs() < 1e-3,
            "{u} {view:?}"
        );
        assert!(
            (f(&u["y"]) - f64::from(view.y)).abs() < 1e-3,
            "{u} {view:?}"
        );
    }
    let mut args: Vec<&str> = base[..base.len() - 1].to_vec();
    args.extend(["--dump-views", "/nonexistent-dir/v.bin"]);
    let (code, err) = run(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--dump-views /nonexistent-dir/v.bin"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
