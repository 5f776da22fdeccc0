//! `map.svg`: the outcome class of every point of a one- or two-axis sweep, with arrival time as
//! shade. When the axes are the target's coordinates the map is drawn to scale with the base, the
//! reach annulus, the obstacles and the start pose: the controller's basin map.

use std::fmt::Write as _;

use lbcs::simulation::Time;
use lbcs::sweep::{PointClass, Sampling, Sweep, Values};

use super::table::{Row, counts};
use crate::figures::axis::{linear_ticks, log_ticks, nice_step};
use crate::figures::svg::{power_label, tick_labels, xml};

/// The colour of a class (arrivals are shaded by [`arrival_colour`] instead).
fn colour(class: PointClass) -> &'static str {
    match class {
        PointClass::Arrived => "#2e7d32",
        PointClass::LocalMinimum => "#ff7f0e",
        PointClass::Stalled => "#f2c12e",
        PointClass::Collided => "#c2185b",
        PointClass::LeftDomain => "#7b1fa2",
        PointClass::TimeLimit => "#1f77b4",
        PointClass::IntegrationFailed => "#8c564b",
        PointClass::Invalid => "#d9d9d9",
    }
}

/// Light green for the quickest arrival, dark green for the slowest (`f` in `[0, 1]`).
fn arrival_colour(f: f64) -> String {
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    format!(
        "rgb({},{},{})",
        mix(199.0, 20.0),
        mix(233.0, 90.0),
        mix(192.0, 30.0)
    )
}

/// One axis of the map: the data range in plot coordinates (`log10 x` on a log axis, the rank
/// among the sorted values on a value list) and the cell edges of each grid value.
struct Scale {
    log: bool,
    /// A value list's distinct values, sorted: one equal cell each, labelled with its value. The
    /// gaps between listed values say nothing about the values between them (`1e-4,1e-3,1e-2`
    /// drawn linearly gives cells 39, 213 and 388 px wide, and colours unmeasured values).
    categories: Option<Vec<f64>>,
    lo: f64,
    hi: f64,
    px0: f64,
    px_per_unit: f64,
    /// Pixels grow downwards (the y axis).
    flip: bool,
}

impl Scale {
    /// The scale of `axis`: categorical for a value list unless the map is `to_scale`.
    fn of(sweep: &Sweep, axis: usize, to_scale: bool) -> Scale {
        let a = &sweep.axes()[axis];
        let log = matches!(a.values(), Values::Range { log: true, .. });
        let categories = match a.values() {
            Values::List(list) if !to_scale => Some(sorted_distinct(list)),
            _ => None,
        };
        let mut scale = Scale {
            log,
            categories,
            lo: 0.0,
            hi: 1.0,
            px0: 0.0,
            px_per_unit: 1.0,
            flip: false,
        };
        (scale.lo, scale.hi) = Cells::of(sweep, axis, &scale).extent(sweep, axis, &scale);
        scale
    }

    /// The plot coordinate of value `x`: its log, its category's centre, or itself.
    fn t(&self, x: f64) -> f64 {
        match &self.categories {
            Some(values) => values.partition_point(|&v| v < x) as f64 + 0.5,
            None if self.log => x.log10(),
            None => x,
        }
    }

    /// Pixel of plot coordinate `t`.
    fn px(&self, t: f64) -> f64 {
        if self.flip {
            self.px0 + (self.hi - t) * self.px_per_unit
        } else {
            self.px0 + (t - self.lo) * self.px_per_unit
        }
    }

    fn length(&self) -> f64 {
        (self.hi - self.lo) * self.px_per_unit
    }
}

/// The distinct values of a list, in increasing order.
fn sorted_distinct(list: &[f64]) -> Vec<f64> {
    let mut sorted = list.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    sorted
}

/// Where the cells of an axis's values lie in plot coordinates.
enum Cells {
    /// Per listed value (in index order): its category's unit cell, else halfway to its
    /// neighbours in value order.
    Listed(Vec<(f64, f64)>),
    /// Per value of a range on the grid: `half` of the even spacing to each side of it (in plot
    /// coordinates). Computed per index, as a range may have far more values than the map
    /// draws: its finished points.
    Spaced { half: f64 },
    /// Random points of a range fill the range itself: its ends are the edges.
    Span(f64, f64),
}

