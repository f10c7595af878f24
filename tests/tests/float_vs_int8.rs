//! Float versus int8 on rollout observations: stated tolerances (issue #3). Measured values
//! are printed (`cargo test -p cross-crate-tests --test float_vs_int8 -- --nocapture`).

use cross_crate_tests::{model, scenario};
use onboard::blob::{Method, QModel};
use trainer::compare::{agreement, rollout_views};

#[test]
fn int8_follows_f32_within_tolerance() {
    for (name, hidden, seed) in [("paper-k20-a1000", 128, 5), ("paper-k40-a1000", 128, 6)] {
        let s = scenario(name, &[]);
        let (fp, _, blob) = model(&s, Method::MaHeadNet, hidden, false, seed);
        let q = QModel::new(&blob).unwrap();
        let views = rollout_views(&s, "wi-lyap", 3, 1000, 100 + seed).unwrap();
        let a = agreement(&fp, &q, &s.onboard_params(), &views);
        println!("{name}: {}", serde_json::to_string(&a).unwrap());
        assert!(a.decisions >= 6000);
        for h in 0..3 {
            // Tolerances: ≥ 97 % equal greedy choices per head, fused-logit error ≤ 0.05 on
            // average and ≤ 0.5 at worst (logits here span ~±3).
            assert!(
                a.argmax_agreement[h] >= 0.97,
                "head {h}: {}",
                a.argmax_agreement[h]
            );
            assert!(
                a.mean_abs_logit_error[h] <= 0.05,
                "head {h}: {}",
                a.mean_abs_logit_error[h]
            );
            assert!(
                a.max_abs_logit_error[h] <= 0.5,
                "head {h}: {}",
                a.max_abs_logit_error[h]
            );
        }
    }
}
