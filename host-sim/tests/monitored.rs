//! The liveness monitor over a policy, in the simulator: it judges progress by what each UAV
//! executes (after the masks and the GT conflicts), not by what the policy asked for.

use host_sim::policy::{Decision, Monitored, Policy, SlotContext};
use host_sim::rng::Rng;
use host_sim::sim::Env;
use onboard::moves::HOVER;

/// Hovers and asks, every slot, for the stalest GT its scheduling mask forbids (out of its
/// coverage): a request that is never served.
struct AsksForTheUnreachable;

impl Policy for AsksForTheUnreachable {
    fn name(&self) -> &str {
        "asks-for-the-unreachable"
    }
    fn act(&mut self, ctx: &SlotContext<'_>, _rng: &mut Rng, out: &mut [Decision]) {
        for (u, d) in out.iter_mut().enumerate() {
            let (view, masks) = (&ctx.views[u], &ctx.masks[u]);
            let gt = (0..view.gts.len())
                .filter(|&k| !masks.sch()[k])
                .max_by(|&a, &b| view.gts[a].aoi_lp_s.total_cmp(&view.gts[b].aoi_lp_s))
                .unwrap_or(view.gts.len());
            *d = Decision {
                gt,
                mv: HOVER,
                interval: 0,
            };
        }
    }
}

#[test]
fn a_policy_that_asks_for_a_stale_gt_it_never_gets_is_handed_over() {
    let s = host_sim::cli::load("paper-k20-a1000", &["T=400", "monitor.enabled=true"]).unwrap();
    let mut inner = AsksForTheUnreachable;
    let mut policy = Monitored::new(&mut inner, s.num_uavs);
    policy.begin_episode();
    let mut env = Env::new(&s, 5).unwrap();
    let mut masked = 0u32;
    while !env.done() {
        let r = env.step(&mut policy, false);
        masked += r.mask_violations;
    }
    // Every request was masked (replaced by "no GT"): the UAVs hover and serve nothing while
    // GTs age past 150 s with LPs waiting, a stall N = 50 slots later.
    assert!(masked > 0);
    assert!(
        policy.stalls() > 0,
        "asking is not serving: the monitor must see the stall"
    );
}