impl Cells {
    /// The cells of `axis` on `scale`.
    fn of(sweep: &Sweep, axis: usize, scale: &Scale) -> Cells {
        let a = &sweep.axes()[axis];
        let t = |x: f64| scale.t(x);
        let list = match (sweep.sampling(), a.values()) {
            (
                Sampling::Grid,
                Values::Range {
                    start, stop, steps, ..
                },
            ) => {
                // The spacing over `steps − 1` gaps, each end divided first: no overflow.
                let gaps = (steps - 1) as f64;
                let half = 0.5 * (t(*stop) / gaps - t(*start) / gaps).abs();
                return Cells::Spaced { half };
            }
            (Sampling::Random { .. }, Values::Range { start, stop, .. }) => {
                let (start, stop) = (t(*start), t(*stop));
                return Cells::Span(start.min(stop), start.max(stop));
            }
            (_, Values::List(list)) => list,
        };
        let ts: Vec<f64> = list.iter().map(|&x| t(x)).collect();
        if scale.categories.is_some() {
            return Cells::Listed(ts.iter().map(|&c| (c - 0.5, c + 0.5)).collect());
        }
        Cells::Listed(halfway_to_neighbours(&ts))
    }

    /// The extent of the cell of value `i` of `axis`.
    fn cell(&self, sweep: &Sweep, axis: usize, scale: &Scale, i: usize) -> (f64, f64) {
        match self {
            Cells::Listed(cells) => cells[i.min(cells.len() - 1)],
            Cells::Spaced { half } => {
                let t = scale.t(sweep.axes()[axis].value(i));
                (t - half, t + half)
            }
            Cells::Span(lo, hi) => (*lo, *hi),
        }
    }

    /// The extent of every cell together.
    fn extent(&self, sweep: &Sweep, axis: usize, scale: &Scale) -> (f64, f64) {
        let join = |(lo, hi): (f64, f64), (l, h): (f64, f64)| (lo.min(l), hi.max(h));
        match self {
            Cells::Listed(cells) => {
                (cells.iter().copied()).fold((f64::INFINITY, f64::NEG_INFINITY), join)
            }
            Cells::Spaced { .. } => {
                let last = sweep.axes()[axis].len() - 1;
                join(
                    self.cell(sweep, axis, scale, 0),
                    self.cell(sweep, axis, scale, last),
                )
            }
            Cells::Span(lo, hi) => (*lo, *hi),
        }
    }
}

/// Per value of `ts` (in its order), halfway to its neighbours in value order; at the ends, as
/// far as to the one neighbour (a tenth of the value's size for a single value).
fn halfway_to_neighbours(ts: &[f64]) -> Vec<(f64, f64)> {
    let sorted = sorted_distinct(ts);
    let gap = |j: usize| match sorted.len() {
        1 => sorted[0].abs().max(1.0) * 0.1,
        _ if j + 1 < sorted.len() => sorted[j + 1] - sorted[j],
        _ => sorted[j] - sorted[j - 1],
    };
    ts.iter()
        .map(|&x| {
            let j = sorted.partition_point(|&s| s < x);
            let left = if j == 0 { gap(0) } else { x - sorted[j - 1] };
            let right = if j + 1 < sorted.len() {
                sorted[j + 1] - x
            } else {
                gap(j)
            };
            (x - 0.5 * left, x + 0.5 * right)
        })
        .collect()
}

/// Whether the axes are `target.a` and `target.b`, both linear ranges: then `(x axis, y axis)`
/// in that order, and the map is drawn to scale. A value list is not drawn to scale: its cells
/// would span the gaps between its values, colouring targets that were never run.
fn target_axes(sweep: &Sweep) -> Option<(usize, usize)> {
    let coordinate = |i: usize| sweep.axes().get(i)?.path().target_coordinate();
    let linear = sweep
        .axes()
        .iter()
        .all(|a| matches!(a.values(), Values::Range { log: false, .. }));
    match (coordinate(0), coordinate(1)) {
        (Some(true), Some(false)) if linear => Some((0, 1)),
        (Some(false), Some(true)) if linear => Some((1, 0)),
        _ => None,
    }
}

const PLOT: f64 = 640.0;
const LEFT: f64 = 80.0;
const TOP: f64 = 56.0;
const LEGEND: f64 = 250.0;

