//! The GT-set actor in training (issue 42): its PPO ratio starts at 1 (the candle forward on
//! the gradient side computes what `onboard::setnet::F32SetActor` computed in the rollout, up
//! to f32 summation order), every method with priors or without trains it, a run resumes bit
//! for bit, and the export is a GT-set `policy.safetensors` and a format-4 `policy.q8`.

use candle_core::Device;
use host_sim::model::FloatPolicy;
mod common;
use common::{outputs, small_config};
use onboard::blob::Method;
use trainer::hyper::NetKind;
use trainer::ppo::Learner;
use trainer::train::{train, ObsLayout, TrainConfig};

fn config(method: Method, out: &str) -> TrainConfig {
    let mut c = small_config(method, "set-train", out);
    c.scenario.set("layout=random").unwrap();
    c.obs_layout = ObsLayout::V3;
    c.hyper.net = NetKind::Set;
    (c.hyper.set_h1, c.hyper.set_embed) = (12, 8);
    c
}

#[test]
fn set_ratio_starts_at_one() {
    use trainer::envs::EnvSlot;
    use trainer::net::Critic;
    use trainer::rollout::{state_dim, Snapshot};
    use trainer::set_net::SetActorVars;

    for method in [
        Method::MaHeadNet,
        Method::FixedGate,
        Method::Mappo,
        Method::Happo,
    ] {
        let c = config(method, "ratio");
        let s = &c.scenario;
        let mut dims = s.dims(32);
        dims.layout = ObsLayout::V3;
        let mut fp = trainer::init::float_set_policy(
            dims,
            c.hyper.set_h1,
            c.hyper.set_embed,
            method,
            s.intervals.clone(),
            2,
            5,
        )
        .unwrap();
        let sd = fp.set_dims().unwrap();
        // Learned logits as large as the priors (the 0.01-gain head makes them tiny), and a
        // query that makes the GT logits differ.
        for a in &mut fp.set.as_mut().unwrap().actors {
            a.layers[4].0.iter_mut().for_each(|w| *w *= 100.0);
            a.layers[3].0.iter_mut().for_each(|w| *w *= 3.0);
            a.kappa = [c.hyper.kappa0 as f32; 3];
        }
        let dev = Device::Cpu;
        let actors: Vec<SetActorVars> = fp
            .set
            .as_ref()
            .unwrap()
            .actors
            .iter()
            .map(|a| SetActorVars::from_weights(a, sd, c.hyper.log_kappa, &dev).unwrap())
            .collect();
        let critic = Critic::init(state_dim(2, s.num_gts), 32, 1, &dev).unwrap();
        let mut l = Learner::new_set(actors, critic, method, c.hyper, &dev).unwrap();
        let mut slot = EnvSlot::new(s, 1, 0, &c.hyper).unwrap();
        let snap = Snapshot::mlp(fp.clone());
        let (steps, boot, _) = slot.collect(&trainer::fast::Acting::new(&snap), 95, 1);
        // The rollout decided with the set actor: some GT logits are in the record.
        assert!(steps.iter().any(|st| st.agents[0].actions[0] < 8));
        let b = l.prepare(&[(steps, boot)], 2).unwrap();
        for u in 0..2 {
            let r = l.ratios(&b, u, 95).unwrap();
            assert_eq!(r.len(), 95);
            let worst = r.iter().map(|x| (x - 1.0).abs()).fold(0.0f32, f32::max);
            assert!(
                worst < 1e-5,
                "{method:?} agent {u}: max |ratio − 1| = {worst}"
            );
        }
        // One update moves every trained parameter: the critic's, and each of the actor's in
        // at least one actor (an agent whose every step had one allowed GT gives its query no
        // gradient).
        let before: Vec<Vec<f32>> = l
            .params()
            .0
            .iter()
            .map(|v| v.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
            .collect();
        l.update(&b, 2, 7).unwrap();
        let moved: Vec<bool> = l
            .params()
            .0
            .iter()
            .zip(&before)
            .map(|(v, old)| {
                let new: Vec<f32> = v.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
                &new != old
            })
            .collect();
        let per_actor = (moved.len() - l.critic.params().len()) / 2;
        for j in 0..per_actor {
            assert!(
                moved[j] || moved[per_actor + j],
                "{method:?}: actor parameter {j} did not move"
            );
        }
        assert!(
            moved[2 * per_actor..].iter().all(|&m| m),
            "{method:?}: critic"
        );
    }
}

#[test]
fn set_runs_resume_exactly_and_export_the_set_network() {
    let whole = config(Method::MaHeadNet, "whole");
    let man = train(&whole).unwrap();
    assert_eq!(man.hyper.net, NetKind::Set);
    // The int8 form is blob format 4, evaluated beside the f32 one.
    let blob = std::fs::read(whole.out.join("policy.q8")).unwrap();
    let q = onboard::blob::QModel::new(&blob).unwrap();
    assert!(matches!(q.net(), onboard::blob::NetLayout::Set(..)));
    assert_eq!(&blob[4..6], &4u16.to_le_bytes());
    assert!(man.eval_int8.is_some() && man.agreement.is_some());
    let fp = FloatPolicy::from_safetensors(
        &std::fs::read(whole.out.join("policy.safetensors")).unwrap(),
    )
    .unwrap();
    let sd = fp.set_dims().expect("a GT-set policy");
    assert_eq!((sd.h1, sd.embed, sd.base.n_gt), (12, 8, 8));
    assert_eq!(fp.kappas(), man.kappa);
    // Interrupted after the first round, then resumed: the same bytes.
    let part = TrainConfig {
        stop_after_rounds: Some(1),
        ..config(Method::MaHeadNet, "part")
    };
    assert!(train(&part).is_err());
    train(&TrainConfig {
        resume: true,
        stop_after_rounds: None,
        ..part.clone()
    })
    .unwrap();
    assert_eq!(outputs(&whole), outputs(&part), "resume changed the result");
    // The other methods train it too.
    for m in [Method::FixedGate, Method::Mappo, Method::Happo] {
        let c = TrainConfig {
            episodes: 2,
            ..config(m, m.name())
        };
        assert_eq!(train(&c).unwrap().method, m.name());
    }
    // The set network reads layout 3 only and has no recurrent cell.
    let wrong_layout = TrainConfig {
        obs_layout: ObsLayout::V1,
        ..config(Method::MaHeadNet, "v1")
    };
    assert!(train(&wrong_layout)
        .unwrap_err()
        .to_string()
        .contains("layout 3"));
    let lstm = config(Method::LstmMappo, "lstm");
    assert!(train(&lstm).unwrap_err().to_string().contains("recurrent"));
}
