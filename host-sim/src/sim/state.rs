//! The simulator's state between slots: GTs with their buffers and AoI bookkeeping, UAVs,
//! and the per-slot scratch of arrivals and mini-slot service.

use crate::traffic::{GtType, Mmpp, PerSlot};
use std::collections::VecDeque;

/// How far a position may leave the area through rounding (f32 mask, f64 motion), as a share
/// of d_area: 2⁻²⁰ (0.95 mm at 1000 m). The simulator clamps such residue; anything larger is
/// a boundary violation. The mask's own rounding stays below 2⁻²² d_area; the clamp moves a
/// UAV by at most ε/8 (ε = 2⁻¹⁷ d_area, `onboard::mask::rounding_allowance_m`), which ε's
/// spare covers, so the collision guarantee survives it.
pub(super) const BOUNDARY_TOLERANCE_SHARE: f64 = 1.0 / 1_048_576.0;

#[derive(Debug, Clone)]
pub(super) struct Lp {
    pub(super) g: f64,
    pub(super) bits: f64,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Sp {
    pub(super) g: f64,
    pub(super) bits: f64,
}

/// One GT: fixed position and type, MMPP state, buffers and AoI bookkeeping.
#[derive(Debug, Clone)]
pub(super) struct Gt {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) kind: GtType,
    pub(super) mmpp: Mmpp,
    /// `mmpp.per_slot(τ)`: the switch probabilities and Poisson limits, computed once.
    pub(super) per_slot: PerSlot,
    pub(super) high: bool,
    pub(super) lp: VecDeque<Lp>,
    /// B^sent: decoded bits of the head LP so far.
    pub(super) lp_sent_bits: f64,
    pub(super) sp: Option<Sp>,
    /// Generation time of the last delivered LP / SP (g* = 0 at start).
    pub(super) g_lp: f64,
    pub(super) g_sp: f64,
    pub(super) lp_tracked: bool,
    pub(super) sp_tracked: bool,
}

/// One UAV: its true position (physics), energy, and the fault state.
#[derive(Debug, Clone, Copy)]
pub(super) struct Uav {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) energy_j: f64,
    /// Left the network (silent: no reports, decisions, service, motion or energy use; its
    /// hull holds its position until it lands, [`Uav::landed`]).
    pub(super) lost: bool,
    /// The slot at whose start it was lost (0 while it flies).
    pub(super) lost_at: usize,
    /// The last report it sent with exact views (true position and slot; with degraded
    /// views the receivers' reports are `Env::reports`).
    pub(super) sent: Report,
    /// This slot's GNSS error (x, y), m: the UAV believes and reports true + error.
    pub(super) gnss_err: (f64, f64),
}

impl Uav {
    /// Whether a lost UAV has landed by slot `t` (left the airspace): `timeout` slots after
    /// it was lost, `timeout` + 1 after its last report (sent at the start of slot
    /// `lost_at` − 1): the first slot that report is older than the timeout, when its
    /// neighbours drop it from their views.
    pub(super) fn landed(&self, t: usize, timeout: usize) -> bool {
        self.lost && t >= self.lost_at + timeout
    }
}

/// The last report UAV u received from UAV j: j's believed position and the slot it arrived
/// in (0: the pre-flight positions every UAV starts with).
#[derive(Debug, Clone, Copy)]
pub(super) struct Report {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) slot: usize,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Arrival {
    pub(super) minislot: u32,
    pub(super) gt: u32,
    pub(super) lp: bool,
    pub(super) bits: f64,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Flight {
    pub(super) gt: usize,
    pub(super) end: usize,
    pub(super) sp: Sp,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Segment {
    pub(super) end: usize,
    pub(super) bits: f64,
}

/// Per-UAV mini-slot service state within one slot.
#[derive(Debug, Clone, Default)]
pub(super) struct Service {
    pub(super) sched: Option<usize>,
    pub(super) interval: usize,
    pub(super) next_cp: usize,
    pub(super) flight: Option<Flight>,
    pub(super) seg: Option<Segment>,
    pub(super) lp_bits: f64,
    pub(super) sp_served: Vec<usize>,
}
