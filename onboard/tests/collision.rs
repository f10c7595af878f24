//! The collision-free trajectory mask (`onboard::mask`, `CollisionRule::Reachable`): hand-worked
//! cases, liveness of a pair, and the guarantee itself — swarms of UAVs that all apply the mask
//! and move at once, each choosing any allowed move (at random, or the one that comes nearest
//! to a neighbour), never come closer than d_safe; the paper's mask, in the same harness, does.

use onboard::mask::{compute, move_allowed, neighbor_margin_m};
use onboard::moves::{DIRECTIONS, HOVER};
use onboard::view::Neighbor;
use onboard::{CollisionRule, LocalView, Params, N_MOVES};
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

const EAST: usize = 1;
const SOUTH: usize = 7;
const WEST: usize = 5;

fn nb(id: u8, x: f32, y: f32, age_slots: u16) -> Neighbor {
    Neighbor {
        id,
        x,
        y,
        age_slots,
    }
}

fn papers_mask() -> Params {
    Params {
        collision: CollisionRule::Paper,
        ..Params::paper()
    }
}

fn view_with(x: f32, y: f32, n: Neighbor) -> LocalView {
    let mut v = LocalView::new(0, x, y, 1e5);
    v.neighbors.push(n).unwrap();
    v
}

#[test]
fn head_on_approach_is_masked_where_the_papers_mask_lets_both_fly() {
    // 50 m apart on a line. The paper's mask lets each fly 20 m toward the other (each ends
    // 30 m from the other's current position ≥ d_safe = 20 m), and they end 10 m apart.
    let u = view_with(500.0, 500.0, nb(1, 550.0, 500.0, 0));
    let n = view_with(550.0, 500.0, nb(0, 500.0, 500.0, 0));
    assert!(move_allowed(&u, &papers_mask(), EAST) && move_allowed(&n, &papers_mask(), WEST));
    // The default masks exactly that move: the neighbour may reach (530, 500), 10 m from
    // (520, 500); every other move separates (a component away from the neighbour) or, for
    // north-east and south-east, ends √(15.858² + 14.142²) = 21.25 m from the nearest
    // position the neighbour can reach (flying west).
    let m = compute(&u, &Params::paper());
    assert_eq!(
        m.tra(),
        &[true, false, true, true, true, true, true, true, true]
    );
}

#[test]
fn inside_d_safe_only_the_moves_straight_away_are_left() {
    // 15 m apart side by side (a fault put them there). The paper's mask lets both fly east
    // side by side for ever (each ends 25 m from the other's start); the default allows only
    // the moves within 67.5° of straight away (south-west, south, south-east: 10.6 and 15 m
    // along the offset, ≥ 15 · 0.38), and masks hover: the gap grows every slot.
    let u = view_with(500.0, 500.0, nb(1, 500.0, 515.0, 0));
    let n = view_with(500.0, 515.0, nb(0, 500.0, 500.0, 0));
    assert!(move_allowed(&u, &papers_mask(), EAST) && move_allowed(&n, &papers_mask(), EAST));
    let m = compute(&u, &Params::paper());
    assert_eq!(
        m.tra(),
        &[false, false, false, false, false, false, true, true, true]
    );
    assert!(!m.forced_hover());
    assert!(move_allowed(&u, &Params::paper(), SOUTH));
}

