//! The time series: `lyapunov.svg` (L, and L̇ with its sign, like the paper's Fig. 3) and
//! `joints.svg` (θ, and the r_k with their limits), drawn on [`Panel`]s with float coordinates.

use std::fmt::Write as _;

use lbcs::Scenario;
use lbcs::simulation::{Outcome, Run};

use super::axis::{Axis, Edge, Panel, Rect, align, linear_ticks};
use super::svg::{self, LARGE, SMALL, WIDTH, text_width, xml};

/// The time axis of every chart, from 0 to the last sample.
fn time_axis(run: &Run) -> Axis {
    let end = run.trajectory.last().map_or(1.0, |s| s.t);
    Axis::range(0.0, if end > 0.0 { end } else { 1.0 }, "t [time units]")
}

/// A panel's outer box: full width, `height` tall, from `top`, less `right` on the right.
fn outer(top: f64, height: f64, right: f64) -> Rect {
    Rect {
        left: 0.0,
        top,
        width: WIDTH - right,
        height,
    }
}

/// The moment the outcome was decided, as a marker label: arrival, stall, or the limit.
pub fn outcome_marker(outcome: &Outcome) -> (f64, String) {
    let time = outcome.time();
    let what = match outcome {
        Outcome::Arrived { .. } => "arrival",
        Outcome::Converged { .. } => "converged",
        Outcome::LocalMinimum { .. } => "local minimum",
        Outcome::Stalled { .. } => "stalled",
        Outcome::StepLimit { .. } => "step limit",
        Outcome::TimeLimit { .. } => "time limit",
        Outcome::StepSizeUnderflow { .. } => "step size underflow",
        Outcome::ValueRose { .. } => "L rose",
        Outcome::LeftDomain { .. } => "left the domain",
        _ => outcome.name(),
    };
    (time, format!("{what}, {}", svg::at_time(time)))
}

/// An upper bound of the bytes of a [`verdict_note`] and the key [`chart_title`] adds to it: a
/// few words, two counts and a time.
pub const VERDICT_NOTE_BYTES: usize = 256 + svg::TIME_BYTES as usize;

/// What outranks the outcome on a figure, as everywhere, if anything does: the run's collisions,
/// else a path beyond a link's travel ([`Run::class`]).
pub fn verdict_note(run: &Run) -> Option<String> {
    collision_verdict(run).or_else(|| {
        let beyond = run.summary.beyond_travel?;
        let at = svg::at_time(beyond.time);
        // Named as the joints' legend names it: link k is r_(k+1).
        let link = format!("r{}", svg::subscript(beyond.link + 1));
        Some(format!("LEFT THE DOMAIN: {link} beyond its travel, {at}"))
    })
}

/// What the run's collisions say on a figure, if there are any. Counted as the headline counts
/// them, the stored ones and those beyond [`MAX_COLLISIONS`](lbcs::simulation::MAX_COLLISIONS);
/// the contacts only not ruled out apart.
fn collision_verdict(run: &Run) -> Option<String> {
    let summary = &run.summary;
    let open = summary.collisions.iter().filter(|c| !c.proven).count();
    let proven = summary.collisions.len() - open;
    let times = |n: usize| match n {
        1 => "with an obstacle".to_string(),
        n => format!("{n} times"),
    };
    let mut verdict = match (proven, open) {
        (0, 0) => return None,
        (0, 1) => "COLLISION NOT RULED OUT".to_string(),
        (0, n) => format!("COLLISION NOT RULED OUT at {n} contacts"),
        (p, 0) => format!("COLLIDED {}", times(p)),
        (p, n) => format!("COLLIDED {}, and {n} more contacts not ruled out", times(p)),
    };
    // Past the store, neither kind is known.
    if summary.collisions_dropped > 0 {
        verdict += &format!(", and {} more not stored", summary.collisions_dropped);
    }
    Some(verdict)
}

