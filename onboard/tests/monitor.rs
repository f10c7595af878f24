//! The liveness monitor (`onboard::monitor`) worked by hand: when it hands over, for how
//! long, and what counts as progress.

mod common;
use common::params;

use onboard::monitor::{Control, Monitor, MonitorParams};
use onboard::view::GtStatus;
use onboard::{Decision, LocalView, Params};

fn monitored(stall_slots: u16, handover_slots: u16) -> Params {
    Params {
        monitor: MonitorParams {
            stall_slots,
            handover_slots,
            ..MonitorParams::SHIPPED
        },
        ..params()
    }
}

/// A UAV at (x, 500) with two GTs, GT 1's LP AoI `aoi_1` s.
fn view(x: f32, aoi_1: f32) -> LocalView {
    let mut v = LocalView::new(0, x, 500.0, 1e5);
    for (gx, aoi) in [(500.0, 5.0), (900.0, aoi_1)] {
        v.gts
            .push(GtStatus {
                x: gx,
                y: 500.0,
                aoi_lp_s: aoi,
                aoi_sp_s: 0.0,
                q_lp: 1,
                q_sp: 0,
            })
            .unwrap();
    }
    v
}

fn on(gt: usize) -> Decision {
    Decision {
        gt,
        mv: 0,
        interval: 0,
    }
}

#[test]
fn a_stall_hands_m_slots_to_the_rule_prior_then_the_policy_again() {
    let p = monitored(4, 3);
    let mut m = Monitor::new();
    // Slot 1 opens the window (no anchor yet), then 4 slots on GT 0 within 40 m while GT 1's
    // AoI is 150 s > 100 s: the 4th is a stall.
    assert_eq!(m.update(&view(500.0, 150.0), &p, &on(0)), Control::Policy);
    for (i, x) in [510.0, 520.0, 530.0].into_iter().enumerate() {
        assert_eq!(
            m.update(&view(x, 150.0), &p, &on(0)),
            Control::Policy,
            "slot {}",
            i + 2
        );
    }
    assert_eq!(
        m.update(&view(530.0, 150.0), &p, &on(0)),
        Control::RulePrior
    );
    assert_eq!(m.stalls(), 1);
    // Three slots of the rule prior (whatever they do), then the policy from a new window.
    assert_eq!(
        m.update(&view(600.0, 150.0), &p, &on(1)),
        Control::RulePrior
    );
    assert_eq!(
        m.update(&view(700.0, 150.0), &p, &on(1)),
        Control::RulePrior
    );
    assert_eq!(m.update(&view(800.0, 150.0), &p, &on(1)), Control::Policy);
    // The new window starts at (800, 500) on GT 1: four more still slots stall again.
    for _ in 0..3 {
        assert_eq!(m.update(&view(800.0, 150.0), &p, &on(1)), Control::Policy);
    }
    // GT 1 is the scheduled one now; GT 0 (5 s) is fresh: not stale, no stall.
    assert_eq!(m.update(&view(800.0, 150.0), &p, &on(1)), Control::Policy);
    assert_eq!(m.stalls(), 1);
}

#[test]
fn moving_or_serving_a_new_gt_is_progress() {
    let p = monitored(3, 5);
    let mut m = Monitor::new();
    m.update(&view(500.0, 150.0), &p, &on(0));
    // 41 m from the anchor: progress, a new window.
    m.update(&view(520.0, 150.0), &p, &on(0));
    m.update(&view(541.0, 150.0), &p, &on(0));
    m.update(&view(545.0, 150.0), &p, &on(0));
    // A new GT: progress.
    m.update(&view(545.0, 150.0), &p, &on(1));
    m.update(&view(545.0, 150.0), &p, &on(1));
    m.update(&view(545.0, 150.0), &p, &on(1));
    assert_eq!(m.control(), Control::Policy);
    // "No GT" (index K = 2) is not a new GT: the third still slot after GT 1 stalls (GT 0 is
    // fresh, but GT 1 is not the scheduled one any more and is stale).
    assert_eq!(
        m.update(&view(545.0, 150.0), &p, &on(2)),
        Control::RulePrior
    );
}

#[test]
fn off_or_without_stale_gts_it_never_hands_over() {
    let mut p = monitored(2, 5);
    let mut m = Monitor::new();
    for _ in 0..50 {
        // Every other GT is fresh (99 s ≤ 100 s).
        assert_eq!(m.update(&view(500.0, 99.0), &p, &on(0)), Control::Policy);
    }
    p.monitor.enabled = false;
    let mut m = Monitor::new();
    for _ in 0..50 {
        assert_eq!(m.update(&view(500.0, 500.0), &p, &on(0)), Control::Policy);
    }
    assert_eq!(m.stalls(), 0);
    // A NaN position (a corrupt estimate) never counts as standing still.
    p.monitor.enabled = true;
    let mut m = Monitor::new();
    for _ in 0..50 {
        assert_eq!(
            m.update(&view(f32::NAN, 500.0), &p, &on(0)),
            Control::Policy
        );
    }
}

#[test]
fn params_check_the_monitor() {
    let mut p = monitored(0, 5);
    assert!(p.check().is_err());
    p.monitor.enabled = false;
    assert!(p.check().is_ok(), "off, N is not used");
    p.monitor.still_m = f32::NAN;
    assert!(p.check().is_err());
    assert!(monitored(100, 30).check().is_ok());
}
