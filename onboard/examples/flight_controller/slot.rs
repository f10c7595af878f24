//! One slot of a flight controller's decision loop, as `docs/integration.md` walks through it.
//!
//! `no_std` and allocation-free like `onboard` itself: the host example
//! (`cargo run -p onboard --example flight_controller`) and the test firmware (`firmware/`,
//! built for Cortex-M4F in CI) compile this same file, so the guide cannot drift from code that
//! builds.

use onboard::blob::QModel;
use onboard::channel::{db_to_linear, Channel};
use onboard::decide::{decide, decide_rule_only, DecideError, GREEDY};
use onboard::monitor::{Control, Monitor, MonitorParams};
use onboard::view::{GtStatus, Neighbor};
use onboard::{CollisionRule, Decision, LocalView, Params, ParamsError};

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

/// The mission's constants: the paper's Table I in a 1000 m area. A real mission fills these
/// from its configuration; check them once, before the first slot.
pub fn mission_params(area_m: f32) -> Result<Params, ParamsError> {
    let mut intervals = heapless::Vec::new();
    for l in [1u16, 2, 5, 10, 20, 50, 100, 200] {
        intervals.push(l).map_err(|_| ParamsError::BadIntervals)?;
    }
    let p = Params {
        area_m,
        v_max_mps: 20.0,
        tau_s: 1.0,
        d_safe_m: 20.0,
        neighbor_radius_m: f32::INFINITY,
        channel: Channel::paper(),
        gamma_th: db_to_linear(5.0f32),
        aoi_th_lp_s: 10.0,
        aoi_th_sp_s: 1.0,
        e_init_j: 200e3,
        q_max_lp: 10,
        q_max_sp: 20,
        intervals,
        minislots: 200,
        gnss_sigma_m: 0.0,
        collision: CollisionRule::Reachable,
        monitor: MonitorParams::SHIPPED,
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
    monitor.update(view, params, &decision);
    Ok(decision)
}
