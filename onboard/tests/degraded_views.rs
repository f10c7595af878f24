//! Degraded views (issue: faults) worked by hand: stale and absent neighbours, GNSS error.
//! The margins of `onboard::mask`: own 3σ, neighbour 3√2σ + V_max τ · age.

use onboard::mask::{compute, coverage_sinr, move_allowed, neighbor_margin_m, own_margin_m};
use onboard::prior;
use onboard::view::{GtStatus, Neighbor};
use onboard::{CollisionRule, LocalView, Params};

const EAST: usize = 1;
const NORTH: usize = 3;
const WEST: usize = 5;

fn nb(id: u8, x: f32, y: f32, age_slots: u16) -> Neighbor {
    Neighbor {
        id,
        x,
        y,
        age_slots,
    }
}

#[test]
fn margins_by_hand() {
    let mut p = Params::paper();
    // Fresh reports, exact positions: no margin at all.
    assert_eq!(own_margin_m(&p), 0.0);
    assert_eq!(neighbor_margin_m(&p, &nb(1, 0.0, 0.0, 0)), 0.0);
    // V_max τ = 20 m per slot of age.
    assert_eq!(neighbor_margin_m(&p, &nb(1, 0.0, 0.0, 3)), 60.0);
    // σ = 1 m at the default risk p = 10⁻⁶: k = √(2 ln 10⁶) = 5.2565.
    p.gnss_sigma_m = 1.0;
    assert!((own_margin_m(&p) - 5.256_5).abs() < 1e-4);
    assert!((p.gnss_k - (2.0f32 * 1e6f32.ln()).sqrt()).abs() < 1e-5);
    // k = 3 (p = e^−4.5 ≈ 1.1 %), σ = 5 m: own 15 m, neighbour 15√2 = 21.213 m (+ age).
    p.gnss_k = 3.0;
    p.gnss_sigma_m = 5.0;
    assert_eq!(own_margin_m(&p), 15.0);
    let m = neighbor_margin_m(&p, &nb(1, 0.0, 0.0, 1));
    assert!((m - (15.0 * 2f32.sqrt() + 20.0)).abs() < 1e-4, "{m}");
}

#[test]
fn a_stale_neighbour_is_kept_at_a_wider_distance_by_the_papers_mask() {
    let p = Params {
        collision: CollisionRule::Paper,
        ..Params::paper()
    };
    // UAV at (500, 500); a neighbour reported 50 m east. Moving east ends 30 m from the
    // report: allowed while the report is fresh (d_safe = 20 m), masked once it is one slot
    // old (20 + 20 = 40 m > 30 m). When it is 30 slots old (the neighbour may be anywhere
    // within 620 m) only the moves that increase the distance to the report stay allowed
    // (north, south and the three westward ones); hover and the eastward moves are masked.
    let mut v = LocalView::new(0, 500.0, 500.0, 1e5);
    v.neighbors.push(nb(1, 550.0, 500.0, 0)).unwrap();
    assert!(move_allowed(&v, &p, EAST));
    v.neighbors[0].age_slots = 1;
    assert!(!move_allowed(&v, &p, EAST));
    assert!(move_allowed(&v, &p, WEST), "70 m from the report ≥ 40 m");
    v.neighbors[0].age_slots = 30;
    let m = compute(&v, &p);
    assert!(!m.forced_hover());
    // Moves: 0 hover, 1 E, 2 NE, 3 N, 4 NW, 5 W, 6 SW, 7 S, 8 SE.
    assert_eq!(
        m.tra(),
        &[false, false, false, true, true, true, true, true, false]
    );
    // An absent neighbour (one that left the network) constrains nothing.
    v.neighbors.clear();
    assert!(compute(&v, &p).tra().iter().all(|&a| a));
}

#[test]
fn gnss_error_keeps_the_uav_off_the_edge_and_lets_it_back() {
    let mut p = Params::paper();
    p.gnss_k = 3.0;
    p.gnss_sigma_m = 5.0; // margin 3σ = 15 m: the allowed box is [15, 985]².
    let at = |x: f32| LocalView::new(0, x, 500.0, 1e5);
    // From x = 40 a west move ends at 20 ≥ 15: allowed; from x = 30 it ends at 10: masked.
    assert!(move_allowed(&at(40.0), &p, WEST));
    assert!(!move_allowed(&at(30.0), &p, WEST));
    // Without the error the same move is allowed.
    p.gnss_sigma_m = 0.0;
    assert!(move_allowed(&at(30.0), &p, WEST));
    p.gnss_sigma_m = 5.0;
    // Believed outside the box (x = 5, 10 m out): east (to 25) brings it in; north keeps it
    // 10 m out, west takes it farther: both masked, and the UAV is not stuck in a hover.
    let v = at(5.0);
    assert!(move_allowed(&v, &p, EAST));
    assert!(!move_allowed(&v, &p, NORTH));
    assert!(!move_allowed(&v, &p, WEST));
    assert!(!compute(&v, &p).forced_hover());
}

