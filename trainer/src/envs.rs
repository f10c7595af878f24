//! The training environments: several step in parallel (one thread per group), each with its
//! own seeded streams, so the data do not depend on the thread count; each collects its
//! transitions and its episode's figures and rule reliance.

use crate::fast::Acting;
use crate::hyper::{CriticInput, Hyper};
use crate::rollout::{global_state, RolloutPolicy, Step};
use host_sim::run::EpisodeSummary;
use host_sim::scenario::{Faults, Layout, Scenario};
use host_sim::sim::Env;
use onboard::mlp::Network;

/// What one environment returns from a collection: transitions, the bootstrap state (if the
/// episode goes on) and the finished episode (if it ended).
pub type Chunk = (Vec<Step>, Option<Vec<f32>>, Option<Finished>);

/// The faults of the training episode seeded `episode_seed` under fault randomization
/// ([`Hyper::fault_randomization`]; domain randomization over the fault fields, so that a
/// policy meets a lost partner, GNSS error and lost reports in training): each kind
/// independently with probability `p`: one UAV (uniform) lost at slot 1 (a quarter of
/// the losses: the UAV flies alone) or at a uniform slot of the episode; a GNSS error σ
/// uniform in [0, 10] m; reports delivered with a probability uniform in [0.5, 1]. Every draw
/// is made whatever the outcome, from the episode's fault stream, so the faults of an episode
/// depend on its seed alone.
pub fn randomized_faults(scenario: &Scenario, episode_seed: u64, p: f64) -> Faults {
    use host_sim::rng::{below, stream, uniform, Purpose};
    let mut rng = stream(episode_seed, 0xFA17, Purpose::Faults);
    let u: [f64; 6] = std::array::from_fn(|_| uniform(&mut rng));
    let uav = below(&mut rng, scenario.num_uavs.max(1) as u32) as usize;
    let slot = 1 + below(&mut rng, scenario.slots.max(1) as u32) as usize;
    let mut f = Faults::default();
    if u[0] < p && scenario.num_uavs > 1 {
        f.loss_uav = Some(uav);
        f.loss_slot = Some(if u[1] < 0.25 { 1 } else { slot });
    }
    if u[2] < p {
        f.gnss_sigma_m = 10.0 * u[3];
    }
    if u[4] < p {
        f.report_p = 0.5 + 0.5 * u[5];
    }
    f
}

/// One environment of the parallel set, with its episode bookkeeping.
pub struct EnvSlot {
    /// The simulator.
    pub env: Env,
    /// Global episode index.
    pub episode: u64,
    /// Σ (1 − ζ) per UAV and head over the episode, and the number of decisions.
    pub reliance: Vec<[f64; 3]>,
    /// Decisions summed in `reliance`.
    pub decisions: u64,
    /// Recurrent state per UAV (zeros at episode start; LSTM actors only).
    pub rnn: Vec<(Vec<f32>, Vec<f32>)>,
    /// How the critic's state encodes AoI.
    critic_input: CriticInput,
    /// Whether reaching T is a truncation (bootstrapped) rather than a terminal state.
    bootstrap_time_limit: bool,
}

/// A finished episode: its figures and mean rule reliance per UAV and head.
#[derive(Debug, Clone, PartialEq)]
pub struct Finished {
    /// Figures.
    pub summary: EpisodeSummary,
    /// Mean 1 − ζ per UAV and head.
    pub reliance: Vec<[f64; 3]>,
}

impl EnvSlot {
    /// Starts episode `episode` of `scenario` (seeded from the run seed), recording what the
    /// protocol `hyper` asks for (critic input, time-limit bootstrap).
    pub fn new(
        scenario: &Scenario,
        run_seed: u64,
        episode: u64,
        hyper: &Hyper,
    ) -> crate::error::Result<Self> {
        let seed = host_sim::rng::episode_seed(run_seed, episode);
        let faults = hyper.fault_randomization > 0.0 && scenario.faults.is_off();
        let pool = hyper.train_layouts > 0 && scenario.layout == Layout::Random;
        let env = if faults || pool {
            let mut s = scenario.clone();
            if faults {
                s.faults = randomized_faults(scenario, seed, hyper.fault_randomization);
            }
            if pool {
                // A pool of N training layouts: fixed layouts 1…N in turn.
                s.layout = Layout::Fixed;
                s.layout_seed = 1 + episode % hyper.train_layouts;
            }
            Env::new(&s, seed)?
        } else {
            Env::new(scenario, seed)?
        };
        Ok(EnvSlot {
            env,
            episode,
            reliance: vec![[0.0; 3]; scenario.num_uavs],
            decisions: 0,
            rnn: Vec::new(),
            critic_input: hyper.critic_input,
            bootstrap_time_limit: hyper.bootstrap_time_limit,
        })
    }

