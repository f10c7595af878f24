//! Whole episodes under the collision-free mask (the default): no collision for any policy
//! that flies, heuristics and the shipped models included, where the paper's mask has them on
//! the same episodes; and the liveness monitor through the binary.

mod common;
use common::host_sim;
use host_sim::policy::by_name;
use host_sim::run::run_episodes;
use host_sim::scenario::Scenario;

fn scenario(name: &str, collision: &str) -> Scenario {
    let mut s = Scenario::builtin(name).unwrap();
    s.set(&format!("mask.collision={collision}")).unwrap();
    s.validate().unwrap();
    s
}

fn collisions(s: &Scenario, policy: &str, episodes: u64) -> Vec<u64> {
    let mut p = by_name(policy).unwrap();
    run_episodes(s, p.as_mut(), episodes, 424242, None)
        .unwrap()
        .iter()
        .map(|e| e.collisions)
        .collect()
}

fn model(scenario: &str) -> String {
    format!(
        "model:{}/../models/{scenario}/ma-head-net/policy.q8",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn no_policy_collides_under_the_default_mask_at_k40() {
    let mut policies: Vec<String> = [
        "random",
        "rule-only",
        "aoi-sto-lite",
        "aoi-hungarian",
        "wi-lyap",
    ]
    .map(String::from)
    .to_vec();
    policies.push(model("paper-k40-a1000"));
    policies.push(model("paper-k40-a1500"));
    for sc in ["paper-k40-a500", "paper-k40-a1000"] {
        let s = scenario(sc, "reachable");
        for p in &policies {
            // A full episode each (the first of the held-out seed 424242; the 20 of
            // `results/safety/mask-cost.md` come from `scripts/mask-cost.sh`).
            assert_eq!(collisions(&s, p, 1), [0], "{sc} {p}");
        }
    }
    // The same episodes under the paper's mask: Rule-Only collides in both at d = 500
    // (47 and 252 pair-slots, `results/safety/mask-cost.md`).
    let paper = collisions(&scenario("paper-k40-a500", "paper"), "rule-only", 2);
    assert!(paper.iter().all(|&c| c > 0), "{paper:?}");
}

#[test]
fn a_start_inside_d_safe_and_a_short_neighbour_radius_are_refused() {
    let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
    s.set("U=8").unwrap();
    s.set("d=100").unwrap();
    let e = s.validate().unwrap_err();
    assert_eq!(e.field, "num_uavs", "{e}");
    let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
    s.set("neighbor_radius_m=50").unwrap();
    let e = s.validate().unwrap_err();
    assert_eq!(e.field, "neighbor_radius_m", "{e}");
    assert!(e.reason.contains("60.008 m"), "{e}");
    // The paper's mask has no such need.
    s.set("mask.collision=paper").unwrap();
    s.validate().unwrap();
    s.set("mask.collision=sideways").unwrap_err();
}

#[test]
fn the_monitor_through_the_binary_hands_a_stalled_uav_to_the_rule_prior() {
    let dir = std::env::temp_dir().join(format!("hs-monitor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("t.jsonl");
    // A hair trigger (N = 2 slots within 1 km serving no GT older than 20 s while one is)
    // hands over at once, and the trace shows every UAV-slot the rule prior decided.
    let common = [
        "run",
        "--scenario",
        "paper-k20-a1000",
        "--set",
        "T=60",
        "--episodes",
        "1",
        "--policy",
        "aoi-sto-lite",
        "--json",
    ];
    let mut args = common.to_vec();
    let t = trace.to_str().unwrap();
    args.extend([
        "--set",
        "monitor.stall_slots=2",
        "--set",
        "monitor.handover_slots=5",
        "--set",
        "monitor.still_m=1000",
        "--set",
        "monitor.stale_aoi_s=20",
        "--trace",
        t,
    ]);
    let (code, out, err) = host_sim(&args);
    assert_eq!(code, 0, "{err}");
    let run: serde_json::Value = serde_json::from_str(&out).unwrap();
    let stalls = run["per_episode"][0]["monitor_stalls"].as_u64().unwrap();
    assert!(stalls >= 2, "{out}");
    assert!(
        err.contains("stalls handed to the rule prior: aoi-sto-lite"),
        "{err}"
    );
    let text = std::fs::read_to_string(&trace).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines[0]["scenario"]["monitor"]["enabled"], true);
    let mut by_rule = 0;
    for l in lines.iter().filter(|l| l["kind"] == "slot") {
        for u in l["uavs"].as_array().unwrap() {
            by_rule += u64::from(u["rule_prior"].as_bool().unwrap());
        }
    }
    // Each stall hands 5 slots over (the last may be cut by the episode's end).
    assert!(
        by_rule >= 5 * (stalls - 1) && by_rule <= 5 * stalls,
        "{by_rule} {stalls}"
    );
    // Off: no stall counted, no rule_prior key, and the scenario as without the monitor.
    let mut args = common.to_vec();
    args.extend(["--monitor", "off", "--trace", t]);
    let (code, out, err) = host_sim(&args);
    assert_eq!(code, 0, "{err}");
    let run: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(run["per_episode"][0]["monitor_stalls"], 0);
    let text = std::fs::read_to_string(&trace).unwrap();
    assert!(!text.contains("rule_prior") && !text.contains("\"monitor\""));
    assert!(!err.contains("liveness monitor"));
    let (code, _, err) = host_sim(&["run", "--monitor", "maybe"]);
    assert_eq!(code, 2, "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// UAV 1 lost at slot 10 of 60: it falls silent (its last report is from slot 9), and once
/// that report is 10 slots old (slot 19, `report_age_slots`) the shipped model's UAV 0 flies
/// the rule prior for good (the trace marks it), unless `monitor.lost_partner=false`; a
/// heuristic keeps flying itself (the fallback is for learned policies).
#[test]
fn a_lost_partner_hands_a_model_to_the_rule_prior_through_the_binary() {
    let dir = std::env::temp_dir().join(format!("hs-lost-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("t.jsonl");
    let t = trace.to_str().unwrap().to_string();
    let m = model("paper-k20-a1000");
    let by_rule = |policy: &str, extra: &[&str]| -> Vec<bool> {
        let mut args = vec![
            "run",
            "--scenario",
            "paper-k20-a1000",
            "--set",
            "T=60",
            "--set",
            "faults.loss_uav=1",
            "--set",
            "faults.loss_slot=10",
            "--episodes",
            "1",
            "--policy",
            policy,
            "--trace",
            &t,
        ];
        args.extend(extra);
        let (code, _, err) = host_sim(&args);
        assert_eq!(code, 0, "{err}");
        std::fs::read_to_string(&trace)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .filter(|l| l["kind"] == "slot")
            .map(|l| l["uavs"][0]["rule_prior"].as_bool().unwrap())
            .collect()
    };
    let on = by_rule(&m, &[]);
    assert_eq!(on.len(), 60);
    let first = on.iter().position(|&b| b).expect("never handed over");
    assert_eq!(first, 18, "first rule-prior slot (index)");
    assert!(on[first..].iter().all(|&b| b), "{on:?}");
    let off = by_rule(&m, &["--set", "monitor.lost_partner=false"]);
    assert!(off.iter().all(|&b| !b), "{off:?}");
    let heuristic = by_rule("wi-lyap", &[]);
    assert!(heuristic.iter().all(|&b| !b), "{heuristic:?}");
    // Lost at slot 1: silent since the pre-flight positions (slot 0), lost from slot 10 on.
    let alone = by_rule(&m, &["--set", "faults.loss_slot=1"]);
    assert_eq!(alone.iter().position(|&b| b), Some(9), "{alone:?}");
    assert!(alone[9..].iter().all(|&b| b), "{alone:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Slots, collisions and the hover share of `policy` at U = 8 in a `d` m area, faults off.
fn dense(policy: &str, d: u32, episodes: u64) -> (u64, u64, f64) {
    let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
    s.set("U=8").unwrap();
    s.set(&format!("d={d}")).unwrap();
    s.validate().unwrap();
    let mut pol = by_name(policy).unwrap();
    let (mut slots, mut collisions, mut hovers) = (0u64, 0u64, 0u64);
    for e in 0..episodes {
        let mut env = host_sim::sim::Env::new(&s, 9_000 + e).unwrap();
        while !env.done() {
            let r = env.step(pol.as_mut(), true);
            hovers += r
                .uavs
                .iter()
                .filter(|u| u.mv == onboard::moves::HOVER)
                .count() as u64;
        }
        slots += env.totals().slots as u64;
        collisions += env.totals().collisions;
    }
    (slots, collisions, hovers as f64 / (8 * slots) as f64)
}

/// The count: 10⁶ slots of U = 8 dense swarms under `random` and `adversarial` (the
/// allowed move nearest a neighbour), faults off, no collision (strict, true positions), and
/// the swarms fly (hover share below 50 %). `cargo test --release -p host-sim --test
/// collision_free -- --ignored` (a CI step).
#[test]
#[ignore = "2 × 10⁶ slots: a release-mode CI step"]
fn a_million_dense_slots_of_random_and_adversarial_policies_without_a_collision() {
    for policy in ["random", "adversarial"] {
        let (mut slots, mut collisions) = (0, 0);
        for d in [150, 200] {
            let (n, c, hover) = dense(policy, d, 500);
            eprintln!("{policy} U=8 d={d}: {n} slots, {c} collisions, hover share {hover:.3}");
            assert!(hover < 0.5, "{policy} d={d}: hover share {hover}");
            slots += n;
            collisions += c;
        }
        assert!(slots >= 1_000_000, "{slots}");
        assert_eq!(collisions, 0, "{policy}");
    }
}
