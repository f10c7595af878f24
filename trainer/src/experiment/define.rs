//! What the experiments are (SPEC §7): the seven experiments of the paper and the three
//! robustness experiments, their points (`point`), methods (`method`), jobs and protocols.

use onboard::blob::Method;

pub use super::method::MethodId;
pub use super::point::{Override, Point};
use std::path::{Path, PathBuf};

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

/// Seeds at a headline scenario under the protocol's seed plan ([`Seeds::Protocol`]): ten
/// (issue 39: with seed spreads of 0.6–15 times the episode noise, five seeds left verdicts
/// near an interval's edge; the t-interval on ten seed means covers ≥ 93 %, docs/results.md).
pub const HEADLINE_SEEDS: u64 = 10;

/// Seeds at every other point (the sweeps' and the robustness experiments') under the
/// protocol's seed plan.
pub const OTHER_SEEDS: u64 = 3;

/// How many seeds (1..=n) each (point, method) of an experiment gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seeds {
    /// [`HEADLINE_SEEDS`] at the four headline scenarios in every experiment of the paper that
    /// has them (reward convergence, vs area, and the sweep points equal to their base),
    /// [`OTHER_SEEDS`] elsewhere and in the robustness experiments (SPEC §7 asks 3 and 1; the
    /// experiments' second round asks 10 and 3 to rank learned methods, ARCHITECTURE.md).
    Protocol,
    /// `n` at every point of every experiment.
    Each(u64),
}

impl Seeds {
    /// The number of seeds of `exp` at `point`.
    pub fn at(self, exp: Experiment, point: &Point) -> u64 {
        match self {
            Seeds::Each(n) => n,
            Seeds::Protocol if !exp.is_robustness() && HEADLINE.contains(&point.id.as_str()) => {
                HEADLINE_SEEDS
            }
            Seeds::Protocol => OTHER_SEEDS,
        }
    }

    /// The CLI flag that gives this plan (empty for the protocol's).
    pub fn flag(self) -> String {
        match self {
            Seeds::Protocol => String::new(),
            Seeds::Each(n) => format!(" --seeds {n}"),
        }
    }
}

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
            Experiment::RobustnessLoss => {
                ("UAVs lost mid-mission (U = 3, the loss at slot T/2)", |p| {
                    f64::from(u8::from(p.has_fault()))
                })
            }
            _ => ("area side d (m)", |p| p.area_m()),
        }
    }

    /// Names of the x positions of a categorical sweep (the lost-UAV figure); empty for a
    /// numeric one.
    pub fn x_categories(self) -> Vec<String> {
        match self {
            Experiment::RobustnessLoss => {
                vec!["none".into(), "one".into()]
            }
            _ => vec![],
        }
    }

    /// The jobs, one per point × method × seed (seeds 1..=`seeds.at(point)`).
    pub fn jobs(self, seeds: Seeds) -> Vec<Job> {
        let mut v = Vec::new();
        for point in self.points() {
            for &method in &self.methods() {
                for seed in 1..=seeds.at(self, &point) {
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
    /// faults. The fault-trained variant always trains at its own point (at a point without
    /// faults, without any): it reads another observation layout than the plain method.
    pub fn trained_by(&self) -> Option<Job> {
        match self.method {
            MethodId::Learned(_) if self.point.has_fault() => Some(Job {
                point: self.point.training_point(),
                method: self.method,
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
    /// The trainer version whose results count ([`crate::train::TRAINER_VERSION`] unless
    /// `--collect --trainer-version` gathers an earlier trainer's jobs; jobs are only ever
    /// trained at the current one).
    pub trainer_version: u32,
}

impl Protocol {
    /// The paper's protocol: 1000 episodes of 1000 steps; 20 evaluation episodes per seed.
    pub const FULL: Protocol = Protocol {
        episodes: 1000,
        steps: 1000,
        eval_episodes: 20,
        trainer_version: crate::train::TRAINER_VERSION,
    };
    /// A smoke run that exercises every code path in CI time.
    pub const QUICK: Protocol = Protocol {
        episodes: 4,
        steps: 30,
        eval_episodes: 2,
        trainer_version: crate::train::TRAINER_VERSION,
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
        // The fault-trained variant trains at every point (layout 2), the plain one only
        // where there is no fault.
        let ft = MethodId::TrainedWithFaults(Method::MaHeadNet);
        let at = |p: &Point, method| Job {
            point: p.clone(),
            method,
            seed: 1,
        };
        assert_eq!(at(&g[3], ft).trained_by(), None);
        assert_eq!(at(&g[0], ft).trained_by(), None);
        assert_eq!(ft.obs_layout(), onboard::obs::ObsLayout::V3);
        let plain = MethodId::Learned(Method::MaHeadNet);
        assert_eq!(plain.obs_layout(), onboard::obs::ObsLayout::V3);
        assert_eq!(
            at(&g[3], plain).trained_by().unwrap().id(),
            "paper-k20-a1000/ma-head-net/seed1"
        );
        assert!(Experiment::RobustnessLoss.methods().contains(&ft));
        assert_eq!(ft.index(), 9);
    }

    #[test]
    fn protocol_seed_plan_gives_the_headline_scenarios_ten_seeds_in_the_paper_experiments() {
        let seeds_at = |e: Experiment| -> Vec<(String, u64)> {
            e.points()
                .iter()
                .map(|p| (p.id.clone(), Seeds::Protocol.at(e, p)))
                .collect()
        };
        let n = |v: &[(String, u64)]| v.iter().map(|&(_, n)| n).collect::<Vec<_>>();
        assert_eq!(
            n(&seeds_at(Experiment::RewardConvergence)),
            [10, 10, 10, 10]
        );
        assert_eq!(n(&seeds_at(Experiment::VsArea)), [3, 10, 10, 3]);
        assert_eq!(n(&seeds_at(Experiment::VsBandwidth)), [3, 10, 3, 3, 3]);
        assert_eq!(n(&seeds_at(Experiment::VsOverhead)), [10, 3, 3, 3, 3]);
        assert_eq!(n(&seeds_at(Experiment::VsBurstiness)), [3; 5]);
        assert_eq!(n(&seeds_at(Experiment::AoiPsrConvergence)), [3]);
        assert_eq!(n(&seeds_at(Experiment::RuleReliance)), [10, 10, 3, 10, 10]);
        // Not the robustness experiments, though their base point is a headline scenario.
        assert_eq!(n(&seeds_at(Experiment::RobustnessGnss)), [3; 5]);
        // The jobs follow the plan; a uniform count overrides it everywhere.
        let jobs = Experiment::VsArea.jobs(Seeds::Protocol);
        assert_eq!(jobs.len(), 9 * 26);
        assert!(jobs
            .iter()
            .any(|j| j.id() == "paper-k40-a1500/mappo/seed10"));
        assert!(jobs.iter().any(|j| j.id() == "paper-k40-a500/mappo/seed3"));
        assert!(!jobs.iter().any(|j| j.id() == "paper-k40-a500/mappo/seed4"));
        assert_eq!(Experiment::VsArea.jobs(Seeds::Each(2)).len(), 9 * 8);
        assert_eq!(
            Seeds::Each(5).at(
                Experiment::RobustnessGnss,
                &Experiment::RobustnessGnss.points()[0]
            ),
            5
        );
        assert_eq!(
            (Seeds::Protocol.flag(), Seeds::Each(2).flag()),
            (String::new(), " --seeds 2".into())
        );
    }
}
