//! What the experiments are (SPEC §7): the seven experiments, their sweep points as typed
//! scenario overrides, the methods of SPEC §6 and the two protocols.

use host_sim::scenario::Scenario;
use onboard::blob::Method;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// One experiment of SPEC §7.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// Training return per episode at the four headline scenarios (and the headline table).
    RewardConvergence,
    /// LP/SP AoI and PSR per training episode at K=20, d=2000.
    AoiPsrConvergence,
    /// MA-HEAD-Net's reliance on the rule priors during training.
    RuleReliance,
    /// Final figures vs the area side d at K=40.
    VsArea,
    /// Final figures vs the burstiness ρ_λ = λH/λL at K=20, d=1000.
    VsBurstiness,
    /// Final figures vs the bandwidth W at K=20, d=1000.
    VsBandwidth,
    /// Final figures vs the checkpoint overhead ρ_oh at K=20, d=1000.
    VsOverhead,
    /// Robustness (not in the paper): final figures vs the GNSS error σ at K=20, d=1000;
    /// learned methods trained without faults.
    RobustnessGnss,
    /// Robustness: final figures vs the neighbour-report delivery probability p.
    RobustnessReports,
    /// Robustness: U = 3 with and without the loss of one UAV mid-mission.
    RobustnessLoss,
}

/// The four headline scenarios (the reward-convergence figure and the headline table).
pub const HEADLINE: [&str; 4] = [
    "paper-k20-a1000",
    "paper-k20-a1500",
    "paper-k40-a1000",
    "paper-k40-a1500",
];

/// The scenario the parameter sweeps vary.
const SWEEP_BASE: &str = "paper-k20-a1000";

/// The five scenarios whose rule reliance is plotted.
const RELIANCE_POINTS: [&str; 5] = [
    "paper-k20-a1000",
    "paper-k20-a1500",
    "paper-k20-a2000",
    "paper-k40-a1000",
    "paper-k40-a1500",
];

/// The scenario whose reliance is also shown per UAV and head.
const RELIANCE_DETAIL: &str = "paper-k40-a1500";

impl Experiment {
    /// Every experiment, in the order `all` runs them (the full-protocol priority order).
    pub const ALL: [Experiment; 7] = [
        Experiment::RewardConvergence,
        Experiment::VsArea,
        Experiment::AoiPsrConvergence,
        Experiment::RuleReliance,
        Experiment::VsOverhead,
        Experiment::VsBurstiness,
        Experiment::VsBandwidth,
    ];

    /// The robustness experiments (`trainer experiment robustness`), not part of `all`.
    pub const ROBUSTNESS: [Experiment; 3] = [
        Experiment::RobustnessGnss,
        Experiment::RobustnessReports,
        Experiment::RobustnessLoss,
    ];

