//! The hand-written PPO update against candle's autodiff on the same batches: every trained
//! parameter's gradient for the joint MAPPO loss, the value loss and HAPPO's factor-weighted
//! actor loss, and the parameters after whole updates, for every method under both profiles
//! (the MLP, and the GT-set actor for the four feed-forward methods), with masked actions, ratios on both sides of the clip, a lost UAV's
//! zero-weight rows and a shared actor.

use candle_core::Device;
use host_sim::scenario::Scenario;
use onboard::blob::Method;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use trainer::init::float_policy;
use trainer::net::{ActorVars, Critic, LstmWeights, MASKED};
use trainer::ppo::{Batch, Hyper, Learner, Loss, UpdateEngine};
use trainer::rollout::{state_dim, AgentStep, Step};
use trainer::set_net::SetActorVars;

type Buffer = Vec<(Vec<Step>, Option<Vec<f32>>)>;

const HIDDEN: usize = 32;

fn unit(rng: &mut ChaCha8Rng) -> f32 {
    (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32
}

/// A learner of `method` at paper-k20-a1000 with the learned logits made to matter (the
/// init's 0.01 gain makes them tiny) and gate logits spread, so ζ is nowhere ½ exactly.
fn learner(method: Method, hyper: Hyper, shared: bool) -> Learner {
    let s = Scenario::load("paper-k20-a1000").unwrap();
    let dims = s.dims(HIDDEN);
    let mut fp = float_policy(dims, method, s.intervals.clone(), s.num_uavs, 3).unwrap();
    for a in fp.actors.iter_mut() {
        a.w3.iter_mut().for_each(|w| *w *= 60.0);
        a.kappa = [hyper.kappa0 as f32, 2.0, 0.5];
        if method == Method::FixedGate {
            // Fixed-Gate's gate rows are zero (ζ = ½) and stay so: keep them.
            let g = dims.gate_offset() * HIDDEN;
            a.w3[g..].iter_mut().for_each(|w| *w = 0.0);
        }
    }
    let dev = Device::Cpu;
    let n = if shared { 1 } else { fp.actors.len() };
    let actors = fp.actors[..n]
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let v = ActorVars::from_float(a, dims, hyper.log_kappa, &dev).unwrap();
            if method == Method::LstmMappo {
                v.with_lstm(&LstmWeights::init(HIDDEN, 3, i as u64), &dev)
                    .unwrap()
            } else {
                v
            }
        })
        .collect();
    let critic = Critic::init(state_dim(s.num_uavs, s.num_gts), HIDDEN, 1, &dev).unwrap();
    Learner::new(actors, critic, method, hyper, &dev).unwrap()
}

/// A GT-set learner of `method` at paper-k20-a1000 (layout 3, H₁ = 12, E = 8, C = 32), its
/// head and query scaled as [`learner`] scales the MLP's head.
fn set_learner(method: Method, hyper: Hyper, shared: bool) -> Learner {
    let s = Scenario::load("paper-k20-a1000").unwrap();
    let mut dims = s.dims(HIDDEN);
    dims.layout = onboard::obs::ObsLayout::V3;
    let mut fp =
        trainer::init::float_set_policy(dims, 12, 8, method, s.intervals.clone(), s.num_uavs, 3)
            .unwrap();
    let sd = fp.set_dims().unwrap();
    let gate_rows = (sd.head_out() - 3) * HIDDEN;
    for a in &mut fp.set.as_mut().unwrap().actors {
        a.layers[4].0.iter_mut().for_each(|w| *w *= 60.0);
        a.layers[3].0.iter_mut().for_each(|w| *w *= 3.0);
        a.kappa = [hyper.kappa0 as f32, 2.0, 0.5];
        if method == Method::FixedGate {
            a.layers[4].0[gate_rows..].iter_mut().for_each(|w| *w = 0.0);
        }
    }
    let dev = Device::Cpu;
    let all = &fp.set.as_ref().unwrap().actors;
    let n = if shared { 1 } else { all.len() };
    let actors = all[..n]
        .iter()
        .map(|a| SetActorVars::from_weights(a, sd, hyper.log_kappa, &dev).unwrap())
        .collect();
    let critic = Critic::init(state_dim(s.num_uavs, s.num_gts), HIDDEN, 1, &dev).unwrap();
    Learner::new_set(actors, critic, method, hyper, &dev).unwrap()
}

