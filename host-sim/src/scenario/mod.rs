//! Scenarios: every parameter of the system model (SPEC §2), TOML files, built-in paper
//! scenarios and command-line overrides.
//!
//! A [`Scenario`] is plain data with a default for every field; [`Scenario::validate`] checks it
//! once and names the first bad field. Units are in the field names.
//!
//! This file holds the fields, their defaults and the quantities derived from them; `sections`
//! the scenario's sections (reward, mask, monitor, faults); `source` the built-ins, TOML and
//! `--set` overrides; `validate` the checks.

mod sections;
mod source;
mod validate;

pub use sections::{Collision, Faults, Layout, Masking, MonitorConfig, RewardCoefficients};
pub use source::{BUILTIN_AREA, BUILTIN_K};

use crate::traffic::{GtType, Mmpp};
use onboard::channel::{db_to_linear, Channel};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Every parameter of one simulated network (SPEC §2). Defaults are the paper's Table I plus
/// the values SPEC §2 fixes where the paper is silent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Name shown in tables and traces.
    pub name: String,
    /// Number of UAVs U.
    pub num_uavs: usize,
    /// Number of GTs K.
    pub num_gts: usize,
    /// Side d_area of the square area, m.
    pub area_m: f64,
    /// UAV altitude H, m.
    pub altitude_m: f64,
    /// GT height z_k, m.
    pub gt_height_m: f64,
    /// Maximum speed V_max, m/s.
    pub v_max_mps: f64,
    /// Initial energy E_init, J.
    pub e_init_j: f64,
    /// Minimum safe energy E_min, J.
    pub e_min_j: f64,
    /// Blade profile power in hover P_0, W.
    pub p0_w: f64,
    /// Induced power in hover P_i, W.
    pub pi_w: f64,
    /// Circuit power P_cir, W.
    pub p_cir_w: f64,
    /// Rotor blade tip speed U_tip, m/s.
    pub u_tip_mps: f64,
    /// Mean rotor induced velocity in hover v_0, m/s.
    pub v0_mps: f64,
    /// Fuselage drag ratio d_0.
    pub d0: f64,
    /// Air density ρ, kg/m³.
    pub air_density: f64,
    /// Rotor solidity S.
    pub rotor_solidity: f64,
    /// Rotor disc area A, m².
    pub rotor_area_m2: f64,
    /// Power-amplifier efficiency η.
    pub pa_efficiency: f64,
    /// LoS-probability constant a_s.
    pub a_s: f64,
    /// LoS-probability constant b_s.
    pub b_s: f64,
    /// Additional LoS loss ξ_LoS, dB.
    pub xi_los_db: f64,
    /// Additional NLoS loss ξ_NLoS, dB.
    pub xi_nlos_db: f64,
    /// Bandwidth W, Hz.
    pub bandwidth_hz: f64,
    /// UAV transmit power P_u, dBm.
    pub tx_power_dbm: f64,
    /// Noise power σ², dBm.
    pub noise_dbm: f64,
    /// Carrier frequency f_c, Hz.
    pub carrier_hz: f64,
    /// Target decoding error probability ε^tar.
    pub eps_target: f64,
    /// SINR threshold γ_th, dB.
    pub gamma_th_db: f64,
    /// Slot length τ, s.
    pub tau_s: f64,
    /// Mini-slot length τ_mini, s (τ/τ_mini must be a whole number L).
    pub tau_mini_s: f64,
    /// LP AoI threshold Δ_th^LP, s.
    pub aoi_th_lp_s: f64,
    /// SP AoI threshold Δ_th^SP, s.
    pub aoi_th_sp_s: f64,
    /// Smallest LP size, bits.
    pub lp_bits_min: f64,
    /// Largest LP size, bits.
    pub lp_bits_max: f64,
    /// Smallest SP size, bits.
    pub sp_bits_min: f64,
    /// Largest SP size, bits.
    pub sp_bits_max: f64,
    /// Episode length T, slots.
    pub slots: usize,
    /// Shares of people, responders and sensors among the GTs.
    pub type_shares: [f64; 3],
    /// MMPP and packet mix of people in distress.
    pub people: Mmpp,
    /// MMPP and packet mix of emergency responders.
    pub responder: Mmpp,
    /// MMPP and packet mix of sensors.
    pub sensor: Mmpp,
    /// Burstiness ρ_λ = λ^H/λ^L: when set, λ^H = ρ_λ λ^L for every GT type (SPEC §7 sweep).
    pub burstiness: Option<f64>,
    /// Checkpoint-interval set 𝓛^int, mini-slots, ascending.
    pub intervals: Vec<u16>,
    /// Minimum inter-UAV distance d_safe, m.
    pub d_safe_m: f64,
    /// LP FIFO capacity Q_max.
    pub q_max_lp: u16,
    /// SP queue capacity Q_max^SP of the interval prior (unset = K).
    pub q_max_sp: Option<u16>,
    /// Neighbour radius (unset = every other UAV is a neighbour).
    pub neighbor_radius_m: Option<f64>,
    /// Seed of the fixed GT layout ([`Layout::Fixed`]; `--set layout_seed=N` selects fixed
    /// layout N).
    pub layout_seed: u64,
    /// Whether the GT layout is fixed (`layout_seed`) or drawn per episode.
    #[serde(default, skip_serializing_if = "Layout::is_fixed")]
    pub layout: Layout,
    /// Checkpoint overhead ρ_oh: each interval loses ρ_oh · L_int mini-slots.
    pub overhead_rho: f64,
    /// Reward coefficients.
    pub reward: RewardCoefficients,
    /// The masks' rules; a scenario file or manifest without `mask` was written when the
    /// paper's mask was the only one, and reads as it.
    #[serde(default = "Masking::before_the_field")]
    pub mask: Masking,
    /// The liveness monitor (off by default).
    #[serde(default, skip_serializing_if = "MonitorConfig::is_default")]
    pub monitor: MonitorConfig,
    /// Faults (all off by default).
    #[serde(default, skip_serializing_if = "Faults::is_off")]
    pub faults: Faults,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "paper-k20-a1000".into(),
            num_uavs: 2,
            num_gts: 20,
            area_m: 1000.0,
            altitude_m: 50.0,
            gt_height_m: 0.0,
            v_max_mps: 20.0,
            e_init_j: 200e3,
            e_min_j: 4e3,
            p0_w: 79.86,
            pi_w: 88.63,
            p_cir_w: 0.2,
            u_tip_mps: 120.0,
            v0_mps: 4.03,
            d0: 0.6,
            air_density: 1.225,
            rotor_solidity: 0.05,
            rotor_area_m2: 0.503,
            pa_efficiency: 0.5,
            a_s: 11.95,
            b_s: 0.14,
            xi_los_db: 3.0,
            xi_nlos_db: 23.0,
            bandwidth_hz: 1e6,
            tx_power_dbm: 20.0,
            noise_dbm: -104.0,
            carrier_hz: 2e9,
            eps_target: 1e-5,
            gamma_th_db: 5.0,
            tau_s: 1.0,
            tau_mini_s: 0.005,
            aoi_th_lp_s: 10.0,
            aoi_th_sp_s: 1.0,
            lp_bits_min: 0.5e6,
            lp_bits_max: 2e6,
            sp_bits_min: 50.0,
            sp_bits_max: 500.0,
            slots: 1000,
            type_shares: [0.7, 0.2, 0.1],
            people: Mmpp {
                lambda_low: 0.3,
                lambda_high: 1.6,
                beta_lh: 0.1,
                beta_hl: 0.5,
                p_lp: 0.33,
            },
            responder: Mmpp {
                lambda_low: 0.1,
                lambda_high: 0.5,
                beta_lh: 2.0,
                beta_hl: 0.005,
                p_lp: 0.0,
            },
            sensor: Mmpp {
                lambda_low: 1.0,
                lambda_high: 5.0,
                beta_lh: 5.0,
                beta_hl: 0.0001,
                p_lp: 0.0,
            },
            burstiness: None,
            intervals: vec![1, 2, 5, 10, 20, 50, 100, 200],
            d_safe_m: 20.0,
            q_max_lp: 10,
            q_max_sp: None,
            neighbor_radius_m: None,
            layout_seed: 1,
            layout: Layout::Fixed,
            overhead_rho: 0.0,
            reward: RewardCoefficients::default(),
            mask: Masking::default(),
            monitor: MonitorConfig::default(),
            faults: Faults::default(),
        }
    }
}

