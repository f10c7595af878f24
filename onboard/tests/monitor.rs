//! The liveness monitor (`onboard::monitor`) worked by hand: when it hands over, for how
//! long, and what counts as progress.

use onboard::monitor::{Control, Monitor};
use onboard::params::MonitorParams;
use onboard::view::{GtStatus, Neighbor};
use onboard::{LocalView, Params};

fn monitored(stall_slots: u16, handover_slots: u16) -> Params {
    Params {
        monitor: MonitorParams {
            stall_slots,
            handover_slots,
            // The hand-worked ages below are against 100 s (the shipped runtime takes 200 s).
            stale_aoi_s: 100.0,
            ..MonitorParams::SHIPPED
        },
        ..Params::paper()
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

#[test]
fn a_stall_hands_m_slots_to_the_rule_prior_then_the_policy_again() {
    let p = monitored(4, 3);
    let mut m = Monitor::new();
    // Slot 1 opens the window (no anchor yet), then 4 slots within 40 m serving GT 0 (5 s,
    // fresh) while GT 1 (150 s > 100 s) is stale: the 4th is a stall.
    assert_eq!(m.update(&view(500.0, 150.0), &p, 0), Control::Policy);
    for (i, x) in [510.0, 520.0, 530.0].into_iter().enumerate() {
        assert_eq!(
            m.update(&view(x, 150.0), &p, 0),
            Control::Policy,
            "slot {}",
            i + 2
        );
    }
    assert_eq!(m.update(&view(530.0, 150.0), &p, 0), Control::RulePrior);
    assert_eq!(m.stalls(), 1);
    // Three slots of the rule prior (whatever they do), then the policy from a new window.
    assert_eq!(m.update(&view(600.0, 150.0), &p, 1), Control::RulePrior);
    assert_eq!(m.update(&view(700.0, 150.0), &p, 1), Control::RulePrior);
    assert_eq!(m.update(&view(800.0, 150.0), &p, 1), Control::Policy);
    // From the new window at (800, 500): serving the stale GT 1 is progress, however long.
    for _ in 0..10 {
        assert_eq!(m.update(&view(800.0, 150.0), &p, 1), Control::Policy);
    }
    assert_eq!(m.stalls(), 1);
}

#[test]
fn moving_or_serving_a_stale_gt_is_progress() {
    let p = monitored(3, 5);
    let mut m = Monitor::new();
    m.update(&view(500.0, 150.0), &p, 0);
    // 41 m from the anchor: progress, a new window.
    m.update(&view(520.0, 150.0), &p, 0);
    m.update(&view(541.0, 150.0), &p, 0);
    m.update(&view(545.0, 150.0), &p, 0);
    // Serving the stale GT: progress.
    m.update(&view(545.0, 150.0), &p, 1);
    m.update(&view(545.0, 150.0), &p, 0);
    m.update(&view(545.0, 150.0), &p, 0);
    assert_eq!(m.control(), Control::Policy);
    // Switching among fresh GTs, or "no GT" (index K = 2), is not: the third still slot
    // after the stale GT was served stalls.
    assert_eq!(m.update(&view(545.0, 150.0), &p, 2), Control::RulePrior);
}

#[test]
fn off_or_without_stale_gts_it_never_hands_over() {
    let mut p = monitored(2, 5);
    let mut m = Monitor::new();
    for _ in 0..50 {
        // Every other GT is fresh (99 s ≤ 100 s).
        assert_eq!(m.update(&view(500.0, 99.0), &p, 0), Control::Policy);
    }
    p.monitor.enabled = false;
    let mut m = Monitor::new();
    for _ in 0..50 {
        assert_eq!(m.update(&view(500.0, 500.0), &p, 0), Control::Policy);
    }
    assert_eq!(m.stalls(), 0);
    // A NaN position (a corrupt estimate) never counts as standing still.
    p.monitor.enabled = true;
    let mut m = Monitor::new();
    for _ in 0..50 {
        assert_eq!(m.update(&view(f32::NAN, 500.0), &p, 0), Control::Policy);
    }
}

#[test]
fn a_gt_aged_with_nothing_waiting_is_not_stale() {
    // GT 1 is 500 s old but has no LP waiting (it generated nothing: bursty traffic's off
    // period): no UAV can refresh it, so hovering beside GT 0 is no stall.
    let p = monitored(2, 5);
    let mut idle = view(500.0, 500.0);
    idle.gts[1].q_lp = 0;
    let mut m = Monitor::new();
    for _ in 0..50 {
        assert_eq!(m.update(&idle, &p, 0), Control::Policy);
    }
    assert_eq!(m.stalls(), 0);
    // One LP arrives at GT 1: now it is stale, and the window starts there (the idle slots
    // before do not count): the second slot standing still is the stall (N = 2).
    idle.gts[1].q_lp = 1;
    assert_eq!(m.update(&idle, &p, 0), Control::Policy);
    assert_eq!(m.update(&idle, &p, 0), Control::RulePrior);
    assert_eq!(m.stalls(), 1);
}

/// `view` (every GT fresh: no stall can start) with a partner at (700, 500) whose report is
/// `age` slots old, or none.
fn with_partner(age: Option<u16>) -> LocalView {
    let mut v = view(500.0, 5.0);
    if let Some(age_slots) = age {
        v.neighbors
            .push(Neighbor {
                id: 1,
                x: 700.0,
                y: 500.0,
                age_slots,
            })
            .unwrap();
    }
    v
}

#[test]
fn a_lost_partner_hands_control_to_the_rule_prior_until_it_reports_again() {
    let p = monitored(100, 30);
    let mut m = Monitor::new();
    // Never heard a partner: flying alone from the start is not a loss.
    assert_eq!(m.update(&with_partner(None), &p, 0), Control::Policy);
    // Heard, then gone from the (unlimited-radius) view: the rule prior from the next slot.
    assert_eq!(m.update(&with_partner(Some(0)), &p, 0), Control::Policy);
    for _ in 0..5 {
        assert_eq!(m.update(&with_partner(None), &p, 0), Control::RulePrior);
    }
    assert_eq!(m.partner_losses(), 1);
    // Back: the policy again.
    assert_eq!(m.update(&with_partner(Some(0)), &p, 0), Control::Policy);
    // A report 9 slots old is a partner; 10 slots old (report_age_slots) a lost one.
    assert_eq!(m.update(&with_partner(Some(9)), &p, 0), Control::Policy);
    assert_eq!(m.update(&with_partner(Some(10)), &p, 0), Control::RulePrior);
    assert_eq!((m.partner_losses(), m.stalls()), (2, 0));
    // With a limited neighbour radius a partner leaves the view by flying away: not a loss.
    let radius = Params {
        neighbor_radius_m: 300.0,
        ..monitored(100, 30)
    };
    let mut m = Monitor::new();
    m.update(&with_partner(Some(0)), &radius, 0);
    assert_eq!(m.update(&with_partner(None), &radius, 0), Control::Policy);
    // Configured for one partner that never reports: lost in the first slot's view already.
    let mut m = Monitor::expecting(1);
    assert_eq!(m.control_for(&with_partner(None), &p), Control::RulePrior);
    assert_eq!(m.update(&with_partner(None), &p, 0), Control::RulePrior);
    assert_eq!(m.partner_losses(), 1);
    // Asked not to: the policy flies on alone.
    let mut off = monitored(100, 30);
    off.monitor.lost_partner = false;
    let mut m = Monitor::new();
    m.update(&with_partner(Some(0)), &off, 0);
    for _ in 0..5 {
        assert_eq!(m.update(&with_partner(None), &off, 0), Control::Policy);
    }
    assert_eq!(m.partner_losses(), 0);
    // A heuristic's monitor: the same loss, the policy flies on, and stalls are still watched.
    let mut m = Monitor::expecting(1).without_partner_fallback();
    assert_eq!(m.control_for(&with_partner(None), &p), Control::Policy);
    for _ in 0..5 {
        assert_eq!(m.update(&with_partner(None), &p, 0), Control::Policy);
    }
    assert_eq!(m.partner_losses(), 0);
    let mut m = Monitor::new().without_partner_fallback();
    let stale = view(500.0, 150.0);
    let control: Vec<Control> = (0..101).map(|_| m.update(&stale, &p, 0)).collect();
    assert_eq!(
        control.last(),
        Some(&Control::RulePrior),
        "N = 100 still slots"
    );
    assert_eq!(m.stalls(), 1);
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
    let mut p = monitored(100, 30);
    p.monitor.report_age_slots = 0;
    assert!(p.check().is_err(), "every report would be too old");
    p.monitor.lost_partner = false;
    assert!(p.check().is_ok());
}