/// Two environments of 150 and 143 transitions (the second's last BPTT chunk padded): uniform
/// observations, priors, states and recurrent states, a quarter of the scheduling and
/// trajectory actions masked, actions among the allowed ones; UAV 1 is lost for the last 33
/// transitions of the second environment.
fn buffer(l: &Learner, seed: u64) -> Buffer {
    let d = l.actor(0).dims();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let heads = [
        (0, d.n_sch()),
        (d.tra_offset(), onboard::N_MOVES),
        (d.int_offset(), d.n_int),
    ];
    let out = d.gate_offset();
    let recurrent = l.actors.first().is_some_and(|a| a.lstm.is_some());
    (0..2)
        .map(|e| {
            let len = if e == 0 { 150 } else { 143 };
            let steps = (0..len)
                .map(|t| Step {
                    agents: (0..d.n_uav)
                        .map(|u| {
                            let obs = (0..d.obs()).map(|_| unit(&mut rng) * 2.0 - 1.0).collect();
                            let prior = (0..out).map(|_| unit(&mut rng) * 2.0 - 1.0).collect();
                            let mut mask = vec![0.0f32; out];
                            let mut actions = [0u32; 3];
                            for (h, (off, n)) in heads.into_iter().enumerate() {
                                for k in 1..n {
                                    if h < 2 && rng.next_u32() % 4 == 0 {
                                        mask[off + k] = MASKED;
                                    }
                                }
                                let ok: Vec<usize> =
                                    (0..n).filter(|&k| mask[off + k] == 0.0).collect();
                                actions[h] = ok[rng.next_u32() as usize % ok.len()] as u32;
                            }
                            AgentStep {
                                obs,
                                prior,
                                mask,
                                actions,
                                logp: 0.0,
                                zeta: [0.5; 3],
                                state: if recurrent {
                                    (
                                        (0..HIDDEN).map(|_| unit(&mut rng) - 0.5).collect(),
                                        (0..HIDDEN).map(|_| 2.0 * unit(&mut rng) - 1.0).collect(),
                                    )
                                } else {
                                    (Vec::new(), Vec::new())
                                },
                                active: !(e == 1 && u == 1 && t >= 110),
                            }
                        })
                        .collect(),
                    state: (0..state_dim(d.n_uav, d.n_gt))
                        .map(|_| unit(&mut rng))
                        .collect(),
                    reward: unit(&mut rng) - 0.5,
                    done: t + 1 == len,
                })
                .collect();
            (steps, None)
        })
        .collect()
}

/// The batch with behaviour log-probabilities near the current ones (ratios spread over
/// about e^±0.3, so some rows are clipped on each side and most are not).
fn batch(l: &mut Learner, seed: u64) -> Batch {
    let mut envs = buffer(l, seed);
    let n_uav = l.actor(0).dims().n_uav;
    let b = l.prepare(&envs, n_uav).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 1);
    for u in 0..n_uav {
        let r = l.ratios(&b, u, b.n).unwrap();
        let mut k = 0;
        for (steps, _) in envs.iter_mut() {
            for s in steps.iter_mut() {
                s.agents[u].logp = r[k].ln() + (unit(&mut rng) - 0.5) * 0.6;
                k += 1;
            }
        }
    }
    l.prepare(&envs, n_uav).unwrap()
}

