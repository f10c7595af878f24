//! One slot of a flight controller's decision loop, as `docs/integration.md` walks through it.
//!
//! `no_std` and allocation-free like `onboard` itself: the host example
//! (`cargo run -p onboard --example flight_controller`) and the test firmware (`firmware/`,
//! built for Cortex-M4F in CI) compile this same file, so the guide cannot drift from code that
//! builds.

use onboard::blob::QModel;
use onboard::decide::{decide, decide_rule_only, DecideError, GREEDY};
use onboard::monitor::{Control, Monitor};
use onboard::params::MonitorParams;
use onboard::view::{GtStatus, Neighbor};
use onboard::{Decision, LocalView, Params, ParamsError};

/// What the vehicle's own estimator says at slot start.
pub struct OwnState {
    /// This UAV's id in the swarm (the same ids the radio link uses).
    pub id: u8,
    /// Position in the mission area's local frame (x east, y north from the area's corner), m.
    pub x_m: f32,
    /// See `x_m`.
    pub y_m: f32,
    /// Remaining battery energy, J.
    pub energy_j: f32,
}

/// A neighbour's last report over the UAV-to-UAV link.
pub struct Report {
    /// Its UAV id.
    pub id: u8,
    /// Its own position estimate when it reported, m.
    pub x_m: f32,
    /// See `x_m`.
    pub y_m: f32,
    /// Slots since that report arrived (0: this slot).
    pub age_slots: u16,
}

/// Why a slot could not be decided by the network (the UAV then flies the safe action).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotError {
    /// More neighbours or GTs than the runtime's capacities (`onboard::config`).
    ViewTooLarge,
    /// The view does not fit the model (GT count, interval set).
    Decide(DecideError),
}

/// The mission's constants: the paper's Table I ([`Params::paper`]) in an `area_m` area, with
/// the shipped liveness monitor on. A real mission sets each field of [`Params`] from its
/// configuration (struct update syntax keeps the paper's value for the rest); check them
/// once, before the first slot.
pub fn mission_params(area_m: f32) -> Result<Params, ParamsError> {
    let p = Params {
        area_m,
        monitor: MonitorParams::SHIPPED,
        ..Params::paper()
    };
    p.check()?;
    Ok(p)
}

/// Refills `view` (kept between slots: a `LocalView` is about 2.7 KiB) from the vehicle's
/// state, the neighbour reports it holds (ascending by id) and the GT statuses of the uplink.
pub fn fill_view(
    view: &mut LocalView,
    own: &OwnState,
    reports: &[Report],
    gts: &[GtStatus],
) -> Result<(), SlotError> {
    view.id = own.id;
    view.x = own.x_m;
    view.y = own.y_m;
    view.energy_j = own.energy_j;
    view.neighbors.clear();
    for r in reports {
        let n = Neighbor {
            id: r.id,
            x: r.x_m,
            y: r.y_m,
            age_slots: r.age_slots,
        };
        view.neighbors
            .push(n)
            .map_err(|_| SlotError::ViewTooLarge)?;
    }
    view.gts.clear();
    for g in gts {
        view.gts.push(*g).map_err(|_| SlotError::ViewTooLarge)?;
    }
    Ok(())
}

/// Decides one slot: the network unless the liveness monitor hands this UAV to the rule
/// prior (after a stall, or from the very slot a partner is seen lost), then tells the monitor
/// what was flown. On an error the caller flies the safe action
/// (hover, no GT, the longest interval) and reports the fault.
pub fn decide_slot(
    model: &QModel<&[u8]>,
    view: &LocalView,
    params: &Params,
    monitor: &mut Monitor,
) -> Result<Decision, SlotError> {
    let decision = match monitor.control_for(view, params) {
        Control::Policy => {
            let actor = model.actor(usize::from(view.id));
            decide(&actor, view, params, GREEDY)
                .map_err(SlotError::Decide)?
                .decision
        }
        Control::RulePrior => decide_rule_only(view, params).0,
    };
    // The GT this UAV serves: the decided one here, where nothing can take it away; a swarm
    // whose link layer gives a contested GT to another UAV passes the GT actually served.
    monitor.update(view, params, decision.gt);
    Ok(decision)
}
