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
    p.gnss_sigma_m = 20.0; // neighbour margin 60√2 = 84.85 m, keep 104.85 m.
    let n = nb(1, 630.0, 500.0, 0);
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

/// A swarm whose UAVs all apply `rule`, moving at once, with optional GNSS error and lost
/// reports inside the margins' assumption (each error within 1.5√2 σ of the truth, so two
/// estimates differ by at most 3√2 σ; a missed report keeps the last one, one slot older).
struct Swarm {
    p: Params,
    truth: Vec<(f64, f64)>,
    /// `reports[u][j]`: what UAV u last received from j (position estimate, age).
    reports: Vec<Vec<((f32, f32), u16)>>,
    report_p: f64,
    rng: ChaCha8Rng,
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

    /// This slot's position estimates (truth plus an error of at most 1.5√2 σ).
    fn estimates(&mut self) -> Vec<(f32, f32)> {
        let r = 1.5 * std::f64::consts::SQRT_2 * f64::from(self.p.gnss_sigma_m);
        let truth = self.truth.clone();
        truth
            .iter()
            .map(|&(x, y)| {
                let (ex, ey) = loop {
                    let e = (
                        2.0 * uniform(&mut self.rng) - 1.0,
                        2.0 * uniform(&mut self.rng) - 1.0,
                    );
                    if e.0 * e.0 + e.1 * e.1 <= 1.0 {
                        break e;
                    }
                };
                ((x + r * ex) as f32, (y + r * ey) as f32)
            })
            .collect()
    }

    /// One slot: reports, views, masks, one move per UAV (`attack`: the allowed move that
    /// ends nearest to a neighbour's report, else uniform among the allowed ones), all at
    /// once. Returns the smallest true pairwise distance after the moves.
    fn step(&mut self, attack: bool) -> f64 {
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
        let mut moves = vec![HOVER; n];
        for u in 0..n {
            let mut v = LocalView::new(u as u8, est[u].0, est[u].1, 1e5);
            for j in (0..n).filter(|&j| j != u) {
                let ((x, y), age) = self.reports[u][j];
                v.neighbors.push(nb(j as u8, x, y, age)).unwrap();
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
        let step = f64::from(self.p.v_max_mps * self.p.tau_s);
        for (t, &a) in self.truth.iter_mut().zip(&moves) {
            let d = DIRECTIONS[a];
            t.0 += f64::from(d[0]) * step;
            t.1 += f64::from(d[1]) * step;
        }
        let mut closest = f64::INFINITY;
        for u in 0..n {
            for j in u + 1..n {
                closest = closest.min(dist(self.truth[u], self.truth[j]));
            }
        }
        closest
    }
}

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// Slots in which some pair ended closer than d_safe (less a rounding tolerance of 1 mm:
/// the masks compute in f32, the truth is f64), over `episodes` × `slots` of swarms of 2…8
/// UAVs in a crowded area (the faults cycle with the episode).
fn violations(rule: CollisionRule, episodes: u64, slots: usize) -> (u64, u64) {
    let mut bad = 0;
    let mut total = 0;
    for e in 0..episodes {
        let n_uav = 2 + (e % 7) as usize;
        let (sigma, report_p) =
            [(0.0, 1.0), (0.0, 0.7), (2.0, 1.0), (5.0, 0.8)][(e / 7 % 4) as usize];
        let p = Params {
            collision: rule,
            area_m: 60.0 + 25.0 * n_uav as f32,
            gnss_sigma_m: sigma,
            ..Params::paper()
        };
        let d_safe = f64::from(p.d_safe_m);
        let mut s = Swarm::new(p, n_uav, report_p, 0xC0 + e);
        for _ in 0..slots {
            total += 1;
            bad += u64::from(s.step(e % 2 == 1) < d_safe - 1e-3);
        }
    }
    (bad, total)
}

#[test]
fn no_two_uavs_come_closer_than_d_safe_whatever_they_choose() {
    let (bad, total) = violations(CollisionRule::Reachable, 56, 500);
    assert_eq!(bad, 0, "{bad} of {total} slots");
    // The same harness finds the paper's mask's collisions: it can fail.
    let (bad, total) = violations(CollisionRule::Paper, 56, 500);
    assert!(bad > 100, "paper mask: {bad} of {total} slots");
    eprintln!("paper mask: {bad} of {total} slots with a pair below d_safe");
}

/// The full count, 10⁶ slots (`cargo test --release -p onboard --test collision --
/// --ignored`, a CI step).
#[test]
#[ignore = "10⁶ slots: a release-mode CI step"]
fn a_million_slots_without_a_pair_below_d_safe() {
    let (bad, total) = violations(CollisionRule::Reachable, 560, 1786);
    assert!(total >= 1_000_000);
    assert_eq!(bad, 0, "{bad} of {total} slots");
}