/// A time series' title: `base`, and the [`verdict_note`], with how [`collision_spans`] draws
/// collisions.
fn chart_title(base: &str, run: &Run) -> String {
    let Some(verdict) = verdict_note(run) else {
        return base.to_string();
    };
    let collisions = &run.summary.collisions;
    if collisions.is_empty() {
        return format!("{base}; {verdict}");
    }
    let key = match (
        collisions.iter().any(|c| c.proven),
        collisions.iter().any(|c| !c.proven),
    ) {
        (true, true) => "shaded: an arm part inside an obstacle; paler: a contact not ruled out",
        (false, _) => "shaded: a contact not ruled out",
        (true, false) => "shaded: an arm part inside an obstacle",
    };
    format!("{base}; {verdict} ({key})")
}

/// An upper bound of the bytes of a chart's title: `base`, the verdict and its note.
fn chart_title_bytes_max(base: &str) -> f64 {
    svg::title_bytes_max(base.len() + VERDICT_NOTE_BYTES)
}

/// An upper bound of the bytes of [`collision_spans`] on one panel: per collision a `<rect>`
/// and its tooltip, the collision's one line with three times.
fn collision_spans_bytes_max(scenario: &Scenario) -> f64 {
    let span = 2.0 * svg::ELEMENT_BYTES + 3.0 * svg::TIME_BYTES;
    crate::output::collisions_max(scenario) as f64 * span
}