    /// CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::RobustnessGnss => "robustness-gnss",
            Experiment::RobustnessReports => "robustness-reports",
            Experiment::RobustnessLoss => "robustness-loss",
            Experiment::RewardConvergence => "reward-convergence",
            Experiment::AoiPsrConvergence => "aoi-psr-convergence",
            Experiment::RuleReliance => "rule-reliance",
            Experiment::VsArea => "vs-area",
            Experiment::VsBurstiness => "vs-burstiness",
            Experiment::VsBandwidth => "vs-bandwidth",
            Experiment::VsOverhead => "vs-overhead",
        }
    }

    /// Parses a CLI name.
    pub fn from_name(name: &str) -> Option<Experiment> {
        Experiment::ALL
            .into_iter()
            .chain(Experiment::ROBUSTNESS)
            .find(|e| e.name() == name)
    }

    /// The sweep points.
    pub fn points(self) -> Vec<Point> {
        let base = |b: &str| Point::new(b, &[]);
        let sweep = |o: fn(f64) -> Override, values: &[f64]| {
            values
                .iter()
                .map(|&v| Point::new(SWEEP_BASE, &[o(v)]))
                .collect()
        };
        match self {
            Experiment::RewardConvergence => HEADLINE.iter().map(|b| base(b)).collect(),
            Experiment::AoiPsrConvergence => vec![base("paper-k20-a2000")],
            Experiment::RuleReliance => RELIANCE_POINTS.iter().map(|b| base(b)).collect(),
            Experiment::VsArea => [500, 1000, 1500, 2000]
                .iter()
                .map(|d| base(&format!("paper-k40-a{d}")))
                .collect(),
            Experiment::VsBurstiness => sweep(Override::Burstiness, &[2.0, 4.0, 6.0, 8.0, 10.0]),
            Experiment::VsBandwidth => sweep(Override::Bandwidth, &[0.5e6, 1e6, 2e6, 3e6, 5e6]),
            Experiment::VsOverhead => sweep(Override::Overhead, &[0.0, 0.02, 0.05, 0.10, 0.15]),
            Experiment::RobustnessGnss => sweep(Override::GnssSigma, &[0.0, 2.0, 5.0, 10.0, 20.0]),
            Experiment::RobustnessReports => sweep(Override::ReportP, &[1.0, 0.8, 0.5, 0.2]),
            Experiment::RobustnessLoss => vec![
                Point::new(SWEEP_BASE, &[Override::Uavs(3)]),
                Point::new(SWEEP_BASE, &[Override::Uavs(3), Override::LossMidway]),
            ],
        }
    }

    /// The methods it runs: every method of SPEC §6, except rule reliance (MA-HEAD-Net only,
    /// the one method whose gates learn).
    pub fn methods(self) -> Vec<MethodId> {
        match self {
            Experiment::RuleReliance => vec![MethodId::Learned(Method::MaHeadNet)],
            // Under faults MA-HEAD-Net is also trained with them.
            Experiment::RobustnessGnss
            | Experiment::RobustnessReports
            | Experiment::RobustnessLoss => {
                let mut v = MethodId::ALL.to_vec();
                v.push(MethodId::TrainedWithFaults(Method::MaHeadNet));
                v
            }
            _ => MethodId::ALL.to_vec(),
        }
    }

    /// The x axis of a sweep: (label with unit, value of a point).
    pub fn x_axis(self) -> (&'static str, fn(&Point) -> f64) {
        match self {
            Experiment::VsArea => ("area side d (m)", |p| p.area_m()),
            Experiment::VsBurstiness => ("burstiness ρ_λ = λH/λL", |p| p.sweep_value()),
            Experiment::VsBandwidth => ("bandwidth W (MHz)", |p| p.sweep_value() / 1e6),
            Experiment::VsOverhead => ("checkpoint overhead ρ_oh", |p| p.sweep_value()),
            Experiment::RobustnessGnss => ("GNSS error σ per axis (m)", |p| p.sweep_value()),
            Experiment::RobustnessReports => ("neighbour report delivery probability p", |p| {
                p.sweep_value()
            }),
            Experiment::RobustnessLoss => ("UAVs lost mid-mission (of U = 3)", |p| {
                f64::from(u8::from(p.has_fault()))
            }),
            _ => ("area side d (m)", |p| p.area_m()),
        }
    }

    /// The jobs, one per point × method × seed (seeds 1..=`seeds`).
    pub fn jobs(self, seeds: u64) -> Vec<Job> {
        let mut v = Vec::new();
        for point in self.points() {
            for &method in &self.methods() {
                for seed in 1..=seeds {
                    v.push(Job {
                        point: point.clone(),
                        method,
                        seed,
                    });
                }
            }
        }
        v
    }

    /// The point shown in more detail (rule reliance: per UAV and head), if any.
    pub fn detail_point(self) -> Option<&'static str> {
        (self == Experiment::RuleReliance).then_some(RELIANCE_DETAIL)
    }

    /// Whether its figures are training curves (per episode) rather than final figures.
    pub fn is_curve(self) -> bool {
        matches!(
            self,
            Experiment::RewardConvergence | Experiment::AoiPsrConvergence
        )
    }

    /// Whether its figures are final figures against a swept value.
    pub fn is_sweep(self) -> bool {
        matches!(
            self,
            Experiment::VsArea
                | Experiment::VsBurstiness
                | Experiment::VsBandwidth
                | Experiment::VsOverhead
                | Experiment::RobustnessGnss
                | Experiment::RobustnessReports
                | Experiment::RobustnessLoss
        )
    }

    /// Whether it is a robustness experiment (faults; collisions among its figures).
    pub fn is_robustness(self) -> bool {
        Experiment::ROBUSTNESS.contains(&self)
    }
}

