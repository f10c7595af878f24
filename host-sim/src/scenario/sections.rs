//! The scenario's sections: the reward coefficients, the trajectory mask's collision rule, the
//! liveness monitor and the faults, each a TOML table of [`super::Scenario`] with its defaults.

use serde::{Deserialize, Serialize};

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

/// Faults the paper does not model: a UAV lost mid-mission, GNSS error, lossy neighbour
/// reports. All off by default, so the paper's figures are unchanged; when off, nothing is
/// drawn and nothing is written (`faults` is left out of every serialized scenario).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Faults {
    /// A UAV (by index) that leaves the network at the start of slot [`Faults::loss_slot`]
    /// (set both or neither).
    pub loss_uav: Option<usize>,
    /// The slot (counted from 1) at whose start [`Faults::loss_uav`] is lost.
    pub loss_slot: Option<usize>,
    /// Per-slot probability that each UAV still flying is lost (at slot start).
    pub loss_hazard: f64,
    /// Standard deviation of each UAV's GNSS position error per axis, m: every slot each UAV
    /// sees (and reports) its true position plus independent Gaussian errors.
    pub gnss_sigma_m: f64,
    /// Probability that a neighbour's report reaches a UAV in a slot; otherwise the UAV keeps
    /// the last one it received, one slot older.
    pub report_p: f64,
    /// The loss timeout, slots: a UAV drops a neighbour whose last report is older than this
    /// from its view, and a lost UAV, which holds its position from the slot it falls silent,
    /// lands (leaves the airspace) this many slots after its last report. Default 10 (10 s at
    /// τ = 1 s, PX4's data-link loss timeout `COM_DL_LOSS_T`).
    pub loss_timeout_slots: usize,
}

/// [`Faults::loss_timeout_slots`]'s default.
pub const DEFAULT_LOSS_TIMEOUT_SLOTS: usize = 10;

impl Default for Faults {
    fn default() -> Self {
        Faults {
            loss_uav: None,
            loss_slot: None,
            loss_hazard: 0.0,
            gnss_sigma_m: 0.0,
            report_p: 1.0,
            loss_timeout_slots: DEFAULT_LOSS_TIMEOUT_SLOTS,
        }
    }
}

impl Faults {
    /// Whether every fault is off (the paper's model).
    pub fn is_off(&self) -> bool {
        *self == Faults::default()
    }
}

/// How the trajectory mask keeps UAVs apart (`onboard::mask`): a departure from the paper,
/// recorded in every serialized scenario (and so in every manifest).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Collision {
    /// The default: no two UAVs come closer than d_safe, whatever the policy
    /// (`onboard::CollisionRule::Reachable`).
    #[default]
    Reachable,
    /// The paper's `eq:action_masking` (d_safe from the neighbours' current positions), which
    /// lets two UAVs that move at once collide; for reproducing the paper.
    Paper,
}

impl Collision {
    /// The onboard rule.
    pub fn rule(self) -> onboard::CollisionRule {
        match self {
            Collision::Reachable => onboard::CollisionRule::Reachable,
            Collision::Paper => onboard::CollisionRule::Paper,
        }
    }

    /// The name in scenario files and results (`reachable`, `paper`).
    pub fn name(self) -> &'static str {
        self.rule().name()
    }
}

/// The action masks' choices (SPEC §3 step 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Masking {
    /// The trajectory mask's collision rule (`mask.collision = "reachable" | "paper"`).
    pub collision: Collision,
    /// The per-pair, per-slot risk p that the difference of two UAVs' GNSS errors exceeds the
    /// masks' margin k(p) √2 σ, k(p) = √(−2 ln p) (`mask.gnss_risk`, in (0, 1); default 10⁻⁶,
    /// k = 5.26). Only matters with GNSS error (`faults.gnss_sigma_m` > 0). Left out of
    /// serialized scenarios while it is the default, so those stay byte-identical to the ones
    /// written before the field.
    #[serde(skip_serializing_if = "is_default_risk")]
    pub gnss_risk: f64,
}

