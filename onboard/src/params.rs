//! Scenario constants a UAV needs on board, in `f32`.
//!
//! The simulator derives one [`Params`] from its scenario; firmware builds it from its mission
//! configuration. [`Params::check`] validates it once; the rest of the runtime relies on that.

use crate::channel::Channel;
use crate::config::MAX_INTERVALS;
use crate::monitor::MonitorParams;
use heapless::Vec;

/// Onboard scenario constants (units in the field names).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Params {
    /// Side d_area of the square area, m.
    pub area_m: f32,
    /// Maximum flight speed V_max, m/s.
    pub v_max_mps: f32,
    /// Slot length τ, s.
    pub tau_s: f32,
    /// Minimum inter-UAV distance d_safe, m.
    pub d_safe_m: f32,
    /// Neighbour radius: UAVs farther than this are not in 𝒩_u (∞ = every other UAV).
    pub neighbor_radius_m: f32,
    /// Channel model used for the coverage set.
    pub channel: Channel<f32>,
    /// SINR threshold γ_th, linear.
    pub gamma_th: f32,
    /// LP AoI threshold Δ_th^LP, s.
    pub aoi_th_lp_s: f32,
    /// SP AoI threshold Δ_th^SP, s.
    pub aoi_th_sp_s: f32,
    /// Initial energy E_init, J.
    pub e_init_j: f32,
    /// LP FIFO capacity Q_max.
    pub q_max_lp: u16,
    /// SP queue capacity Q_max^SP of the interval prior.
    pub q_max_sp: u16,
    /// Checkpoint-interval set 𝓛^int in mini-slots, ascending.
    pub intervals: Vec<u16, MAX_INTERVALS>,
    /// Mini-slots per slot, L.
    pub minislots: u16,
    /// Standard deviation of each UAV's GNSS position error per axis, m (0: positions exact).
    /// The masks keep a margin of [`crate::mask::GNSS_K`] σ for it.
    pub gnss_sigma_m: f32,
    /// Which trajectory mask keeps UAVs apart (`mask::compute`).
    pub collision: CollisionRule,
    /// The liveness monitor's thresholds (`monitor`).
    pub monitor: MonitorParams,
}

/// How the trajectory mask keeps UAVs d_safe apart (`mask` module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CollisionRule {
    /// The default, a departure from the paper: a move keeps d_safe from every position a
    /// neighbour can reach in the slot, or takes the UAV away from every position the
    /// neighbour may be at; hover is always allowed. No two UAVs that apply it come closer
    /// than d_safe, whatever their policies choose.
    #[default]
    Reachable,
    /// The paper's `eq:action_masking`: d_safe from each neighbour's *current* position. Two
    /// UAVs that move in the same slot can collide; kept to reproduce the paper.
    Paper,
}

impl CollisionRule {
    /// The rule's name in scenario files, manifests and results.
    pub const fn name(self) -> &'static str {
        match self {
            CollisionRule::Reachable => "reachable",
            CollisionRule::Paper => "paper",
        }
    }

    /// The wire code of the golden-vector file (0 = paper, 1 = reachable).
    pub const fn code(self) -> u16 {
        match self {
            CollisionRule::Paper => 0,
            CollisionRule::Reachable => 1,
        }
    }

    /// The rule of a wire code, `None` for an unknown one.
    pub const fn from_code(code: u16) -> Option<CollisionRule> {
        match code {
            0 => Some(CollisionRule::Paper),
            1 => Some(CollisionRule::Reachable),
            _ => None,
        }
    }
}

/// Why a [`Params`] is unusable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ParamsError {
    /// A length, time or power is not finite and positive.
    NotPositive(&'static str),
    /// The interval set is empty, not strictly ascending, or has an entry outside 1..=L.
    BadIntervals,
}

impl core::fmt::Display for ParamsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParamsError::NotPositive(name) => write!(f, "{name} must be finite and positive"),
            ParamsError::BadIntervals => {
                f.write_str("checkpoint intervals must be ascending, distinct, within 1..=L")
            }
        }
    }
}

impl core::error::Error for ParamsError {}

impl Params {
    /// Validates every field once.
    pub fn check(&self) -> Result<(), ParamsError> {
        let positive = [
            ("area_m", self.area_m),
            ("v_max_mps", self.v_max_mps),
            ("tau_s", self.tau_s),
            ("aoi_th_lp_s", self.aoi_th_lp_s),
            ("aoi_th_sp_s", self.aoi_th_sp_s),
            ("e_init_j", self.e_init_j),
            ("gamma_th", self.gamma_th),
            ("carrier_hz", self.channel.carrier_hz),
            ("tx_power_w", self.channel.tx_power_w),
            ("noise_w", self.channel.noise_w),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamsError::NotPositive(name));
            }
        }
        if !(self.d_safe_m >= 0.0 && self.d_safe_m.is_finite()) {
            return Err(ParamsError::NotPositive("d_safe_m"));
        }
        if !(self.gnss_sigma_m >= 0.0 && self.gnss_sigma_m.is_finite()) {
            return Err(ParamsError::NotPositive("gnss_sigma_m"));
        }
        if !(self.neighbor_radius_m > 0.0) {
            return Err(ParamsError::NotPositive("neighbor_radius_m"));
        }
        let m = &self.monitor;
        if m.enabled && m.stall_slots == 0 {
            return Err(ParamsError::NotPositive("monitor.stall_slots"));
        }
        if !(m.still_m >= 0.0 && m.still_m.is_finite()) {
            return Err(ParamsError::NotPositive("monitor.still_m"));
        }
        if !(m.stale_aoi_s >= 0.0 && m.stale_aoi_s.is_finite()) {
            return Err(ParamsError::NotPositive("monitor.stale_aoi_s"));
        }
        if m.lost_partner && m.report_age_slots == 0 {
            return Err(ParamsError::NotPositive("monitor.report_age_slots"));
        }
        if self.q_max_lp == 0 {
            return Err(ParamsError::NotPositive("q_max_lp"));
        }
        if self.q_max_sp == 0 {
            return Err(ParamsError::NotPositive("q_max_sp"));
        }
        if self.minislots == 0 {
            return Err(ParamsError::NotPositive("minislots"));
        }
        let ok = !self.intervals.is_empty()
            // A pattern, not w[0] < w[1]: no bounds check, so no panic path in the firmware.
            && self
                .intervals
                .windows(2)
                .all(|w| matches!(w, [a, b] if a < b))
            && self
                .intervals
                .iter()
                .all(|&l| l >= 1 && l <= self.minislots);
        if !ok {
            return Err(ParamsError::BadIntervals);
        }
        Ok(())
    }
}
