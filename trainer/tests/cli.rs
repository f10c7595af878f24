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
    check_rejected(&["train", "--profile", "fast", "--out", o], "--profile");
    check_rejected(&["train", "--kappa0", "0", "--out", o], "--kappa0");
    check_rejected(&["train", "--hyper", "entropi=0", "--out", o], "entropi");
    check_rejected(&["train", "--hyper", "epochs=many", "--out", o], "epochs");
    check_rejected(&["train", "--hyper", "gamma=2", "--out", o], "gamma");
    check_rejected(&["train", "--hyper", "batch=0", "--out", o], "batch");
    check_rejected(
        &["train", "--hyper", "critic_lr=-1", "--out", o],
        "critic_lr",
    );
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
    // A result of the second round (trainer version 4) is another trainer's: still missing,
    // unless --trainer-version 4 asks for that trainer's results.
    let v4 = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../results/experiments-v2/jobs/paper-k40-a1000/ma-head-net/seed1/eval.json"
    );
    let job = out.join("jobs/paper-k40-a1000/ma-head-net/seed1");
    std::fs::create_dir_all(&job).unwrap();
    std::fs::copy(v4, job.join("eval.json")).unwrap();
    let collect = [
        "experiment",
        "vs-area",
        "--collect",
        "--seeds",
        "2",
        "--out",
        o,
    ];
    let said = run(&collect);
    assert!(said.contains("72 jobs without results"), "{said}");
    let said = run(&[&collect[..], &["--trainer-version", "4"]].concat());
    assert!(said.contains("71 jobs without results"), "{said}");
    let csv = std::fs::read_to_string(out.join("vs-area").join("results.csv")).unwrap();
    assert!(csv.contains("ma-head-net"), "{csv}");
    check_rejected(
        &[&collect[..], &["--trainer-version", "99"]].concat(),
        "--trainer-version: 99",
    );
    check_rejected(
        &[
            "experiment",
            "vs-area",
            "--trainer-version",
            "4",
            "--out",
            o,
        ],
        "--collect",
    );
    // Without --seeds, the protocol's plan: 10 seeds at the two headline areas, 3 at the
    // others (9 methods × (3 + 10 + 10 + 3)); the emitted commands give no --seeds, so they name
    // the same plan.
    let said = run(&["experiment", "vs-area", "--emit-jobs", "--out", o]);
    assert!(said.starts_with("234 jobs"), "{said}");
    let list = std::fs::read_to_string(out.join("jobs-vs-area.txt")).unwrap();
    for (job, listed) in [
        ("paper-k40-a1000/ma-head-net/seed5", true),
        ("paper-k40-a1500/wi-lyap/seed10", true),
        ("paper-k40-a1500/wi-lyap/seed11", false),
        ("paper-k40-a500/ma-head-net/seed3", true),
        ("paper-k40-a500/ma-head-net/seed4", false),
        ("paper-k40-a2000/ma-head-net/seed4", false),
        ("paper-k40-a2000/ma-head-net/seed1", true),
    ] {
        assert_eq!(list.contains(&format!("--job '{job}'")), listed, "{job}");
    }
    assert!(!list.contains("--seeds"), "{list}");
    let said = run(&["experiment", "vs-bandwidth", "--emit-jobs", "--out", o]);
    assert!(
        said.starts_with("198 jobs"),
        "9 × (4 × 3 + 10 at W = 1 MHz): {said}"
    );
    let said = run(&["experiment", "robustness-gnss", "--emit-jobs", "--out", o]);
    assert!(said.starts_with("150 jobs"), "10 × 5, three seeds: {said}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// `--profile`, `--kappa0` and `--hyper` reach the run: the manifest records them, the default
/// profile exports the best validated policy and writes validation.csv, the paper profile the
/// last policy.
#[test]
fn profiles_through_the_binary() {
    use trainer::train::ValidationRow;
    let base = std::env::temp_dir().join(format!("trainer-cli-profile-{}", std::process::id()));
    for (profile, extra) in [
        (
            "default",
            vec!["--kappa0", "4", "--hyper", "validate_every=2"],
        ),
        ("paper", vec![]),
    ] {
        let dir = base.join(profile);
        let _ = std::fs::remove_dir_all(&dir);
        let mut args = vec![
            "train",
            "--set",
            "K=6",
            "--steps",
            "20",
            "--episodes",
            "4",
            "--hidden",
            "16",
            "--eval-episodes",
            "2",
            "--threads",
            "1",
            "--quiet",
            "--profile",
            profile,
            "--out",
        ];
        args.push(dir.to_str().unwrap());
        args.extend(extra);
        let out = Command::new(env!("CARGO_BIN_EXE_trainer"))
            .args(&args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap())
                .unwrap();
        assert_eq!(m["profile"], profile);
        assert_eq!(m["hyper"]["profile"], profile);
        assert_eq!(m["eval_f32"]["episodes"], 2);
        assert_eq!(m["eval_sampled"]["episodes"], 2);
        assert_eq!(m["eval_rule_only"]["episodes"], 2);
        if profile == "paper" {
            assert_eq!(m["selection"]["rule"], "last");
            assert_eq!(m["hyper"]["kappa0"], 1.0);
            assert!(!dir.join("validation.csv").exists());
            continue;
        }
        assert_eq!(m["hyper"]["kappa0"], 4.0);
        readers_refuse_damaged_copies(&dir);
        assert_eq!(m["hyper"]["validate_every"], 2);
        assert_eq!(m["selection"]["rule"], "best-validation");
        // Validated at 0, 2 and 4 episodes; the exported one is the best row.
        let rows = ValidationRow::read_csv(&dir.join("validation.csv")).unwrap();
        assert_eq!(
            rows.iter().map(|r| r.episode).collect::<Vec<_>>(),
            [0, 2, 4]
        );
        let best = rows
            .iter()
            .min_by(|a, b| a.objective.total_cmp(&b.objective))
            .unwrap();
        assert_eq!(m["selection"]["episode"], best.episode);
        assert_eq!(m["selection"]["validation_objective"], best.objective);
        assert!(rows
            .iter()
            .filter(|r| r.best)
            .any(|r| r.episode == best.episode));
        // A truncated copy is refused with the file and field named.
        let text = std::fs::read_to_string(dir.join("validation.csv")).unwrap();
        let cut = dir.join("cut.csv");
        std::fs::write(&cut, &text[..text.len() - 4]).unwrap();
        let e = ValidationRow::read_csv(&cut).unwrap_err().to_string();
        assert!(e.contains("cut.csv") && e.contains("field"), "{e}");
    }
}

/// Two processes on one experiment job: the one that finds a live holder's lock leaves the job
/// to it and says so; once the holder is gone, its lock is taken over and the job runs.
#[test]
fn a_locked_job_is_left_to_its_holder() {
    let out = std::env::temp_dir().join(format!("trainer-cli-lock-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let id = "paper-k40-a1000/mappo/seed1";
    let dir = out.join("jobs").join(id);
    std::fs::create_dir_all(&dir).unwrap();
    // The holder: a live process of this host.
    let mut holder = Command::new("sleep").arg("60").spawn().unwrap();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    std::fs::write(
        dir.join("job.lock"),
        format!("{} {}", host.trim(), holder.id()),
    )
    .unwrap();
    let o = out.to_str().unwrap();
    let args = ["experiment", "vs-area", "--quick", "--job", id, "--out", o];
    check_rejected(&args, "being run by");
    assert!(!dir.join("eval.json").exists(), "the held job was not run");
    // `--collect` does not read it either.
    let c = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["experiment", "vs-area", "--quick", "--collect", "--out", o])
        .output()
        .unwrap();
    assert!(c.status.success());
    holder.kill().unwrap();
    holder.wait().unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(err.contains("taking over the lock"), "{err}");
    assert!(dir.join("eval.json").exists() && !dir.join("job.lock").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

/// Every file a run writes is read back through its typed reader, and a truncated or
/// field-renamed copy is refused with the file and the field named.
fn readers_refuse_damaged_copies(dir: &std::path::Path) {
    use trainer::train::{Manifest, MetricsRow};
    let m = Manifest::read(&dir.join("manifest.json")).unwrap();
    assert_eq!(m.episodes, 4);
    assert_eq!(m.eval_f32.per_episode.len(), 2);
    let rows = MetricsRow::read_csv(&dir.join("metrics.csv")).unwrap();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[3].episode, 3);
    assert_eq!(rows[0].reliance.len(), 2);
    // A row written again is the same bytes.
    let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let again: String = std::iter::once(MetricsRow::header(2))
        .chain(rows.iter().map(MetricsRow::to_csv_line))
        .collect();
    assert_eq!(again, text);
    let bad = dir.join("bad");
    let damaged = |name: &str, text: &str| {
        std::fs::write(&bad, text).unwrap();
        match name {
            "manifest" => Manifest::read(&bad).map(|_| ()),
            _ => MetricsRow::read_csv(&bad).map(|_| ()),
        }
        .unwrap_err()
        .to_string()
    };
    let manifest = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    for (copy, field) in [
        (manifest[..manifest.len() / 2].to_string(), "EOF"),
        (
            manifest.replacen("\"eval_f32\"", "\"eval_f64\"", 1),
            "eval_f64",
        ),
        (
            manifest.replacen("\"episodes\": 4", "\"episodes\": \"four\"", 1),
            "four",
        ),
    ] {
        let e = damaged("manifest", &copy);
        assert!(e.contains("bad") && e.contains(field), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let cut = &text[..text.len() - 10];
    let last_field = damaged("metrics", cut);
    assert!(
        last_field.contains("bad") && last_field.contains("line 5"),
        "{last_field}"
    );
    let renamed = damaged("metrics", &text.replacen("aoi_sp", "aoi_sp_s", 1));
    assert!(renamed.contains("header"), "{renamed}");
    let nan = damaged("metrics", &text.replacen(",0,0,0,", ",x,0,0,", 1));
    assert!(nan.contains("field `collisions`"), "{nan}");
    std::fs::remove_file(&bad).unwrap();
}

/// `--set layout=random --hyper train_layouts=N` reaches the run (its manifest records both);
/// a pool of training layouts with a fixed layout is refused with one line.
#[test]
fn a_pool_of_training_layouts_through_the_binary() {
    let dir = std::env::temp_dir().join(format!("trainer-cli-layouts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = dir.to_str().unwrap();
    let common = [
        "train",
        "--steps",
        "10",
        "--episodes",
        "2",
        "--hidden",
        "16",
        "--eval-episodes",
        "1",
        "--threads",
        "1",
        "--envs",
        "1",
        "--quiet",
        "--out",
        o,
    ];
    check_rejected(
        &[&common[..], &["--hyper", "train_layouts=4"]].concat(),
        "--set layout=random",
    );
    let args = [
        &common[..],
        &["--set", "layout=random", "--hyper", "train_layouts=4"],
    ]
    .concat();
    let out = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(&args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = trainer::train::Manifest::read(&dir.join("manifest.json")).unwrap();
    assert_eq!(m.hyper.train_layouts, 4);
    assert_eq!(m.scenario.layout, host_sim::scenario::Layout::Random);
    std::fs::remove_dir_all(&dir).ok();
}

/// `--net set` through the binary: the run trains the GT-set network on random layouts, its
/// manifest records it, it exports a GT-set `policy.safetensors` and no int8 blob, and that
/// policy flies a scenario with fewer GTs than it was trained with and is refused on one with
/// more. An unknown network, a layout other than 3, LSTM-MAPPO and widths beyond the onboard
/// capacity are refused with one line.
#[test]
fn the_set_network_through_the_binary() {
    use host_sim::model::FloatPolicy;
    use host_sim::policy::{F32Policy, Policy};
    let dir = std::env::temp_dir().join(format!("trainer-cli-set-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = dir.to_str().unwrap();
    let common = [
        "train",
        "--steps",
        "20",
        "--episodes",
        "2",
        "--hidden",
        "16",
        "--eval-episodes",
        "1",
        "--threads",
        "1",
        "--envs",
        "1",
        "--quiet",
        "--set",
        "K=6",
        "--set",
        "layout=random",
        "--out",
        o,
    ];
    for (extra, needle) in [
        (&["--net", "deep"][..], "unknown network `deep` (mlp, set)"),
        (&["--net", "set", "--obs-layout", "1"][..], "layout 3"),
        (&["--net", "set", "--method", "lstm-mappo"][..], "recurrent"),
        (
            &["--net", "set", "--hyper", "set_embed=33"][..],
            "`set_embed` = 33",
        ),
    ] {
        check_rejected(&[&common[..], extra].concat(), needle);
    }
    let out = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args([&common[..], &["--net", "set", "--hyper", "set_h1=8"]].concat())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = trainer::train::Manifest::read(&dir.join("manifest.json")).unwrap();
    assert_eq!(m.hyper.net, trainer::hyper::NetKind::Set);
    assert_eq!((m.hyper.set_h1, m.hyper.set_embed), (8, 16));
    assert!(m.eval_int8.is_some());
    let blob = std::fs::read(dir.join("policy.q8")).unwrap();
    let fp = FloatPolicy::from_safetensors(&std::fs::read(dir.join("policy.safetensors")).unwrap())
        .unwrap();
    assert_eq!(
        fp.set_dims().map(|d| (d.h1, d.embed, d.base.n_gt)),
        Some((8, 16, 6))
    );
    let mut s = m.scenario.clone();
    s.set("K=4").unwrap();
    s.set("T=30").unwrap();
    let mut p = F32Policy::new("set".into(), fp);
    let mut q = host_sim::policy::Q8Policy::new("set-int8".into(), blob).unwrap();
    assert!(p.check_scenario(&s).is_ok() && q.check_scenario(&s).is_ok());
    for r in [
        host_sim::run::run_episodes(&s, &mut p, 1, 5, None).unwrap(),
        host_sim::run::run_episodes(&s, &mut q, 1, 5, None).unwrap(),
    ] {
        assert_eq!(r.len(), 1);
    }
    s.set("K=7").unwrap();
    for e in [p.check_scenario(&s), q.check_scenario(&s)] {
        let e = e.unwrap_err().to_string();
        assert!(e.contains("K_max = 6"), "{e}");
    }
    // `quantize` writes the same format-4 blob from the safetensors file, and `golden` writes
    // vectors at K = 4 < K_max whose decisions and digests the file's reader gives back.
    let (q8, gld) = (dir.join("again.q8"), dir.join("k4.gld"));
    let st = dir.join("policy.safetensors");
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
    };
    let scen = ["--set", "K=6", "--set", "layout=random"];
    // `init --net set` writes a fresh GT-set policy of the asked widths; layout 1 is refused.
    let fresh = dir.join("fresh.safetensors");
    run(&[
        &[
            "init",
            "--net",
            "set",
            "--set-h1",
            "12",
            "--set-embed",
            "4",
            "--hidden",
            "8",
            "--out",
            fresh.to_str().unwrap(),
        ][..],
        &scen[..],
    ]
    .concat());
    let f = FloatPolicy::from_safetensors(&std::fs::read(&fresh).unwrap()).unwrap();
    assert_eq!(
        f.set_dims()
            .map(|d| (d.h1, d.embed, d.base.hidden, d.base.n_gt)),
        Some((12, 4, 8, 6))
    );
    check_rejected(
        &[
            "init",
            "--net",
            "set",
            "--obs-layout",
            "1",
            "--out",
            fresh.to_str().unwrap(),
        ],
        "layout 3",
    );
    check_rejected(
        &["init", "--net", "sets", "--out", fresh.to_str().unwrap()],
        "unknown network `sets`",
    );
    run(&[
        &[
            "quantize",
            "--model",
            st.to_str().unwrap(),
            "--out",
            q8.to_str().unwrap(),
        ][..],
        &scen[..],
    ]
    .concat());
    let again = std::fs::read(&q8).unwrap();
    let qm = onboard::blob::QModel::new(&again).unwrap();
    assert!(matches!(qm.net(), onboard::blob::NetLayout::Set(..)));
    run(&[
        "golden",
        "--model",
        q8.to_str().unwrap(),
        "--set",
        "K=4",
        "--set",
        "layout=random",
        "--count",
        "6",
        "--out",
        gld.to_str().unwrap(),
    ]);
    let file = std::fs::read(&gld).unwrap();
    let mut r = onboard::golden::Reader::new(&file);
    assert_eq!(r.header(), Some(6));
    let params = r.params().unwrap();
    let mut v = onboard::LocalView::new(0, 0.0, 0.0, 0.0);
    for _ in 0..6 {
        let want = r.vector(&mut v).unwrap();
        assert_eq!(v.gts.len(), 4);
        let a = qm.actor(usize::from(v.id));
        let o = onboard::decide::decide(&a, &v, &params, onboard::decide::GREEDY).unwrap();
        let mut obs = [0.0f32; onboard::MAX_OBS];
        let n = onboard::obs::observe(&v, &params, onboard::obs::ObsLayout::V3, 2, &mut obs);
        let mut out = [0.0f32; onboard::MAX_OUT];
        assert_eq!(a.forward_digest(&obs[..n], &mut out), want.digest);
        assert_eq!(o.decision, want.decision);
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Observation layouts through the binary: `train` without `--obs-layout` trains layout 3 (the
/// manifest, the blob header and the safetensors metadata record it, the run's identity says
/// so, the int8 model flies a lost-UAV scenario without breaking a mask); `init` writes
/// layouts 1 and 2 when asked; an unknown layout is refused.
#[test]
fn observation_layouts_through_the_binary() {
    use host_sim::model::FloatPolicy;
    use host_sim::policy::Q8Policy;
    use host_sim::run::run_episodes;
    use onboard::obs::ObsLayout;
    use trainer::train::{trainer_identity, Manifest};
    let dir = std::env::temp_dir().join(format!("trainer-cli-obs2-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let set = [
        "--set",
        "K=6",
        "--set",
        "U=3",
        "--set",
        "faults.loss_uav=2",
        "--set",
        "faults.loss_slot=10",
        "--set",
        "p_report=0.5",
    ];
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_trainer"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    // No --obs-layout: layout 3, the default.
    let mut args = vec!["train", "--steps", "20", "--episodes", "2"];
    args.extend([
        "--hidden",
        "16",
        "--eval-episodes",
        "1",
        "--threads",
        "1",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    args.extend(set);
    run(&args);
    let m = Manifest::read(&dir.join("manifest.json")).unwrap();
    assert_eq!(m.obs_layout, 3);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(trainer_identity(&v), "v5/default/obs3");
    let blob = std::fs::read(dir.join("policy.q8")).unwrap();
    let q = onboard::blob::QModel::new(&blob).unwrap();
    assert_eq!(q.header().obs_layout, 3);
    assert_eq!(q.header().dims().obs(), ObsLayout::V3.dim(3, 6));
    let fp = FloatPolicy::from_safetensors(&std::fs::read(dir.join("policy.safetensors")).unwrap())
        .unwrap();
    assert_eq!(fp.dims.layout, ObsLayout::V3);
    let mut s = m.scenario.clone();
    s.slots = 40;
    let mut pol = Q8Policy::new("obs2".into(), blob).unwrap();
    let eps = run_episodes(&s, &mut pol, 2, 3, None).unwrap();
    assert!(eps.iter().all(|e| e.mask_violations == 0 && e.slots == 40));
    // `init` with the flag.
    let init = dir.join("init.safetensors");
    for (flag, layout) in [("1", ObsLayout::V1), ("2", ObsLayout::V2)] {
        run(&[
            "init",
            "--obs-layout",
            flag,
            "--hidden",
            "8",
            "--set",
            "U=3",
            "--out",
            init.to_str().unwrap(),
        ]);
        let p = FloatPolicy::from_safetensors(&std::fs::read(&init).unwrap()).unwrap();
        assert_eq!(p.dims.layout, layout);
    }
    check_rejected(
        &["train", "--obs-layout", "4", "--out", dir.to_str().unwrap()],
        "--obs-layout",
    );
}

/// `trainer stats` through the binary and the files it reads: two methods' `eval.json` of two
/// seeds each, the figures computed by hand. MA-HEAD-Net P1 {1, 2 | 3, 4}: mean 2.5, IQM
/// mean(2, 3) = 2.5. WI-Lyap {2, 3 | 4, 100}: mean 27.25, IQM mean(3, 4) = 3.5, one trap
/// (100 > 3 × median 3.5); MA-HEAD-Net − WI-Lyap = −24.75; P(MA-HEAD-Net better) over the 16
/// pairs = (4 + 3.5 + 2.5 + 1.5)/16 = 0.71875. Run-level: seed means {1.5, 3.5} and {2.5, 52}:
/// IQMs (two values, nothing trimmed) 2.5 and 27.25, P over the 4 pairs of seeds 3/4. With 2
/// seeds the probabilities get no interval (10 seeds a side are needed).
#[test]
fn stats_through_the_binary() {
    use trainer::experiment::{EvalEpisode, JobResult};
    let dir = std::env::temp_dir().join(format!("trainer-stats-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let point = "paper-k20-a1000";
    for (method, runs) in [
        ("ma-head-net", [[1.0, 2.0], [3.0, 4.0]]),
        ("wi-lyap", [[2.0, 3.0], [4.0, 100.0]]),
    ] {
        for (s, eps) in runs.iter().enumerate() {
            let seed = s as u64 + 1;
            let d = dir.join(format!("{point}/{method}/seed{seed}"));
            std::fs::create_dir_all(&d).unwrap();
            let r = JobResult {
                job: format!("{point}/{method}/seed{seed}"),
                method: method.into(),
                seed,
                steps: 1000,
                train_episodes: 0,
                trainer: None,
                mask: "reachable".into(),
                episodes: eps
                    .iter()
                    .enumerate()
                    .map(|(e, &objective)| EvalEpisode {
                        seed: e as u64,
                        ret: -objective,
                        objective,
                        aoi_lp: 1.0,
                        aoi_sp: 1.0,
                        psr_lp: 1.0,
                        psr_sp: 1.0,
                        collisions: 0.0,
                    })
                    .collect(),
            };
            std::fs::write(d.join("eval.json"), serde_json::to_string(&r).unwrap()).unwrap();
        }
    }
    let md = dir.join("stats.md");
    let out = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["stats", "--jobs", dir.to_str().unwrap(), "--point", point])
        .args(["--out", md.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&md).unwrap();
    let row = |m: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("| {m} |")))
            .unwrap_or_else(|| panic!("no row {m}: {text}"))
            .split('|')
            .map(str::trim)
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let (mhn, wi) = (row("ma-head-net"), row("wi-lyap"));
    assert_eq!(mhn[3], "2 × 2");
    assert!(
        mhn[4].starts_with("2.5 [") && mhn[5].starts_with("2.5 [") && mhn[6].starts_with("2.5 ["),
        "{mhn:?}"
    );
    // Student t with 1 df on the seed means 1.5 and 3.5: 2.5 ± 12.706.
    assert_eq!(mhn[4], "2.5 [-10.2, 15.2]");
    assert_eq!((mhn[7].as_str(), mhn[8].as_str()), ("0", "—"));
    assert!(
        wi[4].starts_with("27.2 [") && wi[5].starts_with("3.5 [") && wi[6].starts_with("27.2 ["),
        "{wi:?}"
    );
    assert_eq!(wi[7], "1");
    assert!(wi[8].starts_with("-24.8 ["), "{wi:?}");
    assert_eq!(
        (wi[9].as_str(), wi[10].as_str()),
        ("0.72", "0.75"),
        "{wi:?}"
    );
    // An unknown reference and a missing point are errors naming them.
    for (args, needle) in [
        (vec!["--point", point, "--reference", "nope"], "nope"),
        (vec!["--point", "no-such-point"], "no-such-point"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_trainer"))
            .args(["stats", "--jobs", dir.to_str().unwrap()])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(needle), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