#[test]
fn a_uav_outside_the_box_never_gets_farther_out_on_either_axis() {
    let mut p = Params::paper();
    p.gnss_k = 3.0;
    p.gnss_sigma_m = 10.0; // margin 30 m: the allowed box is [30, 970]².
                           // Believed at x = 5 (25 m out), y = 960 (inside, 10 m from the top). North-east ends at
                           // (19.14, 974.14): 14.1 m gained on x, 4.1 m lost on y. Their sum falls (25 → 15), yet
                           // the true position, up to 30 m from the believed one, could leave the area at the top.
    let v = LocalView::new(0, 5.0, 960.0, 1e5);
    const NORTH_EAST: usize = 2;
    const SOUTH_EAST: usize = 8;
    assert!(!move_allowed(&v, &p, NORTH_EAST));
    // East and south-east gain on x and lose nothing on y.
    assert!(move_allowed(&v, &p, EAST));
    assert!(move_allowed(&v, &p, SOUTH_EAST));
    // Outside on both axes (a corner): a move may gain on both, or on one and hold the other.
    let c = LocalView::new(0, 5.0, 5.0, 1e5);
    assert!(move_allowed(&c, &p, NORTH_EAST));
    assert!(move_allowed(&c, &p, EAST));
    assert!(!move_allowed(&c, &p, SOUTH_EAST));
}

#[test]
fn coverage_takes_the_reports_as_they_are() {
    // Coverage decides which transmissions are worth trying: it uses the best estimates (the
    // report's position whatever its age, the own GNSS estimate), no margin.
    let mut p = Params::paper();
    let mut v = LocalView::new(0, 500.0, 500.0, 1e5);
    v.gts
        .push(GtStatus {
            x: 600.0,
            y: 500.0,
            aoi_lp_s: 5.0,
            aoi_sp_s: 0.5,
            q_lp: 1,
            q_sp: 0,
        })
        .unwrap();
    v.neighbors.push(nb(1, 1000.0, 500.0, 0)).unwrap();
    let fresh = coverage_sinr(&v, &p, 0);
    v.neighbors[0].age_slots = 10;
    p.gnss_sigma_m = 20.0;
    assert_eq!(coverage_sinr(&v, &p, 0), fresh);
    // A nearer neighbour does lower it.
    v.neighbors[0] = nb(1, 800.0, 500.0, 10);
    assert!(coverage_sinr(&v, &p, 0) < fresh);
}

#[test]
fn an_absent_neighbour_leaves_its_gt_to_the_uav() {
    let p = Params::paper();
    // The worked case of `joint_assignment_and_trajectory_prior`: with UAV 1 in its group,
    // UAV 0 takes GT 0 and leaves GT 1 to UAV 1. Make GT 1 the better GT for UAV 0 too.
    let gt = |x: f32, aoi: f32| GtStatus {
        x,
        y: 500.0,
        aoi_lp_s: aoi,
        aoi_sp_s: 0.5,
        q_lp: 1,
        q_sp: 0,
    };
    let mut v0 = LocalView::new(0, 450.0, 500.0, 1e5);
    v0.gts.push(gt(300.0, 4.0)).unwrap();
    v0.gts.push(gt(560.0, 9.0)).unwrap();
    // UAV 1 sits on GT 1: the joint assignment gives it GT 1 and UAV 0 GT 0.
    v0.neighbors.push(nb(1, 560.0, 500.0, 0)).unwrap();
    assert_eq!(prior::compute(&v0, &p, [1.0; 3]).target(), Some(0));
    // A stale report of it still counts (the assignment uses its last known position).
    v0.neighbors[0].age_slots = 5;
    assert_eq!(prior::compute(&v0, &p, [1.0; 3]).target(), Some(0));
    // Lost (absent from the view): UAV 0 takes the better GT itself.
    v0.neighbors.clear();
    assert_eq!(prior::compute(&v0, &p, [1.0; 3]).target(), Some(1));
}

