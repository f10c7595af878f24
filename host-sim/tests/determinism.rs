//! Same scenario and seed ⇒ byte-identical trace (SPEC §3).

use host_sim::policy::by_name;
use host_sim::run::run_episodes;
use host_sim::scenario::Scenario;
use host_sim::trace::TraceWriter;
use std::io::Write;
use std::sync::{Arc, Mutex};

#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Vec<u8>>>);

impl Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn trace(policy: &str, seed: u64) -> Vec<u8> {
    trace_with(policy, seed, &[])
}

fn trace_with(policy: &str, seed: u64, set: &[&str]) -> Vec<u8> {
    let mut s = Scenario::builtin("paper-k20-a1500").unwrap();
    s.set("T=200").unwrap();
    for kv in set {
        s.set(kv).unwrap();
    }
    let buf = Shared::default();
    let mut w = TraceWriter::new(Box::new(buf.clone()), &s).unwrap();
    let mut p = by_name(policy).unwrap();
    run_episodes(&s, p.as_mut(), 2, seed, Some(&mut w)).unwrap();
    w.flush().unwrap();
    let out = buf.0.lock().unwrap().clone();
    out
}

#[test]
fn same_seed_same_bytes() {
    for p in ["random", "wi-lyap"] {
        let a = trace(p, 42);
        assert!(a.len() > 10_000);
        assert_eq!(a, trace(p, 42), "{p}");
        assert_ne!(a, trace(p, 43), "{p}: the seed must matter");
    }
}

#[test]
fn trace_lines_follow_the_documented_format() {
    let text = String::from_utf8(trace("aoi-sto-lite", 3)).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines[0]["kind"], "header");
    assert_eq!(lines[0]["version"], 1);
    assert_eq!(lines[0]["gts"].as_array().unwrap().len(), 20);
    assert_eq!(lines[0]["scenario"]["num_gts"], 20);
    for key in ["id", "x", "y", "type"] {
        assert!(lines[0]["gts"][0].get(key).is_some(), "header gt key {key}");
    }
    let slot = &lines[1];
    assert_eq!(slot["kind"], "slot");
    assert_eq!(slot["t"], 1);
    assert_eq!(slot["episode"], 0);
    for key in [
        "reward",
        "objective",
        "delivered",
        "generated",
        "uavs",
        "gts",
    ] {
        assert!(slot.get(key).is_some(), "slot key {key}");
    }
    for key in [
        "id",
        "x",
        "y",
        "energy_j",
        "move",
        "speed",
        "gt",
        "interval",
        "sinr_db",
        "lp_bits",
        "sp_served",
    ] {
        assert!(slot["uavs"][0].get(key).is_some(), "uav key {key}");
    }
    for key in ["aoi_lp", "aoi_sp", "q_lp", "q_sp", "high"] {
        assert!(slot["gts"][0].get(key).is_some(), "gt key {key}");
    }
    let episodes: Vec<_> = lines.iter().filter(|l| l["kind"] == "episode").collect();
    assert_eq!(episodes.len(), 2);
    assert_eq!(lines.len(), 1 + 2 * 200 + 2);
    for key in [
        "return",
        "aoi_lp",
        "aoi_sp",
        "objective",
        "psr_lp",
        "psr_sp",
        "collisions",
        "boundary",
        "energy_violation",
    ] {
        assert!(episodes[0].get(key).is_some(), "episode key {key}");
    }
    // Untracked LP AoI is null (responders and sensors generate no LP).
    let types: Vec<&str> = lines[0]["gts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["type"].as_str().unwrap())
        .collect();
    for (g, t) in slot["gts"].as_array().unwrap().iter().zip(types) {
        assert_eq!(g["aoi_lp"].is_null(), t != "people");
    }
}

/// With every fault off and the paper's mask, the traces are the bytes of the simulator
/// before faults existed: the CRC-32 of each policy's trace as that simulator wrote it
/// (`host-sim run --scenario paper-k20-a1500 --set T=200 --episodes 2 --seed 42 --policy P
/// --trace F`), once the header's `mask` entry, which that simulator did not write, is taken
/// out. A change that moves one of them changes the paper's figures: it must be deliberate,
/// and these updated. The default mask moves them (it changes which moves are allowed).
#[test]
fn faults_off_traces_with_the_papers_mask_are_the_pre_fault_bytes() {
    let entry = r#","mask":{"collision":"paper"}"#;
    for (p, crc) in [
        ("random", 0x2164_5474u32),
        ("rule-only", 0x2eae_e359),
        ("aoi-sto-lite", 0x162f_d4c4),
        ("aoi-hungarian", 0x3d1c_4801),
        ("wi-lyap", 0xcd67_5f40),
    ] {
        let text = String::from_utf8(trace_with(p, 42, &["mask.collision=paper"])).unwrap();
        let header = text.lines().next().unwrap();
        assert_eq!(header.matches(entry).count(), 1, "{p}: {header}");
        let old = text.replacen(entry, "", 1);
        assert_eq!(onboard::blob::crc32(old.as_bytes()), crc, "{p}");
        assert_ne!(
            trace(p, 42),
            text.as_bytes(),
            "{p}: the default mask must matter"
        );
    }
}