/// A scenario field with a bad value, or a scenario source that cannot be read.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The field (or file) at fault.
    pub field: String,
    /// Why.
    pub reason: String,
}

impl ScenarioError {
    pub(crate) fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        ScenarioError {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "scenario field `{}`: {}", self.field, self.reason)
    }
}

impl std::error::Error for ScenarioError {}

impl Scenario {
    /// Number of mini-slots per slot L = τ/τ_mini.
    pub fn minislots(&self) -> usize {
        (self.tau_s / self.tau_mini_s).round() as usize
    }

    /// Q_max^SP (defaults to K).
    pub fn q_max_sp(&self) -> u16 {
        self.q_max_sp.unwrap_or(self.num_gts as u16)
    }

    /// The MMPP of a GT type, with the burstiness override applied.
    pub fn mmpp(&self, t: GtType) -> Mmpp {
        let mut m = match t {
            GtType::People => self.people.clone(),
            GtType::Responder => self.responder.clone(),
            GtType::Sensor => self.sensor.clone(),
        };
        if let Some(r) = self.burstiness {
            m.lambda_high = r * m.lambda_low;
        }
        m
    }

    /// Transmit power P_u, W.
    pub fn tx_power_w(&self) -> f64 {
        db_to_linear(self.tx_power_dbm - 30.0)
    }

