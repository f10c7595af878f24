//! Rollouts through `onboard`'s f32 path: the transitions PPO learns from, the critic's global
//! state, and the policies that act for training ([`RolloutPolicy`]) and evaluation
//! ([`SnapshotPolicy`]). The environments they step are in [`crate::envs`].

use crate::fast::Acting;
pub use crate::fast::Snapshot;
use crate::hyper::CriticInput;
use crate::net::MASKED;
use host_sim::policy::{Decision, Policy, SlotContext};
use host_sim::rng::Rng;
use onboard::decide::{decide_with, Selection};
use onboard::mlp::Network;
use onboard::obs::{clean, gt_features, observe, own_features};
use onboard::{LocalView, Params};

/// One agent's part of a transition.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentStep {
    /// Observation.
    pub obs: Vec<f32>,
    /// Unit-strength priors (sch | tra | int).
    pub prior: Vec<f32>,
    /// Additive masks (0 or [`MASKED`]), same layout.
    pub mask: Vec<f32>,
    /// Chosen actions: GT, move, interval index.
    pub actions: [u32; 3],
    /// log π_old(a | o) as the rollout computed it.
    pub logp: f32,
    /// Gates ζ.
    pub zeta: [f32; 3],
    /// Recurrent state (h, c) before the step (LSTM actors; empty otherwise).
    pub state: (Vec<f32>, Vec<f32>),
    /// Whether the UAV still flew (a lost UAV's decision is not executed: the update gives
    /// its rows no weight).
    pub active: bool,
}

/// One transition of the swarm.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Per agent.
    pub agents: Vec<AgentStep>,
    /// Global state for the critic.
    pub state: Vec<f32>,
    /// Shared reward r_t.
    pub reward: f32,
    /// Whether the episode ended with this step.
    pub done: bool,
}

/// The critic's global state: every UAV's own-status features, then every GT's six
/// observation features from the origin (absolute positions; GTs lie inside the area, so the
/// observation's [−1, 1] clamp is the [0, 1] of an absolute position), both from
/// [`onboard::obs`]; the two AoI entries per [`CriticInput`] (clipped as the observation, or
/// ln(1 + Δ/Δ_th) unclipped).
pub fn global_state(views: &[LocalView], p: &Params, input: CriticInput) -> Vec<f32> {
    let mut s = Vec::with_capacity(state_dim(views.len(), views[0].gts.len()));
    for v in views {
        s.extend(own_features(v, p));
    }
    for g in &views[0].gts {
        let mut f = gt_features(g, p, 0.0, 0.0);
        if input == CriticInput::LogAoi {
            let log = |a: f32, th: f32| clean((a / th).max(0.0).ln_1p(), 0.0, f32::MAX);
            f[2] = log(g.aoi_lp_s, p.aoi_th_lp_s);
            f[3] = log(g.aoi_sp_s, p.aoi_th_sp_s);
        }
        s.extend(f);
    }
    s
}

/// Length of the global state.
pub fn state_dim(n_uav: usize, n_gt: usize) -> usize {
    3 * n_uav + 6 * n_gt
}

/// log Σ exp over allowed entries (f64).
fn log_prob(logits: &[f32], allowed: impl Fn(usize) -> bool, a: usize) -> f64 {
    let max = logits
        .iter()
        .enumerate()
        .filter(|(i, _)| allowed(*i))
        .map(|(_, &z)| f64::from(z))
        .fold(f64::NEG_INFINITY, f64::max);
    let lse = logits
        .iter()
        .enumerate()
        .filter(|(i, _)| allowed(*i))
        .map(|(_, &z)| (f64::from(z) - max).exp())
        .sum::<f64>()
        .ln()
        + max;
    f64::from(logits[a]) - lse
}

/// The rollout policy: every UAV samples from `onboard::decide` on the f32 actor (or, for an
/// LSTM actor, from the same masked heads after its recurrent cell) and records what the
/// gradient side needs.
pub struct RolloutPolicy<'a> {
    net: &'a Acting,
    /// Recurrent state per UAV (LSTM actors).
    rnn: &'a mut [(Vec<f32>, Vec<f32>)],
    /// Sample (training) or take the argmax (evaluation).
    greedy: bool,
    /// How the recorded global state encodes AoI.
    critic_input: CriticInput,
    /// The record of the last `act`.
    pub last: Vec<AgentStep>,
    /// Global state of the last `act`.
    pub last_state: Vec<f32>,
}

