//! Rule priors and masks against cases worked by hand from the paper's equations.

use onboard::channel::Channel;
use onboard::mask::{compute, coverage_sinr};
use onboard::prior::{self, sch_score};
use onboard::view::{GtStatus, Neighbor};
use onboard::{CollisionRule, LocalView, Params};

fn gt(x: f32, y: f32, aoi_lp_s: f32, q_lp: u16, q_sp: u16) -> GtStatus {
    GtStatus {
        x,
        y,
        aoi_lp_s,
        aoi_sp_s: 0.5,
        q_lp,
        q_sp,
    }
}

fn close(a: f32, b: f32, tol: f32) {
    assert!((a - b).abs() <= tol, "{a} vs {b}");
}

#[test]
fn scheduling_score() {
    let p = Params::paper();
    // Directly below: d = H = 50 m; C = (5/10)/ln(51) = 0.127 167.
    close(
        sch_score(&p, 100.0, 100.0, &gt(100.0, 100.0, 5.0, 2, 0)),
        0.5 / 51f32.ln(),
        1e-7,
    );
    close(
        sch_score(&p, 100.0, 100.0, &gt(100.0, 100.0, 5.0, 2, 0)),
        0.127_167,
        1e-6,
    );
    // 120 m away horizontally: d = 130 m; C = 0.5/ln(131) = 0.5/4.875 197 = 0.102 560.
    close(
        sch_score(&p, 0.0, 0.0, &gt(120.0, 0.0, 5.0, 1, 0)),
        0.102_560,
        1e-6,
    );
    // No queued LP: score 0 whatever the AoI.
    assert_eq!(sch_score(&p, 0.0, 0.0, &gt(0.0, 0.0, 99.0, 0, 1)), 0.0);
}

#[test]
fn joint_assignment_and_trajectory_prior() {
    let p = Params::paper();
    // UAV 0 at (100, 500), UAV 1 at (900, 500); GT 0 near UAV 0 (old LP), GT 1 near UAV 1.
    let mut v0 = LocalView::new(0, 100.0, 500.0, 1e5);
    v0.neighbors
        .push(Neighbor {
            id: 1,
            x: 900.0,
            y: 500.0,
            age_slots: 0,
        })
        .unwrap();
    for g in [
        gt(200.0, 500.0, 8.0, 1, 0),
        gt(800.0, 500.0, 6.0, 1, 0),
        gt(500.0, 0.0, 0.0, 0, 1),
    ] {
        v0.gts.push(g).unwrap();
    }
    let mut v1 = LocalView::new(1, 900.0, 500.0, 1e5);
    v1.neighbors
        .push(Neighbor {
            id: 0,
            x: 100.0,
            y: 500.0,
            age_slots: 0,
        })
        .unwrap();
    v1.gts = v0.gts.clone();
    let p0 = prior::compute(&v0, &p, [1.5, 2.0, 1.0]);
    let p1 = prior::compute(&v1, &p, [1.5, 2.0, 1.0]);
    // Scores: C(0,GT0) = 0.8/ln(112.80) = 0.1693, C(0,GT1) = 0.6/ln(701.78) = 0.0915,
    // C(1,GT0) = 0.8/ln(701.78) = 0.1220, C(1,GT1) = 0.6/ln(112.80) = 0.1270; the optimum
    // (GT 0, GT 1) = 0.2963 beats (GT 1, GT 0) = 0.2135, and both UAVs compute it.
    assert_eq!(p0.target(), Some(0));
    assert_eq!(p1.target(), Some(1));
    assert_eq!(p0.sch(), &[1.5, 0.0, 0.0, 0.0]);
    assert_eq!(p1.sch(), &[0.0, 1.5, 0.0, 0.0]);
    // Trajectory prior of UAV 0: d* = (100, 0, −50), |d*| = 111.803.
    let t = p0.tra();
    close(t[0], 0.0, 0.0); // hover
    close(t[1], 2.0 * 100.0 / 111.803_4, 1e-5); // east: 1.788 854
    close(
        t[2],
        2.0 * 100.0 * std::f32::consts::FRAC_1_SQRT_2 / 111.803_4,
        1e-5,
    ); // NE: 1.264 911
    close(t[3], 0.0, 1e-6); // north: orthogonal
    assert_eq!(t[5], 0.0); // west: negative cosine clipped
    close(t[8], t[2], 1e-6); // SE mirrors NE
}

