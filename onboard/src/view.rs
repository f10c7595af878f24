//! What one UAV knows at the start of a slot: its local view (𝒪_u before normalization).
//!
//! Raw values in SI units (metres, joules, seconds). The view is filled by the caller
//! (simulator or firmware); its capacities are checked by `heapless` at fill time, so a
//! scenario larger than [`crate::config`] allows is an error there, not a panic later.

use crate::config::{MAX_GT, MAX_UAV};
use heapless::Vec;

/// A neighbour UAV j ∈ 𝒩_u as seen by UAV u: the position j last reported (its own GNSS
/// estimate) and how old that report is. A neighbour that left the network is not in the view.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Neighbor {
    /// The neighbour's UAV id (orders the joint assignment).
    pub id: u8,
    /// Position x, m.
    pub x: f32,
    /// Position y, m.
    pub y: f32,
    /// Slots since this report was received (0: this slot). A report that did not arrive
    /// leaves the last one in place, one slot older; the masks widen the neighbour's safety
    /// margin by the distance it may have flown since (`mask::neighbor_margin_m`).
    pub age_slots: u16,
}

/// Status of one GT k as known to the UAV.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct GtStatus {
    /// Position x_k, m.
    pub x: f32,
    /// Position y_k, m.
    pub y: f32,
    /// LP AoI Δ^LP_k, s (0 where the GT generates no LP).
    pub aoi_lp_s: f32,
    /// SP AoI Δ^SP_k, s (0 where the GT generates no SP).
    pub aoi_sp_s: f32,
    /// LPs waiting in the GT's FIFO, Q^LP_k.
    pub q_lp: u16,
    /// SPs waiting in the GT's latest-packet buffer, Q^SP_k ∈ {0, 1}.
    pub q_sp: u16,
}

/// The local view of UAV `id`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LocalView {
    /// This UAV's id.
    pub id: u8,
    /// Own position x_u, m.
    pub x: f32,
    /// Own position y_u, m.
    pub y: f32,
    /// Own remaining energy E_u, J.
    pub energy_j: f32,
    /// Neighbours 𝒩_u, ascending by id.
    pub neighbors: Vec<Neighbor, { MAX_UAV - 1 }>,
    /// Every GT of the scenario, by GT index.
    pub gts: Vec<GtStatus, MAX_GT>,
}

impl LocalView {
    /// An empty view of UAV `id` at (`x`, `y`) with energy `energy_j`.
    pub const fn new(id: u8, x: f32, y: f32, energy_j: f32) -> Self {
        LocalView {
            id,
            x,
            y,
            energy_j,
            neighbors: Vec::new(),
            gts: Vec::new(),
        }
    }

    /// Number of GTs K.
    #[inline]
    pub fn num_gts(&self) -> usize {
        self.gts.len()
    }
}
