//! Fuzzes the decision path on arbitrary degraded views: any bytes become a view (own
//! position, energy, up to 7 neighbours with any report age, up to 16 GTs, any f32 including
//! NaN and ±∞) and a GNSS σ; the masks, priors and the rule-only decision must return without
//! panicking, choose only allowed actions, and the observation must stay in its ranges.
//!
//! `scripts/fuzz.sh` runs it coverage-guided; CI builds it and runs a short smoke.
#![no_main]

use libfuzzer_sys::fuzz_target;
use onboard::decide::decide_rule_only;
use onboard::obs::{observe, ObsLayout, AOI_CLIP};
use onboard::view::{GtStatus, Neighbor};
use onboard::{CollisionRule, LocalView, Params};

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
}

fn params(sigma: f32, collision: CollisionRule) -> Params {
    Params {
        gnss_sigma_m: sigma,
        collision,
        monitor: onboard::MonitorParams::SHIPPED,
        ..Params::paper()
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    // σ within the range Params::check accepts (finite, ≥ 0): its low bits pick it.
    let byte = b.u8();
    let sigma = f32::from(byte % 64);
    // Its top bit picks the collision rule.
    let rule = if byte & 0x80 == 0 {
        CollisionRule::Reachable
    } else {
        CollisionRule::Paper
    };
    let p = params(sigma, rule);
    if p.check().is_err() {
        return;
    }
    let mut v = LocalView::new(0, b.f32(), b.f32(), b.f32());
    let n_nb = b.u8() % 8;
    for i in 0..n_nb {
        let n = Neighbor {
            id: i + 1,
            x: b.f32(),
            y: b.f32(),
            age_slots: b.u16(),
        };
        let _ = v.neighbors.push(n);
    }
    let n_gt = 1 + b.u8() % 16;
    for _ in 0..n_gt {
        let g = GtStatus {
            x: b.f32(),
            y: b.f32(),
            aoi_lp_s: b.f32(),
            aoi_sp_s: b.f32(),
            q_lp: b.u16(),
            q_sp: b.u16() % 2,
        };
        let _ = v.gts.push(g);
    }
    let (d, _, m) = decide_rule_only(&v, &p);
    assert!(m.sch()[d.gt], "masked GT chosen");
    assert!(m.tra()[d.mv], "masked move chosen");
    assert!(d.interval < p.intervals.len());
    let mut obs = [0.0f32; onboard::MAX_OBS];
    for layout in [ObsLayout::V1, ObsLayout::V2, ObsLayout::V3] {
        let n = observe(&v, &p, layout, 8, &mut obs);
        for &x in &obs[..n] {
            assert!(
                x.is_finite() && (-1.0..=AOI_CLIP).contains(&x),
                "observation entry {x}"
            );
        }
    }
});