#[test]
fn two_uavs_inside_each_others_margin_can_separate_under_the_papers_mask() {
    let mut p = Params {
        collision: CollisionRule::Paper,
        ..Params::paper()
    };
    p.gnss_k = 3.0;
    p.gnss_sigma_m = 20.0; // neighbour margin 60√2 = 84.9 m: d_safe + margin = 104.9 m.
    let mut v = LocalView::new(0, 500.0, 500.0, 1e5);
    v.neighbors.push(nb(1, 550.0, 500.0, 0)).unwrap();
    // 50 m apart: moving west (to 70 m) is allowed, east (to 30 m, nearer) is not, and the
    // UAV is not forced to hover.
    assert!(move_allowed(&v, &p, WEST));
    assert!(!move_allowed(&v, &p, EAST));
    assert!(!compute(&v, &p).forced_hover());
    // Nearer than d_safe after the move is never allowed; out of a collision (10 m apart)
    // the moves that end at least d_safe away and farther are.
    v.neighbors[0] = nb(1, 490.0, 500.0, 0);
    assert!(!move_allowed(&v, &p, WEST), "ends 10 m away");
    assert!(move_allowed(&v, &p, EAST), "ends 30 m away, farther");
    assert!(move_allowed(&v, &p, NORTH), "ends 22.4 m away, farther");
}

#[test]
fn observation_layout_2_by_hand() {
    use onboard::obs::{observe, ObsLayout, AGE_CLIP};
    let p = Params::paper();
    let d = p.area_m;
    let mut v = LocalView::new(0, 100.0, 200.0, p.e_init_j / 2.0);
    v.neighbors.push(nb(2, 300.0, 150.0, 3)).unwrap();
    v.gts
        .push(GtStatus {
            x: 100.0,
            y: 200.0 + d / 4.0,
            aoi_lp_s: 2.0 * p.aoi_th_lp_s,
            aoi_sp_s: 0.5,
            q_lp: 1,
            q_sp: 1,
        })
        .unwrap();
    let mut o = [0.0f32; onboard::MAX_OBS];
    // Built for 3 UAVs: the neighbour in the first slot, the second slot empty.
    let n = observe(&v, &p, ObsLayout::V2, 3, &mut o);
    assert_eq!(n, 3 + 4 * 2 + 6);
    assert_eq!(n, ObsLayout::V2.dim(3, 1));
    let own = [100.0 / d, 200.0 / d, 0.5];
    let first = [200.0 / d, -50.0 / d, 1.0, 3.0 / AGE_CLIP];
    let empty = [0.0, 0.0, 0.0, 1.0];
    let gt = [
        0.0,
        0.25,
        2.0,
        0.5 / p.aoi_th_sp_s,
        1.0 / f32::from(p.q_max_lp),
        1.0,
    ];
    let want: Vec<f32> = own
        .iter()
        .chain(&first)
        .chain(&empty)
        .chain(&gt)
        .copied()
        .collect();
    assert_eq!(&o[..n], &want[..]);
    // Layout 1 of the same view: the first two entries of each slot, and an absent
    // neighbour reads like one at the UAV's own position.
    let n1 = observe(&v, &p, ObsLayout::V1, 3, &mut o);
    let want1: Vec<f32> = own
        .iter()
        .chain(&first[..2])
        .chain(&empty[..2])
        .chain(&gt)
        .copied()
        .collect();
    assert_eq!(&o[..n1], &want1[..]);
    // A report older than AGE_CLIP slots reads as 1, like an empty slot's.
    v.neighbors[0].age_slots = 500;
    observe(&v, &p, ObsLayout::V2, 3, &mut o);
    assert_eq!(o[6], 1.0);
    assert_eq!(ObsLayout::from_version(2), Some(ObsLayout::V2));
    assert_eq!(ObsLayout::from_version(3), Some(ObsLayout::V3));
    assert_eq!(ObsLayout::from_version(4), None);
}

