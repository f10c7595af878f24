//! The onboard runtime flown in the simulator through the int8 and f32 paths, as firmware would.

use cross_crate_tests::{model, scenario};
use host_sim::policy::{by_name, F32Policy, Policy, Q8Policy};
use host_sim::run::run_episodes;
use host_sim::sim::Env;
use onboard::blob::Method;

#[test]
fn models_fly_without_breaking_masks() {
    let s = scenario("paper-k20-a1500", &["T=300"]);
    let (fp, _, blob) = model(&s, Method::MaHeadNet, 64, false, 21);
    let mut policies: Vec<Box<dyn Policy>> = vec![
        Box::new(Q8Policy::new("model".into(), blob).unwrap()),
        Box::new(F32Policy::new("model-f32".into(), fp)),
        by_name("rule-only").unwrap(),
    ];
    for p in policies.iter_mut() {
        let mut env = Env::new(&s, 4).unwrap();
        while !env.done() {
            let r = env.step(p.as_mut(), true);
            assert_eq!(r.mask_violations, 0, "{}", p.name());
            for u in &r.uavs {
                assert!(u.masks.tra()[u.mv]);
            }
        }
        assert_eq!(env.t(), 300);
    }
}

#[test]
fn a_model_that_does_not_fit_the_scenario_is_refused() {
    let s = scenario("paper-k20-a1000", &["T=10"]);
    let (_, _, blob) = model(&s, Method::Mappo, 16, true, 2);
    let other = scenario("paper-k40-a1000", &["T=10"]);
    let mut p = Q8Policy::new("model".into(), blob).unwrap();
    let e = run_episodes(&other, &mut p, 1, 1, None).unwrap_err();
    assert!(e.to_string().contains("K = 20"), "{e}");
}

#[test]
fn trace_decisions_carry_the_onboard_internals() {
    use host_sim::trace::TraceWriter;
    use std::io::Write;
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    let s = scenario("paper-k20-a1000", &["T=20"]);
    let (_, _, blob) = model(&s, Method::MaHeadNet, 32, false, 8);
    for (mut p, network) in [
        (
            Box::new(Q8Policy::new("model".into(), blob).unwrap()) as Box<dyn Policy>,
            true,
        ),
        (by_name("rule-only").unwrap(), false),
    ] {
        let buf = Shared::default();
        let mut w = TraceWriter::new(Box::new(buf.clone()), &s)
            .unwrap()
            .with_decisions(true);
        run_episodes(&s, p.as_mut(), 1, 3, Some(&mut w)).unwrap();
        w.flush().unwrap();
        let text = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
        let slot: serde_json::Value = serde_json::from_str(text.lines().nth(1).unwrap()).unwrap();
        let d = &slot["uavs"][0]["decision"];
        assert_eq!(
            d["obs"].as_array().unwrap().len(),
            onboard::obs::obs_dim(2, 20)
        );
        assert_eq!(d["masks"]["sch"].as_array().unwrap().len(), 21);
        assert_eq!(d["masks"]["tra"].as_array().unwrap().len(), 9);
        for head in ["sch", "tra", "int"] {
            assert!(
                d["priors"][head].is_array()
                    && d["fused"][head].is_array()
                    && d["chosen"][head].is_u64()
            );
        }
        assert_eq!(d["learned"].is_null(), !network, "{}", p.name());
        assert_eq!(d["gates"].is_null(), !network);
        // The chosen actions are the executed ones (masks allowed them, no conflict at t = 1
        // changes the move) and the chosen GT is allowed by the recorded mask.
        let chosen_gt = d["chosen"]["sch"].as_u64().unwrap() as usize;
        assert_eq!(d["masks"]["sch"][chosen_gt], true);
        assert_eq!(slot["uavs"][0]["move"], d["chosen"]["tra"]);
    }
}