/// Shades on `panel` the time of each collision the run stored, fainter where contact is only
/// not ruled out; each says what it is in a tooltip.
fn collision_spans(panel: &Panel, out: &mut String, run: &Run) {
    for proven in [true, false] {
        let (class, opacity) = if proven {
            ("collision", 0.16)
        } else {
            ("collision not-ruled-out", 0.07)
        };
        let spans = (run.summary.collisions.iter())
            .filter(|c| c.proven == proven)
            .map(|c| (c.start, c.end, c.to_string()));
        let style = format!(r##"fill="#d62728" fill-opacity="{opacity}" stroke="none""##);
        panel.spans(out, class, spans, &style);
    }
}

/// A sample's `L` or `L̇` as the figures plot it: NaN where its state is outside the model's
/// domain, which axes skip and curves break at.
pub(super) fn plotted(value: Option<f64>) -> f64 {
    value.unwrap_or(f64::NAN)
}

/// The panels of `lyapunov.svg` from `top` down: L, then L̇, their time axes aligned.
pub fn lyapunov_panels(run: &Run, top: f64) -> [Panel; 2] {
    let samples = &run.trajectory;
    let value = Axis::positive(samples.iter().map(|s| plotted(s.value)), "L [length²]");
    let rate = Axis::signed(samples.iter().map(|s| plotted(s.l_dot)), "L̇ [length²/time]");
    let mut panels = [
        Panel::new("lyapunov-L", time_axis(run), value, outer(top, 300.0, 0.0)),
        Panel::new(
            "lyapunov-rate",
            time_axis(run),
            rate,
            outer(top + 300.0, 300.0, 0.0),
        ),
    ];
    align(&mut panels);
    panels
}

const LYAPUNOV_TITLE: &str = "Lyapunov function L(t) and its rate L̇(t) ≤ 0 along the closed loop";

/// An upper bound of the bytes of [`lyapunov_svg`] for `scenario` and at most `samples` samples:
/// the two curves, and on each panel the outcome's marker and one per waypoint, each a line and
/// its label in two lengths with a time.
pub fn lyapunov_bytes_max(scenario: &Scenario, samples: f64) -> f64 {
    let markers = 2.0 * (scenario.waypoints.len() + 1) as f64;
    let marker = 3.0 * svg::ELEMENT_BYTES + 2.0 * svg::TIME_BYTES;
    let collisions = 2.0 * collision_spans_bytes_max(scenario);
    let title = chart_title_bytes_max(LYAPUNOV_TITLE);
    svg::FIXED_BYTES + title + 2.0 * Panel::curve_bytes_max(samples) + markers * marker + collisions
}

/// `lyapunov.svg`: L on a log axis (linear when it spans under a decade), and L̇ on a
/// symmetric-log axis through zero, so that its sign shows; the outcome's time marked on both.
pub fn lyapunov_svg(run: &Run) -> String {
    let title = chart_title(LYAPUNOV_TITLE, run);
    let top = svg::title_lines(&title, WIDTH - 16.0) as f64 * LARGE * 1.25 + 4.0;
    let panels = lyapunov_panels(run, top);
    let mut out = String::new();
    svg::open(&mut out, "lyapunov-figure", WIDTH, top + 600.0, &title);
    svg::title(&mut out, &title, 8.0, LARGE + 4.0, WIDTH - 16.0);
    let (time, label) = outcome_marker(&run.outcome);
    let samples = &run.trajectory;
    for (panel, (class, colour)) in panels
        .iter()
        .zip([("value", "#1f5fb4"), ("rate", "#c0392b")])
    {
        panel.frame(&mut out);
        collision_spans(panel, &mut out, run);
        if class == "rate" && panel.py(0.0).is_finite() {
            let y = panel.py(0.0);
            let _ = writeln!(
                out,
                r##"<line class="zero-line" x1="{:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="#888" stroke-width="1"/>"##,
                panel.plot.left,
                panel.plot.left + panel.plot.width
            );
        }
        let points = samples.iter().map(|s| {
            (
                s.t,
                plotted(if class == "value" { s.value } else { s.l_dot }),
            )
        });
        let style = format!(r#"stroke="{colour}" stroke-width="2" stroke-linejoin="round""#);
        panel.curve(&mut out, class, points, &style);
        // L ends low at the marker and L̇ ends near 0, at the top: the label goes opposite.
        let edge = if class == "value" {
            Edge::Top
        } else {
            Edge::Bottom
        };
        panel.marker(&mut out, "outcome-time", time, &label, edge);
        // The switched controller's target changes at each waypoint: L jumps there. Labelled at
        // the other edge from the outcome's, so the two never overlap.
        let switch_edge = if class == "value" {
            Edge::Bottom
        } else {
            Edge::Top
        };
        let switches: Vec<(f64, String, String)> = (run.summary.waypoint_times.iter())
            .enumerate()
            .map(|(i, &t)| {
                let long = format!("W{i} reached (L jumps), {}", svg::at_time(t));
                (t, long, format!("W{i}, {}", svg::at_time(t)))
            })
            .collect();
        panel.markers(&mut out, "switch-time", &switches, switch_edge);
    }
    out.push_str("</svg>\n");
    out
}

/// The colour of link `k` of `n`: a ramp from dark violet through teal to green (viridis, without
/// its pale yellow end, which vanishes on white).
pub fn link_colour(k: usize, n: usize) -> String {
    const RAMP: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (173.0, 220.0, 48.0),
    ];
    let f = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        0.0
    } * (RAMP.len() - 1) as f64;
    let i = (f.floor() as usize).min(RAMP.len() - 2);
    let u = f - i as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * u).round() as u8;
    let (a, b) = (RAMP[i], RAMP[i + 1]);
    format!("rgb({},{},{})", mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Links up to this many get a legend; more get a colour bar.
const LEGEND_LINKS: usize = 6;
/// The width the colour bar takes from the right of the r_k panel.
const COLOUR_BAR: f64 = 80.0;

const JOINTS_TITLE: &str =
    "Base angle θ(t) and link extensions rₖ(t), with their limits rₖ,max (dashed)";

/// An upper bound of the bytes of [`joints_svg`] for `scenario` and at most `samples` samples:
/// θ's curve, and per link its limit (a line of two points) and its curve.
pub fn joints_bytes_max(scenario: &Scenario, samples: f64) -> f64 {
    let limit = svg::ELEMENT_BYTES + 2.0 * svg::POINT_BYTES;
    let link = limit + Panel::curve_bytes_max(samples);
    let collisions = 2.0 * collision_spans_bytes_max(scenario);
    let title = chart_title_bytes_max(JOINTS_TITLE);
    svg::FIXED_BYTES
        + title
        + Panel::curve_bytes_max(samples)
        + scenario.links() as f64 * link
        + collisions
}

/// `joints.svg`: θ against t, then each r_k against t with its limit, in the link colour ramp,
/// with a legend (n ≤ 6) or a colour bar (more links).
pub fn joints_svg(scenario: &Scenario, run: &Run) -> String {
    let n = scenario.links();
    let title = chart_title(JOINTS_TITLE, run);
    let top = svg::title_lines(&title, WIDTH - 16.0) as f64 * LARGE * 1.25 + 4.0;
    let legend = if n <= LEGEND_LINKS { SMALL * 1.6 } else { 0.0 };
    let bar = if n > LEGEND_LINKS { COLOUR_BAR } else { 0.0 };
    let samples = &run.trajectory;
    let theta = Axis::linear(samples.iter().map(|s| s.theta), 0.08, "θ [rad]");
    let r_top = scenario
        .arm
        .r_max
        .iter()
        .copied()
        .fold(0.0, f64::max)
        .max(1e-9);
    let links = Axis::range(0.0, r_top * 1.08, "rₖ [length units]");
    let mut panels = [
        Panel::new(
            "joints-theta",
            time_axis(run),
            theta,
            outer(top, 260.0, 0.0),
        ),
        Panel::new(
            "joints-r",
            time_axis(run),
            links,
            outer(top + 260.0 + legend, 300.0, bar),
        ),
    ];
    align(&mut panels);
    let [theta, links] = panels;
    let height = top + 560.0 + legend;

    let mut out = String::new();
    svg::open(&mut out, "joints-figure", WIDTH, height, &title);
    svg::title(&mut out, &title, 8.0, LARGE + 4.0, WIDTH - 16.0);
    theta.frame(&mut out);
    collision_spans(&theta, &mut out, run);
    let style = r#"stroke="black" stroke-width="2" stroke-linejoin="round""#;
    theta.curve(
        &mut out,
        "theta",
        samples.iter().map(|s| (s.t, s.theta)),
        style,
    );
    links.frame(&mut out);
    collision_spans(&links, &mut out, run);
    for (k, &r_max) in scenario.arm.r_max.iter().enumerate() {
        let colour = link_colour(k, n);
        let limit = format!(r#"stroke="{colour}" stroke-width="1.2" stroke-dasharray="7 4""#);
        links.curve(
            &mut out,
            "r-limit",
            [(links.x.lo, r_max), (links.x.hi, r_max)].into_iter(),
            &limit,
        );
        let style = format!(
            r#"stroke="{colour}" stroke-width="2" stroke-linejoin="round" data-link="{}""#,
            k + 1
        );
        let points = samples.iter().filter_map(|s| s.r.get(k).map(|&r| (s.t, r)));
        links.curve(&mut out, "r", points, &style);
    }
    if n <= LEGEND_LINKS {
        legend_row(&mut out, n, top + 260.0 + 2.0);
    } else {
        colour_bar(&mut out, n, &links);
    }
    out.push_str("</svg>\n");
    out
}

/// `— r₁  — r₂ …` in one row, centred.
fn legend_row(out: &mut String, n: usize, top: f64) {
    let name = |k: usize| format!("r{}", svg::subscript(k));
    let entry = |k: usize| 34.0 + text_width(&name(k), SMALL) + 12.0;
    let total: f64 = (1..=n).map(entry).sum();
    let mut x = 0.5 * (WIDTH - total);
    let y = top + SMALL;
    let _ = writeln!(out, r#"<g class="legend">"#);
    for k in 1..=n {
        let colour = link_colour(k - 1, n);
        let _ = writeln!(
            out,
            r#"<line x1="{x:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="{colour}" stroke-width="3"/><text class="legend-label" x="{:.2}" y="{y:.2}">{}</text>"#,
            y - 0.35 * SMALL,
            x + 28.0,
            y - 0.35 * SMALL,
            x + 34.0,
            name(k)
        );
        x += entry(k);
    }
    let _ = writeln!(out, "</g>");
}

/// A vertical colour bar beside the r_k panel: link 1 at the bottom, link n at the top.
fn colour_bar(out: &mut String, n: usize, panel: &Panel) {
    let (left, top, height) = (
        panel.outer.left + panel.outer.width + 14.0,
        panel.plot.top,
        panel.plot.height,
    );
    let _ = writeln!(
        out,
        r#"<g class="colour-bar"><linearGradient id="link-ramp" x1="0" y1="1" x2="0" y2="0">"#
    );
    for j in 0..=8 {
        let k = ((n - 1) as f64 * j as f64 / 8.0).round() as usize;
        let _ = writeln!(
            out,
            r#"<stop offset="{:.3}" stop-color="{}"/>"#,
            j as f64 / 8.0,
            link_colour(k, n)
        );
    }
    let _ = writeln!(
        out,
        r##"</linearGradient><rect x="{left:.2}" y="{top:.2}" width="16" height="{height:.2}" fill="url(#link-ramp)" stroke="#444"/>"##
    );
    let _ = writeln!(
        out,
        r#"<text class="axis-label" x="{:.2}" y="{:.2}" text-anchor="middle">k</text>"#,
        left + 8.0,
        top - 0.4 * SMALL
    );
    let last = n as f64;
    let inner = linear_ticks(1.0, last)
        .into_iter()
        .filter(|k| *k > 1.5 && *k < 0.9 * last);
    for k in std::iter::once(1.0).chain(inner).chain([last]) {
        let y = top + height * (1.0 - (k - 1.0) / (n - 1) as f64);
        let _ = writeln!(
            out,
            r##"<text class="tick-label" x="{:.2}" y="{:.2}">{}</text>"##,
            left + 22.0,
            y + 0.35 * SMALL,
            xml(&svg::trim(k))
        );
    }
    let _ = writeln!(out, "</g>");
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbcs::geometry::ArmPart;
    use lbcs::simulation::{Collision, Settings, simulate};

    fn collision(proven: bool) -> Collision {
        Collision {
            obstacle: 0,
            part: ArmPart::Base,
            start: 1.0,
            end: 2.0,
            ongoing: false,
            depth: 0.1,
            deepest_at: 1.5,
            proven,
        }
    }

    /// The figures count collisions as the headline does: the stored ones and those beyond the
    /// store, with the contacts only not ruled out apart.
    #[test]
    fn the_verdict_counts_every_collision_and_tells_the_unproven_apart() {
        let scenario = lbcs::builtin("paper-rp3").unwrap();
        let mut run = simulate(&scenario, &Settings::default()).unwrap();
        assert_eq!(collision_verdict(&run), None);
        let cases: [(&[bool], u64, &str); 6] = [
            (&[true], 0, "COLLIDED with an obstacle"),
            (&[false], 0, "COLLISION NOT RULED OUT"),
            (&[false, false], 0, "COLLISION NOT RULED OUT at 2 contacts"),
            (&[true, true], 0, "COLLIDED 2 times"),
            (
                &[false, true, false],
                0,
                "COLLIDED with an obstacle, and 2 more contacts not ruled out",
            ),
            (
                &[true; 3],
                1010,
                "COLLIDED 3 times, and 1010 more not stored",
            ),
        ];
        for (proven, dropped, verdict) in cases {
            run.summary.collisions = proven.iter().map(|&p| collision(p)).collect();
            run.summary.collisions_dropped = dropped;
            assert_eq!(collision_verdict(&run).as_deref(), Some(verdict));
        }
    }
}
