//! PNG figures of the experiments: line charts with a legend, axis labels and optional 95 %
//! interval bars (any interval, symmetric or not), drawn with plotters' bitmap backend. Colours and the embedded
//! DejaVu Sans are `host_sim::view::style`'s, so a figure renders the same on every machine.

use host_sim::view::style::{register_sans, PALETTE};
use plotters::prelude::*;
use std::path::Path;

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// (x, y) points in x order; NaN points are skipped.
    pub points: Vec<(f64, f64)>,
    /// The 95 % interval (low, high) at each point (empty: no error bars).
    pub err: Vec<(f64, f64)>,
    /// Dashed line (a reference level, e.g. a heuristic's evaluated return).
    pub dashed: bool,
    /// Index into the palette (the same method keeps its colour in every figure).
    pub color: usize,
}

/// A chart: one PNG.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// X axis label with unit.
    pub x_label: String,
    /// Y axis label with unit.
    pub y_label: String,
    /// Names of the x positions 0, 1, … of a categorical axis; when set, only those are
    /// labelled. Empty for a numeric axis.
    pub x_categories: Vec<String>,
    /// The lines.
    pub series: Vec<Series>,
    /// Draw the y axis logarithmically when the data span a decade or more and are all
    /// positive (lower ends of the error bars included); linear otherwise.
    pub log_y: bool,
    /// Draw the x axis logarithmically (every x positive; linear otherwise).
    pub log_x: bool,
}

/// The smallest span (largest / smallest value) drawn on a logarithmic y axis.
const LOG_SPAN: f64 = 10.0;