#[test]
fn interval_prior() {
    let p = Params::paper();
    // Σ Q^SP = 5 of Q^SP_max = 20: ϱ = 0.25, so the preferred L̄ is 0.75.
    let mut v = LocalView::new(0, 500.0, 500.0, 1e5);
    for i in 0..5 {
        v.gts.push(gt(10.0 * i as f32, 0.0, 0.0, 0, 1)).unwrap();
    }
    v.gts.push(gt(0.0, 10.0, 0.0, 0, 0)).unwrap();
    let pr = prior::compute(&v, &p, [1.0, 1.0, 2.0]);
    let lbar = |l: f32| (l - 1.0) / 199.0;
    let want: Vec<f32> = [1.0f32, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0]
        .iter()
        .map(|&l| 2.0 * (1.0 - (lbar(l) - 0.75).abs()))
        .collect();
    for (g, w) in pr.int().iter().zip(&want) {
        close(*g, *w, 1e-6);
    }
    close(pr.int()[7], 1.5, 1e-6); // S(200) = 1 − |1 − 0.75| = 0.75, ×κ_int = 2
    close(pr.int()[0], 0.5, 1e-6); // S(1) = 0.25
                                   // No target (no queued LP anywhere): the "no GT" entry carries κ_sch, moves get nothing.
    assert_eq!(pr.target(), None);
    assert_eq!(pr.sch()[6], 1.0);
    assert!(pr.tra().iter().all(|&b| b == 0.0));
}

#[test]
fn trajectory_mask_hand_cases() {
    let p = Params::paper();
    // At x = 5 m: west, north-west and south-west leave the area.
    let mut v = LocalView::new(0, 5.0, 500.0, 1e5);
    // A neighbour 30 m east: east (to 25 m, 10 m from it) breaks d_safe; north-east ends
    // √((30 − 14.142)² + 14.142²) = 21.25 m away and is allowed.
    v.neighbors
        .push(Neighbor {
            id: 1,
            x: 35.0,
            y: 500.0,
            age_slots: 0,
        })
        .unwrap();
    v.gts.push(gt(0.0, 0.0, 0.0, 0, 0)).unwrap();
    let paper = Params {
        collision: CollisionRule::Paper,
        ..p.clone()
    };
    let m = compute(&v, &paper);
    assert_eq!(
        m.tra(),
        &[true, false, true, true, false, false, false, true, true]
    );
    assert!(!m.forced_hover());
    // The collision-free mask (the default) also masks north-east and south-east: the
    // neighbour may fly west to (15, 500), and (19.14, 514.14) is 14.73 m from there. North
    // and south are perpendicular to the offset (−30, 0), so separating.
    let m = compute(&v, &p);
    assert_eq!(
        m.tra(),
        &[true, false, false, true, false, false, false, true, false]
    );
}

#[test]
fn coverage_hand_case() {
    let p = Params::paper();
    // GT directly below UAV 0; the neighbour 1000 m away horizontally interferes.
    let ch = Channel::<f64>::paper();
    let want = ch.received_w(0.0) / (ch.noise_w + ch.received_w(1000.0));
    let mut v = LocalView::new(0, 0.0, 0.0, 1e5);
    v.neighbors
        .push(Neighbor {
            id: 1,
            x: 1000.0,
            y: 0.0,
            age_slots: 0,
        })
        .unwrap();
    v.gts.push(gt(0.0, 0.0, 0.0, 0, 0)).unwrap(); // below UAV 0
    v.gts.push(gt(1000.0, 0.0, 0.0, 0, 0)).unwrap(); // below the neighbour
    v.gts.push(gt(500.0, 0.0, 0.0, 0, 0)).unwrap(); // half way: equal powers, SINR < 1
    let got = f64::from(coverage_sinr(&v, &p, 0));
    assert!((got / want - 1.0).abs() < 1e-4, "{got} vs {want}");
    let m = compute(&v, &p);
    assert_eq!(m.sch(), &[true, false, false, false]);
    assert_eq!(m.num_covered(), 1);
    assert!(coverage_sinr(&v, &p, 2) < 1.0);
}
