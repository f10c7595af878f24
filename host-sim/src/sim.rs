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

use crate::energy::total_power_w;
use crate::fbl::{q_inv, segment_bits, sp_minislots, sp_time_s};
use crate::policy::{Decision, Policy, SlotContext};
use crate::rng::{below, stream, uniform, Purpose, Rng};
use crate::scenario::{Scenario, ScenarioError};
use crate::traffic::{poisson, GtType, Mmpp};
use onboard::channel::{horizontal_distance, linear_to_db, Channel};
use onboard::mask::{self, Masks, Transmitter, Transmitter::Own};
use onboard::moves::{DIRECTIONS, HOVER};
use onboard::view::{GtStatus, Neighbor};
use onboard::LocalView;
use std::collections::VecDeque;

/// Positions may leave the area by this much through rounding (f32 mask, f64 motion); the
/// simulator clamps such residue. Anything larger is a boundary violation.
const BOUNDARY_TOLERANCE_M: f64 = 1e-3;

#[derive(Debug, Clone)]
struct Lp {
    g: f64,
    bits: f64,
}

#[derive(Debug, Clone, Copy)]
struct Sp {
    g: f64,
    bits: f64,
}

/// One GT: fixed position and type, MMPP state, buffers and AoI bookkeeping.
#[derive(Debug, Clone)]
struct Gt {
    x: f64,
    y: f64,
    kind: GtType,
    mmpp: Mmpp,
    high: bool,
    lp: VecDeque<Lp>,
    /// B^sent: decoded bits of the head LP so far.
    lp_sent_bits: f64,
    sp: Option<Sp>,
    /// Generation time of the last delivered LP / SP (g* = 0 at start).
    g_lp: f64,
    g_sp: f64,
    lp_tracked: bool,
    sp_tracked: bool,
}

/// One UAV.
#[derive(Debug, Clone, Copy)]
struct Uav {
    x: f64,
    y: f64,
    energy_j: f64,
}

#[derive(Debug, Clone, Copy)]
struct Arrival {
    minislot: u32,
    gt: u32,
    lp: bool,
    bits: f64,
}

#[derive(Debug, Clone, Copy)]
struct Flight {
    gt: usize,
    end: usize,
    sp: Sp,
}

#[derive(Debug, Clone, Copy)]
struct Segment {
    end: usize,
    bits: f64,
}

/// Per-UAV mini-slot service state within one slot.
#[derive(Debug, Clone, Default)]
struct Service {
    sched: Option<usize>,
    interval: usize,
    next_cp: usize,
    flight: Option<Flight>,
    seg: Option<Segment>,
    lp_bits: f64,
    sp_served: Vec<usize>,
}

/// What happened to one UAV in a slot (for traces and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct UavSlot {
    /// Position at slot start, m.
    pub x: f64,
    /// Position at slot start, m.
    pub y: f64,
    /// Energy after the slot, J.
    pub energy_j: f64,
    /// Executed trajectory action.
    pub mv: usize,
    /// Flight speed, m/s.
    pub speed: f64,
    /// Scheduled GT after conflict resolution.
    pub gt: Option<usize>,
    /// Checkpoint interval, mini-slots.
    pub interval: u16,
    /// Realized SINR of the scheduled link, dB.
    pub sinr_db: Option<f64>,
    /// Bits of LP segments decoded in the slot.
    pub lp_bits: f64,
    /// GTs whose SP this UAV delivered in the slot.
    pub sp_served: Vec<usize>,
    /// The policy's decision as written (before masking and conflict resolution).
    pub decided: Decision,
    /// The masks the decision was checked against.
    pub masks: Masks,
}

/// State of one GT at slot end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtSlot {
    /// LP AoI, s (`None` where untracked).
    pub aoi_lp: Option<f64>,
    /// SP AoI, s (`None` where untracked).
    pub aoi_sp: Option<f64>,
    /// LP queue length.
    pub q_lp: usize,
    /// SP buffer occupancy (0 or 1).
    pub q_sp: usize,
    /// MMPP state is high.
    pub high: bool,
}

