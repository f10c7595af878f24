//! Scenarios: every parameter of the system model (SPEC §2), TOML files, built-in paper
//! scenarios and command-line overrides.
//!
//! A [`Scenario`] is plain data with a default for every field; [`Scenario::validate`] checks it
//! once and names the first bad field. Units are in the field names.

use crate::traffic::{GtType, Mmpp};
use onboard::channel::{db_to_linear, Channel};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Reward coefficients of the paper (Table I).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardCoefficients {
    /// c_AoI, weight of the AoI penalty r^AoI.
    pub c_aoi: f64,
    /// c_th, weight of the AoI-threshold violation count.
    pub c_th: f64,
    /// c_b, weight of the boundary-violation indicator.
    pub c_b: f64,
    /// c_coll, weight of the collision count.
    pub c_coll: f64,
    /// c_e, weight of the energy-violation indicator.
    pub c_e: f64,
    /// c_succ^LP, reward per delivered LP.
    pub c_succ_lp: f64,
    /// c_succ^SP, reward per delivered SP.
    pub c_succ_sp: f64,
    /// c_AoI^LP, weight of normalized LP AoI inside r^AoI.
    pub c_aoi_lp: f64,
    /// c_AoI^SP, weight of normalized SP AoI inside r^AoI.
    pub c_aoi_sp: f64,
}

impl Default for RewardCoefficients {
    fn default() -> Self {
        RewardCoefficients {
            c_aoi: 0.2,
            c_th: 0.375,
            c_b: 2.0,
            c_coll: 30.0,
            c_e: 20.0,
            c_succ_lp: 20.0,
            c_succ_sp: 1.0,
            c_aoi_lp: 0.2,
            c_aoi_sp: 1.0,
        }
    }
}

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
    /// Seed of the GT layout (fixed for a scenario).
    pub layout_seed: u64,
    /// Checkpoint overhead ρ_oh: each interval loses ρ_oh · L_int mini-slots.
    pub overhead_rho: f64,
    /// Reward coefficients.
    pub reward: RewardCoefficients,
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
            overhead_rho: 0.0,
            reward: RewardCoefficients::default(),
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
    fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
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

/// The GT counts and area sides of the built-in paper scenarios.
pub const BUILTIN_K: [usize; 2] = [20, 40];
/// Area sides of the built-in paper scenarios, m.
pub const BUILTIN_AREA: [u32; 4] = [500, 1000, 1500, 2000];

/// Deep-merges `over` into `base`: tables merge key by key, anything else replaces; an
/// integer replacing a float stays a float (`area_m = 1500` means 1500.0).
fn merge(base: &mut toml::Value, over: toml::Value) {
    match over {
        toml::Value::Table(o) if base.is_table() => {
            if let toml::Value::Table(b) = base {
                for (k, v) in o {
                    match b.get_mut(&k) {
                        Some(slot) => merge(slot, v),
                        None => {
                            b.insert(k, v);
                        }
                    }
                }
            }
        }
        toml::Value::Integer(n) if base.is_float() => *base = toml::Value::Float(n as f64),
        o => *base = o,
    }
}

/// The dotted key of the TOML line containing byte `pos` (`[table]` prefix included).
fn key_at(text: &str, pos: usize) -> String {
    let upto = &text[..pos.min(text.len())];
    let line_start = upto.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let key = line.split('=').next().unwrap_or("").trim();
    let table = upto[..line_start].lines().rev().find_map(|l| {
        l.trim()
            .strip_prefix('[')
            .and_then(|l| l.strip_suffix(']'))
            .map(str::trim)
    });
    match table {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    }
}

/// Short aliases accepted by [`Scenario::set`] for the sweep variables of SPEC §7.
const ALIASES: [(&str, &str); 7] = [
    ("U", "num_uavs"),
    ("K", "num_gts"),
    ("d", "area_m"),
    ("W", "bandwidth_hz"),
    ("rho_oh", "overhead_rho"),
    ("rho_lambda", "burstiness"),
    ("T", "slots"),
];

impl Scenario {
    /// Names of the built-in scenarios, `paper-k{K}-a{d}`.
    pub fn builtin_names() -> Vec<String> {
        let mut v = Vec::new();
        for k in BUILTIN_K {
            for a in BUILTIN_AREA {
                v.push(format!("paper-k{k}-a{a}"));
            }
        }
        v
    }

    /// A built-in paper scenario by name, e.g. `paper-k20-a1000`.
    pub fn builtin(name: &str) -> Option<Scenario> {
        let rest = name.strip_prefix("paper-k")?;
        let (k, a) = rest.split_once("-a")?;
        let k: usize = k.parse().ok()?;
        let a: u32 = a.parse().ok()?;
        if !BUILTIN_K.contains(&k) || !BUILTIN_AREA.contains(&a) {
            return None;
        }
        Some(Scenario {
            name: name.into(),
            num_gts: k,
            area_m: f64::from(a),
            ..Scenario::default()
        })
    }