impl<'a> RolloutPolicy<'a> {
    /// Wraps the current weights and the UAVs' recurrent states.
    pub fn new(
        net: &'a Acting,
        rnn: &'a mut [(Vec<f32>, Vec<f32>)],
        greedy: bool,
        critic_input: CriticInput,
    ) -> Self {
        RolloutPolicy {
            net,
            rnn,
            greedy,
            critic_input,
            last: Vec::new(),
            last_state: Vec::new(),
        }
    }

    fn act_lstm(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]) {
        let Some(cells) = &self.net.lstm else { return };
        let greedy = self.greedy;
        for (u, d) in out.iter_mut().enumerate() {
            let view = &ctx.views[u];
            let ai = if self.net.actors.len() > u { u } else { 0 };
            let (a, cell) = (&self.net.actors[ai], &cells[ai]);
            let dims = a.dims();
            let h = dims.hidden;
            let mut obs = vec![0.0f32; onboard::MAX_OBS];
            let n = observe(view, ctx.params, dims.layout, dims.n_uav, &mut obs);
            obs.truncate(n);
            let masks = onboard::mask::compute(view, ctx.params);
            let (hs, cs) = &mut self.rnn[u];
            let before = (hs.clone(), cs.clone());
            let mut x1 = vec![0.0f32; h];
            a.layers[0].apply(&obs, &mut x1, true);
            cell.step(&x1, hs, cs);
            let mut x2 = vec![0.0f32; h];
            a.layers[1].apply(hs, &mut x2, true);
            let mut z = vec![0.0f32; dims.out()];
            a.layers[2].apply(&x2, &mut z, false);
            let sch = &z[..dims.n_sch()];
            let tra = &z[dims.tra_offset()..dims.int_offset()];
            let int = &z[dims.int_offset()..dims.gate_offset()];
            let mut pick = |l: &[f32], m: Option<&[bool]>| {
                if greedy {
                    onboard::decide::argmax_allowed(l, m)
                } else {
                    onboard::decide::sample_allowed(l, m, &mut *rng)
                }
            };
            let gt = pick(sch, Some(masks.sch())).unwrap_or(masks.no_gt());
            let mv = pick(tra, Some(&masks.tra()[..])).unwrap_or(0);
            let iv = pick(int, None).unwrap_or(dims.n_int - 1);
            *d = Decision {
                gt,
                mv,
                interval: iv,
            };
            let (ms, mt) = (masks.sch(), masks.tra());
            let lp = log_prob(sch, |i| ms[i], gt)
                + log_prob(tra, |i| mt[i], mv)
                + log_prob(int, |_| true, iv);
            let mut mask: Vec<f32> = ms.iter().map(|&m| if m { 0.0 } else { MASKED }).collect();
            mask.extend(mt.iter().map(|&m| if m { 0.0 } else { MASKED }));
            mask.extend(std::iter::repeat_n(0.0, dims.n_int));
            self.last.push(AgentStep {
                obs,
                prior: vec![0.0; mask.len()],
                mask,
                actions: [gt as u32, mv as u32, iv as u32],
                logp: lp as f32,
                zeta: [1.0; 3],
                state: before,
                active: ctx.active.get(u).copied().unwrap_or(true),
            });
        }
        self.last_state = global_state(ctx.views, ctx.params, self.critic_input);
    }
}