/// Whether `chart` is drawn with a logarithmic y axis: it asks for one, and every finite
/// point and lower error-bar end is positive, the largest upper end at least [`LOG_SPAN`]
/// times the smallest lower end.
fn uses_log_y(chart: &Chart) -> bool {
    if !chart.log_y {
        return false;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &chart.series {
        for (i, p) in s.points.iter().enumerate() {
            if !p.1.is_finite() {
                continue;
            }
            let (l, h) = s
                .err
                .get(i)
                .copied()
                .filter(|(l, h)| l.is_finite() && h.is_finite())
                .unwrap_or((p.1, p.1));
            lo = lo.min(l.min(p.1));
            hi = hi.max(h.max(p.1));
        }
    }
    lo > 0.0 && hi >= LOG_SPAN * lo
}

/// Whether `chart` is drawn with a logarithmic x axis: it asks for one and every finite x
/// is positive.
fn uses_log_x(chart: &Chart) -> bool {
    chart.log_x
        && chart
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .all(|p| !p.0.is_finite() || p.0 > 0.0)
}

/// A series as drawn: points (g(x), f(y)) and error bars (g(x), f(low), f(y), f(high)).
type Drawn = (Vec<(f64, f64)>, Vec<(f64, f64, f64, f64)>);

/// Each series' points and bars mapped by `g` (x) and `f` (y) (log10 on a logarithmic axis,
/// the identity otherwise; NaN points skipped).
fn drawn(chart: &Chart, g: impl Fn(f64) -> f64, f: impl Fn(f64) -> f64) -> Vec<Drawn> {
    chart
        .series
        .iter()
        .map(|s| {
            let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
            let pts = s
                .points
                .iter()
                .filter(|p| ok(p))
                .map(|p| (g(p.0), f(p.1)))
                .collect();
            let bars = s
                .points
                .iter()
                .zip(&s.err)
                .filter(|(p, (l, h))| ok(p) && l.is_finite() && h.is_finite())
                .map(|(p, (l, h))| (g(p.0), f(*l), f(p.1), f(*h)))
                .collect();
            (pts, bars)
        })
        .collect()
}

/// A tick label of a logarithmic axis at exponent `e`: the value 10^e to two significant
/// digits (thousands as `k`).
fn log_tick(e: f64) -> String {
    let v = 10f64.powf(e);
    if v >= 1e4 {
        format!("{:.0}k", v / 1e3)
    } else if v >= 100.0 {
        let m = 10f64.powi(v.log10().floor() as i32 - 1);
        format!("{:.0}", (v / m).round() * m)
    } else {
        let digits = (1 - v.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    }
}

/// The padded range of `values` (NaN skipped); a flat or empty range is widened.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

/// A tick label that reads well at the axis' span (thousands as `k` on large spans).
/// An x tick: the category at an integer position of a categorical axis (nothing between
/// them), else the number.
fn x_tick(v: f64, span: f64, categories: &[String]) -> String {
    if categories.is_empty() {
        return tick(v, span);
    }
    let i = v.round();
    match categories.get(i as usize) {
        Some(c) if (v - i).abs() < 1e-6 && i >= 0.0 => c.clone(),
        _ => String::new(),
    }
}

fn tick(v: f64, span: f64) -> String {
    if span >= 2e4 {
        format!("{:.0}k", v / 1e3)
    } else if span >= 20.0 {
        format!("{v:.0}")
    } else if span >= 2.0 {
        format!("{v:.1}")
    } else if span >= 0.2 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// Where the legend hides the least: of the four corners, the one whose legend box (its size
/// estimated from the number of entries and the longest name) covers the fewest points of the
/// lines, each segment sampled at ten points; ties keep the order upper right, lower right,
/// upper left, lower left. Returns the corner, how many samples it covers, and the box's
/// height as a fraction of the plot.
fn legend_corner(
    chart: &Chart,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    (width, height): (u32, u32),
) -> (SeriesLabelPosition, usize, f64) {
    // The plot area is the image less the margins and axis labels (≈ 110 px each way).
    let (pw, ph) = (
        f64::from(width.saturating_sub(110).max(1)),
        f64::from(height.saturating_sub(110).max(1)),
    );
    let longest = chart
        .series
        .iter()
        .map(|s| s.name.chars().count())
        .max()
        .unwrap_or(0);
    let bw = ((longest as f64 * 7.5 + 50.0) / pw).min(1.0);
    let bh = ((chart.series.len() as f64 * 20.0 + 12.0) / ph).min(1.0);
    let norm = |(x, y): (f64, f64)| ((x - x0) / (x1 - x0), (y - y0) / (y1 - y0));
    let mut samples: Vec<(f64, f64)> = Vec::new();
    for s in &chart.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|&p| norm(p))
            .collect();
        samples.extend(&pts);
        for w in pts.windows(2) {
            for k in 1..10 {
                let t = f64::from(k) / 10.0;
                samples.push((
                    w[0].0 + t * (w[1].0 - w[0].0),
                    w[0].1 + t * (w[1].1 - w[0].1),
                ));
            }
        }
    }
    let corners = [
        (SeriesLabelPosition::UpperRight, 1.0 - bw, 1.0 - bh),
        (SeriesLabelPosition::LowerRight, 1.0 - bw, 0.0),
        (SeriesLabelPosition::UpperLeft, 0.0, 1.0 - bh),
        (SeriesLabelPosition::LowerLeft, 0.0, 0.0),
    ];
    let covered = |&(_, bx, by): &(SeriesLabelPosition, f64, f64)| {
        samples
            .iter()
            .filter(|&&(x, y)| x >= bx && x <= bx + bw && y >= by && y <= by + bh)
            .count()
    };
    let mut best = 0;
    for (i, c) in corners.iter().enumerate() {
        if covered(c) < covered(&corners[best]) {
            best = i;
        }
    }
    let n = covered(&corners[best]);
    let corner = corners
        .into_iter()
        .nth(best)
        .map_or(SeriesLabelPosition::UpperRight, |c| c.0);
    (corner, n, bh)
}

/// The legend's corner and the y range: when every corner would cover a line, the range grows
/// upward by the legend's height so that the legend sits above the data, upper right.
fn legend_and_range(
    chart: &Chart,
    x: (f64, f64),
    (y0, y1): (f64, f64),
    size: (u32, u32),
) -> (SeriesLabelPosition, (f64, f64)) {
    let (corner, covered, bh) = legend_corner(chart, x, (y0, y1), size);
    if covered == 0 || bh >= 0.9 {
        return (corner, (y0, y1));
    }
    (
        SeriesLabelPosition::UpperRight,
        (y0, y0 + (y1 - y0) / (1.0 - bh)),
    )
}

/// Draws `chart` as a `width` × `height` PNG at `path`.
pub fn render(path: &Path, chart: &Chart, width: u32, height: u32) -> crate::error::Result<()> {
    register_sans();
    let e =
        |e: &dyn std::fmt::Display| crate::error::Error::Plot(format!("{}: {e}", path.display()));
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let log = uses_log_y(chart);
    let log_x = uses_log_x(chart);
    let f = |v: f64| if log { v.log10() } else { v };
    let g = |v: f64| if log_x { v.log10() } else { v };
    let lines = drawn(chart, g, f);
    let (x0, x1) = range(lines.iter().flat_map(|l| l.0.iter().map(|p| p.0)));
    let (y0, y1) = range(lines.iter().flat_map(|(pts, bars)| {
        pts.iter()
            .map(|p| p.1)
            .chain(bars.iter().flat_map(|b| [b.1, b.3]))
    }));
    // The legend is placed against the lines as drawn.
    let as_drawn = Chart {
        series: chart
            .series
            .iter()
            .zip(&lines)
            .map(|(s, l)| Series {
                points: l.0.clone(),
                err: vec![],
                ..s.clone()
            })
            .collect(),
        ..chart.clone()
    };
    let (legend, (y0, y1)) = legend_and_range(&as_drawn, (x0, x1), (y0, y1), (width, height));
    let y_desc = if log {
        format!("{} (log scale)", chart.y_label)
    } else {
        chart.y_label.clone()
    };
    let x_desc = if log_x {
        format!("{} (log scale)", chart.x_label)
    } else {
        chart.x_label.clone()
    };
    let mut c = ChartBuilder::on(&root)
        .caption(&chart.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(85)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(&x))?;
    c.configure_mesh()
        .x_desc(&x_desc)
        .y_desc(&y_desc)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(WHITE.mix(0.0))
        .x_label_formatter(&|v| {
            if log_x {
                log_tick(*v)
            } else {
                x_tick(*v, x1 - x0, &chart.x_categories)
            }
        })
        .y_label_formatter(&|v| if log { log_tick(*v) } else { tick(*v, y1 - y0) })
        .draw()
        .map_err(|x| e(&x))?;
    for (s, (pts, bars)) in chart.series.iter().zip(lines) {
        let color = PALETTE[s.color % PALETTE.len()];
        let style = ShapeStyle::from(&color).stroke_width(2);
        let anno = if s.dashed {
            c.draw_series(DashedLineSeries::new(pts.clone(), 8, 5, style))
                .map_err(|x| e(&x))?
        } else {
            c.draw_series(LineSeries::new(pts.clone(), style))
                .map_err(|x| e(&x))?
        };
        anno.label(s.name.clone()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
        });
        if !s.err.is_empty() {
            let bars = bars
                .into_iter()
                .map(|(x, lo, mid, hi)| ErrorBar::new_vertical(x, lo, mid, hi, style, 6));
            c.draw_series(bars).map_err(|x| e(&x))?;
            c.draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))
                .map_err(|x| e(&x))?;
        }
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(legend)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corner_name(p: SeriesLabelPosition) -> &'static str {
        match p {
            SeriesLabelPosition::UpperRight => "upper right",
            SeriesLabelPosition::LowerRight => "lower right",
            SeriesLabelPosition::UpperLeft => "upper left",
            SeriesLabelPosition::LowerLeft => "lower left",
            _ => "other",
        }
    }

    #[test]
    fn the_legend_goes_where_no_line_is() {
        let line = |pts: &[(f64, f64)]| Series {
            name: "a method".into(),
            points: pts.to_vec(),
            err: vec![],
            dashed: false,
            color: 0,
        };
        let chart = |series: Vec<Series>| Chart {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            x_categories: vec![],
            series,
            log_y: false,
            log_x: false,
        };
        let at = |c: &Chart| corner_name(legend_corner(c, (0.0, 1.0), (0.0, 1.0), (900, 600)).0);
        // A line along the top: the legend goes to the lower right.
        assert_eq!(
            at(&chart(vec![line(&[(0.0, 0.98), (1.0, 0.98)])])),
            "lower right"
        );
        // Along the bottom: upper right (the first choice).
        assert_eq!(
            at(&chart(vec![line(&[(0.0, 0.02), (1.0, 0.02)])])),
            "upper right"
        );
        // Lines along the top and the bottom right, the upper left free: upper left.
        let c = chart(vec![
            line(&[(0.5, 0.98), (1.0, 0.98)]),
            line(&[(0.0, 0.02), (1.0, 0.02)]),
        ]);
        assert_eq!(at(&c), "upper left");
        // Lines in every corner: the range grows upward by the legend's height, legend upper
        // right above the data.
        let full = chart(vec![
            line(&[(0.0, 0.98), (1.0, 0.98)]),
            line(&[(0.0, 0.02), (1.0, 0.02)]),
        ]);
        let (corner, (y0, y1)) = legend_and_range(&full, (0.0, 1.0), (0.0, 1.0), (900, 600));
        assert_eq!(corner_name(corner), "upper right");
        let bh = legend_corner(&full, (0.0, 1.0), (0.0, 1.0), (900, 600)).2;
        assert_eq!(y0, 0.0);
        assert!((y1 - 1.0 / (1.0 - bh)).abs() < 1e-12);
        assert_eq!(
            legend_and_range(&c, (0.0, 1.0), (0.0, 1.0), (900, 600)).1,
            (0.0, 1.0)
        );
    }

    #[test]
    fn ticks_read_at_their_span() {
        assert_eq!(tick(-250_000.0, 9e5), "-250k");
        assert_eq!(tick(500.0, 1500.0), "500");
        assert_eq!(tick(0.05, 0.15), "0.050");
        assert_eq!(tick(0.5, 1.0), "0.50");
        let cats = ["a".to_string(), "b".to_string()];
        assert_eq!(x_tick(1.0000000000000002, 1.1, &cats), "b");
        assert_eq!(
            (x_tick(0.5, 1.1, &cats), x_tick(0.0, 1.1, &cats)),
            (String::new(), "a".into())
        );
        assert_eq!(
            (x_tick(-1.0, 1.1, &cats), x_tick(2.0, 1.1, &cats)),
            (String::new(), String::new())
        );
        assert_eq!(x_tick(0.5, 1.0, &[]), "0.50");
    }

    #[test]
    fn range_pads_and_widens() {
        assert_eq!(range([1.0, 3.0].into_iter()), (0.9, 3.1));
        assert_eq!(range([f64::NAN].into_iter()), (0.0, 1.0));
        assert_eq!(range([2.0, 2.0].into_iter()), (1.0, 3.0));
    }

    #[test]
    fn renders_a_png() {
        let dir = std::env::temp_dir().join(format!("plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.png");
        let chart = Chart {
            title: "t".into(),
            x_label: "x (s)".into(),
            y_label: "y (s)".into(),
            x_categories: vec!["zero".into(), "one".into()],
            series: vec![
                Series {
                    name: "a".into(),
                    points: vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)],
                    err: vec![(0.9, 1.1), (0.0, 0.0), (2.7, 3.3)],
                    dashed: false,
                    color: 0,
                },
                Series {
                    name: "b".into(),
                    points: vec![(0.0, 2.0), (2.0, 2.0)],
                    err: vec![],
                    dashed: true,
                    color: 1,
                },
            ],
            log_y: false,
            log_x: false,
        };
        render(&path, &chart, 320, 240).unwrap();
        // The same asking for a log axis: a span of 3.3/0.9 < 10 stays linear; scaled to a
        // span of a thousand it goes logarithmic, bars mapped to log10 of their ends.
        let mut log = chart.clone();
        log.log_y = true;
        assert!(!uses_log_y(&log));
        log.series[0].points[2].1 = 1000.0;
        assert!(uses_log_y(&log));
        let d = drawn(&log, |x| x, f64::log10);
        assert_eq!(d[0].0, vec![(0.0, 0.0), (2.0, 3.0)]);
        assert_eq!(d[0].1[0], (0.0, 0.9f64.log10(), 0.0, 1.1f64.log10()));
        render(&path, &log, 320, 240).unwrap();
        // A lower bar end at or below zero keeps the axis linear.
        log.series[0].err[0] = (0.0, 2.0);
        assert!(!uses_log_y(&log));
        // A logarithmic x axis needs every x positive: x = 0 keeps it linear.
        log.log_x = true;
        assert!(!uses_log_x(&log));
        for s in &mut log.series {
            for p in &mut s.points {
                p.0 += 1.0;
            }
        }
        assert!(uses_log_x(&log));
        let d = drawn(&log, f64::log10, |y| y);
        assert_eq!(d[1].0, vec![(0.0, 2.0), (3f64.log10(), 2.0)]);
        render(&path, &log, 320, 240).unwrap();
        assert_eq!(
            [0.0, 1.0, 2.0, 2.5, 3.0, 3.5, 4.5, -1.0, -0.5].map(log_tick),
            ["1.0", "10", "100", "320", "1000", "3200", "32k", "0.10", "0.32"]
        );
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