/// `map.svg` for a sweep of one or two axes (`None` for more).
pub fn map_svg(sweep: &Sweep, rows: &[Row], title: &str) -> Option<String> {
    let axes = sweep.axes().len();
    if axes > 2 {
        return None;
    }
    let to_scale = target_axes(sweep);
    let (xi, yi) = to_scale.unwrap_or((0, 1));
    let mut x = Scale::of(sweep, xi, to_scale.is_some());
    let mut y = (axes == 2).then(|| Scale::of(sweep, yi, to_scale.is_some()));
    if let (Some(_), Some(y)) = (to_scale, y.as_mut()) {
        // Take in the base and the start pose, so that the map shows where the arm comes from.
        let s = sweep.base();
        let reach = s.arm.base + s.initial.r.iter().sum::<f64>();
        let (ex, ey) = (reach * s.initial.theta.cos(), reach * s.initial.theta.sin());
        x.lo = x.lo.min(0.0).min(ex) - 0.4;
        x.hi = x.hi.max(0.0).max(ex) + 0.4;
        y.lo = y.lo.min(0.0).min(ey) - 0.4;
        y.hi = y.hi.max(0.0).max(ey) + 0.4;
    }
    // Equal scales to scale; otherwise each axis fills the plot.
    let span = |s: &Scale| (s.hi - s.lo).max(f64::MIN_POSITIVE);
    match (&mut y, to_scale) {
        (Some(y), Some(_)) => {
            let unit = PLOT / span(&x).max(span(y));
            (x.px_per_unit, y.px_per_unit) = (unit, unit);
        }
        (Some(y), None) => {
            x.px_per_unit = PLOT / span(&x);
            y.px_per_unit = PLOT / span(y);
        }
        (None, _) => x.px_per_unit = PLOT / span(&x),
    }
    x.px0 = LEFT;
    let plot_height = y.as_ref().map_or(60.0, Scale::length);
    if let Some(y) = y.as_mut() {
        (y.px0, y.flip) = (TOP, true);
    }
    let width = LEFT + x.length() + 30.0 + LEGEND;
    let height = (TOP + plot_height + 70.0).max(TOP + 330.0);

    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by lbcs {version}: the outcome of every point of a sweep. -->
<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif" font-size="13">
<rect x="0" y="0" width="{width:.0}" height="{height:.0}" fill="white"/>
<defs><clipPath id="plot"><rect x="{LEFT}" y="{TOP}" width="{:.1}" height="{plot_height:.1}"/></clipPath></defs>
<text x="{LEFT}" y="30" font-size="16">{}</text>"#,
        x.length(),
        xml(title),
        version = env!("CARGO_PKG_VERSION")
    );
    cells(&mut svg, sweep, rows, (xi, &x), y.as_ref().map(|y| (yi, y)));
    if to_scale.is_some()
        && let Some(y) = &y
    {
        scene(&mut svg, sweep, &x, y);
    }
    axes_svg(
        &mut svg,
        sweep,
        (xi, &x),
        y.as_ref().map(|y| (yi, y)),
        plot_height,
    );
    let listed = x.categories.is_some() || y.as_ref().is_some_and(|y| y.categories.is_some());
    let left = LEFT + x.length() + 30.0;
    legend(&mut svg, rows, left, to_scale.is_some(), listed);
    svg.push_str("</svg>\n");
    Some(svg)
}

/// The arrival times of the points that arrived, lowest and highest: the shade's scale. (A point
/// that collided or left the domain may have arrived too; it is drawn in its class's colour.)
fn arrival_range(rows: &[Row]) -> Option<(f64, f64)> {
    let arrived = rows.iter().filter(|r| r.class == PointClass::Arrived);
    (arrived.filter_map(|r| r.arrival_time)).fold(None, |range, t| match range {
        None => Some((t, t)),
        Some((lo, hi)) => Some((t.min(lo), t.max(hi))),
    })
}

/// Where `t` lies in `range`, from 0 to 1 (the middle where every arrival took the same time).
fn shade(t: f64, (lo, hi): (f64, f64)) -> f64 {
    if hi > lo { (t - lo) / (hi - lo) } else { 0.5 }
}