/// A fresh learner with `l`'s variables (its value normalizer reset, as `batch` needs the same
/// one for both engines).
fn learner_like(l: &Learner) -> Learner {
    if !l.set_actors.is_empty() {
        let actors = l
            .set_actors
            .iter()
            .map(|a| {
                SetActorVars::from_weights(&a.to_float().unwrap(), a.dims, a.log_kappa, &l.dev)
                    .unwrap()
            })
            .collect();
        let mut c =
            Learner::new_set(actors, critic_copy(l), method_of(l), l.hyper, &l.dev).unwrap();
        c.vnorm = l.vnorm;
        return c;
    }
    let mut c = Learner::new(
        l.actors
            .iter()
            .map(|a| {
                let v = ActorVars::from_float(&a.to_float().unwrap(), a.dims, a.log_kappa, &l.dev)
                    .unwrap();
                match a.lstm_weights().unwrap() {
                    Some(w) => v.with_lstm(&w, &l.dev).unwrap(),
                    None => v,
                }
            })
            .collect(),
        critic_copy(l),
        method_of(l),
        l.hyper,
        &l.dev,
    )
    .unwrap();
    c.vnorm = l.vnorm;
    c
}

fn critic_copy(l: &Learner) -> Critic {
    Critic {
        layers: l
            .critic
            .layers
            .iter()
            .map(|(w, b)| {
                (
                    candle_core::Var::from_tensor(&w.as_tensor().copy().unwrap()).unwrap(),
                    candle_core::Var::from_tensor(&b.as_tensor().copy().unwrap()).unwrap(),
                )
            })
            .collect(),
    }
}

fn method_of(l: &Learner) -> Method {
    if l.actors.first().is_some_and(|a| a.lstm.is_some()) {
        return Method::LstmMappo;
    }
    match (l.gates, l.train_gates, l.sequential) {
        (trainer::net::GateMode::Learned, true, _) => Method::MaHeadNet,
        (trainer::net::GateMode::Learned, false, _) => Method::FixedGate,
        (_, _, true) => Method::Happo,
        _ => Method::Mappo,
    }
}

fn norm(v: &[f32]) -> f64 {
    v.iter()
        .map(|&x| f64::from(x) * f64::from(x))
        .sum::<f64>()
        .sqrt()
}

/// ‖g_hand − g_autodiff‖ ≤ 1e-4 ‖g_autodiff‖ + 1e-7 for every parameter (f32 sums in
/// another order; the largest seen is 2e-5, on κ, whose terms cancel).
fn assert_close(what: &str, hand: &[Vec<f32>], auto: &[Vec<f32>]) {
    assert_eq!(hand.len(), auto.len(), "{what}: parameter count");
    for (i, (f, a)) in hand.iter().zip(auto).enumerate() {
        assert_eq!(f.len(), a.len(), "{what}: parameter {i} length");
        let diff: Vec<f32> = f.iter().zip(a).map(|(x, y)| x - y).collect();
        let (e, n) = (norm(&diff), norm(a));
        if std::env::var("FUSED_REPORT").is_ok() {
            eprintln!(
                "{what}: parameter {i}: relative error {:.1e}",
                e / n.max(1e-30)
            );
        }
        assert!(
            e <= 1e-4 * n + 1e-7,
            "{what}: parameter {i}: |hand − autodiff| = {e:e}, |autodiff| = {n:e}"
        );
    }
}

const METHODS: [Method; 5] = [
    Method::MaHeadNet,
    Method::FixedGate,
    Method::Mappo,
    Method::Happo,
    Method::LstmMappo,
];

type MakeLearner = fn(Method, Hyper, bool) -> Learner;

