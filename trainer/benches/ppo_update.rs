//! One PPO update of MA-HEAD-Net (two actors and the critic; 4 epochs × 2 minibatches of 256
//! over a 512-transition buffer from 2 environments, the default profile) on a synthetic
//! buffer of the shipped shapes: the learner's share of a training run, without the
//! environment. `scripts/bench_ppo_torch.py` times the same networks and losses in PyTorch.
//! Each case by hand (`hand/…`) and by candle's autodiff (`autodiff/…`), LSTM-MAPPO at K=40
//! too, and the products alone (`gemm_floor/…`, the floor of the hand-written update).
//!
//! `RAYON_NUM_THREADS=1 cargo bench -p trainer --bench ppo_update` (one core, as a sweep
//! job runs); a full-protocol run (1000 episodes × 1000 steps) makes 2000 such updates.
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use candle_core::Device;
use criterion::{criterion_group, criterion_main, Criterion};
use host_sim::scenario::Scenario;
use onboard::blob::Method;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use trainer::init::float_policy;
use trainer::net::{ActorVars, Critic, LstmWeights, MASKED};
use trainer::ppo::{Hyper, Learner, UpdateEngine};
use trainer::rollout::{state_dim, AgentStep, Step};

fn unit(rng: &mut ChaCha8Rng) -> f32 {
    (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32
}

/// A learner as `trainer train` builds it for MA-HEAD-Net, and the 2 × 256 transitions of one
/// update: observations, priors and rewards uniform, a quarter of the scheduling and
/// trajectory actions masked, actions drawn among the allowed ones.
/// Each environment's transitions of one update, with no bootstrap value (what
/// `Learner::prepare` takes).
type Buffer = Vec<(Vec<Step>, Option<Vec<f32>>)>;

fn setup(scenario: &str, method: Method) -> (Learner, Buffer, usize) {
    let s = Scenario::load(scenario).expect("built-in scenario");
    let dims = onboard::mlp::Dims {
        n_uav: s.num_uavs,
        n_gt: s.num_gts,
        n_int: s.intervals.len(),
        hidden: 128,
        layout: onboard::obs::ObsLayout::V1,
    };
    let hyper = Hyper::default_profile();
    let fp = float_policy(dims, method, s.intervals.clone(), s.num_uavs, 1).expect("policy");
    let dev = Device::Cpu;
    let actors = fp
        .actors
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let v = ActorVars::from_float(a, dims, hyper.log_kappa, &dev).expect("actor");
            if method == Method::LstmMappo {
                v.with_lstm(&LstmWeights::init(128, 1, i as u64), &dev)
                    .expect("cell")
            } else {
                v
            }
        })
        .collect();
    let critic = Critic::init(state_dim(s.num_uavs, s.num_gts), 128, 1, &dev).expect("critic");
    let l = Learner::new(actors, critic, method, hyper, &dev).expect("learner");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let heads = [
        (0, dims.n_sch()),
        (dims.tra_offset(), onboard::N_MOVES),
        (dims.int_offset(), dims.n_int),
    ];
    let envs = (0..2)
        .map(|_| {
            let steps = (0..256)
                .map(|t| Step {
                    agents: (0..s.num_uavs)
                        .map(|_| {
                            let obs = (0..dims.obs()).map(|_| unit(&mut rng)).collect();
                            let out = dims.out() - 3;
                            let prior = (0..out).map(|_| unit(&mut rng)).collect();
                            let mut mask = vec![0.0f32; out];
                            let mut actions = [0u32; 3];
                            for (h, (off, n)) in heads.into_iter().enumerate() {
                                for k in 0..n {
                                    if h < 2 && k > 0 && rng.next_u32() % 4 == 0 {
                                        mask[off + k] = MASKED;
                                    }
                                }
                                let allowed: Vec<usize> =
                                    (0..n).filter(|&k| mask[off + k] == 0.0).collect();
                                actions[h] =
                                    allowed[rng.next_u32() as usize % allowed.len()] as u32;
                            }
                            AgentStep {
                                obs,
                                prior,
                                mask,
                                actions,
                                logp: -3.0 - unit(&mut rng),
                                zeta: [0.5; 3],
                                state: if method == Method::LstmMappo {
                                    (vec![0.1; 128], vec![-0.2; 128])
                                } else {
                                    (Vec::new(), Vec::new())
                                },
                                active: true,
                            }
                        })
                        .collect(),
                    state: (0..state_dim(s.num_uavs, s.num_gts))
                        .map(|_| unit(&mut rng))
                        .collect(),
                    reward: unit(&mut rng) - 0.5,
                    done: t == 255,
                })
                .collect();
            (steps, None)
        })
        .collect();
    (l, envs, s.num_uavs)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("ppo_update");
    g.sample_size(10);
    let cases = [
        ("paper-k20-a1000", Method::MaHeadNet),
        ("paper-k40-a1000", Method::MaHeadNet),
        ("paper-k40-a1000", Method::LstmMappo),
    ];
    for (scenario, method) in cases {
        for engine in [UpdateEngine::Hand, UpdateEngine::Autodiff] {
            let (mut l, envs, n_uav) = setup(scenario, method);
            l.engine = engine;
            let mut seed = 0u64;
            let name = match engine {
                UpdateEngine::Hand => "hand",
                UpdateEngine::Autodiff => "autodiff",
            };
            let tag = if method == Method::LstmMappo {
                "/lstm-mappo"
            } else {
                ""
            };
            g.bench_function(format!("{name}/{scenario}{tag}"), |b| {
                b.iter(|| {
                    let batch = l.prepare(&envs, n_uav).expect("batch");
                    seed += 1;
                    l.update(&batch, n_uav, seed).expect("update");
                })
            });
        }
    }
    g.finish();
    let mut g = c.benchmark_group("gemm_floor");
    g.sample_size(10);
    for scenario in ["paper-k20-a1000", "paper-k40-a1000"] {
        let (l, _, _) = setup(scenario, Method::MaHeadNet);
        let d = l.actors[0].dims;
        let sdim = l.critic.layers[0].0.as_tensor().dims2().expect("2-D").1;
        let mut f = Floor::new(d.obs(), sdim, 128, d.out());
        g.bench_function(scenario, |b| b.iter(|| f.update(256, 8)));
    }
    g.finish();
}

