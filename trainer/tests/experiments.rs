//! `trainer experiment … --quick` for every experiment: every file exists, parses, and has the
//! rows and columns its definition implies; a deleted job result comes back byte-identical;
//! the cluster job list has one command per job.

use std::path::Path;
use trainer::experiment::collect::collect;
use trainer::experiment::{emit_jobs, job_list, run_jobs, Experiment, Job, Protocol, Seeds};

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Parses a CSV; every row has the header's width; returns (header, rows).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = read(path);
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{}: {r:?}", path.display());
    }
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

fn is_number(s: &str) -> bool {
    s == "NaN" || s.parse::<f64>().is_ok_and(f64::is_finite)
}

fn png(path: &Path) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(b.len() > 1000 && &b[1..4] == b"PNG", "{}", path.display());
}

#[test]
fn quick_protocol_of_every_experiment_writes_complete_files() {
    let out = std::env::temp_dir().join(format!("experiments-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let seeds = Seeds::Each(1);
    let jobs = job_list(&Experiment::ALL, seeds);
    let failed = run_jobs(&jobs, Protocol::QUICK, &out, 2, false);
    assert!(failed.is_empty(), "{failed:?}");
    let q = Protocol::QUICK;
    for exp in Experiment::ALL {
        let c = collect(exp, &out, seeds, Protocol::QUICK).unwrap();
        assert!(c.missing.is_empty(), "{}: {:?}", exp.name(), c.missing);
        let dir = out.join(exp.name());
        let (n_pts, n_m) = (exp.points().len(), exp.methods().len());
        let n_learned = exp.methods().iter().filter(|m| m.is_learned()).count();
        if exp != Experiment::RuleReliance {
            let (h, rows) = csv(&dir.join("results.csv"));
            assert_eq!(h.len(), 18);
            let seed = col(&h, "seed");
            let per_seed = rows.iter().filter(|r| r[seed] != "all").count();
            let summary = rows.iter().filter(|r| r[seed] == "all").count();
            assert_eq!(
                (per_seed, summary),
                (n_pts * n_m, n_pts * n_m),
                "{}",
                exp.name()
            );
            let eps = col(&h, "episodes");
            assert!(rows.iter().all(|r| r[eps] == q.eval_episodes.to_string()));
            for name in [
                "objective",
                "aoi_lp_s",
                "aoi_sp_s",
                "psr_lp",
                "psr_sp",
                "return",
            ] {
                let i = col(&h, name);
                assert!(rows.iter().all(|r| is_number(&r[i])), "{name}");
                let ci = col(&h, &format!("{name}_ci95"));
                assert!(rows.iter().all(|r| is_number(&r[ci])), "{name}_ci95");
            }
            let aoi = col(&h, "aoi_lp_s");
            assert!(rows.iter().all(|r| r[aoi].parse::<f64>().unwrap() > 0.0));
            // stats.csv: a row per point × method × figure, the reference's own rows without a
            // probability of improvement, every other row with one in [0, 1].
            let (h, rows) = csv(&dir.join("stats.csv"));
            let n_f = if exp.is_robustness() { 7 } else { 6 };
            assert_eq!(rows.len(), n_pts * n_m * n_f, "{}", exp.name());
            let (m, p, lo, hi) = (
                col(&h, "method"),
                col(&h, "p_ma_head_net_better"),
                col(&h, "mean_lo"),
                col(&h, "mean_hi"),
            );
            let seeds = col(&h, "seeds");
            for r in &rows {
                if r[m] == "ma-head-net" {
                    assert_eq!(r[p], "", "{r:?}");
                } else {
                    let v: f64 = r[p].parse().unwrap();
                    assert!((0.0..=1.0).contains(&v), "{r:?}");
                    // Mean(MA-HEAD-Net) − mean(method) is there; its interval and the
                    // probability's need more seeds than one.
                    assert!(is_number(&r[col(&h, "ma_head_net_minus")]), "{r:?}");
                    assert_eq!(r[col(&h, "p_lo")], "", "{r:?}");
                }
                assert!(is_number(&r[col(&h, "mean")]) && is_number(&r[col(&h, "iqm")]));
                assert!(is_number(&r[col(&h, "run_iqm")]), "{r:?}");
                if r[seeds] == "1" {
                    // One seed: an interval over seeds needs two.
                    assert!(r[lo].is_empty() && r[hi].is_empty(), "{r:?}");
                } else {
                    let (l, u, v): (f64, f64, f64) = (
                        r[lo].parse().unwrap(),
                        r[hi].parse().unwrap(),
                        r[col(&h, "mean")].parse().unwrap(),
                    );
                    assert!(l <= v + 1e-9 && v <= u + 1e-9, "{r:?}");
                }
            }
            let table = read(&dir.join("table.md"));
            assert_eq!(table.matches("| MA-HEAD-Net |").count(), n_pts);
            assert_eq!(table.matches("| WI-Lyap |").count(), n_pts);
        }
        match exp {
            Experiment::RewardConvergence | Experiment::AoiPsrConvergence => {
                let (h, rows) = csv(&dir.join("curves.csv"));
                assert_eq!(h.len(), 16);
                let seed = col(&h, "seed");
                let raw = rows.iter().filter(|r| r[seed] == "1").count();
                let win = rows.iter().filter(|r| r[seed] == "all").count();
                let per_run = q.episodes as usize;
                assert_eq!(raw, n_pts * n_learned * per_run, "{}", exp.name());
                assert_eq!(win, n_pts * n_learned * per_run, "window 1 at 4 episodes");
                let ret = col(&h, "return");
                assert!(rows.iter().all(|r| is_number(&r[ret])));
                if exp == Experiment::RewardConvergence {
                    for p in exp.points() {
                        png(&dir.join(format!("return_{}.png", p.id)));
                        png(&dir.join(format!("profile_{}.png", p.id)));
                    }
                    // A row per point and learned method, then one per point and method
                    // against MA-HEAD-Net.
                    let claims = read(&dir.join("claims.md"));
                    assert_eq!(
                        claims.matches("| paper-k").count(),
                        n_pts * n_learned + n_pts * (n_learned - 1)
                    );
                } else {
                    for f in ["aoi_lp_s", "aoi_sp_s", "psr_lp", "psr_sp"] {
                        png(&dir.join(format!("{f}.png")));
                    }
                    // Levels and change per learned method, gaps per method against
                    // MA-HEAD-Net; every figure a number.
                    let claims = read(&dir.join("claims.md"));
                    assert_eq!(
                        claims.matches("| paper-k").count(),
                        n_pts * (3 * n_learned - 1),
                        "{claims}"
                    );
                    assert!(!claims.contains("| – |"), "{claims}");
                }
            }
            Experiment::RuleReliance => {
                let (h, rows) = csv(&dir.join("reliance.csv"));
                assert_eq!(h.len(), 10);
                let (uav, seed, v) = (col(&h, "uav"), col(&h, "seed"), col(&h, "reliance"));
                let means = rows
                    .iter()
                    .filter(|r| r[uav] == "all" && r[seed] == "1")
                    .count();
                assert_eq!(means, n_pts * q.episodes as usize);
                // Per UAV (2) and head (3) at K=40, d=1500.
                let detail = rows.iter().filter(|r| r[uav] != "all" && r[seed] == "1");
                assert_eq!(detail.count(), 6 * q.episodes as usize);
                assert!(rows.iter().all(|r| {
                    let x: f64 = r[v].parse().unwrap();
                    (0.0..=1.0).contains(&x)
                }));
                png(&dir.join("mean_per_scenario.png"));
                png(&dir.join("per_uav_head_paper-k40-a1500.png"));
                // A row per point, then one per pair differing in K or d alone (from and to):
                // K=20 at d = 1000, 1500, 2000 (3 pairs), K=40 at 1000, 1500 (1), K=20 → 40 at
                // d = 1000 and 1500 (2).
                let claims = read(&dir.join("claims.md"));
                assert_eq!(
                    claims.matches("| paper-k").count(),
                    n_pts + 2 * 6,
                    "{claims}"
                );
                assert!(!claims.contains("| – |"), "{claims}");
            }
            _ => {
                for f in ["objective", "aoi_lp_s", "aoi_sp_s", "psr_lp", "psr_sp"] {
                    png(&dir.join(format!("{f}.png")));
                }
            }
        }
    }

    // Skip-if-done and determinism: a deleted result is recomputed to the same bytes, and
    // nothing else runs again.
    let again = |j: &Job| {
        let p = j.dir(&out).join("eval.json");
        let before = std::fs::read(&p).unwrap();
        std::fs::remove_file(&p).unwrap();
        assert!(run_jobs(&jobs, Protocol::QUICK, &out, 1, false).is_empty());
        assert_eq!(std::fs::read(&p).unwrap(), before, "{}", j.id());
    };
    again(jobs.iter().find(|j| !j.method.is_learned()).unwrap());
    let learned = jobs.iter().find(|j| j.method.is_learned()).unwrap();
    std::fs::remove_file(learned.dir(&out).join("manifest.json")).unwrap();
    again(learned);

    // The full protocol refuses the quick results instead of mixing them in.
    let c = collect(Experiment::VsArea, &out, seeds, Protocol::FULL).unwrap();
    assert!(c.missing.iter().all(|m| m.ends_with("(another protocol)")));
    assert_eq!(c.missing.len(), Experiment::VsArea.jobs(seeds).len());
    let wrong = run_jobs(&jobs[..1], Protocol::FULL, &out, 1, false);
    assert!(
        wrong[0].1.to_string().contains("another protocol"),
        "{wrong:?}"
    );

    let (txt, slurm) = emit_jobs("all", &jobs, &out, true, seeds).unwrap();
    assert_eq!(read(&txt).lines().count(), jobs.len());
    assert!(read(&slurm).contains(&format!("--array=1-{}", jobs.len())));
    std::fs::remove_dir_all(&out).unwrap();
}

/// `trainer experiment robustness --quick` through the binary: every robustness file exists
/// with the collisions column; a learned method is trained once, at the point without faults,
/// and only evaluated at the fault points (its result there carries that training); the loss
/// point really loses a UAV mid-episode; a base job whose float policy is gone is trained again,
/// bit for bit, or refused.
#[test]
fn robustness_through_the_binary() {
    use trainer::experiment::JobResult;
    let out = std::env::temp_dir().join(format!("robustness-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = out.to_str().unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args([
            "experiment",
            "robustness",
            "--quick",
            "--out",
            o,
            "--jobs",
            "2",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let result = |id: &str| -> JobResult {
        serde_json::from_str(&read(&out.join("jobs").join(id).join("eval.json"))).unwrap()
    };
    for exp in Experiment::ROBUSTNESS {
        let dir = out.join(exp.name());
        let (h, rows) = csv(&dir.join("results.csv"));
        assert_eq!(h.len(), 20, "{h:?}");
        let c = col(&h, "collisions");
        assert!(rows.iter().all(|r| is_number(&r[c])));
        assert_eq!(
            rows.iter().filter(|r| r[4] == "all").count(),
            exp.points().len() * exp.methods().len()
        );
        for f in [
            "objective",
            "aoi_lp_s",
            "aoi_sp_s",
            "psr_lp",
            "psr_sp",
            "collisions",
        ] {
            png(&dir.join(format!("{f}.png")));
        }
        assert!(read(&dir.join("table.md")).contains("collisions per episode"));
    }
    // MA-HEAD-Net at σ = 10 m: evaluated only, with the training of the base point's job.
    let fault = out.join("jobs/paper-k20-a1000__sigma_gnss-10/ma-head-net/seed1");
    assert!(fault.join("eval.json").exists() && !fault.join("manifest.json").exists());
    let (base, at) = (
        result("paper-k20-a1000/ma-head-net/seed1"),
        result("paper-k20-a1000__sigma_gnss-10/ma-head-net/seed1"),
    );
    assert_eq!(at.trainer, base.trainer);
    assert_eq!(at.train_episodes, Protocol::QUICK.episodes);
    assert_ne!(
        at.episodes, base.episodes,
        "the faults change the evaluation"
    );
    // The fault-trained variant trains at the fault point, with the faults, reading
    // observation layout 3 as every learned method ...
    let ft = out.join("jobs/paper-k20-a1000__sigma_gnss-10/ma-head-net-faults/seed1");
    let m = trainer::train::Manifest::read(&ft.join("manifest.json")).unwrap();
    assert_eq!(m.scenario.faults.gnss_sigma_m, 10.0);
    assert_eq!(m.obs_layout, 3);
    let blob = std::fs::read(ft.join("policy.q8")).unwrap();
    let q = onboard::blob::QModel::new(&blob).unwrap();
    assert_eq!(q.header().obs_layout, 3);
    assert_eq!(
        result("paper-k20-a1000__sigma_gnss-10/ma-head-net-faults/seed1")
            .trainer
            .as_deref(),
        Some("v5/default/obs3")
    );
    // ... and where there are none it trains as the plain method does (layout 3, faults
    // randomized in training, trainer version 4): the same model, the same figures.
    let free = out.join("jobs/paper-k20-a1000/ma-head-net-faults/seed1");
    let m = trainer::train::Manifest::read(&free.join("manifest.json")).unwrap();
    assert_eq!((m.obs_layout, m.scenario.faults.gnss_sigma_m), (3, 0.0));
    assert!(m.hyper.fault_randomization > 0.0);
    assert_eq!(
        result("paper-k20-a1000/ma-head-net-faults/seed1").episodes,
        base.episodes
    );
    // Losing one UAV of three at slot 15 of 30 changes the heuristics' figures.
    let (u3, lost) = (
        result("paper-k20-a1000__U-3/wi-lyap/seed1"),
        result("paper-k20-a1000__U-3__loss-0.5/wi-lyap/seed1"),
    );
    assert_ne!(u3.episodes, lost.episodes);
    // A clone keeps a job's results but not its float policy (gitignored): the fault job
    // trains it again, to the same bytes, and evaluates it as before.
    let base_dir = out.join("jobs/paper-k20-a1000/ma-head-net/seed1");
    let policy = std::fs::read(base_dir.join("policy.safetensors")).unwrap();
    let fault_eval = read(&fault.join("eval.json"));
    let rerun = || {
        std::fs::remove_file(base_dir.join("policy.safetensors")).unwrap();
        std::fs::remove_file(fault.join("eval.json")).unwrap();
        let id = "paper-k20-a1000__sigma_gnss-10/ma-head-net/seed1";
        let args = [
            "experiment",
            "robustness",
            "--quick",
            "--job",
            id,
            "--out",
            o,
        ];
        std::process::Command::new(env!("CARGO_BIN_EXE_trainer"))
            .args(args)
            .output()
            .unwrap()
    };
    let again = rerun();
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{err}");
    assert!(err.contains("training it again"), "{err}");
    assert_eq!(
        std::fs::read(base_dir.join("policy.safetensors")).unwrap(),
        policy
    );
    assert!(!base_dir.join(trainer::experiment::REGEN_DIR).exists());
    assert_eq!(read(&fault.join("eval.json")), fault_eval);
    // A result the new run does not reproduce (here: one figure of the committed eval.json
    // changed) is refused, naming the job, and the fault job stays undone.
    let mut r = result("paper-k20-a1000/ma-head-net/seed1");
    r.episodes[0].objective += 1.0;
    let text = serde_json::to_string_pretty(&r).unwrap() + "\n";
    std::fs::write(base_dir.join("eval.json"), text).unwrap();
    let refused = rerun();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(
        err.contains("paper-k20-a1000/ma-head-net/seed1: training it again gave another result"),
        "{err}"
    );
    assert!(!fault.join("eval.json").exists() && !base_dir.join("policy.safetensors").exists());
    assert!(base_dir
        .join(trainer::experiment::REGEN_DIR)
        .join("manifest.json")
        .exists());
    // `all` is the paper's seven: no robustness job in it.
    assert!(job_list(&Experiment::ALL, Seeds::Protocol)
        .iter()
        .all(|j| !j.point.id.contains("sigma_gnss")));
    std::fs::remove_dir_all(&out).unwrap();
}
