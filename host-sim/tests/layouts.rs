//! GT layouts drawn per episode (`layout = "random"`) against the fixed one: through the
//! library and through the binary's trace.

mod common;
use common::{check_rejected, host_sim};
use host_sim::scenario::{Layout, Scenario};
use host_sim::sim::{episode_layout, layout};
use host_sim::traffic::GtType;

fn counts(l: &[(f64, f64, GtType)]) -> [usize; 3] {
    let mut c = [0; 3];
    for (_, _, t) in l {
        c[match t {
            GtType::People => 0,
            GtType::Responder => 1,
            GtType::Sensor => 2,
        }] += 1;
    }
    c
}

#[test]
fn a_random_layout_is_the_episode_seeds_own_with_the_scenarios_type_shares() {
    let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
    let fixed = layout(&s);
    // Fixed: every episode flies layout_seed's layout.
    assert_eq!(episode_layout(&s, 7), fixed);
    assert_eq!(episode_layout(&s, 8), fixed);
    s.set("layout=random").unwrap();
    assert_eq!(s.layout, Layout::Random);
    s.validate().unwrap();
    let (a, b) = (episode_layout(&s, 7), episode_layout(&s, 8));
    assert_eq!(a, episode_layout(&s, 7), "the same seed, the same layout");
    assert_ne!(a, b);
    for l in [&a, &b] {
        assert_eq!(l.len(), 20);
        assert_eq!(counts(l), counts(&fixed), "14/4/2 as the fixed layout");
        assert!(l
            .iter()
            .all(|&(x, y, _)| (0.0..=1000.0).contains(&x) && (0.0..=1000.0).contains(&y)));
    }
    // No random layout repeats a fixed one (`layout_seed = N` for small N).
    let fixed_ones: Vec<_> = (1..=50u64)
        .map(|n| {
            let mut f = Scenario::builtin("paper-k20-a1000").unwrap();
            f.layout_seed = n;
            layout(&f)
        })
        .collect();
    for seed in 1..=50u64 {
        assert!(!fixed_ones.contains(&episode_layout(&s, seed)), "{seed}");
    }
}

/// `--set layout=random`: the header has no GTs, each episode a `layout` line of its own
/// before its slots, the same bytes for the same seed; a fixed layout's trace has no
/// `layout` line and its header keeps the GTs (and no `layout` key: the bytes of before).
#[test]
fn the_trace_carries_each_episodes_layout() {
    let dir = std::env::temp_dir().join(format!("hs-layouts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |name: &str, set: &[&str]| -> Vec<serde_json::Value> {
        let path = dir.join(name);
        let p = path.to_str().unwrap();
        let mut args = vec!["run", "--episodes", "2", "--set", "T=3", "--trace", p];
        for kv in set {
            args.extend(["--set", kv]);
        }
        let (code, _, err) = host_sim(&args);
        assert_eq!(code, 0, "{err}");
        std::fs::read_to_string(&path)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    let random = run("random.jsonl", &["layout=random"]);
    assert_eq!(random[0]["kind"], "header");
    assert_eq!(random[0]["scenario"]["layout"], "random");
    assert_eq!(random[0]["gts"].as_array().unwrap().len(), 0);
    let kinds: Vec<&str> = random.iter().map(|l| l["kind"].as_str().unwrap()).collect();
    assert_eq!(
        kinds,
        [
            "header", "layout", "slot", "slot", "slot", "episode", "layout", "slot", "slot",
            "slot", "episode"
        ]
    );
    assert_eq!(random[1]["episode"], 0);
    assert_eq!(random[6]["episode"], 1);
    assert_eq!(random[1]["gts"].as_array().unwrap().len(), 20);
    assert_ne!(
        random[1]["gts"], random[6]["gts"],
        "each episode its own layout"
    );
    assert_eq!(run("again.jsonl", &["layout=random"]), random);
    let fixed = run("fixed.jsonl", &[]);
    assert!(fixed[0]["scenario"].get("layout").is_none());
    assert_eq!(fixed[0]["gts"].as_array().unwrap().len(), 20);
    assert!(fixed.iter().all(|l| l["kind"] != "layout"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_layout_setting_that_contradicts_itself_is_refused() {
    let base = [
        "run",
        "--episodes",
        "1",
        "--set",
        "T=3",
        "--set",
        "layout=random",
    ];
    let mut args = base.to_vec();
    args.extend(["--set", "layout_seed=7"]);
    check_rejected(&args, "layout");
    check_rejected(
        &["run", "--episodes", "1", "--set", "layout=sideways"],
        "layout",
    );
}
