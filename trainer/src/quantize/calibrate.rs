//! Calibration: observations from host-sim rollouts of the float policy itself, the actors'
//! activation ranges on them, and the quantization of every actor.

use super::{quantize_actor, QuantPolicy, Ranges};
use host_sim::model::FloatPolicy;
use host_sim::policy::{F32Policy, Policy, SlotContext};
use host_sim::rng::Rng;
use host_sim::run::run_episodes;
use host_sim::scenario::Scenario;
use onboard::mlp::dense_f32;
use onboard::obs::observe;

/// Records the observations every UAV sees while the float policy flies.
struct Recorder {
    inner: F32Policy,
    dims: onboard::mlp::Dims,
    obs: Vec<Vec<Vec<f32>>>,
}

impl Policy for Recorder {
    fn name(&self) -> &str {
        "calibration"
    }
    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [onboard::Decision]) {
        for (u, v) in ctx.views.iter().enumerate() {
            let mut o = vec![0.0f32; onboard::MAX_OBS];
            let n = observe(v, ctx.params, self.dims.layout, self.dims.n_uav, &mut o);
            o.truncate(n);
            self.obs[u].push(o);
        }
        self.inner.act(ctx, rng, out);
    }
}

/// Observations per UAV from `episodes` rollouts of `slots` slots of the float policy.
pub fn rollout_observations(
    p: &FloatPolicy,
    scenario: &Scenario,
    episodes: u64,
    slots: usize,
    seed: u64,
) -> crate::error::Result<Vec<Vec<Vec<f32>>>> {
    let mut s = scenario.clone();
    s.slots = slots.min(s.slots).max(1);
    let mut rec = Recorder {
        inner: F32Policy::new("calibration".into(), p.clone()),
        dims: p.dims,
        obs: vec![Vec::new(); s.num_uavs],
    };
    rec.inner.check_scenario(&s)?;
    run_episodes(&s, &mut rec, episodes, seed, None)?;
    Ok(rec.obs)
}

/// Activation ranges of actor `a` over observations `obs`.
pub fn ranges(p: &FloatPolicy, a: usize, obs: &[Vec<f32>]) -> Ranges {
    let d = p.dims;
    let act = &p.actors[a];
    let h = d.hidden;
    let mut r = Ranges {
        input: (0.0, 0.0),
        h1_max: 0.0,
        h2_max: 0.0,
    };
    let (mut h1, mut h2) = (vec![0.0f32; h], vec![0.0f32; h]);
    for o in obs {
        for &x in o {
            r.input.0 = r.input.0.min(x);
            r.input.1 = r.input.1.max(x);
        }
        dense_f32(&act.w1, &act.b1, o, &mut h1, true);
        dense_f32(&act.w2, &act.b2, &h1, &mut h2, true);
        r.h1_max = h1.iter().fold(r.h1_max, |m, &x| m.max(x));
        r.h2_max = h2.iter().fold(r.h2_max, |m, &x| m.max(x));
    }
    r
}

/// Calibrates on rollouts and quantizes every actor. Actor a is calibrated on the
/// observations of the UAVs it flies (UAV a, or every UAV for a shared actor).
pub fn quantize_policy(
    p: &FloatPolicy,
    scenario: &Scenario,
    episodes: u64,
    slots: usize,
    seed: u64,
) -> crate::error::Result<QuantPolicy> {
    let obs = rollout_observations(p, scenario, episodes, slots, seed)?;
    let actors = (0..p.actors.len())
        .map(|a| {
            let data: Vec<Vec<f32>> = if p.actors.len() == 1 {
                obs.concat()
            } else {
                obs[a].clone()
            };
            quantize_actor(p, a, &ranges(p, a, &data), &data)
        })
        .collect();
    Ok(QuantPolicy {
        dims: p.dims,
        method: p.method,
        intervals: p.intervals.clone(),
        actors,
    })
}

/// The int8 blob of any float policy, calibrated on `episodes` rollouts of `slots` slots:
/// format 3 for the paper's MLP ([`quantize_policy`]), format 4 for a GT-set network
/// ([`super::set`]).
pub fn quantized_blob(
    p: &FloatPolicy,
    scenario: &Scenario,
    episodes: u64,
    slots: usize,
    seed: u64,
) -> crate::error::Result<Vec<u8>> {
    if p.set.is_none() {
        return Ok(quantize_policy(p, scenario, episodes, slots, seed)?.to_blob());
    }
    let obs = rollout_observations(p, scenario, episodes, slots, seed)?;
    let q = super::set::quantize_set_actors(p, &obs).expect("a set policy has set actors");
    Ok(q.to_blob())
}
