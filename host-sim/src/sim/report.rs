//! What a slot and an episode report: per-UAV and per-GT records for traces and tests, the
//! slot's reward and P1 term, and the episode totals.

use crate::policy::Decision;
use onboard::mask::Masks;

/// What happened to one UAV in a slot (for traces and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct UavSlot {
    /// Position at slot start, m.
    pub x: f64,
    /// Position at slot start, m.
    pub y: f64,
    /// Energy after the slot, J.
    pub energy_j: f64,
    /// Executed trajectory action.
    pub mv: usize,
    /// Flight speed, m/s.
    pub speed: f64,
    /// Scheduled GT after conflict resolution.
    pub gt: Option<usize>,
    /// Checkpoint interval, mini-slots.
    pub interval: u16,
    /// Realized SINR of the scheduled link, dB.
    pub sinr_db: Option<f64>,
    /// Bits of LP segments decoded in the slot.
    pub lp_bits: f64,
    /// GTs whose SP this UAV delivered in the slot.
    pub sp_served: Vec<usize>,
    /// The policy's decision as written (before masking and conflict resolution).
    pub decided: Decision,
    /// The masks the decision was checked against.
    pub masks: Masks,
    /// Where the UAV believed it was at slot start (true + GNSS error), m.
    pub believed: (f64, f64),
    /// Whether the UAV has left the network (it no longer decides, serves or moves).
    pub lost: bool,
}

/// State of one GT at slot end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtSlot {
    /// LP AoI, s (`None` where untracked).
    pub aoi_lp: Option<f64>,
    /// SP AoI, s (`None` where untracked).
    pub aoi_sp: Option<f64>,
    /// LP queue length.
    pub q_lp: usize,
    /// SP buffer occupancy (0 or 1).
    pub q_sp: usize,
    /// MMPP state is high.
    pub high: bool,
}

/// The outcome of one slot.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotReport {
    /// Slot t, counted from 1.
    pub t: usize,
    /// Reward r_t.
    pub reward: f64,
    /// Objective term of P1 at slot end: Σ_k (Δ^LP_k/Δ^LP_th + Δ^SP_k/Δ^SP_th).
    pub objective: f64,
    /// LPs / SPs delivered in the slot.
    pub delivered: [u32; 2],
    /// LPs / SPs generated in the slot.
    pub generated: [u32; 2],
    /// Ordered UAV pairs closer than d_safe after the move (the paper's I^coll).
    pub collision_pairs: u32,
    /// Whether a UAV ended outside the area (I^b).
    pub boundary: bool,
    /// Whether the energy penalty I^e applies.
    pub energy_violation: bool,
    /// Decisions that the masks did not allow (replaced by the safe action).
    pub mask_violations: u32,
    /// UAVs in the air whose own bound failed at slot start (GNSS error past k σ on an axis).
    pub own_bound_misses: u32,
    /// Whether the episode is over.
    pub done: bool,
    /// Per-UAV details (filled when details were requested).
    pub uavs: Vec<UavSlot>,
    /// Per-GT state at slot end (filled when details were requested).
    pub gts: Vec<GtSlot>,
    /// The faults of the slot's start.
    pub faults: super::FaultEvents,
}

/// Totals of one episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodeTotals {
    /// Slots simulated.
    pub slots: usize,
    /// Σ r_t.
    pub ret: f64,
    /// Σ over slots of the P1 term.
    pub objective_sum: f64,
    /// Σ over slots and LP-tracked GTs of Δ^LP, and the count of terms.
    pub aoi_lp_sum: f64,
    /// Number of LP AoI terms.
    pub aoi_lp_n: u64,
    /// Σ over slots and SP-tracked GTs of Δ^SP.
    pub aoi_sp_sum: f64,
    /// Number of SP AoI terms.
    pub aoi_sp_n: u64,
    /// Delivered LPs and SPs.
    pub delivered: [u64; 2],
    /// Generated LPs and SPs.
    pub generated: [u64; 2],
    /// Σ over slots of unordered UAV pairs closer than d_safe.
    pub collisions: u64,
    /// Slots with a boundary violation.
    pub boundary: u64,
    /// Whether the episode ended on energy before T.
    pub energy_violation: bool,
    /// Decisions the masks did not allow.
    pub mask_violations: u64,
    /// Collisions (unordered pairs, slots) of pairs that started the slot d_safe apart with
    /// both bounds and both own bounds held (`Env::bounds`, `Env::own_bounds`): the
    /// collision-free mask's guarantee says 0.
    pub collisions_within_bounds: u64,
    /// Unordered pairs and slots in the air with a bound that failed (a GNSS error beyond
    /// its margin, a neighbour dropped after the loss timeout).
    pub bound_misses: u64,
    /// UAVs and slots in the air whose own bound failed (a GNSS error past k σ on an axis).
    pub own_bound_misses: u64,
}