    /// Runs up to `steps` slots (fewer if the episode ends); returns the transitions and, if
    /// the episode did not end (or ended at the time limit with `bootstrap_time_limit`), the
    /// bootstrap state.
    pub fn collect(&mut self, net: &Acting, steps: usize, run_seed: u64) -> Chunk {
        if self.rnn.is_empty() {
            let h = net.actor(0).dims().hidden;
            self.rnn = vec![(vec![0.0; h], vec![0.0; h]); self.reliance.len()];
        }
        let mut pol = RolloutPolicy::new(net, &mut self.rnn, false, self.critic_input);
        let mut out = Vec::with_capacity(steps);
        for _ in 0..steps {
            if self.env.done() {
                break;
            }
            let r = self.env.step(&mut pol, false);
            // Reaching T ends the mission, not the task the stationary onboard policy solves.
            let truncated = r.done && self.bootstrap_time_limit && r.t >= self.env.scenario().slots;
            for (u, a) in pol.last.iter().enumerate() {
                for h in 0..3 {
                    self.reliance[u][h] += 1.0 - f64::from(a.zeta[h]);
                }
            }
            self.decisions += 1;
            out.push(Step {
                agents: std::mem::take(&mut pol.last),
                state: std::mem::take(&mut pol.last_state),
                reward: r.reward as f32,
                done: r.done && !truncated,
            });
        }
        if self.env.done() {
            let n = self.decisions.max(1) as f64;
            let summary = EpisodeSummary::from_totals(
                self.episode,
                host_sim::rng::episode_seed(run_seed, self.episode),
                self.env.totals(),
            );
            let reliance = self
                .reliance
                .iter()
                .map(|r| [r[0] / n, r[1] / n, r[2] / n])
                .collect();
            let boot = out
                .last()
                .is_some_and(|s| !s.done)
                .then(|| self.state_now());
            (out, boot, Some(Finished { summary, reliance }))
        } else {
            let s = self.state_now();
            (out, Some(s), None)
        }
    }

    /// The global state of the environment's current state (the bootstrap state).
    fn state_now(&mut self) -> Vec<f32> {
        let p = self.env.params().clone();
        global_state(self.env.current_views(), &p, self.critic_input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Over 4 000 episodes each fault kind comes up at its rate (binomial, ±4σ), every draw is
    /// a valid scenario, a quarter of the losses are from slot 1, and the same seed gives the
    /// same faults.
    #[test]
    fn randomized_faults_have_their_rates_and_are_valid() {
        let s = Scenario::load("paper-k20-a1000").unwrap();
        let (n, p) = (4000u64, 0.2);
        let (mut loss, mut first, mut gnss, mut reports) = (0u64, 0u64, 0u64, 0u64);
        for e in 0..n {
            let seed = host_sim::rng::episode_seed(7, e);
            let f = randomized_faults(&s, seed, p);
            assert_eq!(f, randomized_faults(&s, seed, p));
            assert!(randomized_faults(&s, seed, 0.0).is_off());
            let mut t = s.clone();
            t.faults = f;
            t.validate().unwrap();
            if let (Some(u), Some(slot)) = (f.loss_uav, f.loss_slot) {
                assert!(u < s.num_uavs && (1..=s.slots).contains(&slot));
                loss += 1;
                first += u64::from(slot == 1);
            }
            if f.gnss_sigma_m > 0.0 {
                assert!(f.gnss_sigma_m <= 10.0);
                gnss += 1;
            }
            if f.report_p < 1.0 {
                assert!(f.report_p >= 0.5);
                reports += 1;
            }
        }
        let sd = (n as f64 * p * (1.0 - p)).sqrt();
        for (what, k) in [("loss", loss), ("gnss", gnss), ("reports", reports)] {
            let z = (k as f64 - n as f64 * p) / sd;
            assert!(z.abs() < 4.0, "{what}: {k} of {n}");
        }
        let q = first as f64 / loss as f64;
        assert!((0.18..0.32).contains(&q), "slot-1 losses {first} of {loss}");
    }

    /// A scenario with its own faults trains at them: randomization only fills a fault-free one.
    #[test]
    fn a_scenario_with_faults_keeps_them() {
        let mut s = Scenario::load("paper-k20-a1000").unwrap();
        s.faults.gnss_sigma_m = 3.0;
        let h = Hyper::default_profile();
        assert!(h.fault_randomization > 0.0);
        for e in 0..50 {
            let slot = EnvSlot::new(&s, 1, e, &h).unwrap();
            assert_eq!(slot.env.scenario().faults, s.faults);
        }
    }

    /// With `train_layouts` = N the training episodes fly fixed layouts 1…N in turn (layout
    /// 1 the paper's); with 0 every episode its own; with a fixed scenario the setting does
    /// nothing.
    #[test]
    fn a_pool_of_training_layouts_cycles_the_fixed_layouts() {
        let paper = Scenario::load("paper-k20-a1000").unwrap();
        let fixed = |n: u64| {
            let mut f = paper.clone();
            f.layout_seed = n;
            host_sim::sim::layout(&f)
        };
        let mut s = paper.clone();
        s.set("layout=random").unwrap();
        let h = |n: u64| Hyper {
            train_layouts: n,
            ..Hyper::default_profile()
        };
        let at = |n: u64, e: u64| EnvSlot::new(&s, 3, e, &h(n)).unwrap().env.gt_layout();
        for e in 0..6 {
            assert_eq!(at(3, e), fixed(1 + e % 3), "episode {e}");
        }
        assert_eq!(at(1, 5), fixed(1));
        let fresh: std::collections::HashSet<Vec<u64>> = (0..6)
            .map(|e| at(0, e).iter().map(|g| g.0.to_bits()).collect())
            .collect();
        assert_eq!(fresh.len(), 6);
        assert!((0..6).all(|e| at(0, e) != fixed(1)));
        let slot = EnvSlot::new(&paper, 3, 4, &h(3)).unwrap();
        assert_eq!(slot.env.gt_layout(), fixed(1));
    }
}