impl Policy for RolloutPolicy<'_> {
    fn name(&self) -> &str {
        "rollout"
    }

    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]) {
        self.last.clear();
        if self.net.lstm.is_some() {
            return self.act_lstm(ctx, rng, out);
        }
        for (u, d) in out.iter_mut().enumerate() {
            let view = &ctx.views[u];
            let actor = self.net.actor(u);
            let sel = if self.greedy {
                Selection::Greedy
            } else {
                Selection::Sample(&mut *rng)
            };
            // The shape at the view's K (a GT-set actor serves any K ≤ K_max).
            let Some(dims) = actor.dims_for(view.num_gts()) else {
                continue; // what `decide` refuses
            };
            if ctx.params.intervals.len() != dims.n_int {
                continue;
            }
            // Observation, masks and unit priors once per agent-step: the record needs them,
            // and `decide_with` on them (the priors scaled to κ bit for bit, see
            // `Priors::scaled`) is exactly `decide`.
            let mut obs = vec![0.0f32; onboard::MAX_OBS];
            let n = observe(view, ctx.params, dims.layout, dims.n_uav, &mut obs);
            obs.truncate(n);
            let unit = onboard::prior::compute(view, ctx.params, [1.0; 3]);
            let kappa = if actor.uses_priors() {
                actor.kappa()
            } else {
                [0.0; 3]
            };
            let masks = onboard::mask::compute(view, ctx.params);
            let o = decide_with(&actor, &obs, masks, unit.scaled(kappa), sel);
            *d = o.decision;
            let mut prior = unit.sch().to_vec();
            prior.extend_from_slice(unit.tra());
            prior.extend_from_slice(unit.int());
            let sch = o.masks.sch();
            let tra = o.masks.tra();
            let mut mask: Vec<f32> = sch.iter().map(|&m| if m { 0.0 } else { MASKED }).collect();
            mask.extend(tra.iter().map(|&m| if m { 0.0 } else { MASKED }));
            mask.extend(std::iter::repeat_n(0.0, dims.n_int));
            let dd = o.decision;
            let lp = log_prob(o.fused.sch(), |i| sch[i], dd.gt)
                + log_prob(o.fused.tra(), |i| tra[i], dd.mv)
                + log_prob(o.fused.int(), |_| true, dd.interval);
            self.last.push(AgentStep {
                obs,
                prior,
                mask,
                actions: [dd.gt as u32, dd.mv as u32, dd.interval as u32],
                logp: lp as f32,
                zeta: o.gates,
                state: (Vec::new(), Vec::new()),
                active: ctx.active.get(u).copied().unwrap_or(true),
            });
        }
        self.last_state = global_state(ctx.views, ctx.params, self.critic_input);
    }
}

/// A [`Snapshot`] as a host-sim policy (greedy or sampled), owning its recurrent state; used to
/// evaluate policies the onboard runtime cannot fly (LSTM-MAPPO).
pub struct SnapshotPolicy {
    net: Acting,
    hidden: usize,
    rnn: Vec<(Vec<f32>, Vec<f32>)>,
    greedy: bool,
    name: String,
}

impl SnapshotPolicy {
    /// Wraps a snapshot.
    pub fn new(name: String, snap: &Snapshot, greedy: bool) -> Self {
        SnapshotPolicy {
            net: Acting::new(snap),
            hidden: snap.policy.dims.hidden,
            rnn: Vec::new(),
            greedy,
            name,
        }
    }
}