/// A method of SPEC §6.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodId {
    /// Trained by `trainer`.
    Learned(Method),
    /// A host-sim heuristic, by its policy name.
    Heuristic(&'static str),
    /// Trained by `trainer` at the fault point itself, faults included (robustness only; at a
    /// point without faults it is the plain learned method).
    TrainedWithFaults(Method),
}

impl MethodId {
    /// Every method, in legend order (the index is its colour).
    pub const ALL: [MethodId; 9] = [
        MethodId::Learned(Method::MaHeadNet),
        MethodId::Learned(Method::Mappo),
        MethodId::Learned(Method::FixedGate),
        MethodId::Learned(Method::Happo),
        MethodId::Learned(Method::LstmMappo),
        MethodId::Heuristic("rule-only"),
        MethodId::Heuristic("aoi-sto-lite"),
        MethodId::Heuristic("aoi-hungarian"),
        MethodId::Heuristic("wi-lyap"),
    ];

    /// CLI and directory name.
    pub fn name(self) -> &'static str {
        match self {
            MethodId::Learned(m) => m.name(),
            MethodId::Heuristic(h) => h,
            MethodId::TrainedWithFaults(Method::MaHeadNet) => "ma-head-net-faults",
            MethodId::TrainedWithFaults(Method::Mappo) => "mappo-faults",
            MethodId::TrainedWithFaults(Method::FixedGate) => "fixed-gate-faults",
            MethodId::TrainedWithFaults(Method::Happo) => "happo-faults",
            MethodId::TrainedWithFaults(Method::LstmMappo) => "lstm-mappo-faults",
        }
    }

    /// The name the paper prints.
    pub fn label(self) -> &'static str {
        match self.name() {
            "ma-head-net" => "MA-HEAD-Net",
            "mappo" => "MAPPO",
            "fixed-gate" => "Fixed-Gate",
            "happo" => "HAPPO",
            "lstm-mappo" => "LSTM-MAPPO",
            "rule-only" => "Rule-Only",
            "aoi-sto-lite" => "AoI-STO-Lite",
            "aoi-hungarian" => "AoI-Hungarian",
            "wi-lyap" => "WI-Lyap",
            "ma-head-net-faults" => "MA-HEAD-Net (trained with faults)",
            other => other,
        }
    }

    /// Position in [`MethodId::ALL`] (the palette index; the fault-trained variant comes
    /// after them).
    pub fn index(self) -> usize {
        MethodId::ALL
            .iter()
            .position(|&m| m == self)
            .unwrap_or(MethodId::ALL.len())
    }

    /// Whether it is trained.
    pub fn is_learned(self) -> bool {
        self.learned_method().is_some()
    }

    /// The training method of a learned method.
    pub fn learned_method(self) -> Option<Method> {
        match self {
            MethodId::Learned(m) | MethodId::TrainedWithFaults(m) => Some(m),
            MethodId::Heuristic(_) => None,
        }
    }

    /// Parses a directory name.
    pub fn from_name(name: &str) -> Option<MethodId> {
        MethodId::ALL.into_iter().find(|m| m.name() == name)
    }
}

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

/// One (point, method, seed).
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Sweep point.
    pub point: Point,
    /// Method.
    pub method: MethodId,
    /// Seed (training run seed; the evaluation seeds derive from it).
    pub seed: u64,
}

impl Job {
    /// `<point>/<method>/seed<s>`, also the job's directory under `OUT/jobs/`.
    pub fn id(&self) -> String {
        format!("{}/{}/seed{}", self.point.id, self.method.name(), self.seed)
    }

    /// The job's directory.
    pub fn dir(&self, out: &Path) -> PathBuf {
        out.join("jobs").join(self.id())
    }

    /// For a learned job that does not train, the job whose exported policy it evaluates: a
    /// learned method at a fault point evaluates the policy trained at the point without the
    /// faults; the fault-trained variant at a point without faults is the plain method's.
    pub fn trained_by(&self) -> Option<Job> {
        match self.method {
            MethodId::Learned(_) if self.point.has_fault() => Some(Job {
                point: self.point.training_point(),
                method: self.method,
                seed: self.seed,
            }),
            MethodId::TrainedWithFaults(m) if !self.point.has_fault() => Some(Job {
                point: self.point.clone(),
                method: MethodId::Learned(m),
                seed: self.seed,
            }),
            _ => None,
        }
    }
}

