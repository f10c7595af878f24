//! Property tests: arbitrary views (NaN, ±∞, huge, negative) and arbitrary masks never panic
//! and never yield a masked action; the all-masked fallback holds (SPEC §8).

use onboard::decide::{argmax_allowed, decide, decide_rule_only, sample_allowed, Selection};
use onboard::mask::{compute_with_powers, received_power};
use onboard::mlp::{Dims, F32Actor};
use onboard::obs::{observe, ObsLayout, AOI_CLIP};
use onboard::view::{GtStatus, Neighbor};
use onboard::{LocalView, Params};
use proptest::prelude::*;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Any f32, with the special values well represented.
fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -100.0f32..1100.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => prop::num::f32::ANY,
        1 => Just(-0.0f32),
    ]
}

fn any_gt() -> impl Strategy<Value = GtStatus> {
    (
        any_f32(),
        any_f32(),
        any_f32(),
        any_f32(),
        any::<u16>(),
        any::<u16>(),
    )
        .prop_map(|(x, y, aoi_lp_s, aoi_sp_s, q_lp, q_sp)| GtStatus {
            x,
            y,
            aoi_lp_s,
            aoi_sp_s,
            q_lp,
            q_sp,
        })
}

fn any_view() -> impl Strategy<Value = LocalView> {
    (
        0u8..8,
        any_f32(),
        any_f32(),
        any_f32(),
        prop::collection::vec((0u8..8, any_f32(), any_f32()), 0..7),
        prop::collection::vec(any_gt(), 1..24),
    )
        .prop_map(|(id, x, y, e, nbs, gts)| {
            let mut v = LocalView::new(id, x, y, e);
            for (nid, nx, ny) in nbs {
                let _ = v.neighbors.push(Neighbor {
                    id: nid,
                    x: nx,
                    y: ny,
                    age_slots: 0,
                });
            }
            for g in gts {
                let _ = v.gts.push(g);
            }
            v
        })
}

/// A small deterministic network for a view with `n_gt` GTs.
struct Net {
    dims: Dims,
    w: [Vec<f32>; 6],
}

impl Net {
    fn new(n_gt: usize, seed: u32) -> Net {
        let dims = Dims {
            n_uav: 3,
            n_gt,
            n_int: 8,
            hidden: 8,
            // Every observation layout goes through the pipeline.
            layout: match seed % 3 {
                0 => ObsLayout::V1,
                1 => ObsLayout::V2,
                _ => ObsLayout::V3,
            },
        };
        let mut s = seed | 1;
        let mut gen = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| {
                    s ^= s << 13;
                    s ^= s >> 17;
                    s ^= s << 5;
                    (s % 2001) as f32 / 1000.0 - 1.0
                })
                .collect()
        };
        let (d, h, o) = (dims.obs(), dims.hidden, dims.out());
        Net {
            dims,
            w: [gen(h * d), gen(h), gen(h * h), gen(h), gen(o * h), gen(o)],
        }
    }

    fn actor(&self) -> F32Actor<'_> {
        let w = &self.w;
        F32Actor::new(
            self.dims,
            [(&w[0], &w[1]), (&w[2], &w[3]), (&w[4], &w[5])],
            [1.0, 2.0, 0.5],
            true,
        )
        .unwrap()
    }
}

