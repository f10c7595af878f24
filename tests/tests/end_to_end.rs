//! End to end: a short training run, export, quantization, golden vectors, and decisions in
//! host-sim through the int8 path (issue #4).

use host_sim::model::FloatPolicy;
use host_sim::policy::{Policy, Q8Policy};
use host_sim::run::run_episodes;
use host_sim::scenario::Scenario;
use onboard::blob::{Method, QModel, QTrace};
use onboard::obs::observe;
use trainer::compare::rollout_views;
use trainer::golden::forward;
use trainer::ppo::Hyper;
use trainer::quantize::quantize_policy;
use trainer::train::{train, TrainConfig};

#[test]
fn train_export_quantize_and_fly() {
    let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
    s.set("K=10").unwrap();
    s.set("T=150").unwrap();
    let out = std::env::temp_dir().join(format!("e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let cfg = TrainConfig {
        scenario: s.clone(),
        method: Method::MaHeadNet,
        episodes: 4,
        seed: 11,
        out: out.clone(),
        resume: false,
        envs: 2,
        threads: 2,
        hidden: 48,
        obs_layout: trainer::train::ObsLayout::V1,
        hyper: Hyper {
            buffer: 128,
            batch: 64,
            ..Hyper::default()
        },
        progress: false,
        eval_episodes: 2,
        stop_after_rounds: None,
    };
    let manifest = train(&cfg).unwrap();
    let agreement = manifest
        .agreement
        .expect("a feed-forward policy has an int8 twin");
    assert!(
        agreement.argmax_agreement.iter().all(|&a| a > 0.9),
        "{agreement:?}"
    );
    for f in [
        "metrics.csv",
        "policy.safetensors",
        "policy.q8",
        "manifest.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // The exported policy reloads, and quantizing it again gives the shipped blob byte for byte.
    let fp = FloatPolicy::from_safetensors(&std::fs::read(out.join("policy.safetensors")).unwrap())
        .unwrap();
    let blob = std::fs::read(out.join("policy.q8")).unwrap();
    let q = quantize_policy(&fp, &s, 4, 250, cfg.seed ^ 0xCA11).unwrap();
    assert_eq!(q.to_blob(), blob);
    // Golden model = onboard int8 path on the trained model.
    let m = QModel::new(&blob).unwrap();
    let p = s.onboard_params();
    for v in rollout_views(&s, "wi-lyap", 1, 100, 2).unwrap() {
        let u = usize::from(v.id);
        let mut o = vec![0.0f32; onboard::MAX_OBS];
        let n = observe(&v, &p, q.dims.layout, 2, &mut o);
        let g = forward(&q.actors[u], &q.dims, &o[..n]);
        let mut t = QTrace::default();
        let mut logits = [0.0f32; onboard::MAX_OUT];
        m.actor(u).forward_traced(&o[..n], &mut t, &mut logits);
        assert_eq!(&t.acc3[..q.dims.out()], &g.acc3[..]);
    }
    // The int8 model flies in host-sim without breaking a mask.
    let mut pol = Q8Policy::new("model".into(), blob).unwrap();
    let eps = run_episodes(&s, &mut pol, 2, 99, None).unwrap();
    assert!(eps.iter().all(|e| e.mask_violations == 0 && e.slots == 150));
    assert_eq!(pol.name(), "model");
}
