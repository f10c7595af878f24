//! The learning defects of the paper profile, and what the default profile does about them:
//! a fresh MA-HEAD-Net follows its rule prior (greedy and sampled), value normalization copes
//! with returns of any scale, GAE matches a hand computation, and the time limit is a
//! truncation.

use host_sim::scenario::Scenario;
use onboard::blob::Method;
use onboard::decide::{decide, decide_rule_only, Selection, GREEDY};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use std::path::PathBuf;
use trainer::envs::EnvSlot;
use trainer::ppo::{gae, Hyper, Profile, ValueNorm};
use trainer::rollout::Snapshot;
use trainer::train::{initial_policy, TrainConfig};

fn config(scenario: &str, hyper: Hyper) -> TrainConfig {
    TrainConfig {
        scenario: Scenario::builtin(scenario).unwrap(),
        method: Method::MaHeadNet,
        episodes: 1,
        seed: 1,
        out: PathBuf::from("unused"),
        resume: false,
        envs: 2,
        threads: 1,
        hidden: 128,
        obs_layout: trainer::train::ObsLayout::V1,
        hyper,
        progress: false,
        eval_episodes: 1,
        stop_after_rounds: None,
    }
}

/// Whether the rule has a clear preference on a head: one allowed action's prior (on the unit
/// scale, κ = 1) exceeds every other allowed one's by at least `margin`. Without one, Rule-Only's
/// choice is its lowest-index tie-break (e.g. when the assigned target is outside coverage, or
/// the UAV has no target) or a near-tie (two directions almost equally aligned with the target)
/// that the learned logits' init noise may decide.
fn strict(prior: &[f32], mask: Option<&[bool]>, margin: f32) -> bool {
    let mut vals: Vec<f32> = prior
        .iter()
        .enumerate()
        .filter(|(i, _)| mask.is_none_or(|m| m[*i]))
        .map(|(_, &v)| v)
        .collect();
    vals.sort_by(|a, b| b.total_cmp(a));
    vals.len() == 1 || (vals.len() > 1 && vals[0] > vals[1] + margin)
}

/// Agreement of a fresh policy with Rule-Only, per head, over the views where the rule has a
/// clear preference (`margin`): (greedy share, sampled share, share of views that count).
fn agreement_with_rule(
    cfg: &TrainConfig,
    views: &[onboard::LocalView],
    margin: f32,
) -> [[f64; 3]; 3] {
    let p = initial_policy(cfg).unwrap();
    let params = cfg.scenario.onboard_params();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut greedy, mut sampled, mut n) = ([0u32; 3], [0u32; 3], [0u32; 3]);
    for (i, v) in views.iter().enumerate() {
        let actor = p.actor(i % cfg.scenario.num_uavs);
        let (rule, pri, masks) = decide_rule_only(v, &params);
        let g = decide(&actor, v, &params, GREEDY).unwrap().decision;
        let s = decide(&actor, v, &params, Selection::Sample(&mut rng))
            .unwrap()
            .decision;
        let heads = [
            (
                g.gt,
                s.gt,
                rule.gt,
                strict(pri.sch(), Some(masks.sch()), margin),
            ),
            (
                g.mv,
                s.mv,
                rule.mv,
                strict(pri.tra(), Some(&masks.tra()[..]), margin),
            ),
            (
                g.interval,
                s.interval,
                rule.interval,
                strict(pri.int(), None, margin),
            ),
        ];
        for (h, (a, b, r, is_strict)) in heads.into_iter().enumerate() {
            if is_strict {
                n[h] += 1;
                greedy[h] += u32::from(a == r);
                sampled[h] += u32::from(b == r);
            }
        }
    }
    let share = |c: [u32; 3]| [0, 1, 2].map(|h| f64::from(c[h]) / f64::from(n[h].max(1)));
    [
        share(greedy),
        share(sampled),
        n.map(|k| f64::from(k) / views.len() as f64),
    ]
}

#[test]
fn a_fresh_policy_follows_its_prior() {
    let s = Scenario::builtin("paper-k40-a1000").unwrap();
    // 2 episodes × 600 slots × 2 UAVs = 2400 observations, flown by the prior itself (UAV 0
    // and UAV 1 alternate, as the actors that fly them).
    let views = trainer::compare::rollout_views(&s, "rule-only", 2, 600, 11).unwrap();
    let default = config("paper-k40-a1000", Hyper::default());
    let paper = config("paper-k40-a1000", Hyper::paper());
    let [greedy, sampled, strict] = agreement_with_rule(&default, &views, 0.05);
    let [greedy_any, _, strict_any] = agreement_with_rule(&default, &views, 0.0);
    let [greedy_paper, sampled_paper, _] = agreement_with_rule(&paper, &views, 0.05);
    eprintln!(
        "{} views; clear preference (margin 0.05) on {strict:.3?}: default greedy {greedy:.4?} \
         sampled {sampled:.3?}, paper greedy {greedy_paper:.4?} sampled {sampled_paper:.3?}; \
         any strict preference on {strict_any:.3?}: default greedy {greedy_any:.4?}",
        views.len()
    );
    assert!(views.len() >= 2000);
    for h in 0..3 {
        assert!(
            strict[h] > 0.3,
            "head {h}: the rule is clear on {}",
            strict[h]
        );
        // Wherever the rule prefers one action, a fresh policy's greedy choice is that action…
        assert!(
            greedy[h] >= 0.99,
            "head {h}: greedy agreement {}",
            greedy[h]
        );
        assert!(
            greedy_any[h] >= 0.97,
            "head {h}: greedy agreement {}",
            greedy_any[h]
        );
    }
    // …and with κ₀ = 8 the sampled policy PPO learns from takes it most of the time, far more
    // often than with the paper profile's κ₀ = 1.
    assert!(sampled[0] >= 0.90, "scheduling sampled {}", sampled[0]);
    assert!(sampled[1] >= 0.40, "trajectory sampled {}", sampled[1]);
    assert!(sampled[2] >= 0.20, "interval sampled {}", sampled[2]);
    for h in 0..3 {
        assert!(sampled[h] > sampled_paper[h] + 0.05, "head {h}");
    }
}

