//! The network simulator: one slot in the order of SPEC §3.
//!
//! 1. MMPP states switch; the slot's arrivals are drawn with their mini-slots.
//! 2. Every UAV's local view is built from the state at slot start.
//! 3. `onboard` computes the masks from each view (the one definition the UAV itself uses).
//! 4. The policy decides; masked decisions are replaced by the safe action and counted; two
//!    UAVs on one GT: the higher coverage SINR keeps it.
//! 5. Mini-slots: checkpoints every L_int mini-slots, one SP per checkpoint, LP segments coded
//!    separately (`eq:tau_required`, `eq:SentBits`, `eq:HPSP_AoI`, `eq:LTS_AoI`).
//! 6. UAVs move (`eq:trajectory`) and spend energy (`eq:energy_update`).
//! 7. Reward (paper Section IV-A-4) and the objective term of P1.
//! 8. The episode ends at T or when a UAV's energy falls below E_min.
//!
//! AoI is kept as the generation time g* of the last delivered packet of each class: at any
//! time T the AoI is T − g*, which is exactly the recursion of `eq:HPSP_AoI` and `eq:LTS_AoI`
//! (reset to T_end − g on delivery, + τ_mini per mini-slot otherwise).
//!
//! Files, one step each: `arrivals` (1), `views` (2–3), `decisions` (4), `service` (5),
//! `motion` (6), `reward` (7); [`report`] holds what a slot and an episode report, `state`
//! what persists between slots. This file holds the environment and the slot's order.

mod arrivals;
mod decisions;
mod faults;
mod motion;
pub mod report;
mod reward;
mod service;
mod state;
mod views;

pub use faults::FaultEvents;
pub use motion::energy_update;
pub use report::{EpisodeTotals, GtSlot, SlotReport, UavSlot};

use crate::fbl::q_inv;
use crate::policy::{Decision, Policy};
use crate::rng::{below, stream, uniform, Purpose, Rng};
use crate::scenario::{Layout, Scenario, ScenarioError};
use crate::traffic::GtType;
use onboard::channel::{linear_to_db, Channel};
use onboard::mask::Masks;
use onboard::LocalView;
use state::{Arrival, Gt, Report, Service, Uav};
use std::collections::VecDeque;

/// The simulated network of one episode.
pub struct Env {
    sc: Scenario,
    params: onboard::Params,
    ch: Channel<f64>,
    q_inv_eps: f64,
    minislots: usize,
    gts: Vec<Gt>,
    uavs: Vec<Uav>,
    t: usize,
    done: bool,
    rng_mmpp: Rng,
    rng_arrivals: Rng,
    rng_decoding: Rng,
    rng_policy: Rng,
    rng_faults: Rng,
    totals: EpisodeTotals,
    /// Last report each UAV received from each other UAV, `[receiver · U + sender]`.
    reports: Vec<Report>,
    /// Whether each UAV still flies (for the policies).
    active: Vec<bool>,
    /// Whether the bound of each ordered pair held at slot start, `[u · U + j]`: j is in u's
    /// view and their true offset is within j's margin of the believed one, or j is out of
    /// u's radius (physics keeps them apart). All true without faults.
    bounds: Vec<bool>,
    /// Whether each UAV's own bound held at slot start: its GNSS error within k σ on each axis
    /// (`onboard::mask::own_margin_m`), which keeps it in the area and its clamp within the
    /// mask's rounding budget. A lost UAV's is true (it flies nothing). All true without faults.
    own_bounds: Vec<bool>,
    /// True positions at slot start.
    starts: Vec<(f64, f64)>,
    // Scratch, reused every slot.
    views: Vec<LocalView>,
    masks: Vec<Masks>,
    decisions: Vec<Decision>,
    arrivals: Vec<Arrival>,
    /// The arrivals as drawn (GT order), and the count per mini-slot, for the sort.
    drawn: Vec<Arrival>,
    per_minislot: Vec<u32>,
    gain: Vec<f64>,
    /// The FBL terms of each UAV's last link SINR (reused while it stays the same).
    capacity: Vec<crate::fbl::Capacity>,
    /// Received power of each UAV at each GT as the onboard side computes it (f32, `[U·K]`).
    power: Vec<f32>,
    /// Covered GT indices of each UAV this slot (ascending).
    covered: Vec<Vec<usize>>,
    service: Vec<Service>,
    sp_pending: Vec<bool>,
    sp_key: Vec<f64>,
    sp_in_flight: Vec<bool>,
}

/// The fixed GT layout of a scenario ([`Layout::Fixed`]), drawn from `layout_seed`: positions
/// uniform in the area; types by share, rounded (K = 20 → 14/4/2), shuffled over the GT
/// indices.
pub fn layout(sc: &Scenario) -> Vec<(f64, f64, GtType)> {
    layout_from(sc, stream(sc.layout_seed, 0, Purpose::Layout))
}