/// Layout 3 by hand: layout 2's entries with the AoI ones ln(1 + Δ/Δ_th). A GT 1 000 s old
/// reads ln(1 + 1000/Δ_th), not the clip at 10 thresholds that layouts 1 and 2 give.
#[test]
fn layout_three_reads_log_aoi_unclipped() {
    use onboard::obs::{observe, ObsLayout, AGE_CLIP, AOI_CLIP, LOG_AOI_CLIP};
    let p = Params::paper();
    let d = p.area_m;
    let mut v = LocalView::new(0, 100.0, 200.0, p.e_init_j / 2.0);
    v.neighbors.push(nb(2, 300.0, 150.0, 3)).unwrap();
    v.gts
        .push(GtStatus {
            x: 100.0,
            y: 200.0 + d / 4.0,
            aoi_lp_s: 1000.0,
            aoi_sp_s: 1000.0,
            q_lp: 1,
            q_sp: 1,
        })
        .unwrap();
    let mut o = [0.0f32; onboard::MAX_OBS];
    let n = observe(&v, &p, ObsLayout::V3, 2, &mut o);
    assert_eq!(n, ObsLayout::V3.dim(2, 1));
    assert_eq!(n, 3 + 4 + 6);
    // Δ_th^LP = 10 s, Δ_th^SP = 1 s: ln(101) = 4.61512, ln(1001) = 6.90875.
    assert_eq!((p.aoi_th_lp_s, p.aoi_th_sp_s), (10.0, 1.0));
    let want = [
        100.0 / d,
        200.0 / d,
        0.5,
        200.0 / d,
        -50.0 / d,
        1.0,
        3.0 / AGE_CLIP,
        0.0,
        0.25,
        101.0f32.ln(),
        1001.0f32.ln(),
        1.0 / f32::from(p.q_max_lp),
        1.0,
    ];
    for (i, (got, want)) in o[..n].iter().zip(want).enumerate() {
        assert!((got - want).abs() <= 1e-6, "entry {i}: {got} vs {want}");
    }
    assert!((o[9] - 4.615_121).abs() < 1e-5 && (o[10] - 6.908_755).abs() < 1e-5);
    // Layout 2 of the same view clips both at 10 thresholds.
    observe(&v, &p, ObsLayout::V2, 2, &mut o);
    assert_eq!((o[9], o[10]), (AOI_CLIP, AOI_CLIP));
    // Beyond 1000 thresholds, and for NaN or negative ages: the clip, 0, 0.
    for (aoi, want) in [(1e9, LOG_AOI_CLIP), (f32::NAN, 0.0), (-5.0, 0.0)] {
        v.gts[0].aoi_sp_s = aoi;
        observe(&v, &p, ObsLayout::V3, 2, &mut o);
        assert_eq!(o[10], want, "SP AoI {aoi}");
    }
}

/// The observation's ln(1 + x) against f64 over [0, 1000]: every f32 of [0, 2⁻¹⁰] sampled
/// finely, then a geometric grid to 1000, and the octave boundaries (where the mantissa
/// range switches) exactly: absolute error below 5 · 10⁻⁷ everywhere, 0 at 0.
#[test]
fn the_fast_logarithm_is_within_its_stated_error() {
    use onboard::obs::log1p_fast;
    let mut worst = (0.0f64, 0.0f32);
    let mut check = |x: f32| {
        let err = (f64::from(log1p_fast(x)) - f64::from(x).ln_1p()).abs();
        if err > worst.0 {
            worst = (err, x);
        }
    };
    for i in 0..=100_000u32 {
        check(i as f32 * (1.0 / 1024.0) / 100_000.0);
    }
    let mut x = 1.0 / 1024.0f32;
    while x <= 1000.0 {
        check(x);
        x *= 1.000_37;
    }
    for e in -3..10 {
        let b = 2f32.powi(e) * core::f32::consts::FRAC_1_SQRT_2 - 1.0;
        for d in [-2i32, -1, 0, 1, 2] {
            let v = f32::from_bits((b.max(0.0).to_bits() as i32 + d).max(0) as u32);
            check(v);
        }
    }
    check(1000.0);
    assert!(worst.0 < 5e-7, "error {} at x = {}", worst.0, worst.1);
    assert_eq!(log1p_fast(0.0), 0.0);
}

/// An output shorter than the observation gets its first entries, in every layout, whatever
/// the cut (inside the GTs' block or before it).
#[test]
fn a_short_output_gets_the_observations_prefix() {
    use onboard::obs::{observe, ObsLayout};
    let p = Params::paper();
    let mut v = LocalView::new(0, 100.0, 200.0, p.e_init_j / 2.0);
    v.neighbors.push(nb(2, 300.0, 150.0, 3)).unwrap();
    for i in 0..5 {
        v.gts
            .push(GtStatus {
                x: 90.0 * i as f32,
                y: 700.0,
                aoi_lp_s: 17.0 * i as f32,
                aoi_sp_s: 2.0,
                q_lp: i,
                q_sp: 1,
            })
            .unwrap();
    }
    for layout in [ObsLayout::V1, ObsLayout::V2, ObsLayout::V3] {
        let mut full = [0.0f32; onboard::MAX_OBS];
        let n = observe(&v, &p, layout, 3, &mut full);
        assert_eq!(n, layout.dim(3, 5));
        for cut in [0, 2, 7, 12, n - 7, n - 1] {
            let mut short = vec![0.0f32; cut];
            assert_eq!(observe(&v, &p, layout, 3, &mut short), cut);
            assert_eq!(&short[..], &full[..cut], "{layout:?} cut at {cut}");
        }
    }
}
