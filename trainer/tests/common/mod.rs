//! The small training run the training tests share (`training.rs`, `set_training.rs`).

use host_sim::scenario::Scenario;
use onboard::blob::Method;
use trainer::ppo::Hyper;
use trainer::train::{ObsLayout, TrainConfig};

/// Four episodes of 120 slots at K = 8 (seed 3, two environments, hidden 32, buffer 128,
/// minibatch 64, observation layout 1) into a fresh temporary directory named by `prefix`,
/// the process and `out`.
pub fn small_config(method: Method, prefix: &str, out: &str) -> TrainConfig {
    let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
    s.set("T=120").unwrap();
    s.set("K=8").unwrap();
    let dir = std::env::temp_dir().join(format!("{prefix}-{}-{out}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    TrainConfig {
        scenario: s,
        method,
        episodes: 4,
        seed: 3,
        out: dir,
        resume: false,
        envs: 2,
        threads: 2,
        hidden: 32,
        obs_layout: ObsLayout::V1,
        hyper: Hyper {
            buffer: 128,
            batch: 64,
            ..Hyper::default()
        },
        progress: false,
        eval_episodes: 1,
        stop_after_rounds: None,
    }
}

/// metrics.csv without the wall-time column (the only non-deterministic output) and a digest
/// of the trained policy file.
pub fn outputs(c: &TrainConfig) -> (String, u32) {
    let metrics = std::fs::read_to_string(c.out.join("metrics.csv")).unwrap();
    let metrics: String = metrics
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
        .collect();
    (
        metrics,
        onboard::blob::crc32(&std::fs::read(c.out.join("policy.safetensors")).unwrap()),
    )
}