#[test]
fn margins_widen_the_reach_and_the_separation() {
    let mut p = Params::paper();
    // k(10⁻⁶) = √(2 ln 10⁶) = 5.2565 (the default): the margin at σ = 1 m is 7.434 m.
    p.gnss_sigma_m = 1.0;
    let n = nb(1, 630.0, 500.0, 0);
    assert!((neighbor_margin_m(&p, &n) - 5.256_5 * std::f32::consts::SQRT_2).abs() < 1e-3);
    // k = 3 (p = e^−4.5 ≈ 1.1 %), σ = 20 m: neighbour margin 60√2 = 84.85 m, keep 104.85 m.
    p.gnss_k = 3.0;
    p.gnss_sigma_m = 20.0;
    assert!((neighbor_margin_m(&p, &n) - 84.852_81).abs() < 1e-3);
    // 130 m apart: west, north-west and south-west separate (130 and 91.9 m ≥ 84.85 m along
    // the offset); north and south end √(110² + 20²) = 111.8 m from the nearest reachable
    // position (610, 500); east, north-east and south-east end 90 and 96.9 m from it.
    let m = compute(&view_with(500.0, 500.0, n), &p);
    assert_eq!(
        m.tra(),
        &[true, false, false, true, true, true, true, true, false]
    );
    // 50 m apart: no move can be certified (the neighbour may be on any side within its
    // margin): hover only, which is allowed, not forced.
    let m = compute(&view_with(500.0, 500.0, nb(1, 550.0, 500.0, 0)), &p);
    assert_eq!(
        m.tra(),
        &[true, false, false, false, false, false, false, false, false]
    );
    assert!(!m.forced_hover());
    // A report 30 slots old (the neighbour may be anywhere within 600 m): hover only.
    p.gnss_sigma_m = 0.0;
    let m = compute(&view_with(500.0, 500.0, nb(1, 550.0, 500.0, 30)), &p);
    assert_eq!(m.tra().iter().filter(|&&a| a).count(), 1);
    assert!(m.tra()[HOVER]);
}

/// Whether UAV `me` of a pair (both exact, fresh) has an allowed move other than hover.
fn can_move(p: &Params, me: (f32, f32), other: (f32, f32)) -> bool {
    let v = view_with(me.0, me.1, nb(1, other.0, other.1, 0));
    let m = compute(&v, p);
    m.tra().iter().enumerate().any(|(a, &ok)| ok && a != HOVER)
}

#[test]
fn no_pair_deadlocks_walls_and_corners_included() {
    // Every pair d_safe … d_safe + 2 V τ + 20 m apart (where the reach matters), one UAV on
    // a grid over a corner region of a 500 m area, the other around it at every 5°: at least
    // one of the two can move (module docs: the move nearest to the offset separates, and
    // one of the two has it inside the area).
    let mut p = Params::paper();
    p.area_m = 500.0;
    let mut pairs = 0;
    for gx in 0..=12 {
        for gy in 0..=12 {
            let a = (gx as f32 * 5.0, gy as f32 * 5.0);
            for ring in [20.0f32, 25.0, 40.0, 60.0, 80.0] {
                for deg in (0..360).step_by(5) {
                    let t = (deg as f32).to_radians();
                    let b = (a.0 + ring * t.cos(), a.1 + ring * t.sin());
                    if !(0.0..=p.area_m).contains(&b.0) || !(0.0..=p.area_m).contains(&b.1) {
                        continue;
                    }
                    pairs += 1;
                    assert!(
                        can_move(&p, a, b) || can_move(&p, b, a),
                        "both stuck: {a:?} and {b:?}"
                    );
                }
            }
        }
    }
    assert!(pairs > 30_000, "{pairs}");
    // In the open, against one neighbour at any bearing, at least four moves stay allowed
    // (the closed half-plane away from it holds four of the eight directions).
    for deg in 0..360 {
        let t = (deg as f32).to_radians();
        for ring in [21.0f32, 30.0, 50.0] {
            let v = view_with(
                500.0,
                500.0,
                nb(1, 500.0 + ring * t.cos(), 500.0 + ring * t.sin(), 0),
            );
            let moves = compute(&v, &Params::paper()).tra()[1..]
                .iter()
                .filter(|&&a| a)
                .count();
            assert!(moves >= 4, "{deg}° {ring} m: {moves}");
        }
    }
}

/// A swarm whose UAVs all apply `rule`, moving at once, with Gaussian GNSS errors (σ per axis,
/// a fresh draw each slot) and lost reports (a missed report keeps the last one, one slot
/// older). Each slot records, per ordered pair, whether its bound held: the true offset within
/// the neighbour's margin ([`neighbor_margin_m`]) of the believed one.
struct Swarm {
    p: Params,
    truth: Vec<(f64, f64)>,
    /// `reports[u][j]`: what UAV u last received from j (position estimate, age).
    reports: Vec<Vec<((f64, f64), u16)>>,
    report_p: f64,
    rng: ChaCha8Rng,
}

