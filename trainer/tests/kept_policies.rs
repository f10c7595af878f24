//! The headline jobs keep their int8 policies (`results/experiments-v2/jobs/<headline
//! point>/<method>/seed<s>/policy.q8`, committed; the float policies are not): every finished
//! feed-forward job has one, and it is the policy its manifest evaluated, so anyone can fly a
//! result without retraining.

use host_sim::policy::Q8Policy;
use host_sim::run::run_episodes;
use std::path::{Path, PathBuf};
use trainer::experiment::HEADLINE;
use trainer::train::{eval_seed, Manifest};

fn jobs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/experiments-v2/jobs")
}

/// Every finished job directory (`manifest.json` present) of a headline point.
fn finished(point: &str) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let Ok(methods) = std::fs::read_dir(jobs().join(point)) else {
        return v;
    };
    for m in methods.flatten() {
        for s in std::fs::read_dir(m.path()).into_iter().flatten().flatten() {
            if s.path().join("manifest.json").exists() {
                v.push(s.path());
            }
        }
    }
    v.sort();
    v
}

#[test]
fn every_finished_headline_job_keeps_its_int8_policy() {
    let mut n = 0;
    for point in HEADLINE {
        for dir in finished(point) {
            let m = Manifest::read(&dir.join("manifest.json")).unwrap();
            // LSTM-MAPPO has no int8 path (onboard cannot fly it), nor a blob.
            if m.eval_int8.is_some() {
                assert!(
                    dir.join("policy.q8").exists(),
                    "{}: no policy.q8",
                    dir.display()
                );
                n += 1;
            }
        }
    }
    // MA-HEAD-Net and Fixed-Gate, seed 1, at the four headline points at least.
    assert!(n >= 8, "only {n} kept policies");
}

/// Its manifest's first held-out episode, flown again with the kept blob: the same P1 to the
/// bit (MA-HEAD-Net, seed 1, every headline point; the test flies one 1000-slot episode each).
#[test]
fn a_kept_policy_is_the_one_its_manifest_evaluated() {
    for point in HEADLINE {
        let dir = jobs().join(point).join("ma-head-net/seed1");
        let m = Manifest::read(&dir.join("manifest.json")).unwrap();
        let blob = std::fs::read(dir.join("policy.q8")).unwrap();
        let mut p = Q8Policy::new("kept".into(), blob).unwrap();
        let eps = run_episodes(&m.scenario, &mut p, 1, eval_seed(m.seed), None).unwrap();
        let want = m.eval_int8.as_ref().unwrap().per_episode[0].objective;
        assert_eq!(eps[0].objective, want, "{point}");
    }
}
