//! Runtime assurance for liveness, the Simplex pattern: the learned policy (unverified, high
//! performance) flies; the rule prior (`decide::decide_rule_only`, simple and trusted) takes
//! over when a monitor sees the UAV stalled; control returns to the policy after a fixed time.
//! Safety never depends on it: the masks hold for both controllers.
//!
//! A UAV is **stalled** when, for [`MonitorParams::stall_slots`](crate::params::MonitorParams::stall_slots) (N) slots in a row, it stayed
//! within [`MonitorParams::still_m`](crate::params::MonitorParams::still_m) of where the window began and scheduled no stale GT (one
//! whose LP AoI is above [`MonitorParams::stale_aoi_s`](crate::params::MonitorParams::stale_aoi_s) with an LP waiting, so that serving it
//! would cut its age) while some GT is stale. A GT aged only because it generated nothing
//! (the off periods of bursty traffic) is not stale: nobody can refresh it (safety v2: the
//! criterion without the waiting LP handed a good MA-HEAD-Net policy at ρ_λ = 8 over 104
//! times in 20 episodes). Moving on,
//! or serving a stale GT, is progress. This is the trap of a policy whose heads disagree (the
//! trajectory follows the prior toward one GT, the schedule another) or whose observation
//! stopped changing (every AoI at the clip): the same action for hundreds of slots while GTs
//! age; and the parking of a heuristic that keeps serving the fresh GTs around it while the
//! far ones age. The rule prior then decides for [`MonitorParams::handover_slots`](crate::params::MonitorParams::handover_slots) (M) slots,
//! then the policy again, from a new window.
//!
//! A UAV has also **lost a partner** when a neighbour it heard this mission is gone from its
//! view (with an unlimited neighbour radius, where only a lost UAV leaves the view) or its
//! report is older than [`MonitorParams::report_age_slots`](crate::params::MonitorParams::report_age_slots). A learned policy was trained for
//! its swarm with every partner reporting (losses in a tenth of its training episodes at most),
//! so flying on without one is outside what it was trained for; while a partner is missing the
//! rule prior decides, when [`MonitorParams::lost_partner`](crate::params::MonitorParams::lost_partner) asks for it, for learned policies
//! only: a heuristic is built for any swarm, and its monitor is built
//! [`Monitor::without_partner_fallback`]. A partner that reports again gives control back.
//!
//! The caller keeps one [`Monitor`] per UAV (a few words, no allocation), asks
//! [`Monitor::control_for`] which controller decides the slot, and reports the slot's decision
//! with [`Monitor::update`].

use crate::params::Params;
use crate::view::LocalView;

/// Which controller decides a slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Control {
    /// The policy (the network, or whatever the caller flies).
    Policy,
    /// The rule prior (`decide::decide_rule_only`), after a stall or while a partner is lost.
    RulePrior,
}

/// One UAV's monitor state.
#[derive(Debug, Clone, PartialEq)]
pub struct Monitor {
    /// Where the current window began (NaN before the first slot).
    anchor: (f32, f32),
    /// Slots in the current window without progress.
    still: u16,
    /// Slots the rule prior still decides.
    handover_left: u16,
    /// Stalls seen since [`Monitor::new`].
    stalls: u32,
    /// The most neighbours the view held at once since [`Monitor::new`].
    heard: u8,
    /// Whether a partner is lost now.
    alone: bool,
    /// Partner losses seen since [`Monitor::new`] (each loss once, until it reports again).
    losses: u32,
    /// Whether a lost partner may hand control to the rule prior (with
    /// [`MonitorParams::lost_partner`](crate::params::MonitorParams::lost_partner)); off for a controller built for any swarm.
    partner_fallback: bool,
}

impl Default for Monitor {
    fn default() -> Self {
        Monitor::new()
    }
}

impl Monitor {
    /// A monitor of a UAV flying with `partners` other UAVs (the swarm it was configured
    /// for): one missing from the first slot on is lost too.
    pub const fn expecting(partners: u8) -> Self {
        let mut m = Monitor::new();
        m.heard = partners;
        m
    }

    /// A monitor before the first slot, expecting no partner (a partner counts once heard).
    pub const fn new() -> Self {
        Monitor {
            anchor: (f32::NAN, f32::NAN),
            still: 0,
            handover_left: 0,
            stalls: 0,
            heard: 0,
            alone: false,
            losses: 0,
            partner_fallback: true,
        }
    }

