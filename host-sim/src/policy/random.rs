//! `random`: uniform over the unmasked actions of each head, the interval uniform over 𝓛^int.

use super::{Decision, Policy, SlotContext};
use crate::rng::{below, Rng};

/// Uniform over the allowed actions of each head.
#[derive(Debug, Clone, Copy, Default)]
pub struct RandomPolicy;

/// Index of the `r`-th `true` entry of `mask`, with `r` uniform over the `true` entries.
pub(crate) fn uniform_allowed(mask: &[bool], rng: &mut Rng) -> Option<usize> {
    let n = mask.iter().filter(|&&m| m).count() as u32;
    if n == 0 {
        return None;
    }
    let r = below(rng, n) as usize;
    mask.iter()
        .enumerate()
        .filter(|(_, &m)| m)
        .nth(r)
        .map(|(i, _)| i)
}

impl Policy for RandomPolicy {
    fn name(&self) -> &str {
        "random"
    }

    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]) {
        for (u, d) in out.iter_mut().enumerate() {
            let m = &ctx.masks[u];
            d.gt = uniform_allowed(m.sch(), rng).unwrap_or(m.no_gt());
            d.mv = uniform_allowed(m.tra(), rng).unwrap_or(0);
            d.interval = below(rng, ctx.params.intervals.len() as u32) as usize;
        }
    }
}

/// `adversarial`, for testing the collision-free mask: every UAV takes the allowed move other
/// than hover that ends nearest to some neighbour's reported position (ties: the lower move
/// index; hover only when nothing else is allowed, since staying is often nearest), and
/// schedules and picks its interval as `random` does. Not a baseline (not in `compare`'s
/// default list): a policy that tries to collide.
#[derive(Debug, Clone, Copy, Default)]
pub struct Adversarial;

impl Policy for Adversarial {
    fn name(&self) -> &str {
        "adversarial"
    }

    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]) {
        for (u, d) in out.iter_mut().enumerate() {
            let (m, v) = (&ctx.masks[u], &ctx.views[u]);
            d.gt = uniform_allowed(m.sch(), rng).unwrap_or(m.no_gt());
            d.interval = below(rng, ctx.params.intervals.len() as u32) as usize;
            let p = ctx.params;
            let nearest = |a: usize| {
                let (x, y) = onboard::moves::next_position(v.x, v.y, a, p.v_max_mps, p.tau_s);
                v.neighbors
                    .iter()
                    .map(|n| (x - n.x).hypot(y - n.y))
                    .fold(f32::INFINITY, f32::min)
            };
            d.mv = (0..m.tra().len())
                .filter(|&a| m.tra()[a] && a != onboard::moves::HOVER)
                .min_by(|&a, &b| nearest(a).total_cmp(&nearest(b)))
                .unwrap_or(onboard::moves::HOVER);
        }
    }
}
