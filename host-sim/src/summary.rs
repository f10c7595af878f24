//! The figures of one episode (SPEC §7 metrics) from the simulator's totals, and the JSON
//! readers for what this workspace writes. Used by the runner and by the trace writer.

use crate::sim::EpisodeTotals;
use serde::{Deserialize, Serialize};

/// Reading back the JSON this workspace writes: serde_json writes a non-finite `f64` (a PSR
/// with nothing generated, an interval of one episode) as `null`; these read `null` as NaN, and
/// anything but a number or `null` is an error naming the field.
pub mod nullable {
    use serde::{Deserialize, Deserializer};

    /// An `f64`.
    pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }

    /// A (mean, half-width) pair.
    pub fn pair<'de, D: Deserializer<'de>>(d: D) -> Result<(f64, f64), D::Error> {
        let (a, b) = <(Option<f64>, Option<f64>)>::deserialize(d)?;
        Ok((a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)))
    }

    /// Three `f64`s (one per head).
    pub fn triple<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        let v = <[Option<f64>; 3]>::deserialize(d)?;
        Ok(v.map(|x| x.unwrap_or(f64::NAN)))
    }
}

/// The figures of one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeSummary {
    /// Episode index within the run, from 0.
    pub episode: u64,
    /// Seed of the episode's traffic, decoding and policy streams.
    pub seed: u64,
    /// Slots simulated.
    pub slots: usize,
    /// Σ r_t.
    #[serde(rename = "return")]
    #[serde(deserialize_with = "nullable::f64")]
    pub ret: f64,
    /// Mean LP AoI over slots and LP-generating GTs, s.
    #[serde(deserialize_with = "nullable::f64")]
    pub aoi_lp: f64,
    /// Mean SP AoI over slots and SP-generating GTs, s.
    #[serde(deserialize_with = "nullable::f64")]
    pub aoi_sp: f64,
    /// Objective P1 (mean over slots of Σ_k normalized AoI).
    #[serde(deserialize_with = "nullable::f64")]
    pub objective: f64,
    /// LP packet success ratio (delivered / generated).
    #[serde(deserialize_with = "nullable::f64")]
    pub psr_lp: f64,
    /// SP packet success ratio.
    #[serde(deserialize_with = "nullable::f64")]
    pub psr_sp: f64,
    /// Σ over slots of UAV pairs closer than d_safe.
    pub collisions: u64,
    /// Slots with a UAV outside the area.
    pub boundary: u64,
    /// Whether a UAV ran below E_min before T.
    pub energy_violation: bool,
    /// Decisions the masks did not allow (replaced by the safe action).
    pub mask_violations: u64,
    /// Stalls the liveness monitor handed to the rule prior (0 with the monitor off).
    #[serde(default)]
    pub monitor_stalls: u64,
    /// Collisions of pairs that started their slot d_safe apart with every bound held (the
    /// collision-free mask's guarantee: 0). Left out of the file while 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub collisions_within_bounds: u64,
    /// Pair-slots with a bound that failed (a GNSS error past its margin, a neighbour dropped
    /// after the loss timeout); left out of the file while 0 (always without faults).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub bound_misses: u64,
    /// UAV-slots whose own position error passed its margin k σ on an axis; left out of the
    /// file while 0 (always without GNSS error).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub own_bound_misses: u64,
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

impl EpisodeSummary {
    /// Summarizes the totals of one episode.
    pub fn from_totals(episode: u64, seed: u64, t: &EpisodeTotals) -> Self {
        EpisodeSummary {
            episode,
            seed,
            slots: t.slots,
            ret: t.ret,
            aoi_lp: if t.aoi_lp_n == 0 {
                0.0
            } else {
                t.aoi_lp_sum / t.aoi_lp_n as f64
            },
            aoi_sp: if t.aoi_sp_n == 0 {
                0.0
            } else {
                t.aoi_sp_sum / t.aoi_sp_n as f64
            },
            objective: t.objective_sum / t.slots.max(1) as f64,
            psr_lp: ratio(t.delivered[0], t.generated[0]),
            psr_sp: ratio(t.delivered[1], t.generated[1]),
            collisions: t.collisions,
            boundary: t.boundary,
            energy_violation: t.energy_violation,
            mask_violations: t.mask_violations,
            monitor_stalls: 0,
            collisions_within_bounds: t.collisions_within_bounds,
            bound_misses: t.bound_misses,
            own_bound_misses: t.own_bound_misses,
        }
    }
}