    /// This monitor without the lost-partner fallback, whatever [`MonitorParams::lost_partner`](crate::params::MonitorParams::lost_partner)
    /// says: for a controller that is built for any swarm (a heuristic), where flying on
    /// without a partner is within what it was designed for. Stalls are watched as before.
    #[must_use]
    pub const fn without_partner_fallback(mut self) -> Self {
        self.partner_fallback = false;
        self
    }

    /// Whether the lost-partner fallback applies: asked for by `p` and not switched off by
    /// [`Monitor::without_partner_fallback`].
    #[inline]
    fn watches_partners(&self, p: &Params) -> bool {
        p.monitor.lost_partner && self.partner_fallback
    }

    /// Who decides the next slot.
    #[inline]
    pub fn control(&self) -> Control {
        if self.handover_left > 0 || self.alone {
            Control::RulePrior
        } else {
            Control::Policy
        }
    }

    /// Who decides this slot, given its view: [`Monitor::control`], after checking the view's
    /// partners (a partner lost in this very view hands this slot over already).
    pub fn control_for(&mut self, view: &LocalView, p: &Params) -> Control {
        if p.monitor.enabled && self.watches_partners(p) {
            self.watch_partners(view, p);
        }
        self.control()
    }

    /// How many stalls the monitor has handed to the rule prior.
    #[inline]
    pub fn stalls(&self) -> u32 {
        self.stalls
    }

    /// How many times a partner was lost (counted once per loss).
    #[inline]
    pub fn partner_losses(&self) -> u32 {
        self.losses
    }

    /// Takes the slot's view (at slot start) and the GT served in it (`served_gt`: the GT the
    /// UAV actually serves, after the masks and the swarm's conflict rule, not the one a
    /// policy asked for; K or any index past the view's GTs for "no GT"); returns who
    /// decides the next slot. With the monitor off, always [`Control::Policy`].
    pub fn update(&mut self, view: &LocalView, p: &Params, served_gt: usize) -> Control {
        let m = &p.monitor;
        if !m.enabled {
            return Control::Policy;
        }
        if self.watches_partners(p) {
            self.watch_partners(view, p);
        }
        if self.handover_left > 0 {
            self.handover_left -= 1;
            if self.handover_left == 0 {
                self.restart(view);
            }
            return self.control();
        }
        // Stale and refreshable: an aged GT with an LP waiting (serving it would cut its age).
        // A GT that is old only because it generated nothing (bursty traffic's off periods)
        // no UAV can refresh, and a policy hovering next to it makes no mistake.
        let stale = |g: &crate::view::GtStatus| g.aoi_lp_s > m.stale_aoi_s && g.q_lp > 0;
        let (dx, dy) = (view.x - self.anchor.0, view.y - self.anchor.1);
        // NaN (no window yet, or a corrupt position) counts as progress: a new window.
        let moved = !(dx * dx + dy * dy <= m.still_m * m.still_m);
        let serves_stale = view.gts.get(served_gt).is_some_and(stale);
        // A slot with no stale GT is no stall either: the window counts only slots in a row
        // where a GT could be refreshed and the UAV neither moves nor serves one. So a UAV
        // parked while its partners leave no GT stale at least once every N slots is not
        // handed over: the swarm as a whole keeps up.
        let any_stale = view.gts.iter().any(stale);
        if moved || serves_stale || !any_stale {
            self.restart(view);
            return self.control();
        }
        self.still = self.still.saturating_add(1);
        if self.still >= m.stall_slots && m.handover_slots > 0 {
            self.handover_left = m.handover_slots;
            self.stalls = self.stalls.saturating_add(1);
        }
        self.control()
    }

    /// Whether a partner is lost: one heard before is gone from an unlimited-radius view, or a
    /// report has aged past the threshold.
    fn watch_partners(&mut self, view: &LocalView, p: &Params) {
        let n = view.neighbors.len() as u8;
        self.heard = self.heard.max(n);
        let gone = p.neighbor_radius_m == f32::INFINITY && n < self.heard;
        let old = view
            .neighbors
            .iter()
            .any(|nb| nb.age_slots >= p.monitor.report_age_slots);
        let alone = gone || old;
        if alone && !self.alone {
            self.losses = self.losses.saturating_add(1);
        }
        self.alone = alone;
    }

    fn restart(&mut self, view: &LocalView) {
        self.anchor = (view.x, view.y);
        self.still = 0;
    }
}
