//! Training: the PPO ratio starts at exactly 1 (rollout and gradient sides agree), results do
//! not depend on the thread count, and `--resume` continues a run bit for bit.

mod common;
use common::{outputs, small_config};
use onboard::blob::Method;
use trainer::ppo::Hyper;
use trainer::train::{train, TrainConfig};

fn config(method: Method, out: &str) -> TrainConfig {
    small_config(method, "trainer-test", out)
}

#[test]
fn ratio_starts_at_one() {
    use candle_core::Device;
    use trainer::envs::EnvSlot;
    use trainer::net::{ActorVars, Adam, Critic, GateMode, LstmWeights};
    use trainer::ppo::{Learner, ValueNorm};
    use trainer::rollout::{state_dim, Snapshot};

    let cases = [
        (Method::MaHeadNet, GateMode::Learned),
        (Method::FixedGate, GateMode::Learned),
        (Method::Mappo, GateMode::NoPriors),
        (Method::Happo, GateMode::NoPriors),
        (Method::LstmMappo, GateMode::NoPriors),
    ];
    for ((method, gates), hyper) in cases
        .into_iter()
        .flat_map(|c| [(c, Hyper::default()), (c, Hyper::paper())])
    {
        let c = TrainConfig {
            hyper: Hyper {
                buffer: 128,
                batch: 64,
                ..hyper
            },
            ..config(method, "ratio")
        };
        let s = &c.scenario;
        let dims = s.dims(32);
        let mut fp = trainer::init::float_policy(dims, method, s.intervals.clone(), 2, 5).unwrap();
        // Make the learned logits matter (the 0.01-gain init makes them tiny).
        for a in fp.actors.iter_mut() {
            a.w3.iter_mut().for_each(|w| *w *= 100.0);
            // κ₀ of the profile (trained as ln κ in the default one).
            a.kappa = [c.hyper.kappa0 as f32; 3];
        }
        let dev = Device::Cpu;
        let lstm = method == Method::LstmMappo;
        let cells: Vec<LstmWeights> = (0..2).map(|i| LstmWeights::init(32, 5, i)).collect();
        let actors: Vec<ActorVars> = fp
            .actors
            .iter()
            .zip(&cells)
            .map(|(a, cell)| {
                let v = ActorVars::from_float(a, dims, c.hyper.log_kappa, &dev).unwrap();
                if lstm {
                    v.with_lstm(cell, &dev).unwrap()
                } else {
                    v
                }
            })
            .collect();
        let mut l = Learner {
            actors,
            set_actors: Vec::new(),
            critic: Critic::init(state_dim(2, s.num_gts), 32, 1, &dev).unwrap(),
            adam: Adam {
                m: vec![],
                v: vec![],
                t: 0,
            },
            vnorm: ValueNorm::default(),
            gates,
            train_gates: true,
            train_kappa: true,
            sequential: false,
            hyper: c.hyper,
            dev,
            engine: trainer::ppo::UpdateEngine::Hand,
            hand: None,
        };
        let mut slot = EnvSlot::new(s, 1, 0, &c.hyper).unwrap();
        // 95 steps: the LSTM's last BPTT chunk of 10 is padded.
        let snap = Snapshot {
            policy: fp.clone(),
            lstm: lstm.then(|| cells.clone()),
        };
        let (steps, boot, _) = slot.collect(&trainer::fast::Acting::new(&snap), 95, 1);
        let b = l.prepare(&[(steps, boot)], 2).unwrap();
        assert_eq!(b.valid.is_some(), lstm, "only the recurrent layout pads");
        for u in 0..2 {
            let r = l.ratios(&b, u, 95).unwrap();
            assert_eq!(r.len(), 95, "every transition, no padding");
            let worst = r.iter().map(|x| (x - 1.0).abs()).fold(0.0f32, f32::max);
            assert!(
                worst < 1e-5,
                "{method:?} agent {u}: max |ratio − 1| = {worst}"
            );
        }
    }
}

#[test]
fn results_do_not_depend_on_threads_and_resume_is_exact() {
    let a = config(Method::MaHeadNet, "a");
    train(&a).unwrap();
    let b = TrainConfig {
        threads: 1,
        ..config(Method::MaHeadNet, "b")
    };
    train(&b).unwrap();
    assert_eq!(outputs(&a), outputs(&b), "thread count changed the result");
    // Interrupted after the first round, then resumed.
    let c = TrainConfig {
        stop_after_rounds: Some(1),
        ..config(Method::MaHeadNet, "c")
    };
    assert!(train(&c).is_err());
    let rows = std::fs::read_to_string(c.out.join("metrics.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 1 + 2, "the completed round's episodes are on disk");
    train(&TrainConfig {
        resume: true,
        stop_after_rounds: None,
        ..c.clone()
    })
    .unwrap();
    assert_eq!(outputs(&a), outputs(&c), "resume changed the result");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.out.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["method"], "ma-head-net");
    assert!(manifest["agreement"]["decisions"].as_u64().unwrap() >= 1000);
    // LSTM-MAPPO resumes too (its cells are in the checkpoint).
    let l = TrainConfig {
        stop_after_rounds: Some(1),
        ..config(Method::LstmMappo, "l")
    };
    assert!(train(&l).is_err());
    train(&TrainConfig {
        resume: true,
        stop_after_rounds: None,
        ..l.clone()
    })
    .unwrap();
    let whole = config(Method::LstmMappo, "l2");
    train(&whole).unwrap();
    assert_eq!(
        outputs(&l),
        outputs(&whole),
        "LSTM resume changed the result"
    );
}

#[test]
fn every_method_trains() {
    for m in [
        Method::Mappo,
        Method::FixedGate,
        Method::Happo,
        Method::LstmMappo,
    ] {
        let c = TrainConfig {
            episodes: 2,
            ..config(m, m.name())
        };
        let man = train(&c).unwrap();
        assert_eq!(man.method, m.name());
        if m == Method::LstmMappo {
            // Recurrent: host-only, no blob, the cells in their own file.
            assert!(
                !c.out.join("policy.q8").exists() && c.out.join("policy.lstm.safetensors").exists()
            );
            assert!(man.eval_int8.is_none());
        } else {
            let blob = std::fs::read(c.out.join("policy.q8")).unwrap();
            assert_eq!(
                onboard::blob::QModel::new(&blob).unwrap().header().method,
                m
            );
        }
    }
}