#[test]
fn value_normalization_is_scale_free() {
    for scale in [1e3, 1e6] {
        let mut vn = ValueNorm::default();
        // Returns around −scale with a spread of scale/10, in batches as the updates see them.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut all = Vec::new();
        for _ in 0..50 {
            let batch: Vec<f64> = (0..512)
                .map(|_| {
                    let u = rand_core::RngCore::next_u32(&mut rng) as f64 / f64::from(u32::MAX);
                    -scale + (u - 0.5) * scale / 10.0 * 12f64.sqrt()
                })
                .collect();
            vn.update(&batch);
            all.extend(batch);
        }
        let z: Vec<f64> = all.iter().map(|&x| vn.normalize(x)).collect();
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let var = z.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / z.len() as f64;
        assert!(mean.abs() < 0.05, "scale {scale}: normalized mean {mean}");
        assert!(
            (var.sqrt() - 1.0).abs() < 0.05,
            "scale {scale}: normalized std {}",
            var.sqrt()
        );
        for &x in &all[..10] {
            let back = vn.denormalize(vn.normalize(x));
            assert!((back - x).abs() <= 1e-9 * scale, "round trip {x} → {back}");
        }
    }
}

#[test]
fn gae_by_hand() {
    // γ = 0.5, λ = 0.5, three steps, values 1, 2, 3, bootstrap 4.
    let (r, v) = ([1.0, 0.0, 2.0], [1.0, 2.0, 3.0]);
    // Not terminal: δ = (1 + 1 − 1, 0 + 1.5 − 2, 2 + 2 − 3) = (1, −0.5, 1);
    // Â_2 = 1, Â_1 = −0.5 + 0.25·1 = −0.25, Â_0 = 1 + 0.25·(−0.25) = 0.9375.
    let a = gae(&r, &v, 4.0, &[false; 3], 0.5, 0.5);
    assert_eq!(a, vec![0.9375, -0.25, 1.0]);
    // Terminal last step: δ_2 = 2 − 3 = −1, Â_1 = −0.5 − 0.25 = −0.75, Â_0 = 1 − 0.1875.
    let a = gae(&r, &v, 4.0, &[false, false, true], 0.5, 0.5);
    assert_eq!(a, vec![0.8125, -0.75, -1.0]);
    // A terminal step in the middle cuts the recursion: Â_0 = δ_0 = 1 − 1 = 0.
    let a = gae(&r, &v, 4.0, &[true, false, false], 0.5, 0.5);
    assert_eq!(a[0], 0.0);
}

#[test]
fn the_time_limit_is_a_truncation_in_the_default_profile() {
    let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
    s.set("T=30").unwrap();
    let p = initial_policy(&TrainConfig {
        scenario: s.clone(),
        hidden: 16,
        ..config("paper-k20-a1000", Hyper::default())
    })
    .unwrap();
    let snap = Snapshot::mlp(p);
    for (hyper, bootstrapped) in [(Hyper::default(), true), (Hyper::paper(), false)] {
        let mut slot = EnvSlot::new(&s, 1, 0, &hyper).unwrap();
        let (steps, boot, fin) = slot.collect(&trainer::fast::Acting::new(&snap), 100, 1);
        assert_eq!(steps.len(), 30);
        assert!(fin.is_some(), "the episode ended");
        assert!(steps[..29].iter().all(|x| !x.done));
        assert_eq!(steps[29].done, !bootstrapped, "{:?}", hyper.profile);
        assert_eq!(boot.is_some(), bootstrapped, "{:?}", hyper.profile);
    }
}

#[test]
fn profiles_and_overrides() {
    assert_eq!(Hyper::of(Profile::Paper), Hyper::paper());
    assert_eq!(Hyper::default().profile, Profile::Default);
    let h = Hyper::with_override(&Hyper::default(), "entropy=0").unwrap();
    assert_eq!(h.entropy, 0.0);
    let h = Hyper::with_override(&h, "critic_max_grad_norm=null").unwrap();
    assert_eq!(h.critic_max_grad_norm, None);
    let h = Hyper::with_override(&h, "entropy_on=fused").unwrap();
    assert_eq!(h.entropy_on, trainer::ppo::EntropyOn::Fused);
    assert!(Hyper::with_override(&h, "entropi=0")
        .unwrap_err()
        .to_string()
        .contains("unknown key"));
    assert!(Hyper::with_override(&h, "profile=paper").is_err());
    assert!(Hyper::with_override(&h, "epochs=-1").is_err());
    assert!(Hyper::with_override(&h, "entropy").is_err());
}