/// What one slot of a [`Swarm`] did.
struct SlotOutcome {
    /// Pairs that ended closer than d_safe (strictly, true positions).
    collisions: u32,
    /// Of those, pairs that started the slot d_safe apart with both bounds held: the
    /// guarantee says none.
    within_bounds: u32,
    /// Pairs with a bound that failed this slot.
    misses: u32,
    /// UAVs that hovered.
    hovers: u32,
}

impl Swarm {
    fn new(p: Params, n_uav: usize, report_p: f64, seed: u64) -> Swarm {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut truth: Vec<(f64, f64)> = Vec::new();
        let area = f64::from(p.area_m);
        while truth.len() < n_uav {
            let q = (uniform(&mut rng) * area, uniform(&mut rng) * area);
            let apart = truth
                .iter()
                .all(|t| dist(*t, q) >= f64::from(p.d_safe_m) + 1.0);
            if apart {
                truth.push(q);
            }
        }
        let reports = vec![vec![((0.0, 0.0), 0); n_uav]; n_uav];
        let mut s = Swarm {
            p,
            truth,
            reports,
            report_p,
            rng,
        };
        let est = s.estimates();
        for u in 0..n_uav {
            for j in 0..n_uav {
                s.reports[u][j] = (est[j], 0);
            }
        }
        s
    }

    /// This slot's position estimates: truth plus N(0, σ²) on each axis (Box–Muller).
    fn estimates(&mut self) -> Vec<(f64, f64)> {
        let sigma = f64::from(self.p.gnss_sigma_m);
        let truth = self.truth.clone();
        truth
            .iter()
            .map(|&(x, y)| {
                let r = (-2.0 * (1.0 - uniform(&mut self.rng)).ln()).sqrt();
                let a = std::f64::consts::TAU * uniform(&mut self.rng);
                (x + sigma * r * a.cos(), y + sigma * r * a.sin())
            })
            .collect()
    }

    /// One slot: reports, views, masks, one move per UAV (`attack`: half the time the
    /// allowed move that ends nearest to a neighbour's report, else uniform among the allowed
    /// ones), all at once.
    fn step(&mut self, attack: bool) -> SlotOutcome {
        let n = self.truth.len();
        let est = self.estimates();
        for u in 0..n {
            for j in 0..n {
                if u != j {
                    if uniform(&mut self.rng) < self.report_p {
                        self.reports[u][j] = (est[j], 0);
                    } else {
                        self.reports[u][j].1 = self.reports[u][j].1.saturating_add(1);
                    }
                }
            }
        }
        let mut held = vec![vec![true; n]; n];
        let mut moves = vec![HOVER; n];
        for u in 0..n {
            let me = (est[u].0 as f32, est[u].1 as f32);
            let mut v = LocalView::new(u as u8, me.0, me.1, 1e5);
            for j in (0..n).filter(|&j| j != u) {
                let ((x, y), age) = self.reports[u][j];
                let nbj = nb(j as u8, x as f32, y as f32, age);
                // The bound, in f64 before the view's f32 rounding (the mask's ε covers it).
                let e = (
                    (self.truth[u].0 - self.truth[j].0) - (est[u].0 - x),
                    (self.truth[u].1 - self.truth[j].1) - (est[u].1 - y),
                );
                held[u][j] = e.0.hypot(e.1) <= f64::from(neighbor_margin_m(&self.p, &nbj)) + 1e-9;
                v.neighbors.push(nbj).unwrap();
            }
            let m = compute(&v, &self.p);
            let allowed: Vec<usize> = (0..N_MOVES).filter(|&a| m.tra()[a]).collect();
            moves[u] = if attack && uniform(&mut self.rng) < 0.5 {
                // The allowed move that ends nearest to some neighbour's report.
                let near = |a: usize| {
                    let d = DIRECTIONS[a];
                    let q = (v.x + d[0] * 20.0, v.y + d[1] * 20.0);
                    v.neighbors
                        .iter()
                        .map(|nb| (q.0 - nb.x).hypot(q.1 - nb.y))
                        .fold(f32::INFINITY, f32::min)
                };
                *allowed
                    .iter()
                    .min_by(|&&a, &&b| near(a).total_cmp(&near(b)))
                    .unwrap()
            } else {
                allowed[(self.rng.next_u32() as usize) % allowed.len()]
            };
        }
        let before = self.truth.clone();
        let step = f64::from(self.p.v_max_mps * self.p.tau_s);
        for (t, &a) in self.truth.iter_mut().zip(&moves) {
            let d = DIRECTIONS[a];
            t.0 += f64::from(d[0]) * step;
            t.1 += f64::from(d[1]) * step;
        }
        let d_safe = f64::from(self.p.d_safe_m);
        let mut out = SlotOutcome {
            collisions: 0,
            within_bounds: 0,
            misses: 0,
            hovers: moves.iter().filter(|&&a| a == HOVER).count() as u32,
        };
        for u in 0..n {
            for j in u + 1..n {
                let ok = held[u][j] && held[j][u];
                let hit = dist(self.truth[u], self.truth[j]) < d_safe;
                out.misses += u32::from(!ok);
                out.collisions += u32::from(hit);
                out.within_bounds += u32::from(hit && ok && dist(before[u], before[j]) >= d_safe);
            }
        }
        out
    }
}

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// Totals over `episodes` × `slots` of swarms of 2…8 UAVs in a crowded area (the faults cycle
/// with the episode: exact, lost reports, σ = 2 m, σ = 5 m with lost reports).
#[derive(Debug, Default)]
struct Totals {
    slots: u64,
    /// Slots with a collision.
    colliding_slots: u64,
    /// Collisions of pairs within their bounds (pair-slots).
    within_bounds: u64,
    /// Pair-slots with a failed bound.
    misses: u64,
    pair_slots: u64,
    hovers: u64,
    uav_slots: u64,
}

