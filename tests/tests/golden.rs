//! Bit-exact: the onboard int8 path equals the std integer golden model, on rollout and random
//! observations, for several random models (issue #3).

use cross_crate_tests::{model_in, scenario, XorShift};
use onboard::blob::{Method, QModel, QTrace};
use onboard::obs::{observe, ObsLayout};
use trainer::compare::rollout_views;
use trainer::golden::forward;

fn check_model(
    s: &host_sim::scenario::Scenario,
    method: Method,
    hidden: usize,
    shared: bool,
    seed: u64,
) -> usize {
    check_model_in(s, method, hidden, shared, seed, ObsLayout::V1)
}

fn check_model_in(
    s: &host_sim::scenario::Scenario,
    method: Method,
    hidden: usize,
    shared: bool,
    seed: u64,
    layout: ObsLayout,
) -> usize {
    let (_, q, blob) = model_in(s, method, hidden, shared, seed, layout);
    let m = QModel::new(&blob).expect("the written blob validates");
    assert_eq!(m.header().obs_layout, layout.version());
    let dims = q.dims;
    assert_eq!(m.header().dims(), dims);
    let params = s.onboard_params();
    // Rollout observations.
    let mut inputs: Vec<(usize, Vec<f32>)> = Vec::new();
    for v in rollout_views(s, "wi-lyap", 1, 300, seed).unwrap() {
        let mut o = vec![0.0f32; onboard::MAX_OBS];
        let n = observe(&v, &params, dims.layout, dims.n_uav, &mut o);
        o.truncate(n);
        inputs.push((usize::from(v.id), o));
    }
    // Random observations, including values the observation never produces (NaN, ±∞, huge).
    let mut rng = XorShift(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    for i in 0..1500 {
        let o: Vec<f32> = (0..dims.obs())
            .map(|_| {
                if i % 3 == 0 {
                    rng.wild(-2.0, 12.0)
                } else {
                    rng.range(-1.0, 10.0)
                }
            })
            .collect();
        inputs.push((i % s.num_uavs, o));
    }
    for (u, o) in &inputs {
        let actor_index = if q.actors.len() == 1 { 0 } else { *u };
        let g = forward(&q.actors[actor_index], &dims, o);
        let mut t = QTrace::default();
        let mut logits = [0.0f32; onboard::MAX_OUT];
        m.actor(*u).forward_traced(o, &mut t, &mut logits);
        assert_eq!(&t.x[..dims.obs()], &g.x[..], "quantized input");
        assert_eq!(&t.h1[..dims.hidden], &g.h1[..], "hidden 1");
        assert_eq!(&t.h2[..dims.hidden], &g.h2[..], "hidden 2");
        assert_eq!(&t.acc3[..dims.out()], &g.acc3[..], "head accumulators");
        let bits: Vec<u32> = logits[..dims.out()].iter().map(|x| x.to_bits()).collect();
        let want: Vec<u32> = g.logits.iter().map(|x| x.to_bits()).collect();
        assert_eq!(bits, want, "dequantized logits");
    }
    inputs.len()
}

#[test]
fn int8_path_is_bit_exact_with_the_golden_model() {
    let mut total = 0;
    total += check_model(
        &scenario("paper-k20-a1000", &[]),
        Method::MaHeadNet,
        64,
        false,
        1,
    );
    total += check_model(
        &scenario("paper-k40-a1500", &[]),
        Method::MaHeadNet,
        128,
        true,
        2,
    );
    total += check_model(
        &scenario("paper-k20-a500", &["U=3", "K=7"]),
        Method::Mappo,
        32,
        false,
        3,
    );
    total += check_model(
        &scenario("paper-k20-a2000", &["W=2e6"]),
        Method::FixedGate,
        48,
        false,
        4,
    );
    assert!(total > 7000, "{total} comparisons");
}

/// Layout 2 (neighbour presence and report age) on views with a lost UAV and stale reports.
#[test]
fn int8_path_is_bit_exact_with_the_golden_model_on_layout_2() {
    let s = scenario(
        "paper-k20-a1000",
        &[
            "U=3",
            "K=8",
            "T=300",
            "faults.loss_uav=2",
            "faults.loss_slot=100",
            "p_report=0.5",
        ],
    );
    // The rollout check_model_in compares on has both kinds of degraded view.
    let views = rollout_views(&s, "wi-lyap", 1, 300, 5).unwrap();
    assert!(
        views.iter().any(|v| v.neighbors.len() < 2),
        "no lost neighbour"
    );
    assert!(views
        .iter()
        .flat_map(|v| &v.neighbors)
        .any(|nb| nb.age_slots > 0));
    let n = check_model_in(&s, Method::MaHeadNet, 32, false, 5, ObsLayout::V2);
    assert!(n > 2000, "{n} comparisons");
}