/// A view where every GT is within a few hundred metres of the UAV and of its neighbours, so
/// that coverage is decided by the neighbours' interference as often as by the own signal.
fn crowded_view() -> impl Strategy<Value = LocalView> {
    let pos = || 0.0f32..300.0;
    (
        pos(),
        pos(),
        prop::collection::vec((pos(), pos()), 0..4),
        prop::collection::vec((pos(), pos()), 1..40),
    )
        .prop_map(|(x, y, nbs, gts)| {
            let mut v = LocalView::new(0, x, y, 1e5);
            for (i, (nx, ny)) in nbs.into_iter().enumerate() {
                let _ = v.neighbors.push(Neighbor {
                    id: i as u8 + 1,
                    x: nx,
                    y: ny,
                    age_slots: 0,
                });
            }
            for (gx, gy) in gts {
                let _ = v.gts.push(GtStatus {
                    x: gx,
                    y: gy,
                    aoi_lp_s: 1.0,
                    aoi_sp_s: 1.0,
                    q_lp: 1,
                    q_sp: 0,
                });
            }
            v
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Masks from supplied received powers (what the simulator does with one power table for
    /// all UAVs) are the masks, for any view and for crowded ones where interference decides.
    #[test]
    fn masks_from_supplied_powers_are_the_masks(view in any_view(), crowded in crowded_view()) {
        let p = Params::paper();
        for v in [&view, &crowded] {
            let supplied = compute_with_powers(v, &p, |tx, k| received_power(v, &p, tx, k));
            prop_assert_eq!(supplied, onboard::mask::compute(v, &p));
        }
    }

    #[test]
    fn decisions_respect_masks_on_any_view(view in any_view(), seed in any::<u32>(), rng_seed in any::<u64>()) {
        let p = Params::paper();
        let net = Net::new(view.num_gts(), seed);
        let actor = net.actor();
        let greedy = decide::<_, ChaCha8Rng>(&actor, &view, &p, Selection::Greedy).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(rng_seed);
        let sampled = decide(&actor, &view, &p, Selection::Sample(&mut rng)).unwrap();
        for o in [&greedy, &sampled] {
            let d = o.decision;
            prop_assert!(o.masks.sch()[d.gt], "masked GT {} chosen", d.gt);
            prop_assert!(o.masks.tra()[d.mv], "masked move {} chosen", d.mv);
            prop_assert!(d.interval < 8);
            prop_assert!(o.gates.iter().all(|g| (0.0..=1.0).contains(g)));
        }
        let (d, _, m) = decide_rule_only(&view, &p);
        prop_assert!(m.sch()[d.gt] && m.tra()[d.mv] && d.interval < 8);
    }

    /// Unit priors scaled to κ are the priors at κ, bit for bit (the trainer computes the unit
    /// ones once per step and scales them for the network), for any κ: negative, zero, ±∞, NaN.
    #[test]
    fn unit_priors_scaled_are_the_priors_at_kappa(view in any_view(), kappa in [any_f32(), any_f32(), any_f32()]) {
        let p = Params::paper();
        let scaled = onboard::prior::compute(&view, &p, [1.0; 3]).scaled(kappa);
        let direct = onboard::prior::compute(&view, &p, kappa);
        let bits = |pr: &onboard::prior::Priors| -> Vec<u32> {
            pr.sch().iter().chain(pr.tra()).chain(pr.int()).map(|v| v.to_bits()).collect()
        };
        prop_assert_eq!(bits(&scaled), bits(&direct));
        prop_assert_eq!(scaled.target(), direct.target());
    }

    #[test]
    fn observations_are_finite_and_in_range(view in any_view()) {
        let p = Params::paper();
        let mut o = [0.0f32; onboard::MAX_OBS];
        for layout in [ObsLayout::V1, ObsLayout::V2, ObsLayout::V3] {
            let n = observe(&view, &p, layout, 3, &mut o);
            prop_assert_eq!(n, layout.dim(3, view.num_gts()));
            for &x in &o[..n] {
                prop_assert!(x.is_finite() && (-1.0..=AOI_CLIP).contains(&x), "{}", x);
            }
        }
    }

    #[test]
    fn selection_never_picks_a_masked_entry(
        logits in prop::collection::vec(any_f32(), 1..40),
        mask in prop::collection::vec(any::<bool>(), 1..40),
        seed in any::<u64>(),
    ) {
        let any_allowed = mask.iter().take(logits.len()).any(|&m| m);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for got in [argmax_allowed(&logits, Some(&mask)), sample_allowed(&logits, Some(&mask), &mut rng)] {
            match got {
                Some(i) => prop_assert!(i < logits.len() && mask[i]),
                None => prop_assert!(!any_allowed, "an allowed entry exists but none was chosen"),
            }
        }
    }
}

#[test]
fn all_masked_heads_fall_back() {
    // The masks of `onboard::mask` always allow one action per head; a head whose mask allows
    // nothing selects nothing, and `decide` then returns hover / "no GT" / the longest interval.
    assert_eq!(argmax_allowed(&[1.0, 2.0], Some(&[false, false])), None);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    assert_eq!(
        sample_allowed(&[1.0, 2.0], Some(&[false, false]), &mut rng),
        None
    );
    // A UAV boxed in by neighbours on every side: every move is masked, hover is forced.
    let p = Params::paper();
    let mut v = LocalView::new(0, 500.0, 500.0, 1e5);
    for (i, (dx, dy)) in [(15.0, 0.0), (-15.0, 0.0), (0.0, 15.0), (0.0, -15.0)]
        .iter()
        .enumerate()
    {
        v.neighbors
            .push(Neighbor {
                id: i as u8 + 1,
                x: 500.0 + dx,
                y: 500.0 + dy,
                age_slots: 0,
            })
            .unwrap();
    }
    v.gts
        .push(GtStatus {
            x: 0.0,
            y: 0.0,
            aoi_lp_s: 1.0,
            aoi_sp_s: 1.0,
            q_lp: 1,
            q_sp: 1,
        })
        .unwrap();
    let m = onboard::mask::compute(&v, &p);
    assert!(m.forced_hover());
    assert_eq!(m.tra().iter().filter(|&&t| t).count(), 1);
    let (d, _, _) = decide_rule_only(&v, &p);
    assert_eq!(d.mv, 0);
    // Nothing covered: only "no GT".
    assert_eq!(m.sch(), &[false, true]);
    assert_eq!(d.gt, 1);
}

/// The three cases of coverage: covered; own signal strong enough over the noise but drowned
/// by a neighbour; too weak over the noise alone — in the masks, computed either way.
#[test]
fn coverage_cases_by_hand() {
    let p = Params::paper();
    let mut v = LocalView::new(0, 0.0, 0.0, 1e5);
    let _ = v.neighbors.push(Neighbor {
        id: 1,
        x: 300.0,
        y: 0.0,
        age_slots: 0,
    });
    for (x, y) in [(0.0, 0.0), (250.0, 0.0), (3000.0, 3000.0)] {
        let _ = v.gts.push(GtStatus {
            x,
            y,
            aoi_lp_s: 1.0,
            aoi_sp_s: 1.0,
            q_lp: 1,
            q_sp: 0,
        });
    }
    let ch = &p.channel;
    let snr = |k: usize| {
        let g = &v.gts[k];
        ch.sinr(ch.received_w(g.x.hypot(g.y)), 0.0)
    };
    let sinr = |k| onboard::mask::coverage_sinr(&v, &p, k);
    assert!(sinr(0) >= p.gamma_th);
    // Strong enough over the noise alone; the neighbour's power is what uncovers it.
    assert!(snr(1) >= p.gamma_th && sinr(1) < p.gamma_th);
    assert!(snr(2) < p.gamma_th);
    let m = onboard::mask::compute(&v, &p);
    assert_eq!(
        (0..3).map(|k| m.covered(k)).collect::<Vec<_>>(),
        [true, false, false]
    );
    assert_eq!(
        compute_with_powers(&v, &p, |tx, k| received_power(&v, &p, tx, k)),
        m
    );
}

/// A view with another GT count than the network's: fewer is a mismatch, more than it serves
/// is "too many GTs"; never a decision on a misread observation.
#[test]
fn a_view_of_another_size_is_refused_with_its_reason() {
    use onboard::decide::DecideError;
    let net = Net::new(3, 7);
    let p = Params::paper();
    let view = |k: usize| {
        let mut v = LocalView::new(0, 500.0, 500.0, 1e5);
        for i in 0..k {
            v.gts
                .push(GtStatus {
                    x: 100.0 * i as f32,
                    y: 200.0,
                    aoi_lp_s: 5.0,
                    aoi_sp_s: 1.0,
                    q_lp: 1,
                    q_sp: 0,
                })
                .unwrap();
        }
        v
    };
    let run = |k: usize| decide(&net.actor(), &view(k), &p, Selection::<ChaCha8Rng>::Greedy);
    assert!(run(3).is_ok());
    assert_eq!(run(2).unwrap_err(), DecideError::GtCountMismatch);
    assert_eq!(run(4).unwrap_err(), DecideError::TooManyGts);
}

proptest! {
    /// `obs::clean` on any bits (NaN payloads, infinities, subnormals, ±0) is "NaN → 0, then
    /// clamp": the definition the observation's sanitizing rule states (SPEC §8).
    #[test]
    fn clean_is_nan_to_zero_then_clamp(bits in any::<u32>(), range in 0usize..3) {
        let (lo, hi) = [(-1.0f32, 1.0f32), (0.0, 1.0), (0.0, 1000.0)][range];
        let x = f32::from_bits(bits);
        let want = if x.is_nan() { 0.0 } else { x.clamp(lo, hi) };
        prop_assert_eq!(onboard::obs::clean(x, lo, hi).to_bits(), want.to_bits());
        if range == 0 {
            prop_assert_eq!(onboard::obs::clean_unit(x).to_bits(), want.to_bits());
        }
        if range == 1 {
            prop_assert_eq!(onboard::obs::clean_01(x).to_bits(), want.to_bits());
        }
        // Layout 3's AoI entry is the fast logarithm of the ratio cleaned to [0, 1000].
        let cleaned = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1000.0) };
        let want = onboard::obs::log1p_fast(cleaned).min(onboard::obs::LOG_AOI_CLIP);
        prop_assert_eq!(onboard::obs::log_aoi(x, 1.0).to_bits(), want.to_bits());
    }
}