    /// Noise power σ², W.
    pub fn noise_w(&self) -> f64 {
        db_to_linear(self.noise_dbm - 30.0)
    }

    /// The channel model in the given precision.
    pub fn channel<F: onboard::real::Real>(&self) -> Channel<F> {
        Channel {
            a_s: F::from_f64(self.a_s),
            b_s: F::from_f64(self.b_s),
            xi_los_db: F::from_f64(self.xi_los_db),
            xi_nlos_db: F::from_f64(self.xi_nlos_db),
            carrier_hz: F::from_f64(self.carrier_hz),
            height_diff_m: F::from_f64(self.altitude_m - self.gt_height_m),
            tx_power_w: F::from_f64(self.tx_power_w()),
            noise_w: F::from_f64(self.noise_w()),
        }
    }

    /// The shape of an actor for this scenario (U, K, |𝓛^int|) with hidden width `hidden`,
    /// reading observation layout 1 (the paper's).
    pub fn dims(&self, hidden: usize) -> onboard::mlp::Dims {
        onboard::mlp::Dims {
            n_uav: self.num_uavs,
            n_gt: self.num_gts,
            n_int: self.intervals.len(),
            hidden,
            layout: onboard::obs::ObsLayout::V1,
        }
    }

    /// UAV start positions: on a circle of radius d/4 around the centre, UAV u at angle
    /// 2πu/U. [`Scenario::validate`] checks these very positions against d_safe.
    pub fn start_positions(&self) -> Vec<(f64, f64)> {
        let c = self.area_m / 2.0;
        let r = self.area_m / 4.0;
        (0..self.num_uavs)
            .map(|u| {
                let a = 2.0 * std::f64::consts::PI * u as f64 / self.num_uavs as f64;
                (c + r * a.cos(), c + r * a.sin())
            })
            .collect()
    }

    /// The onboard constants derived from this scenario. Call after [`Scenario::validate`].
    pub fn onboard_params(&self) -> onboard::Params {
        let mut intervals = heapless::Vec::new();
        for &l in self.intervals.iter().take(onboard::MAX_INTERVALS) {
            let _ = intervals.push(l);
        }
        onboard::Params {
            area_m: self.area_m as f32,
            v_max_mps: self.v_max_mps as f32,
            tau_s: self.tau_s as f32,
            d_safe_m: self.d_safe_m as f32,
            neighbor_radius_m: self.neighbor_radius_m.unwrap_or(f64::INFINITY) as f32,
            channel: self.channel::<f32>(),
            gamma_th: db_to_linear(self.gamma_th_db) as f32,
            aoi_th_lp_s: self.aoi_th_lp_s as f32,
            aoi_th_sp_s: self.aoi_th_sp_s as f32,
            e_init_j: self.e_init_j as f32,
            q_max_lp: self.q_max_lp,
            q_max_sp: self.q_max_sp(),
            intervals,
            minislots: self.minislots() as u16,
            gnss_sigma_m: self.faults.gnss_sigma_m as f32,
            gnss_k: self.mask.gnss_k() as f32,
            collision: self.mask.collision.rule(),
            monitor: self.monitor.params(),
        }
    }
}
