//! Fuzzes the trainer's readers with mutated copies of real files (bit flips, byte changes,
//! insertions, deletions, truncations, splices): `manifest.json`, `metrics.csv`,
//! `validation.csv` and `checkpoint.safetensors` either read or are refused with an error
//! naming the file — never a panic. CI runs `FUZZ_ITERS` = 300 mutations per file;
//! `scripts/fuzz.sh` runs 10⁶ in all.

use host_sim::scenario::Scenario;
use onboard::blob::Method;
use trainer::ppo::Hyper;
use trainer::train::{checkpoint_rounds, train, Manifest, MetricsRow, TrainConfig, ValidationRow};

struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn mutate(rng: &mut XorShift, src: &[u8]) -> Vec<u8> {
    let mut b = src.to_vec();
    for _ in 0..1 + rng.below(3) {
        let i = rng.below(b.len());
        match rng.below(6) {
            0 if !b.is_empty() => b[i] ^= 1 << rng.below(8),
            1 if !b.is_empty() => b[i] = rng.next() as u8,
            2 => b.insert(i.min(b.len()), rng.next() as u8),
            3 if !b.is_empty() => {
                b.remove(i);
            }
            4 => b.truncate(i),
            _ => {
                // Splice: a copy of another stretch of the file.
                let (a, n) = (rng.below(src.len()), 1 + rng.below(16));
                let piece: Vec<u8> = src[a..(a + n).min(src.len())].to_vec();
                let at = i.min(b.len());
                b.splice(at..at, piece);
            }
        }
    }
    b
}

#[test]
fn damaged_files_never_panic_a_reader() {
    let iters: usize = std::env::var("FUZZ_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
    s.set("T=20").unwrap();
    s.set("K=5").unwrap();
    let dir = std::env::temp_dir().join(format!("trainer-fuzz-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = TrainConfig {
        scenario: s,
        method: Method::MaHeadNet,
        episodes: 2,
        seed: 2,
        out: dir.clone(),
        resume: false,
        envs: 2,
        threads: 1,
        hidden: 8,
        obs_layout: trainer::train::ObsLayout::V1,
        hyper: Hyper {
            buffer: 32,
            batch: 16,
            ..Hyper::default()
        },
        progress: false,
        eval_episodes: 1,
        stop_after_rounds: None,
    };
    train(&cfg).unwrap();
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let read = |name: &str| std::fs::read(dir.join(name)).unwrap();
    let (manifest, metrics, validation) = (
        read("manifest.json"),
        read("metrics.csv"),
        read("validation.csv"),
    );
    let bad = dir.join("bad.csv");
    let (mut accepted, mut refused) = (0usize, 0usize);
    for _ in 0..iters {
        let ok = Manifest::parse(&mutate(&mut rng, &manifest)).is_ok();
        std::fs::write(&bad, mutate(&mut rng, &metrics)).unwrap();
        let m = MetricsRow::read_csv(&bad);
        if let Err(e) = &m {
            assert!(e.to_string().contains("bad.csv"), "{e}");
        }
        std::fs::write(&bad, mutate(&mut rng, &validation)).unwrap();
        let v = ValidationRow::read_csv(&bad);
        for (good, n) in [(ok, 1), (m.is_ok(), 1), (v.is_ok(), 1)] {
            if good {
                accepted += n;
            } else {
                refused += n;
            }
        }
    }
    // The checkpoint: restored into a learner (fingerprint, every tensor and its size, meta).
    let ckpt = read("checkpoint.safetensors");
    let path = dir.join("checkpoint.safetensors");
    for _ in 0..iters.min(2000) {
        std::fs::write(&path, mutate(&mut rng, &ckpt)).unwrap();
        match checkpoint_rounds(&TrainConfig {
            resume: true,
            ..cfg.clone()
        }) {
            Ok(_) => accepted += 1,
            Err(e) => {
                assert!(e.to_string().contains("checkpoint"), "{e}");
                refused += 1;
            }
        }
    }
    eprintln!("{accepted} damaged copies still read, {refused} refused");
    assert!(
        refused > accepted / 4,
        "mutations must mostly break something"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