/// Quick (CI smoke) or full (the paper's protocol) figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Protocol {
    /// Training episodes.
    pub episodes: u64,
    /// Slots per episode (training and evaluation).
    pub steps: usize,
    /// Greedy evaluation episodes per seed (held-out seeds).
    pub eval_episodes: u64,
}

impl Protocol {
    /// The paper's protocol: 1000 episodes of 1000 steps; 20 evaluation episodes per seed.
    pub const FULL: Protocol = Protocol {
        episodes: 1000,
        steps: 1000,
        eval_episodes: 20,
    };
    /// A smoke run that exercises every code path in CI time.
    pub const QUICK: Protocol = Protocol {
        episodes: 4,
        steps: 30,
        eval_episodes: 2,
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_point_equal_to_its_base_shares_the_base_jobs() {
        let bw = Experiment::VsBandwidth.points();
        assert_eq!(
            bw[1].id, "paper-k20-a1000",
            "W = 1 MHz is the base scenario"
        );
        assert_eq!(bw[0].id, "paper-k20-a1000__W-500000");
        assert_eq!(bw[0].scenario(None).unwrap().bandwidth_hz, 0.5e6);
        let oh = Experiment::VsOverhead.points();
        assert_eq!(oh[0].id, "paper-k20-a1000");
        assert_eq!(oh[3].scenario(Some(7)).unwrap().overhead_rho, 0.10);
        assert_eq!(oh[3].scenario(Some(7)).unwrap().slots, 7);
        let b = Experiment::VsBurstiness.points();
        assert!(b.iter().all(|p| p.id.contains("rho_lambda")));
    }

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

    #[test]
    fn robustness_points_train_without_their_faults() {
        let g = Experiment::RobustnessGnss.points();
        assert_eq!(g[0].id, "paper-k20-a1000", "σ = 0 is the base point");
        assert_eq!(g[3].id, "paper-k20-a1000__sigma_gnss-10");
        assert!(g[3].has_fault() && !g[0].has_fault());
        assert_eq!(g[3].training_point().id, "paper-k20-a1000");
        assert_eq!(g[3].scenario(None).unwrap().faults.gnss_sigma_m, 10.0);
        let r = Experiment::RobustnessReports.points();
        assert_eq!(r[0].id, "paper-k20-a1000", "p = 1 is the base point");
        let l = Experiment::RobustnessLoss.points();
        assert_eq!(l[0].id, "paper-k20-a1000__U-3");
        assert_eq!(l[1].id, "paper-k20-a1000__U-3__loss-0.5");
        assert_eq!(l[1].training_point(), l[0]);
        let s = l[1].scenario(None).unwrap();
        assert_eq!(
            (s.num_uavs, s.faults.loss_uav, s.faults.loss_slot),
            (3, Some(2), Some(500))
        );
        // Mid-mission of whatever episode length the protocol sets.
        assert_eq!(l[1].scenario(Some(30)).unwrap().faults.loss_slot, Some(15));
        let (_, x) = Experiment::RobustnessLoss.x_axis();
        assert_eq!((x(&l[0]), x(&l[1])), (0.0, 1.0));
        assert_eq!(
            Experiment::from_name("robustness-loss"),
            Some(Experiment::RobustnessLoss)
        );
        assert!(!Experiment::ALL.contains(&Experiment::RobustnessGnss));
        // The fault-trained variant trains at fault points and reuses the plain job elsewhere.
        let ft = MethodId::TrainedWithFaults(Method::MaHeadNet);
        let at = |p: &Point| Job {
            point: p.clone(),
            method: ft,
            seed: 1,
        };
        assert_eq!(at(&g[3]).trained_by(), None);
        assert_eq!(
            at(&g[0]).trained_by().unwrap().id(),
            "paper-k20-a1000/ma-head-net/seed1"
        );
        assert!(Experiment::RobustnessLoss.methods().contains(&ft));
        assert_eq!(ft.index(), 9);
    }
}
