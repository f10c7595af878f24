//! Sweep points: a built-in scenario with typed overrides, the paper's sweep variables and the
//! faults, and the point a learned method is trained at.

use crate::error::{Error, Result};
use host_sim::scenario::Scenario;

/// The scenario the parameter sweeps vary (for the tests).
#[cfg(test)]
const SWEEP_BASE: &str = "paper-k20-a1000";

/// One scenario change of a sweep point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Override {
    /// ρ_λ = λH/λL ([`Scenario::burstiness`]).
    Burstiness(f64),
    /// W, Hz ([`Scenario::bandwidth_hz`]).
    Bandwidth(f64),
    /// ρ_oh ([`Scenario::overhead_rho`]).
    Overhead(f64),
    /// U, the number of UAVs.
    Uavs(usize),
    /// GNSS error σ per axis, m (a fault).
    GnssSigma(f64),
    /// Neighbour report delivery probability (a fault).
    ReportP(f64),
    /// The last UAV is lost mid-mission, at the start of slot ⌈T/2⌉ (a fault; the value is
    /// the fraction ½ of the episode).
    LossMidway,
}

impl Override {
    /// The field's short name (its `--set` alias), used in the point's directory name.
    pub fn key(self) -> &'static str {
        match self {
            Override::Burstiness(_) => "rho_lambda",
            Override::Bandwidth(_) => "W",
            Override::Overhead(_) => "rho_oh",
            Override::Uavs(_) => "U",
            Override::GnssSigma(_) => "sigma_gnss",
            Override::ReportP(_) => "p_report",
            Override::LossMidway => "loss",
        }
    }

    /// The value it sets.
    pub fn value(self) -> f64 {
        match self {
            Override::Burstiness(v)
            | Override::Bandwidth(v)
            | Override::Overhead(v)
            | Override::GnssSigma(v)
            | Override::ReportP(v) => v,
            Override::Uavs(n) => n as f64,
            Override::LossMidway => 0.5,
        }
    }

    /// Whether it is a fault (learned methods are trained without it and evaluated with it).
    pub fn is_fault(self) -> bool {
        matches!(
            self,
            Override::GnssSigma(_) | Override::ReportP(_) | Override::LossMidway
        )
    }

    /// Sets the field in `s`.
    pub fn apply(self, s: &mut Scenario) {
        match self {
            Override::Burstiness(v) => s.burstiness = Some(v),
            Override::Bandwidth(v) => s.bandwidth_hz = v,
            Override::Overhead(v) => s.overhead_rho = v,
            Override::Uavs(n) => s.num_uavs = n,
            Override::GnssSigma(v) => s.faults.gnss_sigma_m = v,
            Override::ReportP(v) => s.faults.report_p = v,
            Override::LossMidway => {
                s.faults.loss_uav = Some(s.num_uavs.saturating_sub(1));
                s.faults.loss_slot = Some(s.slots.div_ceil(2).max(1));
            }
        }
    }
}

/// A sweep point: a built-in scenario with some fields overridden.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Directory name: the base name, then `__<key>-<value>` for each override that changes
    /// the scenario (an override equal to the base value adds nothing, so such a point *is*
    /// the base point and shares its jobs).
    pub id: String,
    /// Built-in scenario name.
    pub base: String,
    /// The overrides, applied in order.
    pub set: Vec<Override>,
}

impl Point {
    /// The point of built-in scenario `base` with `set` applied.
    pub fn new(base: &str, set: &[Override]) -> Point {
        let mut id = base.to_string();
        if let Some(mut s) = Scenario::builtin(base) {
            for &o in set {
                let before = s.clone();
                o.apply(&mut s);
                if s != before {
                    id = format!("{id}__{}-{}", o.key(), o.value());
                }
            }
        }
        Point {
            id,
            base: base.to_string(),
            set: set.to_vec(),
        }
    }

    /// The scenario, with `slots` overriding the episode length.
    pub fn scenario(&self, slots: Option<usize>) -> Result<Scenario> {
        let mut s = Scenario::builtin(&self.base)
            .ok_or_else(|| Error::Config(format!("{}: not a built-in scenario", self.base)))?;
        // The episode length first: an override may depend on it (the mid-mission loss).
        if let Some(t) = slots {
            s.slots = t;
        }
        for o in &self.set {
            o.apply(&mut s);
        }
        s.validate()?;
        Ok(s)
    }

    /// The swept value: the last override's (NaN for a point without one).
    pub fn sweep_value(&self) -> f64 {
        self.set.last().map_or(f64::NAN, |o| o.value())
    }

    /// The area side d, m.
    pub fn area_m(&self) -> f64 {
        Scenario::builtin(&self.base).map_or(f64::NAN, |s| s.area_m)
    }

    /// Whether it has a fault that changes the scenario.
    pub fn has_fault(&self) -> bool {
        self.training_point().id != self.id
    }

    /// The point learned methods are trained at: this one without its faults.
    pub fn training_point(&self) -> Point {
        let kept: Vec<Override> = self.set.iter().copied().filter(|o| !o.is_fault()).collect();
        Point::new(&self.base, &kept)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::Experiment;

    #[test]
    fn an_override_is_the_scenario_field_its_set_alias_names() {
        // Each typed override gives the scenario `--set <alias>=<value>` gives.
        for e in [
            Experiment::VsBurstiness,
            Experiment::VsBandwidth,
            Experiment::VsOverhead,
            Experiment::RobustnessGnss,
            Experiment::RobustnessReports,
        ] {
            for p in e.points() {
                let o = p.set[0];
                let mut by_set = Scenario::builtin(&p.base).unwrap();
                by_set.set(&format!("{}={}", o.key(), o.value())).unwrap();
                assert_eq!(p.scenario(None).unwrap(), by_set, "{}", p.id);
            }
        }
    }

    #[test]
    fn a_bad_override_is_refused_by_the_scenario_check() {
        let p = Point::new(SWEEP_BASE, &[Override::Bandwidth(-1.0)]);
        assert_eq!(p.id, "paper-k20-a1000__W--1");
        assert!(matches!(p.scenario(None), Err(Error::Scenario(_))));
    }
}