/// The GT layout an episode of seed `episode_seed` flies: the fixed one, or with
/// [`Layout::Random`] its own, drawn from the episode seed's layout stream (sub-stream 1, so
/// it never repeats a fixed layout `layout_seed = N`).
pub fn episode_layout(sc: &Scenario, episode_seed: u64) -> Vec<(f64, f64, GtType)> {
    match sc.layout {
        Layout::Fixed => layout(sc),
        Layout::Random => layout_from(sc, stream(episode_seed, 1, Purpose::Layout)),
    }
}

/// GT positions and types drawn from `rng`: uniform in the area; types by share, rounded
/// (K = 20 → 14/4/2), shuffled over the GT indices.
fn layout_from(sc: &Scenario, mut rng: Rng) -> Vec<(f64, f64, GtType)> {
    let k = sc.num_gts;
    let people = ((sc.type_shares[0] * k as f64).round() as usize).min(k);
    let responders = ((sc.type_shares[1] * k as f64).round() as usize).min(k - people);
    let mut kinds: Vec<GtType> = (0..k)
        .map(|i| {
            if i < people {
                GtType::People
            } else if i < people + responders {
                GtType::Responder
            } else {
                GtType::Sensor
            }
        })
        .collect();
    for i in (1..k).rev() {
        let j = below(&mut rng, (i + 1) as u32) as usize;
        kinds.swap(i, j);
    }
    kinds
        .into_iter()
        .map(|kind| {
            let x = uniform(&mut rng) * sc.area_m;
            let y = uniform(&mut rng) * sc.area_m;
            (x, y, kind)
        })
        .collect()
}

/// UAV start positions ([`Scenario::start_positions`]).
pub fn start_positions(sc: &Scenario) -> Vec<(f64, f64)> {
    sc.start_positions()
}