impl Policy for SnapshotPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    fn begin_episode(&mut self) {
        self.rnn.clear();
    }

    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]) {
        if self.rnn.is_empty() {
            let h = self.hidden;
            self.rnn = vec![(vec![0.0; h], vec![0.0; h]); ctx.views.len()];
        }
        RolloutPolicy::new(
            &self.net,
            &mut self.rnn,
            self.greedy,
            CriticInput::ClippedAoi,
        )
        .act(ctx, rng, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use host_sim::scenario::Scenario;
    use onboard::view::GtStatus;

    /// The trainer's greedy rollout (observation, masks and priors once per step, the fast
    /// network, `decide_with`) flies the same episodes as host-sim's `model-f32` policy
    /// (`onboard::decide` on `F32Actor`), slot for slot, for a network with priors and one
    /// without, with learned logits as large as the priors, so that both decide.
    #[test]
    fn greedy_rollout_is_onboard_decide() {
        let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
        s.set("T=120").unwrap();
        for method in [
            onboard::blob::Method::MaHeadNet,
            onboard::blob::Method::Mappo,
        ] {
            let dims = s.dims(32);
            let mut fp =
                crate::init::float_policy(dims, method, s.intervals.clone(), s.num_uavs, 4)
                    .unwrap();
            // Policy rows scaled so that learned logits and priors weigh alike; the gates stay
            // near ½, so the fused logits depend on both.
            let g = dims.gate_offset() * 32;
            for a in fp.actors.iter_mut() {
                a.w3[..g].iter_mut().for_each(|w| *w *= 40.0);
                a.kappa = [3.0, 0.7, 1.9];
            }
            let snap = Snapshot::mlp(fp.clone());
            let mut ours = SnapshotPolicy::new("ours".into(), &snap, true);
            let mut theirs = host_sim::policy::F32Policy::new("theirs".into(), fp);
            let a = host_sim::run::run_episodes(&s, &mut ours, 3, 17, None).unwrap();
            let b = host_sim::run::run_episodes(&s, &mut theirs, 3, 17, None).unwrap();
            assert_eq!(a, b, "{method:?}");
        }
    }

    /// The same for a GT-set policy: the rollout's input-major set actor flies host-sim's
    /// `model-f32` (`onboard::setnet::F32SetActor`) slot for slot, on random layouts.
    #[test]
    fn greedy_set_rollout_is_onboard_decide() {
        let mut s = Scenario::builtin("paper-k20-a1000").unwrap();
        s.set("T=120").unwrap();
        s.set("layout=random").unwrap();
        let mut dims = s.dims(32);
        dims.layout = onboard::obs::ObsLayout::V3;
        let method = onboard::blob::Method::MaHeadNet;
        let mut fp =
            crate::init::float_set_policy(dims, 16, 8, method, s.intervals.clone(), s.num_uavs, 4)
                .unwrap();
        for a in &mut fp.set.as_mut().unwrap().actors {
            a.layers[4].0.iter_mut().for_each(|w| *w *= 40.0);
            a.layers[3].0.iter_mut().for_each(|w| *w *= 5.0);
            a.kappa = [3.0, 0.7, 1.9];
        }
        let snap = Snapshot::mlp(fp.clone());
        let mut ours = SnapshotPolicy::new("ours".into(), &snap, true);
        let mut theirs = host_sim::policy::F32Policy::new("theirs".into(), fp);
        let a = host_sim::run::run_episodes(&s, &mut ours, 3, 17, None).unwrap();
        let b = host_sim::run::run_episodes(&s, &mut theirs, 3, 17, None).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn global_state_is_the_own_and_absolute_gt_features() {
        let s = Scenario::builtin("paper-k20-a1000").unwrap();
        let p = s.onboard_params();
        // d = 1000 m, E_init, Δ_th from the scenario.
        let (th_lp, th_sp) = (p.aoi_th_lp_s, p.aoi_th_sp_s);
        let mut a = LocalView::new(0, 250.0, 500.0, p.e_init_j / 2.0);
        let b = LocalView::new(1, 1000.0, 0.0, p.e_init_j);
        let g = GtStatus {
            x: 100.0,
            y: 900.0,
            aoi_lp_s: 3.0 * th_lp,
            aoi_sp_s: 20.0 * th_sp,
            q_lp: p.q_max_lp / 2,
            q_sp: 1,
        };
        a.gts.push(g).unwrap();
        let views = [a, b];
        let clipped = global_state(&views, &p, CriticInput::ClippedAoi);
        let want = [
            0.25, 0.5, 0.5, 1.0, 0.0, 1.0, // UAVs
            0.1, 0.9, 3.0, 10.0, 0.5, 1.0, // the GT, AoI clipped at 10 thresholds
        ];
        assert_eq!(clipped.len(), state_dim(2, 1));
        for (i, (x, w)) in clipped.iter().zip(want).enumerate() {
            assert!((x - w).abs() < 1e-6, "entry {i}: {x} vs {w}");
        }
        let log = global_state(&views, &p, CriticInput::LogAoi);
        assert!((log[8] - 4f32.ln()).abs() < 1e-6);
        assert!(
            (log[9] - 21f32.ln()).abs() < 1e-5,
            "not clipped: {}",
            log[9]
        );
        assert_eq!(log[..8], clipped[..8]);
    }
}