fn run(rule: CollisionRule, episodes: u64, slots: usize, risk: f32) -> Totals {
    let mut t = Totals::default();
    for e in 0..episodes {
        let n_uav = 2 + (e % 7) as usize;
        let (sigma, report_p) =
            [(0.0, 1.0), (0.0, 0.7), (2.0, 1.0), (5.0, 0.8)][(e / 7 % 4) as usize];
        let p = Params {
            collision: rule,
            area_m: 60.0 + 25.0 * n_uav as f32,
            gnss_sigma_m: sigma,
            gnss_k: Params::gnss_k_for_risk(risk),
            ..Params::paper()
        };
        let mut s = Swarm::new(p, n_uav, report_p, 0xC0 + e);
        for _ in 0..slots {
            let o = s.step(e % 2 == 1);
            t.slots += 1;
            t.colliding_slots += u64::from(o.collisions > 0);
            t.within_bounds += u64::from(o.within_bounds);
            t.misses += u64::from(o.misses);
            t.pair_slots += (n_uav * (n_uav - 1) / 2) as u64;
            t.hovers += u64::from(o.hovers);
            t.uav_slots += n_uav as u64;
        }
    }
    t
}

#[test]
fn no_two_uavs_come_closer_than_d_safe_whatever_they_choose() {
    // p = 10⁻²: the bounds fail in about 0.5 % of the pair-slots; no pair within its bounds
    // collides.
    let t = run(CollisionRule::Reachable, 56, 500, 1e-2);
    assert_eq!(t.within_bounds, 0, "{t:?}");
    assert!(
        t.misses > 1000,
        "the bounds must fail sometimes at p = 1e-2: {t:?}"
    );
    eprintln!("reachable, p = 1e-2: {t:?}");
    // The same harness finds the paper's mask's collisions: it can fail.
    let t = run(CollisionRule::Paper, 56, 500, 1e-2);
    assert!(t.within_bounds > 100, "paper mask: {t:?}");
    eprintln!("paper mask: {t:?}");
}

/// The full count, 10⁶ slots (`cargo test --release -p onboard --test collision --
/// --ignored`, a CI step).
#[test]
#[ignore = "10⁶ slots: a release-mode CI step"]
fn a_million_slots_without_a_pair_below_d_safe() {
    let t = run(CollisionRule::Reachable, 560, 1786, 1e-6);
    assert!(t.slots >= 1_000_000);
    assert_eq!(t.within_bounds, 0, "{t:?}");
    // A zero must mean something: the swarms fly.
    let hover = t.hovers as f64 / t.uav_slots as f64;
    assert!(hover < 0.5, "hover share {hover}: {t:?}");
    eprintln!("reachable, p = 1e-6: {t:?}, hover share {hover:.3}");
}
