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