/// The outcome of one slot.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotReport {
    /// Slot t, counted from 1.
    pub t: usize,
    /// Reward r_t.
    pub reward: f64,
    /// Objective term of P1 at slot end: Σ_k (Δ^LP_k/Δ^LP_th + Δ^SP_k/Δ^SP_th).
    pub objective: f64,
    /// LPs / SPs delivered in the slot.
    pub delivered: [u32; 2],
    /// LPs / SPs generated in the slot.
    pub generated: [u32; 2],
    /// Ordered UAV pairs closer than d_safe after the move (the paper's I^coll).
    pub collision_pairs: u32,
    /// Whether a UAV ended outside the area (I^b).
    pub boundary: bool,
    /// Whether the energy penalty I^e applies.
    pub energy_violation: bool,
    /// Decisions that the masks did not allow (replaced by the safe action).
    pub mask_violations: u32,
    /// Whether the episode is over.
    pub done: bool,
    /// Per-UAV details (filled when details were requested).
    pub uavs: Vec<UavSlot>,
    /// Per-GT state at slot end (filled when details were requested).
    pub gts: Vec<GtSlot>,
}

/// Totals of one episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodeTotals {
    /// Slots simulated.
    pub slots: usize,
    /// Σ r_t.
    pub ret: f64,
    /// Σ over slots of the P1 term.
    pub objective_sum: f64,
    /// Σ over slots and LP-tracked GTs of Δ^LP, and the count of terms.
    pub aoi_lp_sum: f64,
    /// Number of LP AoI terms.
    pub aoi_lp_n: u64,
    /// Σ over slots and SP-tracked GTs of Δ^SP.
    pub aoi_sp_sum: f64,
    /// Number of SP AoI terms.
    pub aoi_sp_n: u64,
    /// Delivered LPs and SPs.
    pub delivered: [u64; 2],
    /// Generated LPs and SPs.
    pub generated: [u64; 2],
    /// Σ over slots of unordered UAV pairs closer than d_safe.
    pub collisions: u64,
    /// Slots with a boundary violation.
    pub boundary: u64,
    /// Whether the episode ended on energy before T.
    pub energy_violation: bool,
    /// Decisions the masks did not allow.
    pub mask_violations: u64,
}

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
    totals: EpisodeTotals,
    // Scratch, reused every slot.
    views: Vec<LocalView>,
    masks: Vec<Masks>,
    decisions: Vec<Decision>,
    arrivals: Vec<Arrival>,
    gain: Vec<f64>,
    /// Received power of each UAV at each GT as the onboard side computes it (f32, `[U·K]`).
    power: Vec<f32>,
    /// Covered GT indices of each UAV this slot (ascending).
    covered: Vec<Vec<usize>>,
    service: Vec<Service>,
    sp_pending: Vec<bool>,
    sp_key: Vec<f64>,
    sp_in_flight: Vec<bool>,
}

