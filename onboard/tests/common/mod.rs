//! Shared fixtures of the onboard integration tests.

use onboard::channel::{db_to_linear, Channel};
use onboard::Params;

/// The paper's scenario constants (Table I, d = 1000 m, K = 20) as onboard parameters.
pub fn params() -> Params {
    let mut intervals = heapless::Vec::new();
    for l in [1u16, 2, 5, 10, 20, 50, 100, 200] {
        intervals.push(l).unwrap();
    }
    Params {
        area_m: 1000.0,
        v_max_mps: 20.0,
        tau_s: 1.0,
        d_safe_m: 20.0,
        neighbor_radius_m: f32::INFINITY,
        channel: Channel::paper(),
        gamma_th: db_to_linear(5.0f32),
        aoi_th_lp_s: 10.0,
        aoi_th_sp_s: 1.0,
        e_init_j: 200e3,
        q_max_lp: 10,
        q_max_sp: 20,
        intervals,
        minislots: 200,
        gnss_sigma_m: 0.0,
        collision: onboard::CollisionRule::Reachable,
        monitor: onboard::monitor::MonitorParams::OFF,
    }
}
