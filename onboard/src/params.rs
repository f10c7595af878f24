//! Scenario constants a UAV needs on board, in `f32`.
//!
//! The simulator derives one [`Params`] from its scenario; firmware builds it from its mission
//! configuration. [`Params::check`] validates it once; the rest of the runtime relies on that.

use crate::channel::{db_to_linear, Channel};
use crate::config::MAX_INTERVALS;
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
    /// The masks keep a margin of [`Params::gnss_k`] σ for it (`crate::mask`).
    pub gnss_sigma_m: f32,
    /// k(p) = √(−2 ln p), how many standard deviations the masks' GNSS margins keep for the
    /// per-pair, per-slot risk p that two UAVs' errors exceed them ([`Params::gnss_k_for_risk`];
    /// [`Params::paper`] takes p = 10⁻⁶, k = 5.26).
    pub gnss_k: f32,
    /// Which trajectory mask keeps UAVs apart (`mask::compute`).
    pub collision: CollisionRule,
    /// The liveness monitor's thresholds (`monitor`).
    pub monitor: MonitorParams,
}

/// The per-pair, per-slot risk p that [`Params::paper`] sizes the GNSS margins for: 10⁻⁶.
pub const DEFAULT_GNSS_RISK: f32 = 1e-6;

/// How the trajectory mask keeps UAVs d_safe apart (`mask` module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CollisionRule {
    /// The default, a departure from the paper: a move keeps d_safe from every position a
    /// neighbour can reach in the slot, or takes the UAV away from every position the
    /// neighbour may be at; hover passes unless the UAV believes itself inside d_safe of a
    /// neighbour (the area box still applies to every move, hover included). No two UAVs
    /// that apply it come closer than d_safe while every position error is within its
    /// margin, whatever their policies choose.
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

/// The liveness monitor's thresholds (`crate::monitor`), part of [`Params`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MonitorParams {
    /// Whether the monitor runs (off: the policy always decides, as in the paper's protocol).
    pub enabled: bool,
    /// N, slots without progress that make a stall.
    pub stall_slots: u16,
    /// M, slots the rule prior keeps control after a stall.
    pub handover_slots: u16,
    /// Displacement from the window's start that counts as progress, m.
    pub still_m: f32,
    /// LP AoI above which a GT is stale, s: standing still while one is, and serving none, is a
    /// stall.
    pub stale_aoi_s: f32,
    /// Whether a lost partner hands control to the rule prior until it reports again.
    pub lost_partner: bool,
    /// Age of a neighbour's last report, slots, from which the partner counts as lost.
    pub report_age_slots: u16,
}

impl MonitorParams {
    /// Off: the paper's protocol (training, the experiments).
    pub const OFF: MonitorParams = MonitorParams {
        enabled: false,
        ..MonitorParams::SHIPPED
    };
    /// The shipped runtime's: N = 50 slots within 40 m (2 V_max τ of the paper) serving no
    /// stale GT (LP AoI above 150 s, 15 Δ_th^LP, with an LP waiting) while one is, then M = 30
    /// slots of the rule prior (thresholds chosen on validation episodes, seed 777,
    /// `results/safety/monitor-v2.md`: the good ρ_λ = 8 policy is never handed over, and the
    /// trap policy's and WI-Lyap's parking traps are cut the most of the settings tried); a
    /// partner silent for 10 slots (the simulator's default loss timeout, after which it is
    /// dropped from the view) is lost.
    pub const SHIPPED: MonitorParams = MonitorParams {
        enabled: true,
        stall_slots: 50,
        handover_slots: 30,
        still_m: 40.0,
        stale_aoi_s: 150.0,
        lost_partner: true,
        report_age_slots: 10,
    };
}

/// Why a [`Params`] is unusable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ParamsError {
    /// A length, time or power is not finite and positive.
    NotPositive(&'static str),
    /// The interval set is empty, not strictly ascending, or has an entry outside 1..=L.
    BadIntervals,
    /// The area shrunk by the own GNSS margin k σ on each side is narrower than one step
    /// V_max τ: a UAV outside it could step across it and out of the area.
    NoRoomToMove,
}

impl core::fmt::Display for ParamsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParamsError::NotPositive(name) => write!(f, "{name} must be finite and positive"),
            ParamsError::BadIntervals => {
                f.write_str("checkpoint intervals must be ascending, distinct, within 1..=L")
            }
            ParamsError::NoRoomToMove => f.write_str(
                "the GNSS margin leaves no room to move: area_m - 2 k sigma must be at least \
                 v_max tau (raise the risk p or lower sigma)",
            ),
        }
    }
}

impl core::error::Error for ParamsError {}

impl Params {
    /// The paper's Table I at K = 20 in a 1000 m area, with this runtime's defaults where the
    /// paper names none (SPEC §2): V_max = 20 m/s, τ = 1 s, d_safe = 20 m, every other UAV a
    /// neighbour, the paper's channel ([`Channel::paper`]), γ_th = 5 dB, Δ_th^LP = 10 s,
    /// Δ_th^SP = 1 s, E_init = 200 kJ, Q_max = 10, Q_max^SP = 20, 𝓛^int = {1, 2, 5, 10, 20,
    /// 50, 100, 200} of L = 200 mini-slots, exact positions, the collision-free mask
    /// ([`CollisionRule::Reachable`]) and the monitor off (the paper's protocol). Change
    /// fields with struct update syntax (`Params { area_m: 1500.0, ..Params::paper() }`).
    pub fn paper() -> Params {
        let mut intervals = Vec::new();
        for l in [1u16, 2, 5, 10, 20, 50, 100, 200] {
            // MAX_INTERVALS ≥ 8 (config.rs), so every push fits.
            let _ = intervals.push(l);
        }
        Params {
            area_m: 1000.0,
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
            gnss_k: Params::gnss_k_for_risk(DEFAULT_GNSS_RISK),
            collision: CollisionRule::Reachable,
            monitor: MonitorParams::OFF,
        }
    }

    /// k(p) = √(−2 ln p) for the risk p ∈ (0, 1) that the difference of two UAVs' GNSS
    /// errors (each 2-D Gaussian, σ per axis) is longer than k √2 σ: its length is Rayleigh
    /// with scale √2 σ, so P(‖e_u − e_n‖ > k √2 σ) = e^(−k²/2) = p. NaN outside (0, 1).
    pub fn gnss_k_for_risk(p: f32) -> f32 {
        if p > 0.0 && p < 1.0 {
            libm::sqrtf(-2.0 * libm::logf(p))
        } else {
            f32::NAN
        }
    }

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
        if !(self.gnss_k >= 0.0 && self.gnss_k.is_finite()) {
            return Err(ParamsError::NotPositive("gnss_k"));
        }
        if !(self.neighbor_radius_m > 0.0) {
            return Err(ParamsError::NotPositive("neighbor_radius_m"));
        }
        // The allowed box (`mask`, the area less the own margin on each side) must be wider
        // than a step, so that no step from outside it can cross it.
        if !(self.area_m - 2.0 * crate::mask::own_margin_m(self) >= self.v_max_mps * self.tau_s) {
            return Err(ParamsError::NoRoomToMove);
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
