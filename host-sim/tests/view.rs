//! `host-sim view` through the binary and the files: a trace written by `run` is drawn as a
//! PNG of the stated size, the map's events are the trace's, and every bad input (not a
//! trace, a truncated one, a missing episode, no output named) is refused with one line and
//! exit 2, leaving no output file behind.

mod common;
use common::{check_rejected, host_sim};
use std::path::PathBuf;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("host-sim-view-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The PNG's width and height from its IHDR chunk.
fn png_size(path: &std::path::Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn a_trace_is_drawn_and_bad_inputs_leave_nothing_behind() {
    let d = dir();
    let trace = d.join("t.jsonl");
    let t = trace.to_str().unwrap();
    let (code, _, err) = host_sim(&[
        "run",
        "--policy",
        "wi-lyap",
        "--episodes",
        "2",
        "--set",
        "T=60",
        "--set",
        "U=3",
        "--set",
        "faults.loss_uav=1",
        "--set",
        "faults.loss_slot=20",
        "--trace",
        t,
    ]);
    assert_eq!(code, 0, "{err}");
    let png = d.join("e1.png");
    let p = png.to_str().unwrap();
    let (code, _, err) = host_sim(&["view", t, "--png", p, "--episode", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("episode 1 (60 slots)"), "{err}");
    assert_eq!(png_size(&png), (1400, 700));
    // The events the map marks are the trace's: UAV 1 is lost once, at its slot-20 position.
    let f = std::fs::File::open(&trace).unwrap();
    let ep = host_sim::view::read::read_episode(std::io::BufReader::new(f), 1, |_| {}).unwrap();
    assert_eq!(ep.slots.len(), 60);
    let ev = host_sim::view::png::events(&ep);
    let at20 = &ep.slots[19].uavs[1];
    assert!(at20.lost && !ep.slots[18].uavs[1].lost);
    assert_eq!(ev.losses, vec![(at20.x, at20.y)]);
    assert!(ev.collisions.is_empty(), "the collision-free mask: {ev:?}");

    // Bad inputs: one line, exit 2, no output file.
    let out = d.join("never.png");
    let o = out.to_str().unwrap();
    check_rejected(
        &["view", t, "--png", o, "--episode", "7"],
        "episode 7 is not in the trace (it holds 0 to 1)",
    );
    let text = d.join("notes.txt");
    std::fs::write(&text, "hello\n").unwrap();
    check_rejected(
        &["view", text.to_str().unwrap(), "--png", o],
        "not a host-sim trace",
    );
    let all = std::fs::read_to_string(&trace).unwrap();
    let cut = d.join("cut.jsonl");
    std::fs::write(&cut, &all[..all.len() - 200]).unwrap();
    check_rejected(
        &["view", cut.to_str().unwrap(), "--png", o, "--episode", "1"],
        "line ",
    );
    // Cut on a line boundary before episode 1's last line: truncated.
    let lines: Vec<&str> = all.lines().collect();
    std::fs::write(&cut, lines[..lines.len() - 1].join("\n")).unwrap();
    check_rejected(
        &["view", cut.to_str().unwrap(), "--png", o, "--episode", "1"],
        "truncated",
    );
    check_rejected(&["view", t], "--png");
    check_rejected(
        &["view", d.join("absent.jsonl").to_str().unwrap(), "--png", o],
        "absent.jsonl",
    );
    assert!(!out.exists(), "a refusal left {o}");
    let leftovers: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_replay_page_and_an_mcap_file_hold_the_traces_values() {
    // Its own folder: the other test removes its own when it is done.
    let d = std::env::temp_dir().join(format!("host-sim-replay-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let trace = d.join("m.jsonl");
    let t = trace.to_str().unwrap();
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/paper-k20-a1000/ma-head-net/policy.q8"
    );
    let policy = format!("model:{model}");
    let (code, _, err) = host_sim(&[
        "run",
        "--policy",
        &policy,
        "--episodes",
        "1",
        "--set",
        "T=40",
        "--trace",
        t,
        "--trace-decisions",
    ]);
    assert_eq!(code, 0, "{err}");
    let (html, mcap) = (d.join("r.html"), d.join("r.mcap"));
    let (code, _, err) = host_sim(&[
        "view",
        t,
        "--html",
        html.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("240 messages on 6 topics"), "{err}");
    let f = std::fs::File::open(&trace).unwrap();
    let ep = host_sim::view::read::read_episode(std::io::BufReader::new(f), 0, |_| {}).unwrap();

    // The page: self-contained (nothing loaded from elsewhere), its data the trace's.
    let page = std::fs::read_to_string(&html).unwrap();
    for outside in ["src=\"http", "href=\"http", "<link", "import(", "fetch("] {
        assert!(!page.contains(outside), "the page loads {outside}");
    }
    let data = page
        .split("<script type=\"application/json\" id=\"episode\">")
        .nth(1)
        .and_then(|s| s.split("</script>").next())
        .unwrap();
    let data: serde_json::Value = serde_json::from_str(data).unwrap();
    assert_eq!(data["slots"].as_array().unwrap().len(), 40);
    for (s, want) in data["slots"].as_array().unwrap().iter().zip(&ep.slots) {
        for (u, w) in s["uavs"].as_array().unwrap().iter().zip(&want.uavs) {
            assert_eq!((u["x"].as_f64(), u["y"].as_f64()), (Some(w.x), Some(w.y)));
            let masks = &u["decision"]["masks_sch"];
            let wd = w.decision.as_ref().unwrap();
            assert_eq!(masks.as_array().unwrap().len(), wd.masks.sch.len());
        }
    }

    // The MCAP file, read back with the mcap crate: one message per slot on every topic, the
    // UAV states equal to the trace's, stamped (t − 1) τ.
    let bytes = std::fs::read(&mcap).unwrap();
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        *counts.entry(topic.clone()).or_default() += 1;
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(
            (
                schema.encoding.as_str(),
                m.channel.message_encoding.as_str()
            ),
            ("jsonschema", "json")
        );
        if topic == "/uav/1/state" {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let t = v["t"].as_u64().unwrap() as usize;
            let w = &ep.slots[t - 1].uavs[1];
            assert_eq!((v["x"].as_f64(), v["y"].as_f64()), (Some(w.x), Some(w.y)));
            assert_eq!(v["energy_j"].as_f64(), Some(w.energy_j));
            assert_eq!(m.log_time, (t as u64 - 1) * 1_000_000_000);
            assert!(v["gates"].as_array().is_some_and(|g| g.len() == 3));
        }
    }
    let want: Vec<(&str, usize)> = vec![
        ("/aoi", 40),
        ("/scene", 40),
        ("/uav/0", 40),
        ("/uav/0/state", 40),
        ("/uav/1", 40),
        ("/uav/1/state", 40),
    ];
    let got: Vec<(&str, usize)> = counts.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    assert_eq!(got, want);

    // Refusals leave neither file.
    let (h2, m2) = (d.join("never.html"), d.join("never.mcap"));
    check_rejected(
        &[
            "view",
            t,
            "--html",
            h2.to_str().unwrap(),
            "--mcap",
            m2.to_str().unwrap(),
            "--episode",
            "3",
        ],
        "episode 3 is not in the trace",
    );
    let nowhere = d.join("no-such-dir").join("x.mcap");
    check_rejected(&["view", t, "--mcap", nowhere.to_str().unwrap()], "x.mcap");
    assert!(!h2.exists() && !m2.exists());
    std::fs::remove_dir_all(&d).ok();
}