impl Env {
    /// A new episode of `scenario` with traffic, decoding and policy randomness from `seed`.
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Env, ScenarioError> {
        scenario.validate()?;
        let sc = scenario.clone();
        let mut rng_mmpp = stream(seed, 0, Purpose::Mmpp);
        let gts: Vec<Gt> = episode_layout(&sc, seed)
            .into_iter()
            .map(|(x, y, kind)| {
                let mmpp = sc.mmpp(kind);
                let high = uniform(&mut rng_mmpp) < mmpp.stationary_high();
                let lp_tracked = mmpp.p_lp > 0.0 && mmpp.mean_rate() > 0.0;
                let sp_tracked = mmpp.p_lp < 1.0 && mmpp.mean_rate() > 0.0;
                Gt {
                    x,
                    y,
                    kind,
                    per_slot: mmpp.per_slot(sc.tau_s),
                    mmpp,
                    high,
                    lp: VecDeque::with_capacity(usize::from(sc.q_max_lp)),
                    lp_sent_bits: 0.0,
                    sp: None,
                    g_lp: 0.0,
                    g_sp: 0.0,
                    lp_tracked,
                    sp_tracked,
                }
            })
            .collect();
        let uavs: Vec<Uav> = start_positions(&sc)
            .into_iter()
            .map(|(x, y)| Uav {
                x,
                y,
                energy_j: sc.e_init_j,
                lost: false,
                lost_at: 0,
                sent: Report { x, y, slot: 0 },
                gnss_err: (0.0, 0.0),
            })
            .collect();
        // Before the first slot every UAV knows every start position.
        let reports = (0..uavs.len())
            .flat_map(|_| {
                uavs.iter().map(|a| Report {
                    x: a.x,
                    y: a.y,
                    slot: 0,
                })
            })
            .collect();
        let params = sc.onboard_params();
        let k = sc.num_gts;
        let u = sc.num_uavs;
        Ok(Env {
            ch: sc.channel::<f64>(),
            q_inv_eps: q_inv(sc.eps_target),
            minislots: sc.minislots(),
            gts,
            uavs,
            t: 0,
            done: false,
            rng_mmpp,
            rng_arrivals: stream(seed, 0, Purpose::Arrivals),
            rng_decoding: stream(seed, 0, Purpose::Decoding),
            rng_policy: stream(seed, 0, Purpose::Policy),
            rng_faults: stream(seed, 0, Purpose::Faults),
            totals: EpisodeTotals::default(),
            reports,
            active: vec![true; u],
            bounds: vec![true; u * u],
            own_bounds: vec![true; u],
            starts: Vec::with_capacity(u),
            views: (0..u)
                .map(|i| LocalView::new(i as u8, 0.0, 0.0, 0.0))
                .collect(),
            masks: Vec::with_capacity(u),
            decisions: vec![Decision::default(); u],
            arrivals: Vec::new(),
            drawn: Vec::new(),
            per_minislot: Vec::new(),
            gain: vec![0.0; u * k],
            capacity: vec![crate::fbl::Capacity::of(f64::NAN); u],
            power: Vec::with_capacity(u * k),
            covered: vec![Vec::with_capacity(k); u],
            service: vec![Service::default(); u],
            sp_pending: vec![false; k],
            sp_key: vec![0.0; k],
            sp_in_flight: vec![false; k],
            params,
            sc,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.sc
    }

    /// The onboard constants.
    pub fn params(&self) -> &onboard::Params {
        &self.params
    }

    /// Slots simulated so far.
    pub fn t(&self) -> usize {
        self.t
    }

    /// Whether the episode is over.
    pub fn done(&self) -> bool {
        self.done
    }

    /// Totals so far.
    pub fn totals(&self) -> &EpisodeTotals {
        &self.totals
    }

    /// Current UAV positions and energies (x, y, E).
    pub fn uav_states(&self) -> Vec<(f64, f64, f64)> {
        self.uavs.iter().map(|u| (u.x, u.y, u.energy_j)).collect()
    }

    /// Whether each UAV still flies (false once lost).
    pub fn active(&self) -> Vec<bool> {
        self.uavs.iter().map(|u| !u.lost).collect()
    }

    /// GT positions and types.
    pub fn gt_layout(&self) -> Vec<(f64, f64, GtType)> {
        self.gts.iter().map(|g| (g.x, g.y, g.kind)).collect()
    }

    /// The local views of the last simulated slot (state at that slot's start).
    pub fn views(&self) -> &[LocalView] {
        &self.views
    }

    /// The local views of the current state (what the next slot's policy will see, before that
    /// slot's arrivals), e.g. to bootstrap a value estimate after the last simulated slot.
    pub fn current_views(&mut self) -> &[LocalView] {
        let now = self.t as f64 * self.sc.tau_s;
        self.build_views(now);
        &self.views
    }

    /// LP and SP AoI of a GT at time `now` (`None` where the class is untracked).
    fn aoi(g: &Gt, now: f64) -> (Option<f64>, Option<f64>) {
        (
            g.lp_tracked.then_some(now - g.g_lp),
            g.sp_tracked.then_some(now - g.g_sp),
        )
    }

    /// Simulates one slot with `policy`, in the order of the module docs. With `details`, the
    /// report carries per-UAV and per-GT records (for traces); without, those vectors stay
    /// empty and the slot allocates nothing.
    pub fn step(&mut self, policy: &mut dyn Policy, details: bool) -> SlotReport {
        let t = self.t + 1;
        let slot_start = (t - 1) as f64 * self.sc.tau_s;
        // 1. Traffic.
        let generated = self.draw_traffic();
        // Faults at slot start (nothing drawn when they are off).
        let faults = self.apply_faults(t);
        // 2–3. Views and masks.
        self.build_views(slot_start);
        self.compute_masks();
        // 4. Decisions, masks enforced, conflicts resolved.
        let decided = self.decide(policy, t, details);
        let mask_violations = self.enforce_masks();
        self.resolve_conflicts();
        self.tell_served(policy);
        self.start_service();
        // 5. Mini-slot service.
        let delivered = self.serve_minislots(slot_start);
        // The trace's SINR is the one the service used: slot-start positions (before step 6).
        let sinr_db: Vec<Option<f64>> = if details {
            (0..self.uavs.len())
                .map(|u| {
                    self.service[u]
                        .sched
                        .map(|k| linear_to_db(self.realized_sinr(u, k)))
                })
                .collect()
        } else {
            Vec::new()
        };
        // 6. Motion and energy.
        let (uav_slots, boundary) = self.move_and_spend(details, &decided, &sinr_db);
        // 7. Reward and objective at slot end.
        let score = self.score(t, delivered, boundary, details);
        // 8. Termination.
        self.t = t;
        self.done = t >= self.sc.slots || score.energy_out;
        let tot = &mut self.totals;
        tot.slots = t;
        tot.ret += score.reward;
        tot.objective_sum += score.objective;
        tot.delivered[0] += u64::from(delivered[0]);
        tot.delivered[1] += u64::from(delivered[1]);
        tot.generated[0] += u64::from(generated[0]);
        tot.generated[1] += u64::from(generated[1]);
        tot.collisions += u64::from(score.collision_pairs / 2);
        tot.collisions_within_bounds += u64::from(score.within_bounds);
        tot.bound_misses += u64::from(score.bound_misses);
        tot.own_bound_misses += u64::from(score.own_bound_misses);
        tot.boundary += u64::from(boundary);
        tot.energy_violation |= score.energy_violation;
        tot.mask_violations += u64::from(mask_violations);
        SlotReport {
            t,
            reward: score.reward,
            objective: score.objective,
            delivered,
            generated,
            collision_pairs: score.collision_pairs,
            boundary,
            energy_violation: score.energy_violation,
            mask_violations,
            own_bound_misses: score.own_bound_misses,
            done: self.done,
            uavs: uav_slots,
            gts: score.gts,
            faults,
        }
    }
}