    /// Parses a TOML scenario (unknown keys are an error; missing keys take defaults, also
    /// inside the per-type tables such as `[people]`).
    pub fn from_toml(text: &str) -> Result<Scenario, ScenarioError> {
        let user: toml::Table = toml::from_str(text)
            .map_err(|e| ScenarioError::new("toml", e.message().replace('\n', " ")))?;
        let mut root = toml::Value::try_from(Scenario::default())
            .map_err(|e| ScenarioError::new("toml", e.to_string()))?;
        merge(&mut root, toml::Value::Table(user));
        root.try_into().map_err(|e: toml::de::Error| {
            let msg = e.message().replace('\n', " ");
            // Unknown keys are named in the message; for type errors, parsing the text alone
            // yields a span, whose line names the key.
            let field = msg
                .strip_prefix("unknown field `")
                .and_then(|m| m.split('`').next())
                .map(str::to_string)
                .or_else(|| {
                    toml::from_str::<Scenario>(text)
                        .err()
                        .and_then(|d| d.span())
                        .map(|sp| key_at(text, sp.start))
                })
                .unwrap_or_else(|| "toml".to_string());
            ScenarioError::new(field, msg)
        })
    }

    /// A built-in name or a TOML file path.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if let Some(s) = Scenario::builtin(name_or_path) {
            return Ok(s);
        }
        let text = std::fs::read_to_string(name_or_path).map_err(|e| {
            ScenarioError::new(
                name_or_path,
                format!(
                    "not a built-in scenario ({}) and not a readable file: {e}",
                    Scenario::builtin_names().join(", ")
                ),
            )
        })?;
        let mut s = Scenario::from_toml(&text).map_err(|e| ScenarioError {
            field: e.field,
            reason: format!("{} (in {name_or_path})", e.reason),
        })?;
        if s.name == Scenario::default().name {
            s.name = name_or_path.to_string();
        }
        Ok(s)
    }

    /// Applies one `key=value` override; `key` may be dotted (`people.lambda_high`) or one of
    /// the aliases U, K, d, W, rho_oh, rho_lambda, T. The value is read as TOML (a number,
    /// a boolean, a quoted string, an array), or else as a bare string.
    pub fn set(&mut self, assignment: &str) -> Result<(), ScenarioError> {
        let (key, value) = assignment
            .split_once('=')
            .ok_or_else(|| ScenarioError::new(assignment, "expected KEY=VALUE"))?;
        let key = key.trim();
        let key = ALIASES
            .iter()
            .find(|(a, _)| *a == key)
            .map_or(key, |(_, f)| *f);
        let new: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", value.trim()))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.trim().to_string()));
        let parsed = self.with_value(key, new.clone()).or_else(|e| match new {
            // An integer given for a float field that has no value yet (an unset option).
            toml::Value::Integer(n) => self.with_value(key, toml::Value::Float(n as f64)),
            _ => Err(e),
        })?;
        *self = parsed;
        Ok(())
    }

    fn with_value(&self, key: &str, mut new: toml::Value) -> Result<Scenario, ScenarioError> {
        let mut root =
            toml::Value::try_from(self).map_err(|e| ScenarioError::new(key, e.to_string()))?;
        let mut slot = &mut root;
        let parts: Vec<&str> = key.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let table = slot.as_table_mut().ok_or_else(|| {
                ScenarioError::new(key, format!("`{part}` is not inside a table"))
            })?;
            if i + 1 == parts.len() {
                if let (Some(toml::Value::Float(_)), toml::Value::Integer(n)) =
                    (table.get(*part), &new)
                {
                    new = toml::Value::Float(*n as f64);
                }
                table.insert((*part).to_string(), new);
                break;
            }
            slot = table
                .get_mut(*part)
                .ok_or_else(|| ScenarioError::new(key, "no such field"))?;
        }
        root.try_into()
            .map_err(|e: toml::de::Error| ScenarioError::new(key, e.message().replace('\n', " ")))
    }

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

    /// The shape of an actor for this scenario (U, K, |𝓛^int|) with hidden width `hidden`.
    pub fn dims(&self, hidden: usize) -> onboard::mlp::Dims {
        onboard::mlp::Dims {
            n_uav: self.num_uavs,
            n_gt: self.num_gts,
            n_int: self.intervals.len(),
            hidden,
        }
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
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        fn positive(name: &str, v: f64) -> Result<(), ScenarioError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::new(
                    name,
                    format!("must be a finite positive number, got {v}"),
                ))
            }
        }
        fn non_negative(name: &str, v: f64) -> Result<(), ScenarioError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::new(
                    name,
                    format!("must be finite and ≥ 0, got {v}"),
                ))
            }
        }
        fn finite(name: &str, v: f64) -> Result<(), ScenarioError> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ScenarioError::new(name, format!("must be finite, got {v}")))
            }
        }
        if self.num_uavs == 0 || self.num_uavs > onboard::MAX_UAV {
            return Err(ScenarioError::new(
                "num_uavs",
                format!("must be 1..={}, got {}", onboard::MAX_UAV, self.num_uavs),
            ));
        }
        if self.num_gts == 0 || self.num_gts > onboard::MAX_GT {
            return Err(ScenarioError::new(
                "num_gts",
                format!("must be 1..={}, got {}", onboard::MAX_GT, self.num_gts),
            ));
        }
        if self.slots == 0 {
            return Err(ScenarioError::new("slots", "must be at least 1"));
        }
        for (name, v) in [
            ("area_m", self.area_m),
            ("altitude_m", self.altitude_m),
            ("v_max_mps", self.v_max_mps),
            ("e_init_j", self.e_init_j),
            ("p0_w", self.p0_w),
            ("pi_w", self.pi_w),
            ("u_tip_mps", self.u_tip_mps),
            ("v0_mps", self.v0_mps),
            ("air_density", self.air_density),
            ("rotor_solidity", self.rotor_solidity),
            ("rotor_area_m2", self.rotor_area_m2),
            ("pa_efficiency", self.pa_efficiency),
            ("a_s", self.a_s),
            ("b_s", self.b_s),
            ("bandwidth_hz", self.bandwidth_hz),
            ("carrier_hz", self.carrier_hz),
            ("tau_s", self.tau_s),
            ("tau_mini_s", self.tau_mini_s),
            ("aoi_th_lp_s", self.aoi_th_lp_s),
            ("aoi_th_sp_s", self.aoi_th_sp_s),
            ("lp_bits_min", self.lp_bits_min),
            ("sp_bits_min", self.sp_bits_min),
        ] {
            positive(name, v)?;
        }
        for (name, v) in [
            ("gt_height_m", self.gt_height_m),
            ("e_min_j", self.e_min_j),
            ("p_cir_w", self.p_cir_w),
            ("d0", self.d0),
            ("d_safe_m", self.d_safe_m),
            ("overhead_rho", self.overhead_rho),
        ] {
            non_negative(name, v)?;
        }
        for (name, v) in [
            ("xi_los_db", self.xi_los_db),
            ("xi_nlos_db", self.xi_nlos_db),
            ("tx_power_dbm", self.tx_power_dbm),
            ("noise_dbm", self.noise_dbm),
            ("gamma_th_db", self.gamma_th_db),
        ] {
            finite(name, v)?;
        }
        if self.gt_height_m >= self.altitude_m {
            return Err(ScenarioError::new(
                "gt_height_m",
                "must be below altitude_m",
            ));
        }
        if !(self.eps_target > 0.0 && self.eps_target < 0.5) {
            return Err(ScenarioError::new(
                "eps_target",
                format!("must be in (0, 0.5), got {}", self.eps_target),
            ));
        }
        if self.pa_efficiency > 1.0 {
            return Err(ScenarioError::new("pa_efficiency", "must be at most 1"));
        }
        if self.e_min_j >= self.e_init_j {
            return Err(ScenarioError::new("e_min_j", "must be below e_init_j"));
        }
        let l = self.tau_s / self.tau_mini_s;
        if (l - l.round()).abs() > 1e-9 * l || l.round() < 1.0 || l.round() > f64::from(u16::MAX) {
            return Err(ScenarioError::new(
                "tau_mini_s",
                format!("τ/τ_mini must be a whole number of mini-slots, got {l}"),
            ));
        }
        if !(self.lp_bits_max.is_finite() && self.lp_bits_max >= self.lp_bits_min) {
            return Err(ScenarioError::new(
                "lp_bits_max",
                "must be finite and ≥ lp_bits_min",
            ));
        }
        if !(self.sp_bits_max.is_finite() && self.sp_bits_max >= self.sp_bits_min) {
            return Err(ScenarioError::new(
                "sp_bits_max",
                "must be finite and ≥ sp_bits_min",
            ));
        }
        let sum: f64 = self.type_shares.iter().sum();
        if self
            .type_shares
            .iter()
            .any(|s| !(s.is_finite() && *s >= 0.0))
            || (sum - 1.0).abs() > 1e-6
        {
            return Err(ScenarioError::new(
                "type_shares",
                format!(
                    "must be three non-negative shares summing to 1, got {:?}",
                    self.type_shares
                ),
            ));
        }
        for (name, m) in [
            ("people", &self.people),
            ("responder", &self.responder),
            ("sensor", &self.sensor),
        ] {
            m.validate()
                .map_err(|(f, r)| ScenarioError::new(format!("{name}.{f}"), r))?;
        }
        if let Some(r) = self.burstiness {
            positive("burstiness", r)?;
        }
        let lmax = self.minislots() as u16;
        if self.intervals.is_empty()
            || self.intervals.len() > onboard::MAX_INTERVALS
            || !self.intervals.windows(2).all(|w| w[0] < w[1])
            || self.intervals.iter().any(|&v| v == 0 || v > lmax)
        {
            return Err(ScenarioError::new(
                "intervals",
                format!(
                    "must be 1..={} ascending distinct values in 1..={lmax}",
                    onboard::MAX_INTERVALS
                ),
            ));
        }
        if self.q_max_lp == 0 {
            return Err(ScenarioError::new("q_max_lp", "must be at least 1"));
        }
        if self.q_max_sp == Some(0) {
            return Err(ScenarioError::new("q_max_sp", "must be at least 1"));
        }
        if let Some(r) = self.neighbor_radius_m {
            positive("neighbor_radius_m", r)?;
        }
        let c = &self.reward;
        for (name, v) in [
            ("reward.c_aoi", c.c_aoi),
            ("reward.c_th", c.c_th),
            ("reward.c_b", c.c_b),
            ("reward.c_coll", c.c_coll),
            ("reward.c_e", c.c_e),
            ("reward.c_succ_lp", c.c_succ_lp),
            ("reward.c_succ_sp", c.c_succ_sp),
            ("reward.c_aoi_lp", c.c_aoi_lp),
            ("reward.c_aoi_sp", c.c_aoi_sp),
        ] {
            non_negative(name, v)?;
        }
        self.onboard_params()
            .check()
            .map_err(|e| ScenarioError::new("onboard", e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_validate() {
        for n in Scenario::builtin_names() {
            let s = Scenario::builtin(&n).unwrap();
            s.validate().unwrap();
        }
        let s = Scenario::builtin("paper-k40-a1500").unwrap();
        assert_eq!((s.num_gts, s.area_m), (40, 1500.0));
        assert!(Scenario::builtin("paper-k30-a1000").is_none());
        assert_eq!(Scenario::default().minislots(), 200);
    }

    #[test]
    fn toml_round_trip_and_unknown_keys() {
        let s = Scenario::default();
        let text = toml::to_string(&s).unwrap();
        assert_eq!(Scenario::from_toml(&text).unwrap(), s);
        let e = Scenario::from_toml("num_gts = 30\nbandwith_hz = 1.0\n").unwrap_err();
        assert_eq!(e.field, "bandwith_hz");
        let partial = Scenario::from_toml("num_gts = 30\n[people]\nlambda_high = 2.0\n").unwrap();
        assert_eq!(partial.num_gts, 30);
        assert_eq!(partial.people.lambda_high, 2.0);
        assert_eq!(partial.people.lambda_low, 0.3);
        assert_eq!(
            Scenario::from_toml("area_m = 1500\n").unwrap().area_m,
            1500.0
        );
        let e = Scenario::from_toml("[people]\nlambda_low = \"x\"\n").unwrap_err();
        assert_eq!(e.field, "people.lambda_low");
        let e = Scenario::from_toml("num_gts = -3\n").unwrap_err();
        assert_eq!(e.field, "num_gts");
    }

    #[test]
    fn overrides() {
        let mut s = Scenario::default();
        s.set("W=2e6").unwrap();
        assert_eq!(s.bandwidth_hz, 2e6);
        s.set("area_m=1500").unwrap();
        assert_eq!(s.area_m, 1500.0);
        s.set("people.lambda_high=2").unwrap();
        assert_eq!(s.people.lambda_high, 2.0);
        s.set("rho_lambda=4").unwrap();
        assert_eq!(s.mmpp(GtType::Sensor).lambda_high, 4.0);
        s.set("rho_oh=0.05").unwrap();
        assert_eq!(s.overhead_rho, 0.05);
        assert!(s.set("nonsense=1").is_err());
        assert!(s.set("num_gts=abc").is_err());
        assert!(s.set("novalue").is_err());
    }

    #[test]
    fn validation_names_the_field() {
        let cases: [(&str, &str); 7] = [
            ("area_m=-5", "area_m"),
            ("K=0", "num_gts"),
            ("K=129", "num_gts"),
            ("tau_mini_s=0.003", "tau_mini_s"),
            ("intervals=[5, 2]", "intervals"),
            ("people.beta_lh=-1", "people.beta_lh"),
            ("eps_target=0", "eps_target"),
        ];
        for (set, field) in cases {
            let mut s = Scenario::default();
            s.set(set).unwrap();
            assert_eq!(s.validate().unwrap_err().field, field, "{set}");
        }
        let s = Scenario {
            area_m: f64::NAN,
            ..Scenario::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "area_m");
    }
}
