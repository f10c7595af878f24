//! `host-sim view --png`: one episode as a picture (plotters, bitmap backend, the `dejavu`
//! font embedded so it renders the same everywhere). Left, the map: GTs by type (people ●,
//! responder ▲, sensor ■) coloured by their mean LP AoI over the episode, every UAV's path,
//! collisions (×, red: closer than d_safe), near misses (•, orange: closer than 2 d_safe),
//! monitor hand-overs (◆) and where a UAV was lost (✚). Right, the GTs' mean and largest LP
//! AoI over the slots.

use super::read::Episode;
use super::style::{register_sans, PALETTE};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

/// What the map marks, found from the slots (positions at slot start).
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Events {
    /// Midpoints of pairs closer than d_safe (one per pair and slot).
    pub collisions: Vec<(f64, f64)>,
    /// Midpoints of pairs closer than 2 d_safe but not d_safe.
    pub near_misses: Vec<(f64, f64)>,
    /// Where a UAV's monitor handed it to the rule prior (the first slot of each hand-over).
    pub handovers: Vec<(f64, f64)>,
    /// Where each lost UAV stopped.
    pub losses: Vec<(f64, f64)>,
}

/// Points of one kind of event, their colour and their legend.
type Mark<'a> = (&'a [(f64, f64)], RGBColor, &'static str);

/// The [`Events`] of an episode.
pub fn events(ep: &Episode) -> Events {
    let mut ev = Events::default();
    let mut prev: Option<&super::read::Slot> = None;
    for s in &ep.slots {
        for (i, a) in s.uavs.iter().enumerate() {
            for b in &s.uavs[i + 1..] {
                let d = (a.x - b.x).hypot(a.y - b.y);
                let mid = ((a.x + b.x) / 2.0, (a.y + b.y) / 2.0);
                if d < ep.d_safe_m {
                    ev.collisions.push(mid);
                } else if d < 2.0 * ep.d_safe_m {
                    ev.near_misses.push(mid);
                }
            }
            let before = prev.and_then(|p| p.uavs.iter().find(|u| u.id == a.id));
            if a.rule_prior && !before.is_some_and(|u| u.rule_prior) {
                ev.handovers.push((a.x, a.y));
            }
            if a.lost && !before.is_some_and(|u| u.lost) {
                ev.losses.push((a.x, a.y));
            }
        }
        prev = Some(s);
    }
    ev
}

/// Mean LP AoI of each GT over the slots (`None`: untracked).
fn mean_ages(ep: &Episode) -> Vec<Option<f64>> {
    (0..ep.gts.len())
        .map(|g| {
            let v: Vec<f64> = ep
                .slots
                .iter()
                .filter_map(|s| s.gts.get(g).and_then(|a| a.aoi_lp))
                .collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        })
        .collect()
}

/// Green (the freshest GT of the episode, `lo`) to red (the oldest, `hi`).
fn heat(v: f64, lo: f64, hi: f64) -> RGBColor {
    let f = if hi > lo {
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    RGBColor((40.0 + 200.0 * f) as u8, (170.0 - 140.0 * f) as u8, 60)
}

/// A panel's coordinates: f64 on both axes.
type Plane = Cartesian2d<RangedCoordf64, RangedCoordf64>;

/// The legend of a panel, boxed, at `at`.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Plane>,
    at: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .position(at)
        .draw()
}