/// One `<rect class="cell">` per finished grid point (a `<circle class="cell">` per random point).
fn cells(
    svg: &mut String,
    sweep: &Sweep,
    rows: &[Row],
    x: (usize, &Scale),
    y: Option<(usize, &Scale)>,
) {
    let arrivals = arrival_range(rows);
    let x_cells = Cells::of(sweep, x.0, x.1);
    let y_cells = y.map(|(yi, ys)| Cells::of(sweep, yi, ys));
    let grid = sweep.sampling() == Sampling::Grid;
    let lens: Vec<usize> = sweep.axes().iter().map(|a| a.len()).collect();
    let _ = writeln!(svg, r#"<g class="cells" shape-rendering="crispEdges">"#);
    for row in rows {
        let fill = match (row.class, row.arrival_time, arrivals) {
            (PointClass::Arrived, Some(t), Some(range)) => arrival_colour(shade(t, range)),
            (class, ..) => colour(class).to_string(),
        };
        let data = format!(
            r#"data-point="{}" data-outcome="{}" fill="{fill}""#,
            row.index, row.class
        );
        let value = |axis: usize| row.values.get(axis).copied().unwrap_or(0.0);
        if !grid {
            let cx = x.1.px(x.1.t(value(x.0)));
            let cy = y.map_or(TOP + 30.0, |(yi, ys)| ys.px(ys.t(value(yi))));
            let _ = writeln!(
                svg,
                r#"<circle class="cell" {data} cx="{cx:.2}" cy="{cy:.2}" r="4"/>"#
            );
            continue;
        }
        // The grid index of each axis, from the point index (the last axis fastest).
        let coordinate =
            |axis: usize| (row.index / lens[axis + 1..].iter().product::<usize>()) % lens[axis];
        let (x0, x1) = x_cells.cell(sweep, x.0, x.1, coordinate(x.0));
        let (px0, px1) = (x.1.px(x0), x.1.px(x1));
        let (py0, py1) = match (y, &y_cells) {
            (Some((yi, ys)), Some(cells)) => {
                let (y0, y1) = cells.cell(sweep, yi, ys, coordinate(yi));
                (ys.px(y1), ys.px(y0))
            }
            _ => (TOP, TOP + 60.0),
        };
        let _ = writeln!(
            svg,
            r#"<rect class="cell" {data} x="{px0:.2}" y="{py0:.2}" width="{:.2}" height="{:.2}"/>"#,
            px1 - px0,
            py1 - py0
        );
    }
    let _ = writeln!(svg, "</g>");
}

/// The base, the reach annulus, the obstacles, the base scenario's target and the start pose, in
/// the workspace's coordinates.
fn scene(svg: &mut String, sweep: &Sweep, x: &Scale, y: &Scale) {
    let s = sweep.base();
    let unit = x.px_per_unit;
    let (cx, cy) = (x.px(0.0), y.px(0.0));
    let _ = writeln!(
        svg,
        r#"<g class="scene" clip-path="url(#plot)" fill="none">"#
    );
    let max = s.arm.base + s.arm.r_max.iter().sum::<f64>();
    for radius in [s.arm.base, max] {
        let _ = writeln!(
            svg,
            r##"<circle class="reach" cx="{cx:.2}" cy="{cy:.2}" r="{:.2}" stroke="#333" stroke-width="1.5" stroke-dasharray="6 4"/>"##,
            radius * unit
        );
    }
    for (i, o) in s.obstacles.iter().enumerate() {
        let _ = writeln!(
            svg,
            r##"<circle class="obstacle" data-index="{i}" cx="{:.2}" cy="{:.2}" r="{:.2}" stroke="black" stroke-width="2.5"/><text x="{:.1}" y="{:.1}" fill="black" stroke="none" text-anchor="middle">O{i}</text>"##,
            x.px(o.ox),
            y.px(o.oy),
            o.ro * unit,
            x.px(o.ox),
            y.px(o.oy) + 4.0,
        );
    }
    let t = s.target;
    let _ = writeln!(
        svg,
        r##"<circle class="target" cx="{:.2}" cy="{:.2}" r="{:.2}" stroke="black" stroke-width="2"/>"##,
        x.px(t.a),
        y.px(t.b),
        (t.radius * unit).max(4.0)
    );
    let (c, sn) = (s.initial.theta.cos(), s.initial.theta.sin());
    let reach = s.arm.base + s.initial.r.iter().sum::<f64>();
    let _ = writeln!(
        svg,
        r##"<polyline class="arm" points="{cx:.2},{cy:.2} {:.2},{:.2} {:.2},{:.2}" stroke="black" stroke-width="3" stroke-linejoin="round"/><circle class="base" cx="{cx:.2}" cy="{cy:.2}" r="4" fill="black"/>"##,
        x.px(s.arm.base * c),
        y.px(s.arm.base * sn),
        x.px(reach * c),
        y.px(reach * sn)
    );
    let _ = writeln!(svg, "</g>");
}

/// Ticks at round values, as the figures' axes place them (decades on a log axis, with their 2s
/// and 5s, then every digit, under a few decades; within one digit's span, linear ticks); on a
/// value list, one at each cell's centre labelled with its value.
fn ticks(s: &Scale) -> Vec<(f64, String)> {
    if let Some(values) = &s.categories {
        let centres = (0..values.len()).map(|k| k as f64 + 0.5);
        return centres.zip(listed(values)).collect();
    }
    let values = if s.log {
        let (lo, hi) = (10f64.powf(s.lo), 10f64.powf(s.hi));
        if !(lo.is_normal() && hi.is_finite()) {
            return exponent_ticks(s);
        }
        Some(log_ticks(lo, hi))
            .filter(|ticks| ticks.len() >= 2)
            .unwrap_or_else(|| linear_ticks(lo, hi))
    } else {
        linear_ticks(s.lo, s.hi)
    };
    let labels = tick_labels(&values);
    values.iter().map(|&v| s.t(v)).zip(labels).collect()
}

/// A log axis whose ends (padded by half a cell) pass the ends of f64: ticks at whole decades,
/// in exponent space, where no value overflows.
fn exponent_ticks(s: &Scale) -> Vec<(f64, String)> {
    let step = nice_step((s.hi - s.lo) / 8.0).max(1.0);
    let first = (s.lo / step).ceil() * step;
    (0..20)
        .map(|k| first + f64::from(k) * step)
        .take_while(|&t| t <= s.hi)
        .map(|t| (t, power_label(t as i32)))
        .collect()
}

/// Listed values as a user would have typed them, in one form for the axis: exponent form
/// (`1e-4`, `1e-3`) when it saves some value two characters, else plain (`0.02`, `3`).
fn listed(values: &[f64]) -> Vec<String> {
    let plain: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
    let exponent: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
    let shorter = plain
        .iter()
        .zip(&exponent)
        .any(|(p, e)| e.len() + 2 <= p.len());
    if shorter { exponent } else { plain }
}

fn axes_svg(
    svg: &mut String,
    sweep: &Sweep,
    x: (usize, &Scale),
    y: Option<(usize, &Scale)>,
    plot_height: f64,
) {
    let bottom = TOP + plot_height;
    let _ = writeln!(svg, r##"<g class="axes" stroke="#666" stroke-width="1">"##);
    let _ = writeln!(
        svg,
        r#"<rect x="{LEFT}" y="{TOP}" width="{:.1}" height="{plot_height:.1}" fill="none"/>"#,
        x.1.length()
    );
    let mut free_from = f64::NEG_INFINITY;
    for (t, label) in ticks(x.1) {
        let px = x.1.px(t);
        // Many listed values: a label that would run into the previous one is left out.
        let half = 4.0 * label.chars().count() as f64;
        if px - half < free_from {
            continue;
        }
        free_from = px + half + 4.0;
        let _ = writeln!(
            svg,
            r##"<line x1="{px:.1}" y1="{bottom:.1}" x2="{px:.1}" y2="{:.1}"/><text x="{px:.1}" y="{:.1}" stroke="none" fill="#333" text-anchor="middle">{label}</text>"##,
            bottom + 5.0,
            bottom + 19.0
        );
    }
    let label = |axis: usize| xml(sweep.axes()[axis].path().as_str());
    let _ = writeln!(
        svg,
        r##"<text x="{:.1}" y="{:.1}" stroke="none" fill="black" text-anchor="middle">{}</text>"##,
        LEFT + x.1.length() / 2.0,
        bottom + 40.0,
        label(x.0)
    );
    if let Some((yi, ys)) = y {
        let mut last_py = f64::NEG_INFINITY;
        for (t, text) in ticks(ys) {
            let py = ys.px(t);
            // As on the x axis: a label that would overlap the previous one is left out.
            if (py - last_py).abs() < 14.0 {
                continue;
            }
            last_py = py;
            let _ = writeln!(
                svg,
                r##"<line x1="{:.1}" y1="{py:.1}" x2="{LEFT}" y2="{py:.1}"/><text x="{:.1}" y="{:.1}" stroke="none" fill="#333" text-anchor="end">{text}</text>"##,
                LEFT - 5.0,
                LEFT - 8.0,
                py + 4.0
            );
        }
        let _ = writeln!(
            svg,
            r##"<text transform="translate(22 {:.1}) rotate(-90)" stroke="none" fill="black" text-anchor="middle">{}</text>"##,
            TOP + plot_height / 2.0,
            label(yi)
        );
    }
    let _ = writeln!(svg, "</g>");
}

/// A class as the legend names it: its name in words, and `time_limit` as what it covers.
fn legend_name(class: PointClass) -> String {
    match class {
        PointClass::TimeLimit => "time or step limit".into(),
        class => class.name().replace('_', " "),
    }
}

/// The classes with their counts, the shade of arrival time, and (to scale) what the lines are.
fn legend(svg: &mut String, rows: &[Row], left: f64, to_scale: bool, listed: bool) {
    let counts = counts(rows);
    let _ = writeln!(svg, r#"<g class="legend">"#);
    let mut y = TOP + 8.0;
    for class in PointClass::ALL {
        let fill = match class {
            PointClass::Arrived => arrival_colour(0.5),
            _ => colour(class).to_string(),
        };
        let _ = writeln!(
            svg,
            r##"<rect x="{left}" y="{:.1}" width="14" height="14" fill="{fill}" stroke="#666"/><text x="{:.1}" y="{:.1}">{} ({})</text>"##,
            y - 11.0,
            left + 20.0,
            y + 1.0,
            legend_name(class),
            counts.get(class.name()).copied().unwrap_or(0)
        );
        y += 20.0;
    }
    y += 10.0;
    let _ = writeln!(
        svg,
        r#"<text x="{left}" y="{y:.1}">arrival time (shade):</text>"#
    );
    y += 8.0;
    for k in 0..10 {
        let _ = writeln!(
            svg,
            r#"<rect x="{:.1}" y="{y:.1}" width="18" height="12" fill="{}"/>"#,
            left + 18.0 * k as f64,
            arrival_colour(k as f64 / 9.0)
        );
    }
    if let Some((t_min, t_max)) = arrival_range(rows) {
        let (t_min, t_max) = (Time(t_min), Time(t_max));
        let _ = writeln!(
            svg,
            r#"<text x="{left}" y="{:.1}" font-size="11">{t_min}</text><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{t_max}</text>"#,
            y + 26.0,
            left + 180.0,
            y + 26.0
        );
    }
    y += 50.0;
    let mut notes = vec!["blank: not run yet"];
    if listed {
        notes.extend([
            "value lists: one equal cell",
            "per value, in increasing order",
        ]);
    }
    if to_scale {
        notes.extend([
            "to scale; black circles: obstacles",
            "(O0 is obstacles[0] of the file)",
            "dashed: reach l and l + Σ r_max",
            "black ring: the base's target",
            "black line: the arm at the start",
        ]);
    }
    for note in notes {
        let _ = writeln!(
            svg,
            r##"<text x="{left}" y="{y:.1}" font-size="12" fill="#444">{}</text>"##,
            xml(note)
        );
        y += 17.0;
    }
    let _ = writeln!(svg, "</g>");
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(class: PointClass, arrival_time: Option<f64>) -> Row {
        Row {
            index: 0,
            values: vec![0.0],
            class,
            arrival_time,
            final_distance: None,
            min_clearance: None,
            final_value: None,
            gradient_evaluations: None,
            wall_time: 0.0,
            error: String::new(),
        }
    }

    /// The shade spans the arrivals of the points that arrived: one that collided and went on
    /// to arrive later is not on its scale.
    #[test]
    fn the_shade_spans_the_points_that_arrived() {
        let rows = [
            row(PointClass::Arrived, Some(70.0)),
            row(PointClass::Collided, Some(13979.0)),
            row(PointClass::Arrived, Some(5183.0)),
            row(PointClass::Collided, Some(63.9)),
        ];
        assert_eq!(arrival_range(&rows), Some((70.0, 5183.0)));
        assert_eq!(shade(5183.0, (70.0, 5183.0)), 1.0);
        assert_eq!(
            shade(3.0, (3.0, 3.0)),
            0.5,
            "one arrival time: the middle, not NaN"
        );
        assert_eq!(arrival_range(&rows[1..2]), None);
    }

    /// Random points fill their range: the map spans its ends, unpadded.
    #[test]
    fn a_map_of_random_points_spans_their_ranges() {
        use lbcs::sweep::{Axis, MAX_POINTS};
        let values = Values::Range {
            start: 1e-4,
            stop: 1e-2,
            steps: 2,
            log: true,
        };
        let axes = vec![Axis::new("gains.mu", values).unwrap()];
        let (base, settings) = (lbcs::builtin("paper-rp3").unwrap(), Default::default());
        let sampling = Sampling::Random { count: 5, seed: 1 };
        let sweep = Sweep::new(base, settings, axes, sampling, MAX_POINTS).unwrap();
        let scale = Scale::of(&sweep, 0, false);
        assert_eq!((scale.lo, scale.hi), (-4.0, -2.0));
    }

    /// A grid axis of 10¹² values, of which the map draws two finished points: its cells are
    /// computed per point, not for every value (which would take 16 TB), and each is the
    /// spacing wide, centred on its value.
    #[test]
    fn a_map_reads_only_the_cells_of_its_points() {
        use lbcs::sweep::{Axis, MAX_POINTS};
        let values = Values::Range {
            start: 1.0,
            stop: 2.0,
            steps: 1_000_000_000_001,
            log: false,
        };
        let axes = vec![Axis::new("target.a", values).unwrap()];
        let (base, settings) = (lbcs::builtin("paper-rp3").unwrap(), Default::default());
        let limit = MAX_POINTS.max(1 << 41);
        let sweep = Sweep::new(base, settings, axes, Sampling::Grid, limit).unwrap();
        let scale = Scale::of(&sweep, 0, false);
        assert_eq!((scale.lo, scale.hi), (1.0 - 0.5e-12, 2.0 + 0.5e-12));
        let mut last = row(PointClass::Arrived, Some(1.0));
        last.index = 1_000_000_000_000;
        let cells = Cells::of(&sweep, 0, &scale);
        let (lo, hi) = cells.cell(&sweep, 0, &scale, last.index);
        assert_eq!((lo, hi), (2.0 - 0.5e-12, 2.0 + 0.5e-12));
        let svg = map_svg(&sweep, &[row(PointClass::Arrived, Some(2.0)), last], "a").unwrap();
        assert_eq!(svg.matches(r#"<rect class="cell""#).count(), 2);
    }

    fn scale(log: bool, lo: f64, hi: f64) -> Scale {
        Scale {
            log,
            categories: None,
            lo,
            hi,
            px0: 0.0,
            px_per_unit: 1.0,
            flip: false,
        }
    }

    /// A log axis under a decade gets ticks between its decades; a log axis within one digit's
    /// span, and a linear one, get linear ticks: always at least two, each at its value.
    #[test]
    fn every_axis_gets_ticks_it_can_be_read_by() {
        let log = |lo: f64, hi: f64| ticks(&scale(true, lo.log10(), hi.log10()));
        let under_a_decade = log(2e-3, 8e-3);
        let labels: Vec<&str> = under_a_decade.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(
            labels,
            [
                "0.002", "0.003", "0.004", "0.005", "0.006", "0.007", "0.008"
            ]
        );
        assert_eq!(under_a_decade[0].0, 2e-3f64.log10());
        for (lo, hi) in [(2.1e-3, 2.4e-3), (0.3, 0.6), (1e-9, 1e9)] {
            assert!(log(lo, hi).len() >= 2, "{lo}..{hi}: {:?}", log(lo, hi));
        }
        // Ends padded past f64's range: decades, every position finite.
        for (lo, hi) in [(-310.0, -100.0), (100.0, 310.0)] {
            let ticks = ticks(&scale(true, lo, hi));
            assert!(ticks.len() >= 2, "{ticks:?}");
            assert!(
                ticks
                    .iter()
                    .all(|(t, _)| t.is_finite() && (lo..=hi).contains(t))
            );
            assert_eq!(ticks[1].1, power_label(ticks[1].0 as i32));
        }
        assert!(ticks(&scale(false, 1e6, 1e6 + 1.0)).len() >= 2);
    }
}