/// Only the matrix products of one update, on the same shapes through the same calls: the
/// floor the rest of the hand-written update is measured against (and, with the FLOP count,
/// the machine's single-core GEMM rate on these shapes).
struct Floor {
    dims: (usize, usize, usize, usize),
    w: [Vec<f32>; 5],
    x: Vec<f32>,
    a: [Vec<f32>; 4],
    g: [Vec<f32>; 5],
}

impl Floor {
    fn new(obs: usize, sdim: usize, h: usize, out: usize) -> Floor {
        let v = |n: usize| {
            (0..n)
                .map(|i| ((i % 17) as f32 - 8.0) * 0.01)
                .collect::<Vec<f32>>()
        };
        let rows = 512;
        Floor {
            dims: (obs, sdim, h, out),
            w: [v(h * obs), v(h * h), v(out * h), v(h * sdim), v(h * h)],
            x: v(rows * obs.max(sdim)),
            a: [v(rows * h), v(rows * h), v(rows * out), v(rows * h)],
            g: [v(h * obs), v(h * h), v(out * h), v(h * sdim), v(h * h)],
        }
    }

    /// One update's products: per minibatch two actors (3 layers forward, 3 weight and 2 input
    /// gradients) and the critic (2 layers forward, 2 weight and 1 input gradient); FLOPs
    /// returned.
    fn update(&mut self, rows: usize, steps: usize) -> u64 {
        use trainer::handgrad::gemm::{forward, input_grad, weight_grad};
        let (obs, sdim, h, out) = self.dims;
        let (bh, bo) = (vec![0.0f32; h], vec![0.0f32; out]);
        let (mut dbh, mut dbo) = (vec![0.0f32; h], vec![0.0f32; out]);
        let [a0, a1, a2, a3] = &mut self.a;
        let [g0, g1, g2, g3, g4] = &mut self.g;
        let [w0, w1, w2, w3, w4] = &self.w;
        for _ in 0..steps {
            for _ in 0..2 {
                forward(&self.x, w0, &bh, a0, rows);
                forward(a0, w1, &bh, a1, rows);
                forward(a1, w2, &bo, a2, rows);
                weight_grad(a2, a1, g2, &mut dbo, rows);
                input_grad(a2, w2, a3, rows, out);
                weight_grad(a3, a0, g1, &mut dbh, rows);
                input_grad(a3, w1, a1, rows, h);
                weight_grad(a1, &self.x, g0, &mut dbh, rows);
            }
            forward(&self.x, w3, &bh, a0, rows);
            forward(a0, w4, &bh, a1, rows);
            weight_grad(a1, a0, g4, &mut dbh, rows);
            input_grad(a1, w4, a3, rows, h);
            weight_grad(a3, &self.x, g3, &mut dbh, rows);
        }
        let actor = 2 * (3 * (obs * h + h * h + h * out) - obs * h);
        let critic = 3 * (sdim * h + h * h) - sdim * h;
        (2 * rows * steps * (actor + critic)) as u64
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