/// The MLP for every method, the GT-set actor for every method but LSTM-MAPPO.
fn cases() -> Vec<(&'static str, MakeLearner, Method)> {
    let mut v: Vec<(&'static str, MakeLearner, Method)> = METHODS
        .iter()
        .map(|&m| ("mlp", learner as MakeLearner, m))
        .collect();
    v.extend(
        METHODS[..4]
            .iter()
            .map(|&m| ("set", set_learner as MakeLearner, m)),
    );
    v
}

#[test]
fn gradients_match_autodiff_for_every_method_and_profile() {
    for (net, make, method) in cases() {
        // Each profile, and each with an entropy bonus that weighs as much as the surrogate
        // (at 0.01 and 0.05 an error in its gradient would hide under the rounding).
        let profiles = [Hyper::default_profile(), Hyper::paper()];
        // The heavy variants weigh the gate prior as much too, with the gate input detached.
        let heavy = profiles.map(|h| Hyper {
            entropy: 2.0,
            gate_prior: 0.5,
            gate_detach: true,
            ..h
        });
        for hyper in profiles.into_iter().chain(heavy) {
            for shared in [false, true] {
                let what = format!(
                    "{net} {method:?} {:?} entropy {} gate prior {} detached {} shared={shared}",
                    hyper.profile, hyper.entropy, hyper.gate_prior, hyper.gate_detach
                );
                let mut l = make(method, hyper, shared);
                let b = batch(&mut l, 11);
                let mut e = trainer::handgrad::Engine::new(&l).unwrap();
                let units: Vec<u32> = (0..b.units as u32).rev().step_by(2).collect();
                let factor: Vec<f32> = (0..b.n).map(|i| 0.5 + (i % 7) as f32 * 0.2).collect();
                let losses = [
                    ("joint", Loss::Joint { n_uav: 2 }),
                    ("value", Loss::Value),
                    (
                        "actor 1 with factor",
                        Loss::Actor {
                            u: 1,
                            factor: Some(factor),
                        },
                    ),
                    ("actor 0", Loss::Actor { u: 0, factor: None }),
                ];
                for (name, loss) in &losses {
                    let g_auto = l.autodiff_gradient(&b, loss, &units).unwrap();
                    let g_hand = e.gradient(&l, &b, loss, &units).unwrap();
                    assert!(
                        g_auto.iter().any(|g| norm(g) > 1e-3),
                        "{what} {name}: a zero gradient proves nothing"
                    );
                    assert_close(&format!("{what} {name}"), &g_hand, &g_auto);
                }
            }
        }
    }
}

/// The parameters after one whole update (every epoch and minibatch, HAPPO's critic steps,
/// agent order and factor included) agree to a small fraction of one Adam step.
#[test]
fn one_update_moves_the_parameters_as_autodiff_does() {
    for (net, make, method) in cases() {
        for hyper in [Hyper::default_profile(), Hyper::paper()] {
            let hyper = Hyper {
                batch: 100,
                epochs: 2,
                ..hyper
            };
            let mut a = make(method, hyper, false);
            let b = batch(&mut a, 5);
            let mut f = learner_like(&a);
            a.engine = UpdateEngine::Autodiff;
            f.engine = UpdateEngine::Hand;
            let before = a
                .params()
                .0
                .iter()
                .map(|p| {
                    p.as_tensor()
                        .flatten_all()
                        .unwrap()
                        .to_vec1::<f32>()
                        .unwrap()
                })
                .collect::<Vec<_>>();
            a.update(&b, 2, 9).unwrap();
            f.update(&b, 2, 9).unwrap();
            assert_eq!(a.adam.t, f.adam.t);
            let (pa, lrs) = a.params();
            let (pf, _) = f.params();
            let mut moved = 0usize;
            for (i, ((x, y), lr)) in pa.iter().zip(&pf).zip(&lrs).enumerate() {
                let x = x
                    .as_tensor()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap();
                let y = y
                    .as_tensor()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap();
                for k in 0..x.len() {
                    let step = (x[k] - before[i][k]).abs();
                    moved += usize::from(step > 0.5 * *lr as f32);
                    let d = (x[k] - y[k]).abs();
                    assert!(
                        d <= 0.02 * *lr as f32 + 1e-6 * x[k].abs(),
                        "{net} {method:?} {:?}: parameter {i}[{k}]: autodiff {} hand {} (lr {lr})",
                        hyper.profile,
                        x[k],
                        y[k]
                    );
                }
            }
            assert!(
                moved > 1000,
                "{net} {method:?}: the update moved only {moved} entries by half a step"
            );
        }
    }
}

/// Gate logits driven to ±50 saturate ζ = σ(g) (1, or 2·10⁻²² in f32): the surrogate's
/// gradient into the gate then vanishes (the gate is dead), and the gate prior c_g mean Σ g²
/// still pulls it back with 2 c_g g on each gate bias, in the hand-written update and in autodiff
/// alike.
#[test]
fn a_saturated_gate_is_pulled_back_by_the_gate_prior() {
    for sign in [1.0f32, -1.0] {
        for c in [0.0, 0.1] {
            let hyper = Hyper {
                gate_prior: c,
                ..Hyper::default_profile()
            };
            // One actor per UAV: actor 0's loss is its own rows' mean.
            let mut l = learner(Method::MaHeadNet, hyper, false);
            let a = &l.actors[0];
            a.wg.set(&a.wg.zeros_like().unwrap()).unwrap();
            let bias = candle_core::Tensor::new(&[50.0 * sign; 3], &candle_core::Device::Cpu);
            a.bg.set(&bias.unwrap()).unwrap();
            let b = batch(&mut l, 3);
            // One minibatch's worth of rows (as the other tests: half the batch).
            let units: Vec<u32> = (0..b.units as u32).step_by(2).collect();
            let at = l
                .params()
                .0
                .iter()
                .position(|p| p.as_tensor().id() == l.actors[0].bg.as_tensor().id())
                .expect("the gate biases are trained");
            let loss = Loss::Actor { u: 0, factor: None };
            let mut e = trainer::handgrad::Engine::new(&l).unwrap();
            let hand = e.gradient(&l, &b, &loss, &units).unwrap();
            let auto = l.autodiff_gradient(&b, &loss, &units).unwrap();
            let want = 2.0 * c as f32 * 50.0 * sign;
            for g in [&hand[at], &auto[at]] {
                for (k, &gk) in g.iter().enumerate() {
                    assert!(
                        (gk - want).abs() <= 1e-4 * want.abs().max(1.0),
                        "c_g {c}, g = {}: ∂L/∂b_g[{k}] = {gk}, want {want}",
                        50.0 * sign
                    );
                }
            }
        }
    }
}

/// With the gate input detached, the gate weights' and the policy heads' gradients are those of
/// the attached network, and the trunk's (first two layers) change: the gate's loss no longer
/// reaches them. Both engines agree on both.
#[test]
fn a_detached_gate_leaves_the_trunk_to_the_policy_heads() {
    let grads = |detach: bool| {
        let hyper = Hyper {
            gate_prior: 0.5,
            gate_detach: detach,
            ..Hyper::default_profile()
        };
        let mut l = learner(Method::MaHeadNet, hyper, false);
        let b = batch(&mut l, 7);
        let units: Vec<u32> = (0..b.units as u32).step_by(2).collect();
        let loss = Loss::Actor { u: 0, factor: None };
        let mut e = trainer::handgrad::Engine::new(&l).unwrap();
        let hand = e.gradient(&l, &b, &loss, &units).unwrap();
        let auto = l.autodiff_gradient(&b, &loss, &units).unwrap();
        assert_close(&format!("detached {detach}"), &hand, &auto);
        hand
    };
    let (attached, detached) = (grads(false), grads(true));
    // Actor 0's parameters in Learner::params order: w1 b1 w2 b2 wh bh, then wg bg κ.
    for (i, (a, d)) in attached.iter().zip(&detached).enumerate().take(9) {
        let diff = a
            .iter()
            .zip(d)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        if i < 4 {
            assert!(
                diff > 1e-6,
                "parameter {i}: the trunk's gradient must change"
            );
        } else {
            assert_eq!(a, d, "parameter {i}: heads, gates and κ see the same h2");
        }
    }
}