/// Draws `ep` into the PNG file `path` (1400 × 700 pixels).
pub fn draw(ep: &Episode, path: &Path) -> Result<(), String> {
    register_sans();
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let root = BitMapBackend::new(path, (1400, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (left, right) = root.split_horizontally(700);
    let n_uav = ep.slots.first().map_or(0, |s| s.uavs.len());
    let title = format!(
        "episode {}: {} UAVs, {} GTs, {} × {} m, {} slots",
        ep.index,
        n_uav,
        ep.gts.len(),
        ep.area_m,
        ep.area_m,
        ep.slots.len()
    );
    let a = ep.area_m;
    let ages = mean_ages(ep);
    let oldest = ages
        .iter()
        .flatten()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    let freshest = ages.iter().flatten().cloned().fold(f64::INFINITY, f64::min);
    let x_desc = if oldest.is_finite() {
        format!(
            "x (m) · GTs ● people ▲ responder ■ sensor, mean LP AoI green {freshest:.0} s → red {oldest:.0} s (grey: none)"
        )
    } else {
        "x (m)".to_string()
    };
    let mut map = ChartBuilder::on(&left)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..a, 0.0..a)
        .map_err(|x| e(&x))?;
    map.configure_mesh()
        .x_desc(x_desc)
        .y_desc("y (m)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|x| e(&x))?;
    let h = a * 0.008;
    for (g, age) in ep.gts.iter().zip(&ages) {
        let style = age
            .map_or(RGBColor(160, 160, 160), |v| heat(v, freshest, oldest))
            .filled();
        let r = map.plotting_area();
        match g.kind.as_str() {
            "responder" => r.draw(&TriangleMarker::new((g.x, g.y), 7, style)),
            "sensor" => r.draw(&Rectangle::new(
                [(g.x - h, g.y - h), (g.x + h, g.y + h)],
                style,
            )),
            _ => r.draw(&Circle::new((g.x, g.y), 6, style)),
        }
        .map_err(|x| e(&x))?;
    }
    for u in 0..n_uav {
        let c = PALETTE[u % PALETTE.len()];
        let path: Vec<(f64, f64)> = ep
            .slots
            .iter()
            .filter_map(|s| s.uavs.get(u).map(|p| (p.x, p.y)))
            .collect();
        map.draw_series(LineSeries::new(path.iter().copied(), c.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(format!("UAV {u}"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
        if let Some(&s) = path.first() {
            map.plotting_area()
                .draw(&Circle::new(s, 5, c.stroke_width(2)))
                .map_err(|x| e(&x))?;
        }
    }
    let ev = events(ep);
    let marks: [Mark<'_>; 4] = [
        (
            &ev.near_misses,
            RGBColor(255, 150, 0),
            "near miss (< 2 d_safe)",
        ),
        (&ev.collisions, RGBColor(220, 0, 0), "collision (< d_safe)"),
        (&ev.handovers, BLACK, "monitor hand-over"),
        (&ev.losses, RGBColor(90, 0, 140), "UAV lost"),
    ];
    for (k, (pts, c, label)) in marks.into_iter().enumerate() {
        let style = c.stroke_width(2);
        let label = format!("{label}: {}", pts.len());
        if k == 0 {
            map.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(|x| e(&x))?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 8, y), 3, c.filled()));
        } else {
            map.draw_series(pts.iter().map(|&p| Cross::new(p, 7, style)))
                .map_err(|x| e(&x))?
                .label(label)
                .legend(move |(x, y)| Cross::new((x + 8, y), 5, style));
        }
    }
    legend(&mut map, SeriesLabelPosition::UpperRight).map_err(|x| e(&x))?;
    // Right: the GTs' LP AoI over time.
    let series = |f: fn(&[f64]) -> f64| -> Vec<(f64, f64)> {
        ep.slots
            .iter()
            .filter_map(|s| {
                let v: Vec<f64> = s.gts.iter().filter_map(|g| g.aoi_lp).collect();
                (!v.is_empty()).then(|| (s.t as f64, f(&v)))
            })
            .collect()
    };
    let mean = series(|v| v.iter().sum::<f64>() / v.len() as f64);
    let max = series(|v| v.iter().cloned().fold(0.0, f64::max));
    let top = max.iter().map(|p| p.1).fold(1.0f64, f64::max) * 1.05;
    let t_end = ep.slots.last().map_or(1.0, |s| s.t as f64).max(1.0);
    let mut aoi = ChartBuilder::on(&right)
        .caption("GTs' LP AoI over the episode", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..t_end, 0.0..top)
        .map_err(|x| e(&x))?;
    aoi.configure_mesh()
        .x_desc("slot")
        .y_desc("LP AoI (s)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|x| e(&x))?;
    for (pts, c, label) in [
        (mean, PALETTE[0], "mean over GTs"),
        (max, PALETTE[3], "largest"),
    ] {
        aoi.draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
    }
    legend(&mut aoi, SeriesLabelPosition::UpperLeft).map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}