impl Default for Masking {
    fn default() -> Self {
        Masking {
            collision: Collision::Reachable,
            gnss_risk: DEFAULT_GNSS_RISK,
        }
    }
}

/// [`Masking::gnss_risk`]'s default, 10⁻⁶ (`onboard::params::DEFAULT_GNSS_RISK`).
pub const DEFAULT_GNSS_RISK: f64 = 1e-6;

fn is_default_risk(p: &f64) -> bool {
    *p == DEFAULT_GNSS_RISK
}

impl Masking {
    /// What a scenario written before the field existed was run with: the paper's mask.
    pub fn before_the_field() -> Self {
        Masking {
            collision: Collision::Paper,
            ..Masking::default()
        }
    }

    /// k(p) = √(−2 ln p) of [`Masking::gnss_risk`], in f64 (the onboard constant is its f32).
    pub fn gnss_k(&self) -> f64 {
        (-2.0 * self.gnss_risk.ln()).sqrt()
    }
}

/// The onboard liveness monitor (`onboard::monitor`): off by default, as in the paper's
/// protocol (training and the experiments); `host-sim run` and `compare` turn it on, as the
/// shipped runtime has it. Left out of every serialized scenario while it is the default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MonitorConfig {
    /// Whether the monitor runs.
    pub enabled: bool,
    /// N, slots without progress that make a stall.
    pub stall_slots: u16,
    /// M, slots the rule prior keeps control after a stall.
    pub handover_slots: u16,
    /// Displacement that counts as progress, m.
    pub still_m: f64,
    /// LP AoI above which a GT is stale, s (standing still while one is, serving none, is a
    /// stall).
    pub stale_aoi_s: f64,
    /// Whether a lost partner hands a learned policy's UAV to the rule prior until the partner
    /// reports again.
    pub lost_partner: bool,
    /// Report age, slots, from which a partner counts as lost.
    pub report_age_slots: u16,
}

impl Default for MonitorConfig {
    fn default() -> Self {
        let m = onboard::params::MonitorParams::OFF;
        MonitorConfig {
            enabled: m.enabled,
            stall_slots: m.stall_slots,
            handover_slots: m.handover_slots,
            still_m: f64::from(m.still_m),
            stale_aoi_s: f64::from(m.stale_aoi_s),
            lost_partner: m.lost_partner,
            report_age_slots: m.report_age_slots,
        }
    }
}

impl MonitorConfig {
    /// Whether it is the default (off, the shipped thresholds).
    pub fn is_default(&self) -> bool {
        *self == MonitorConfig::default()
    }

    /// The onboard thresholds.
    pub fn params(&self) -> onboard::params::MonitorParams {
        onboard::params::MonitorParams {
            enabled: self.enabled,
            stall_slots: self.stall_slots,
            handover_slots: self.handover_slots,
            still_m: self.still_m as f32,
            stale_aoi_s: self.stale_aoi_s as f32,
            lost_partner: self.lost_partner,
            report_age_slots: self.report_age_slots,
        }
    }
}

/// Where the GTs stand. The paper says only that they are "randomly deployed"; its
/// experiments keep one layout per scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// One layout for every episode, drawn from `layout_seed` (the paper's experiments; a
    /// scenario file or manifest without `layout` is fixed).
    #[default]
    Fixed,
    /// Each episode draws its own GT positions and types (with the scenario's type shares)
    /// from its episode seed, so seed streams that are disjoint (training, validation,
    /// held-out evaluation) fly disjoint layouts.
    Random,
}

impl Layout {
    /// Whether it is the fixed layout (left out of serialized scenarios, so they stay
    /// byte-identical to those written before the field).
    pub fn is_fixed(&self) -> bool {
        *self == Layout::Fixed
    }

    /// The name in scenario files and `--set layout=…`.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Fixed => "fixed",
            Layout::Random => "random",
        }
    }
}
