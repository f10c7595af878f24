//! Bad input ends with one line naming the culprit and exit code 2, never a panic (SPEC §8).

mod common;
use common::{check_rejected, host_sim};

#[test]
fn bad_scenario_values_name_the_field() {
    let base = ["run", "--episodes", "1", "--set", "T=5"];
    for (set, field) in [
        ("area_m=-5", "area_m"),
        ("K=0", "num_gts"),
        ("area_m=nan", "area_m"),
        ("W=inf", "bandwidth_hz"),
        ("U=9", "num_uavs"),
        ("bogus=1", "bogus"),
        ("people.lambda_low=-1", "people.lambda_low"),
    ] {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(["--set", set]);
        check_rejected(&args, field);
    }
}

/// Starts that the rounded start positions put below d_safe (six UAVs in a 120 m area,
/// 29.999999999999993 m apart, against d_safe = 29.999999999999996 m) are refused, where the
/// chord formula let the run start and count a collision every slot.
#[test]
fn starts_below_d_safe_by_a_rounding_are_refused() {
    check_rejected(
        &[
            "run",
            "--policy",
            "random",
            "--episodes",
            "1",
            "--set",
            "U=6",
            "--set",
            "d=120",
            "--set",
            "d_safe_m=29.999999999999996",
        ],
        "29.999999999999993 m apart",
    );
}

#[test]
fn bad_names_files_and_flags() {
    check_rejected(&["run", "--policy", "magic"], "magic");
    check_rejected(
        &["run", "--scenario", "no-such-scenario"],
        "no-such-scenario",
    );
    let dir = std::env::temp_dir().join(format!("host-sim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "num_gts = 20\nbandwith_hz = 2e6\n").unwrap();
    check_rejected(&["run", "--scenario", bad.to_str().unwrap()], "bandwith_hz");
    std::fs::write(&bad, "num_gts = \"twenty\"\n").unwrap();
    check_rejected(&["run", "--scenario", bad.to_str().unwrap()], "num_gts");
    check_rejected(&["run", "--episodes", "0"], "--episodes");
    check_rejected(
        &["run", "--set", "T=2", "--trace", "/nonexistent-dir/x.jsonl"],
        "--trace",
    );
    let (code, _, err) = host_sim(&["run", "--episodes", "many"]);
    assert_eq!(code, 2);
    assert!(err.contains("--episodes"));
}

#[test]
fn good_runs_print_tables_and_json() {
    let (code, out, err) = host_sim(&[
        "run",
        "--policy",
        "aoi-hungarian",
        "--episodes",
        "2",
        "--set",
        "T=50",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("aoi-hungarian") && out.contains("LP AoI"));
    let (code, out, _) = host_sim(&[
        "compare",
        "--episodes",
        "1",
        "--set",
        "T=30",
        "--json",
        "--policies",
        "random,wi-lyap",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
    assert_eq!(v[1]["policy"], "wi-lyap");
    let (code, out, _) = host_sim(&["scenarios"]);
    assert_eq!(code, 0);
    assert_eq!(out.lines().filter(|l| l.starts_with("paper-k")).count(), 8);
}

/// `compare --baseline`: the table's geometric mean of the per-episode P1 ratios and its
/// count of worse episodes are the ones computed here from the same run's JSON; a baseline
/// that is not compared is refused with one line.
#[test]
fn compare_against_a_baseline() {
    let common = [
        "compare",
        "--episodes",
        "6",
        "--seed",
        "3",
        "--set",
        "T=60",
        "--set",
        "K=6",
        "--set",
        "layout=random",
        "--policies",
        "rule-only,wi-lyap,aoi-hungarian",
    ];
    let (code, json, err) = host_sim(&[&common[..], &["--json"]].concat());
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let p1 = |i: usize| -> Vec<f64> {
        v[i]["per_episode"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["objective"].as_f64().unwrap())
            .collect()
    };
    let (code, out, err) = host_sim(&[&common[..], &["--baseline", "wi-lyap"]].concat());
    assert_eq!(code, 0, "{err}");
    let table = out
        .split("against a baseline")
        .nth(1)
        .expect("the baseline table");
    let base = p1(1);
    for (i, name) in ["rule-only", "wi-lyap", "aoi-hungarian"].iter().enumerate() {
        let mine = p1(i);
        let gm = (mine
            .iter()
            .zip(&base)
            .map(|(a, b)| (a / b).ln())
            .sum::<f64>()
            / 6.0)
            .exp();
        let worse = mine.iter().zip(&base).filter(|(a, b)| a > b).count();
        let row = table
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no row for {name}: {table}"));
        let cells: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cells[1], format!("{gm:.3}"), "{row}");
        assert_eq!(cells[2], format!("{worse}/6"), "{row}");
    }
    check_rejected(
        &[&common[..], &["--baseline", "random"]].concat(),
        "--baseline random: not one of the compared policies",
    );
}