/// GT positions and types of a scenario: uniform in the area from `layout_seed`; types by
/// share, rounded (K = 20 → 14/4/2), shuffled over the GT indices.
pub fn layout(sc: &Scenario) -> Vec<(f64, f64, GtType)> {
    let k = sc.num_gts;
    let mut rng = stream(sc.layout_seed, 0, Purpose::Layout);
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

/// UAV start positions: on a circle of radius d/4 around the centre, UAV u at angle 2πu/U.
pub fn start_positions(sc: &Scenario) -> Vec<(f64, f64)> {
    let c = sc.area_m / 2.0;
    let r = sc.area_m / 4.0;
    (0..sc.num_uavs)
        .map(|u| {
            let a = 2.0 * std::f64::consts::PI * u as f64 / sc.num_uavs as f64;
            (c + r * a.cos(), c + r * a.sin())
        })
        .collect()
}

impl Env {
    /// A new episode of `scenario` with traffic, decoding and policy randomness from `seed`.
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Env, ScenarioError> {
        scenario.validate()?;
        let sc = scenario.clone();
        let mut rng_mmpp = stream(seed, 0, Purpose::Mmpp);
        let gts: Vec<Gt> = layout(&sc)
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
        let uavs = start_positions(&sc)
            .into_iter()
            .map(|(x, y)| Uav {
                x,
                y,
                energy_j: sc.e_init_j,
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
            totals: EpisodeTotals::default(),
            views: (0..u)
                .map(|i| LocalView::new(i as u8, 0.0, 0.0, 0.0))
                .collect(),
            masks: Vec::with_capacity(u),
            decisions: vec![Decision::default(); u],
            arrivals: Vec::new(),
            gain: vec![0.0; u * k],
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

    /// Fills `self.views` from the state at slot start (time `now`).
    fn build_views(&mut self, now: f64) {
        let radius = self.sc.neighbor_radius_m.unwrap_or(f64::INFINITY);
        for (u, view) in self.views.iter_mut().enumerate() {
            let me = self.uavs[u];
            view.id = u as u8;
            view.x = me.x as f32;
            view.y = me.y as f32;
            view.energy_j = me.energy_j as f32;
            view.neighbors.clear();
            for (j, other) in self.uavs.iter().enumerate() {
                if j != u && horizontal_distance(me.x, me.y, other.x, other.y) <= radius {
                    // Capacity U − 1 ≤ MAX_UAV − 1 is checked by Scenario::validate.
                    let _ = view.neighbors.push(Neighbor {
                        id: j as u8,
                        x: other.x as f32,
                        y: other.y as f32,
                    });
                }
            }
            view.gts.clear();
            for g in &self.gts {
                let status = GtStatus {
                    x: g.x as f32,
                    y: g.y as f32,
                    aoi_lp_s: if g.lp_tracked {
                        (now - g.g_lp) as f32
                    } else {
                        0.0
                    },
                    aoi_sp_s: if g.sp_tracked {
                        (now - g.g_sp) as f32
                    } else {
                        0.0
                    },
                    q_lp: g.lp.len() as u16,
                    q_sp: u16::from(g.sp.is_some()),
                };
                let _ = view.gts.push(status);
            }
        }
    }

    /// Every UAV's masks, as `mask::compute` of its view gives them, with each UAV–GT received
    /// power computed once: a neighbour in a view is another UAV at the position that UAV's
    /// own view holds (same f32 values), so its power at a GT is the one already in the table.
    /// A view whose neighbour positions differ from the owners' computes its own.
    fn compute_masks(&mut self) {
        let k_total = self.gts.len();
        self.power.clear();
        for v in &self.views {
            self.power
                .extend((0..k_total).map(|k| mask::received_power(v, &self.params, Own, k)));
        }
        self.masks.clear();
        for (u, v) in self.views.iter().enumerate() {
            let shared = v.neighbors.iter().all(|n| {
                self.views.get(usize::from(n.id)).is_some_and(|o| {
                    o.x.to_bits() == n.x.to_bits() && o.y.to_bits() == n.y.to_bits()
                })
            });
            let m = if shared {
                let power = &self.power;
                mask::compute_with_powers(v, &self.params, |tx, k| {
                    let j = match tx {
                        Own => u,
                        Transmitter::Neighbor(i) => v.neighbors.get(i).map_or(u, |n| n.id.into()),
                    };
                    power[j * k_total + k]
                })
            } else {
                mask::compute(v, &self.params)
            };
            self.masks.push(m);
        }
        // Covered GTs by index, for the checkpoints of the slot.
        self.covered.resize_with(self.views.len(), Vec::new);
        for (ids, m) in self.covered.iter_mut().zip(&self.masks) {
            ids.clear();
            ids.extend((0..k_total).filter(|&k| m.covered(k)));
        }
    }

    /// Draws the slot's MMPP switches and arrivals (sorted by mini-slot, then GT).
    fn draw_traffic(&mut self) -> [u32; 2] {
        let tau = self.sc.tau_s;
        self.arrivals.clear();
        for g in &mut self.gts {
            if uniform(&mut self.rng_mmpp) < g.mmpp.switch_probability(g.high, tau) {
                g.high = !g.high;
            }
        }
        let l = self.minislots as u32;
        for (i, g) in self.gts.iter().enumerate() {
            let n = poisson(&mut self.rng_arrivals, g.mmpp.rate(g.high) * tau);
            for _ in 0..n {
                let minislot = below(&mut self.rng_arrivals, l);
                let lp = uniform(&mut self.rng_arrivals) < g.mmpp.p_lp;
                let (lo, hi) = if lp {
                    (self.sc.lp_bits_min, self.sc.lp_bits_max)
                } else {
                    (self.sc.sp_bits_min, self.sc.sp_bits_max)
                };
                let bits = lo + (hi - lo) * uniform(&mut self.rng_arrivals);
                self.arrivals.push(Arrival {
                    minislot,
                    gt: i as u32,
                    lp,
                    bits,
                });
            }
        }
        self.arrivals.sort_by_key(|a| (a.minislot, a.gt));
        let lps = self.arrivals.iter().filter(|a| a.lp).count() as u32;
        [lps, self.arrivals.len() as u32 - lps]
    }

    /// Realized gain G_{u,k} at slot-start positions, computed on first use in a slot (most
    /// pairs are never needed: only links of transmitting UAVs to GTs they serve).
    fn gain_at(&mut self, u: usize, k: usize) -> f64 {
        let i = u * self.gts.len() + k;
        let g = self.gain[i];
        if !g.is_nan() {
            return g;
        }
        let (uav, gt) = (&self.uavs[u], &self.gts[k]);
        let g = self.ch.gain(horizontal_distance(uav.x, uav.y, gt.x, gt.y));
        self.gain[i] = g;
        g
    }

    /// Realized SINR of link u → k: interference from every other UAV with a scheduled GT.
    fn realized_sinr(&mut self, u: usize, k: usize) -> f64 {
        let p = self.ch.tx_power_w;
        let mut interference = 0.0;
        for j in 0..self.service.len() {
            if j != u && self.service[j].sched.is_some() {
                interference += p * self.gain_at(j, k);
            }
        }
        let signal = p * self.gain_at(u, k);
        self.ch.sinr(signal, interference)
    }

    /// Simulates one slot with `policy`. With `details`, the report carries per-UAV and per-GT
    /// records (for traces); without, those vectors stay empty and the slot allocates nothing.
    pub fn step(&mut self, policy: &mut dyn Policy, details: bool) -> SlotReport {
        let sc = &self.sc;
        let tau = sc.tau_s;
        let t = self.t + 1;
        let slot_start = (t - 1) as f64 * tau;
        let k_total = self.gts.len();
        let n_uav = self.uavs.len();

        // 1. Traffic.
        let generated = self.draw_traffic();

        // 2–3. Views and masks.
        self.build_views(slot_start);
        self.compute_masks();

        // 4. Decisions.
        for d in self.decisions.iter_mut() {
            *d = Decision {
                gt: k_total,
                mv: HOVER,
                interval: 0,
            };
        }
        {
            let ctx = SlotContext {
                t,
                scenario: &self.sc,
                params: &self.params,
                views: &self.views,
                masks: &self.masks,
            };
            policy.act(&ctx, &mut self.rng_policy, &mut self.decisions);
        }
        let decided: Vec<Decision> = if details {
            self.decisions.clone()
        } else {
            Vec::new()
        };
        let n_int = self.params.intervals.len();
        let mut mask_violations = 0u32;
        for (u, d) in self.decisions.iter_mut().enumerate() {
            let m = &self.masks[u];
            let mut bad = false;
            if !m.sch().get(d.gt).copied().unwrap_or(false) {
                bad = true;
                d.gt = k_total;
            }
            if !m.tra().get(d.mv).copied().unwrap_or(false) {
                bad = true;
                d.mv = HOVER;
            }
            if d.interval >= n_int {
                bad = true;
                d.interval = n_int - 1;
            }
            mask_violations += u32::from(bad);
        }
        // Conflicts: the higher coverage SINR keeps the GT (ties: lower UAV id).
        for u in 0..n_uav {
            let k = self.decisions[u].gt;
            if k >= k_total {
                continue;
            }
            for j in (u + 1)..n_uav {
                if self.decisions[j].gt == k {
                    let su = mask::coverage_sinr(&self.views[u], &self.params, k);
                    let sj = mask::coverage_sinr(&self.views[j], &self.params, k);
                    if sj > su {
                        self.decisions[u].gt = k_total;
                        break;
                    }
                    self.decisions[j].gt = k_total;
                }
            }
        }
        for (u, s) in self.service.iter_mut().enumerate() {
            let d = self.decisions[u];
            s.sched = (d.gt < k_total).then_some(d.gt);
            s.interval = usize::from(self.params.intervals[d.interval]);
            s.next_cp = 0;
            s.flight = None;
            s.seg = None;
            s.lp_bits = 0.0;
            s.sp_served.clear();
        }
        self.gain.fill(f64::NAN);

        // 5. Mini-slot service.
        let delivered = self.serve_minislots(slot_start);
        // The trace's SINR is the one the service used: slot-start positions (before step 6).
        let sinr_db: Vec<Option<f64>> = if details {
            (0..n_uav)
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
        let mut uav_slots = Vec::new();
        let mut boundary = false;
        for u in 0..n_uav {
            let d = self.decisions[u];
            let uav = &mut self.uavs[u];
            let (x0, y0) = (uav.x, uav.y);
            let dir = DIRECTIONS[d.mv];
            let speed = if d.mv == HOVER {
                0.0
            } else {
                self.sc.v_max_mps
            };
            let mut nx = uav.x + f64::from(dir[0]) * speed * tau;
            let mut ny = uav.y + f64::from(dir[1]) * speed * tau;
            let area = self.sc.area_m;
            for c in [&mut nx, &mut ny] {
                if *c < -BOUNDARY_TOLERANCE_M || *c > area + BOUNDARY_TOLERANCE_M {
                    boundary = true;
                } else {
                    *c = c.clamp(0.0, area);
                }
            }
            uav.x = nx;
            uav.y = ny;
            let transmitting = self.service[u].sched.is_some();
            uav.energy_j -= total_power_w(&self.sc, speed, transmitting) * tau;
            if details {
                let s = &self.service[u];
                uav_slots.push(UavSlot {
                    x: x0,
                    y: y0,
                    energy_j: uav.energy_j,
                    mv: d.mv,
                    speed,
                    gt: s.sched,
                    interval: s.interval as u16,
                    sinr_db: sinr_db[u],
                    lp_bits: s.lp_bits,
                    sp_served: s.sp_served.clone(),
                    decided: decided[u],
                    masks: self.masks[u].clone(),
                });
            }
        }
        // 7. Reward and objective at slot end.
        let sc = &self.sc;
        let now = t as f64 * tau;
        let c = &sc.reward;
        let mut r_aoi = 0.0;
        let mut objective = 0.0;
        let mut violations = 0u32;
        let mut gt_slots = Vec::new();
        for g in &self.gts {
            let (lp, sp) = Env::aoi(g, now);
            if let Some(a) = lp {
                r_aoi += c.c_aoi_lp * a / sc.aoi_th_lp_s;
                objective += a / sc.aoi_th_lp_s;
                violations += u32::from(a > sc.aoi_th_lp_s);
                self.totals.aoi_lp_sum += a;
                self.totals.aoi_lp_n += 1;
            }
            if let Some(a) = sp {
                r_aoi += c.c_aoi_sp * a / sc.aoi_th_sp_s;
                objective += a / sc.aoi_th_sp_s;
                violations += u32::from(a > sc.aoi_th_sp_s);
                self.totals.aoi_sp_sum += a;
                self.totals.aoi_sp_n += 1;
            }
            if details {
                gt_slots.push(GtSlot {
                    aoi_lp: lp,
                    aoi_sp: sp,
                    q_lp: g.lp.len(),
                    q_sp: usize::from(g.sp.is_some()),
                    high: g.high,
                });
            }
        }
        let mut collision_pairs = 0u32;
        for u in 0..n_uav {
            for j in 0..n_uav {
                if u != j {
                    let (a, b) = (self.uavs[u], self.uavs[j]);
                    collision_pairs +=
                        u32::from(horizontal_distance(a.x, a.y, b.x, b.y) < sc.d_safe_m);
                }
            }
        }
        let min_energy = self
            .uavs
            .iter()
            .map(|u| u.energy_j)
            .fold(f64::INFINITY, f64::min);
        let energy_out = min_energy < sc.e_min_j;
        let energy_violation = energy_out && t < sc.slots;
        let r_succ = c.c_succ_lp * f64::from(delivered[0]) + c.c_succ_sp * f64::from(delivered[1]);
        let reward = r_succ
            - c.c_aoi * r_aoi
            - c.c_th * f64::from(violations)
            - c.c_b * f64::from(u8::from(boundary))
            - c.c_coll * f64::from(collision_pairs)
            - c.c_e * f64::from(u8::from(energy_violation));

        // 8. Termination.
        self.t = t;
        self.done = t >= sc.slots || energy_out;
        let tot = &mut self.totals;
        tot.slots = t;
        tot.ret += reward;
        tot.objective_sum += objective;
        tot.delivered[0] += u64::from(delivered[0]);
        tot.delivered[1] += u64::from(delivered[1]);
        tot.generated[0] += u64::from(generated[0]);
        tot.generated[1] += u64::from(generated[1]);
        tot.collisions += u64::from(collision_pairs / 2);
        tot.boundary += u64::from(boundary);
        tot.energy_violation |= energy_violation;
        tot.mask_violations += u64::from(mask_violations);
        SlotReport {
            t,
            reward,
            objective,
            delivered,
            generated,
            collision_pairs,
            boundary,
            energy_violation,
            mask_violations,
            done: self.done,
            uavs: uav_slots,
            gts: gt_slots,
        }
    }

    /// Step 5 of SPEC §3 for every UAV with a scheduled GT; returns delivered [LP, SP].
    fn serve_minislots(&mut self, slot_start: f64) -> [u32; 2] {
        let l_total = self.minislots;
        let tau_mini = self.sc.tau_mini_s;
        let eps = self.sc.eps_target;
        let w = self.sc.bandwidth_hz;
        let q_max = usize::from(self.sc.q_max_lp);
        let overhead = self.sc.overhead_rho;
        let mut delivered = [0u32; 2];
        let mut next_arrival = 0usize;
        let mut pending_count = self.sp_pending.iter().filter(|&&p| p).count();
        let n_uav = self.service.len();
        for l in 0..=l_total {
            // (a) Completions at mini-slot boundary l: SPs, then LP segments.
            for u in 0..n_uav {
                if let Some(f) = self.service[u].flight.filter(|f| f.end == l) {
                    self.service[u].flight = None;
                    self.sp_in_flight[f.gt] = false;
                    let ok = uniform(&mut self.rng_decoding) >= eps;
                    let g = &mut self.gts[f.gt];
                    if ok {
                        // eq:HPSP_AoI: Δ^SP ← T_end − g, i.e. g* ← g.
                        g.g_sp = f.sp.g;
                        self.sp_key[f.gt] = -f.sp.g;
                        delivered[1] += 1;
                        self.service[u].sp_served.push(f.gt);
                    } else if g.sp.is_none() {
                        // A failed SP stays buffered unless a newer one overwrote it.
                        g.sp = Some(f.sp);
                        self.sp_pending[f.gt] = true;
                        pending_count += 1;
                    }
                }
            }
            for u in 0..n_uav {
                let s = &mut self.service[u];
                if let (Some(seg), Some(k)) = (s.seg.filter(|s| s.end == l), s.sched) {
                    s.seg = None;
                    if uniform(&mut self.rng_decoding) >= eps {
                        s.lp_bits += seg.bits;
                        let g = &mut self.gts[k];
                        // eq:SentBits; the LP is complete when B^sent ≥ D^LP (surplus dropped).
                        g.lp_sent_bits += seg.bits;
                        if let Some(head) = g.lp.front() {
                            if g.lp_sent_bits >= head.bits {
                                // eq:LTS_AoI: Δ^LP ← T_curr − g.
                                g.g_lp = head.g;
                                g.lp.pop_front();
                                g.lp_sent_bits = 0.0;
                                delivered[0] += 1;
                            }
                        }
                    }
                }
            }
            if l == l_total {
                break;
            }
            // (b) Arrivals at mini-slot l.
            while let Some(a) = self
                .arrivals
                .get(next_arrival)
                .filter(|a| a.minislot as usize == l)
            {
                next_arrival += 1;
                let gt = a.gt as usize;
                let g = &mut self.gts[gt];
                let gen = slot_start_plus(slot_start, l, tau_mini);
                if a.lp {
                    if g.lp.len() < q_max {
                        g.lp.push_back(Lp {
                            g: gen,
                            bits: a.bits,
                        });
                    }
                } else {
                    if g.sp.is_none() {
                        pending_count += 1;
                    }
                    g.sp = Some(Sp {
                        g: gen,
                        bits: a.bits,
                    });
                    self.sp_pending[gt] = true;
                }
            }
            // (c) Checkpoints at mini-slot l, in UAV id order.
            for u in 0..n_uav {
                let s = &self.service[u];
                let Some(sched) = s.sched else { continue };
                if s.next_cp != l {
                    continue;
                }
                let interval = s.interval;
                let end = (l + interval).min(l_total);
                let mut sp_len = 0usize;
                if pending_count > 0 {
                    let choice = onboard::checkpoint::choose_sp_among(
                        Some(sched),
                        &self.covered[u],
                        &self.sp_pending,
                        &self.sp_key,
                        &self.sp_in_flight,
                    );
                    if let Some(k) = choice {
                        let sp = self.gts[k].sp.unwrap_or(Sp { g: 0.0, bits: 0.0 });
                        let gamma = self.realized_sinr(u, k);
                        let need =
                            sp_minislots(sp_time_s(gamma, sp.bits, w, self.q_inv_eps), tau_mini)
                                as usize;
                        // An SP that cannot finish inside this interval is not started.
                        if need <= end - l {
                            self.gts[k].sp = None;
                            self.sp_pending[k] = false;
                            pending_count -= 1;
                            self.sp_in_flight[k] = true;
                            self.service[u].flight = Some(Flight {
                                gt: k,
                                end: l + need,
                                sp,
                            });
                            sp_len = need;
                        }
                    }
                }
                let seg_s =
                    (end - l - sp_len) as f64 * tau_mini - overhead * interval as f64 * tau_mini;
                let s = &mut self.service[u];
                s.next_cp = end;
                if seg_s > 0.0 && !self.gts[sched].lp.is_empty() {
                    let gamma = self.realized_sinr(u, sched);
                    let bits = segment_bits(gamma, seg_s, w, self.q_inv_eps);
                    self.service[u].seg = Some(Segment { end, bits });
                }
            }
        }
        delivered
    }
}

/// (t − 1)τ + l τ_mini.
#[inline]
fn slot_start_plus(slot_start: f64, l: usize, tau_mini: f64) -> f64 {
    slot_start + l as f64 * tau_mini
}
