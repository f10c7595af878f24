//! The training environments: several step in parallel (one thread per group), each with its
//! own seeded streams, so the data do not depend on the thread count; each collects its
//! transitions and its episode's figures and rule reliance.

use crate::fast::Acting;
use crate::hyper::{CriticInput, Hyper};
use crate::rollout::{global_state, RolloutPolicy, Step};
use host_sim::run::EpisodeSummary;
use host_sim::scenario::Scenario;
use host_sim::sim::Env;
use onboard::mlp::Network;

/// What one environment returns from a collection: transitions, the bootstrap state (if the
/// episode goes on) and the finished episode (if it ended).
pub type Chunk = (Vec<Step>, Option<Vec<f32>>, Option<Finished>);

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
        let env = Env::new(scenario, host_sim::rng::episode_seed(run_seed, episode))?;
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
