//! Float versus int8: the same observations through both paths of one policy.

use host_sim::model::FloatPolicy;
use host_sim::policy::by_name;
use host_sim::run::nullable;
use host_sim::run::run_episodes_observed;
use host_sim::scenario::Scenario;
use onboard::blob::QModel;
use onboard::decide::{decide, Selection};
use onboard::LocalView;
use serde::{Deserialize, Serialize};

/// Agreement of the two paths over a set of views.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Agreement {
    /// Decisions compared.
    pub decisions: u64,
    /// Share of equal greedy choices per head (sch, tra, int).
    #[serde(deserialize_with = "nullable::triple")]
    pub argmax_agreement: [f64; 3],
    /// Largest |fused logit difference| over allowed actions, per head.
    #[serde(deserialize_with = "nullable::triple")]
    pub max_abs_logit_error: [f64; 3],
    /// Mean |fused logit difference| over allowed actions, per head.
    #[serde(deserialize_with = "nullable::triple")]
    pub mean_abs_logit_error: [f64; 3],
}

/// Views every UAV saw over `episodes` rollouts of `slots` slots of `policy` (a CLI policy
/// name), seeded from `seed`.
pub fn rollout_views(
    scenario: &Scenario,
    policy: &str,
    episodes: u64,
    slots: usize,
    seed: u64,
) -> crate::error::Result<Vec<LocalView>> {
    let mut s = scenario.clone();
    s.slots = slots.clamp(1, s.slots);
    let mut pol = by_name(policy)?;
    let mut out = Vec::new();
    run_episodes_observed(&s, pol.as_mut(), episodes, seed, None, &mut |env| {
        out.extend(env.views().iter().cloned())
    })?;
    Ok(out)
}

/// Compares the f32 and int8 paths of a policy on `views` (greedy, fused logits).
pub fn agreement(
    fp: &FloatPolicy,
    q: &QModel<impl AsRef<[u8]>>,
    params: &onboard::Params,
    views: &[LocalView],
) -> Agreement {
    let mut a = Agreement::default();
    let mut same = [0u64; 3];
    let mut sum_err = [0.0f64; 3];
    let mut n_err = [0u64; 3];
    for v in views {
        let u = usize::from(v.id);
        let f = decide::<_, rand_chacha::ChaCha8Rng>(&fp.actor(u), v, params, Selection::Greedy);
        let i = decide::<_, rand_chacha::ChaCha8Rng>(&q.actor(u), v, params, Selection::Greedy);
        let (Ok(f), Ok(i)) = (f, i) else { continue };
        a.decisions += 1;
        same[0] += u64::from(f.decision.gt == i.decision.gt);
        same[1] += u64::from(f.decision.mv == i.decision.mv);
        same[2] += u64::from(f.decision.interval == i.decision.interval);
        let heads = [
            (f.fused.sch(), i.fused.sch(), Some(f.masks.sch())),
            (f.fused.tra(), i.fused.tra(), Some(&f.masks.tra()[..])),
            (f.fused.int(), i.fused.int(), None),
        ];
        for (h, (fl, il, mask)) in heads.into_iter().enumerate() {
            for (k, (x, y)) in fl.iter().zip(il).enumerate() {
                if mask.is_some_and(|m| !m[k]) {
                    continue;
                }
                let e = f64::from((x - y).abs());
                a.max_abs_logit_error[h] = a.max_abs_logit_error[h].max(e);
                sum_err[h] += e;
                n_err[h] += 1;
            }
        }
    }
    for h in 0..3 {
        a.argmax_agreement[h] = same[h] as f64 / a.decisions.max(1) as f64;
        a.mean_abs_logit_error[h] = sum_err[h] / n_err[h].max(1) as f64;
    }
    a
}
