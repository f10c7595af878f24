//! Any policy under the onboard liveness monitor (`onboard::monitor`), as the shipped runtime
//! flies it: the policy decides every slot (so its own randomness is drawn as without the
//! monitor), and where a UAV's monitor has handed control to the rule prior, Rule-Only's
//! decision (`onboard::decide::rule_only_with_masks`) replaces the policy's for that UAV.

use super::{Decision, DecisionDetails, Policy, PolicyError, SlotContext};
use crate::rng::Rng;
use crate::scenario::Scenario;
use onboard::decide::rule_only_with_masks;
use onboard::monitor::{Control, Monitor};

/// The partners of a UAV in a swarm of `n_uav`.
fn partners(n_uav: usize) -> u8 {
    u8::try_from(n_uav.saturating_sub(1)).unwrap_or(u8::MAX)
}

/// A fresh monitor for one UAV of a swarm of `n_uav` flying `inner`: with the lost-partner
/// fallback for a learned policy only (`onboard::monitor`; a heuristic is built for any swarm).
fn fresh(inner: &dyn Policy, n_uav: usize) -> Monitor {
    let m = Monitor::expecting(partners(n_uav));
    if inner.learned() {
        m
    } else {
        m.without_partner_fallback()
    }
}

/// `inner` under one [`Monitor`] per UAV.
pub struct Monitored<'a> {
    inner: &'a mut dyn Policy,
    monitors: Vec<Monitor>,
    /// Whether the rule prior decided each UAV's last slot.
    fallback: Vec<bool>,
}

impl<'a> Monitored<'a> {
    /// `inner` under fresh monitors for `n_uav` UAVs.
    pub fn new(inner: &'a mut dyn Policy, n_uav: usize) -> Self {
        let monitors = vec![fresh(inner, n_uav); n_uav];
        Monitored {
            inner,
            monitors,
            fallback: vec![false; n_uav],
        }
    }

    /// Stalls handed to the rule prior this episode, summed over the UAVs.
    pub fn stalls(&self) -> u32 {
        self.monitors.iter().map(Monitor::stalls).sum()
    }
}

impl Policy for Monitored<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]) {
        self.inner.act(ctx, rng, out);
        let params = ctx.params;
        for (u, d) in out.iter_mut().enumerate() {
            let (Some(m), Some(view), Some(masks)) =
                (self.monitors.get_mut(u), ctx.views.get(u), ctx.masks.get(u))
            else {
                continue;
            };
            if !ctx.active.get(u).copied().unwrap_or(false) {
                continue;
            }
            let by_rule = m.control_for(view, params) == Control::RulePrior;
            if by_rule {
                *d = rule_only_with_masks(view, ctx.params, masks).0;
            }
            if let Some(f) = self.fallback.get_mut(u) {
                *f = by_rule;
            }
        }
    }

    /// The monitor sees the GT each UAV serves after the masks and the conflicts: a policy that
    /// keeps asking for a stale GT it never gets (masked, or kept by a UAV with a better link)
    /// makes no progress.
    fn served(&mut self, ctx: &SlotContext<'_>, served: &[Decision]) {
        for (u, d) in served.iter().enumerate() {
            let (Some(m), Some(view)) = (self.monitors.get_mut(u), ctx.views.get(u)) else {
                continue;
            };
            if ctx.active.get(u).copied().unwrap_or(false) {
                m.update(view, ctx.params, d.gt);
            }
        }
        self.inner.served(ctx, served);
    }

    fn begin_episode(&mut self) {
        let m = fresh(self.inner, self.monitors.len());
        self.monitors.iter_mut().for_each(|x| *x = m.clone());
        self.fallback.iter_mut().for_each(|f| *f = false);
        self.inner.begin_episode();
    }

    fn record_details(&mut self, on: bool) {
        self.inner.record_details(on);
    }

    fn details(&self, u: usize) -> Option<&DecisionDetails> {
        self.inner.details(u)
    }

    fn learned(&self) -> bool {
        self.inner.learned()
    }

    fn check_scenario(&self, scenario: &Scenario) -> Result<(), PolicyError> {
        self.inner.check_scenario(scenario)
    }

    fn rule_prior_decided(&self, u: usize) -> Option<bool> {
        self.fallback.get(u).copied()
    }

    fn take_failure(&mut self) -> Option<PolicyError> {
        self.inner.take_failure()
    }

    fn monitor_stalls(&self) -> Option<u32> {
        Some(self.stalls())
    }
}
