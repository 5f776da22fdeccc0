//! `arm.svg`: the arm at snapshot times over the obstacles, the target disk and the end
//! effector's path, in the workspace's own coordinates at equal scales (the paper's Fig. 2, 4, 5).
//!
//! Each snapshot is one `<g class="snapshot">`: the revolute base link (thick) from the base to
//! the revolute joint at distance `l` (a ring), then the prismatic links (thin), with a square at
//! each joint between two links and a dot at the end effector. Early snapshots are light, late
//! ones dark; snapshots during a contact with an obstacle are drawn in the contact colour, and so
//! is that obstacle's outline.

use std::fmt::Write as _;

use lbcs::Target;
use lbcs::simulation::{Run, Sample};

use super::axis::{Axis, Panel, Rect};
use super::labels::{self, Bounds, Disk, Obstructions};
use super::svg::{self, SMALL, WIDTH, text_width, xml};
use crate::source::Loaded;

/// The colour of snapshots and obstacles in contact.
pub const CONTACT: &str = "#e6007e";

/// A stretch of time during which some part of the arm overlapped obstacle `obstacle`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Start of the stretch.
    pub from: f64,
    /// Its end.
    pub to: f64,
    /// The obstacle's index in the scenario.
    pub obstacle: usize,
}

impl Contact {
    fn covers(&self, t: f64) -> bool {
        t >= self.from && t <= self.to
    }
}

/// The length unit written on the axes (the one place a scenario's own unit would go).
pub const LENGTH_UNIT: &str = "length units";

/// The workspace box that holds the base, the disks and the path, padded, with its aspect
/// (height/width) kept in [0.5, 1.2] so that the figure stays a column figure.
fn extent(loaded: &Loaded, trajectory: &[Sample]) -> [f64; 4] {
    let scenario = &loaded.scenario;
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    // Held within ±1e300, so that the spans, pads and scales below stay finite (a disk of radius
    // 9e307 would otherwise span more than f64 holds).
    let clip = |v: f64| v.clamp(-1e300, 1e300);
    let mut include = |x: f64, y: f64, r: f64| {
        if x.is_finite() && y.is_finite() && r.is_finite() {
            let ([left, right], [low, high]) = ([x - r, x + r].map(clip), [y - r, y + r].map(clip));
            (x0, x1, y0, y1) = (x0.min(left), x1.max(right), y0.min(low), y1.max(high));
        }
    };
    for target in scenario.route() {
        include(target.a, target.b, target.radius);
    }
    for o in &scenario.obstacles {
        include(o.ox, o.oy, o.ro);
    }
    for s in trajectory {
        include(s.x, s.y, 0.0);
    }
    // Room for a label beside an arm at the edge.
    let pad = 0.09 * (x1 - x0).max(y1 - y0).max(1e-9);
    let (mut w, mut h) = (x1 - x0 + 2.0 * pad, y1 - y0 + 2.0 * pad);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    w = w.max(h / 1.2);
    h = h.max(0.5 * w);
    [cx - 0.5 * w, cx + 0.5 * w, cy - 0.5 * h, cy + 0.5 * h]
}

/// The panel from `top` (below the title) down, its height set so that both axes have the same
/// scale.
fn layout(extent: [f64; 4], top: f64) -> Panel {
    let [x0, x1, y0, y1] = extent;
    let axis = |lo, hi, name| Axis::range(lo, hi, &format!("{name} [{LENGTH_UNIT}]"));
    let outer = |height| Rect {
        left: 0.0,
        top,
        width: WIDTH,
        height,
    };
    let trial = Panel::new("arm", axis(x0, x1, "x"), axis(y0, y1, "y"), outer(400.0));
    let scale = trial.plot.width / (x1 - x0);
    let height = 400.0 - trial.plot.height + plot_height((y1 - y0) * scale, trial.plot.height);
    Panel::new("arm", axis(x0, x1, "x"), axis(y0, y1, "y"), outer(height))
}

/// The plot's height at equal scales, `equal`, if it is a positive number; else `fallback` (the
/// trial panel's), so that the figure's height is positive and finite whatever the extent.
fn plot_height(equal: f64, fallback: f64) -> f64 {
    if equal.is_finite() && equal > 0.0 {
        equal
    } else {
        fallback
    }
}

/// The figure's title: the scenario and the outcome.
pub fn title(loaded: &Loaded, run: &Run) -> String {
    let geometry = if loaded.builtin {
        " (geometry reconstructed)"
    } else {
        ""
    };
    let (_, outcome) = super::charts::outcome_marker(&run.outcome);
    let verdict = super::charts::verdict_note(run).map_or(String::new(), |v| v + "; ");
    format!("{}{geometry}: {verdict}{outcome}", loaded.name)
}

/// An upper bound of the bytes of the geometry note, the verdict and the outcome in [`title`]: the
/// verdict note and the outcome's marker, each with a time.
const TITLE_EXTRA_BYTES: usize = 128 + super::charts::VERDICT_NOTE_BYTES + svg::TIME_BYTES as usize;

/// An upper bound of the bytes of a link of a snapshot arm: its joint's square (107 bytes) and its
/// point on the links' polyline.
const LINK_BYTES: f64 = 128.0;

/// An upper bound of the bytes of [`arm_svg`] for `loaded` and at most `samples` samples: the
/// title, the disks with their names, the end effector's path (a point per sample: the path may
/// turn back in x, so that no column thins it), and the snapshot arms, each of a few elements
/// and a link per link. The snapshots are [`snapshot_indices`]' (at most [`SNAPSHOTS`] and the
/// last sample) and the first sample of each contact, of which there are at most
/// [`MAX_COLLISIONS`](lbcs::simulation::MAX_COLLISIONS) when there are obstacles.
pub fn bytes_max(loaded: &Loaded, samples: f64) -> f64 {
    let scenario = &loaded.scenario;
    let (q, w) = (scenario.obstacles.len(), scenario.waypoints.len());
    let contacts = crate::output::collisions_max(scenario);
    let snapshots = samples.min((SNAPSHOTS + 1 + contacts) as f64);
    let snapshot =
        8.0 * svg::ELEMENT_BYTES + 2.0 * svg::TIME_BYTES + scenario.links() as f64 * LINK_BYTES;
    let disks = (2 * (q + w) + 1) as f64 * svg::ELEMENT_BYTES;
    let path = (w + 1) as f64 * svg::ELEMENT_BYTES + samples * svg::POINT_BYTES;
    let title = svg::title_bytes_max(loaded.name.len() + TITLE_EXTRA_BYTES);
    svg::FIXED_BYTES + title + disks + path + snapshots * snapshot
}

/// `arm.svg`, with the snapshots and obstacles of `contacts` in the contact colour.
pub fn arm_svg(loaded: &Loaded, run: &Run, contacts: &[Contact]) -> String {
    let title = title(loaded, run);
    let top = svg::title_lines(&title, WIDTH - 16.0) as f64 * svg::LARGE * 1.25 + 8.0;
    let panel = layout(extent(loaded, &run.trajectory), top);
    let caption = caption(loaded.scenario.arm.base, !contacts.is_empty());
    let caption_lines = svg::wrap(&caption, WIDTH - 16.0, SMALL);
    let caption_top = panel.outer.top + panel.outer.height + 4.0;
    let height = caption_top + caption_lines.len() as f64 * SMALL * 1.25 + 6.0;

    let mut out = String::new();
    svg::open(&mut out, "arm-figure", WIDTH, height, &title);
    svg::title(&mut out, &title, 8.0, svg::LARGE + 4.0, WIDTH - 16.0);
    panel.frame(&mut out);
    disks(&mut out, &panel, loaded, contacts);
    end_effector_path(&mut out, &panel, &run.trajectory);
    snapshots(&mut out, &panel, loaded, run, contacts);
    for (i, line) in caption_lines.iter().enumerate() {
        let _ = writeln!(
            out,
            r##"<text class="caption" x="8" y="{:.1}" fill="#333">{}</text>"##,
            caption_top + (i as f64 + 0.8) * SMALL * 1.25,
            xml(line)
        );
    }
    out.push_str("</svg>\n");
    out
}

/// What the drawing's marks mean; with `contacts`, the contact colour too.
fn caption(base: f64, contacts: bool) -> String {
    let contact = if contacts {
        " Magenta: the arm while a part of it overlapped an obstacle (a collision, or one not \
         ruled out), and that obstacle's outline."
    } else {
        ""
    };
    format!(
        "Thick: base link to the revolute joint ○ at l = {}; thin: prismatic links, joints □, end \
         effector •; light to dark: early to late; dashed: end-effector path; Oi, Wi: \
         obstacles[i], waypoints[i].{contact}",
        svg::scientific(base)
    )
}

/// The obstacles, the waypoints and the target disk, then the obstacles' and waypoints' names
/// that fit ([`names`]): first of the obstacles the arm touched, then the waypoints', then the
/// other obstacles' in order.
fn disks(out: &mut String, panel: &Panel, loaded: &Loaded, contacts: &[Contact]) {
    let scale = panel.plot.width / (panel.x.hi - panel.x.lo);
    let (obstacles, waypoints) = (&loaded.scenario.obstacles, &loaded.scenario.waypoints);
    let touched = |i: usize| contacts.iter().any(|c| c.obstacle == i);
    let (mut first, mut rest) = (Vec::new(), Vec::new());
    for (i, o) in obstacles.iter().enumerate() {
        let touched = touched(i);
        let (class, stroke, width) = if touched {
            ("obstacle colliding", CONTACT, 3.0)
        } else {
            ("obstacle", "#d62728", 1.5)
        };
        let (cx, cy) = (panel.px(o.ox), panel.py(o.oy));
        let _ = writeln!(
            out,
            r##"<circle class="{class}" data-index="{i}" cx="{cx:.2}" cy="{cy:.2}" r="{:.2}" fill="#d62728" fill-opacity="0.3" stroke="{stroke}" stroke-width="{width}"/>"##,
            o.ro * scale
        );
        let name = Name {
            class: "obstacle-label",
            colour: "#8b0000",
            text: format!("O{i}"),
            x: cx,
            baseline: cy + 0.35 * SMALL,
        };
        if touched {
            first.push(name)
        } else {
            rest.push(name)
        }
    }
    for (i, w) in waypoints.iter().enumerate() {
        let (cx, cy, r) = (panel.px(w.a), panel.py(w.b), drawn_radius(w, scale));
        let _ = writeln!(
            out,
            r##"<circle class="waypoint" data-index="{i}" cx="{cx:.2}" cy="{cy:.2}" r="{r:.2}" fill="none" stroke="#2ca02c" stroke-width="1.5" stroke-dasharray="4 3"/>"##,
        );
        first.push(Name {
            class: "waypoint-label",
            colour: "#1b5e20",
            text: format!("W{i}"),
            x: cx,
            baseline: cy - r - 0.3 * SMALL,
        });
    }
    let target = loaded.scenario.target;
    let _ = writeln!(
        out,
        r##"<circle class="target" cx="{:.2}" cy="{:.2}" r="{:.2}" fill="#2ca02c" fill-opacity="0.35" stroke="#2ca02c" stroke-width="1.5"/>"##,
        panel.px(target.a),
        panel.py(target.b),
        drawn_radius(&target, scale)
    );
    first.append(&mut rest);
    names(out, &first);
}

/// The radius, in pixels, that the target's or a waypoint's disk is drawn with: at least 2, so
/// that a tiny one still shows.
fn drawn_radius(disk: &Target, scale: f64) -> f64 {
    (disk.radius * scale).max(2.0)
}

/// A disk's name, centred on `x`.
struct Name {
    class: &'static str,
    colour: &'static str,
    text: String,
    x: f64,
    baseline: f64,
}

/// The names, in order of priority, that keep about a space clear of the ones before them
/// ([`labels::thin`]): a crowd of disks shows some of its names rather than a smear of all.
fn names(out: &mut String, names: &[Name]) {
    let boxes: Vec<Bounds> = names
        .iter()
        .map(|name| {
            let width = text_width(&name.text, SMALL);
            Bounds {
                left: name.x - 0.5 * width,
                top: name.baseline - 0.8 * SMALL,
                width,
                height: SMALL,
            }
        })
        .collect();
    let kept = labels::thin(&boxes, 0.4 * SMALL);
    for name in names
        .iter()
        .zip(kept)
        .filter_map(|(name, kept)| kept.then_some(name))
    {
        let _ = writeln!(
            out,
            r##"<text class="{}" x="{:.2}" y="{:.2}" fill="{}" text-anchor="middle">{}</text>"##,
            name.class, name.x, name.baseline, name.colour, name.text
        );
    }
}

/// The end effector's path, dashed, one colour per leg of the route (waypoints, then the target).
fn end_effector_path(out: &mut String, panel: &Panel, trajectory: &[Sample]) {
    const LEGS: [&str; 4] = ["#1f77b4", "#ff7f0e", "#9467bd", "#17becf"];
    for leg in trajectory.chunk_by(|a, b| a.leg == b.leg) {
        let colour = LEGS[leg[0].leg % LEGS.len()];
        let _ = writeln!(
            out,
            r##"<polyline class="end-effector-path" data-leg="{}" points="{}" fill="none" stroke="{colour}" stroke-width="1.5" stroke-dasharray="5 4"/>"##,
            leg[0].leg,
            svg::curve_points(leg.iter().map(|s| (panel.px(s.x), panel.py(s.y))))
        );
    }
}

/// The pixel positions along the arm: the base, the revolute joint at `l`, the end of each
/// prismatic link (the last is the end effector).
pub fn joints(panel: &Panel, base: f64, sample: &Sample) -> Vec<(f64, f64)> {
    let (c, s) = (sample.theta.cos(), sample.theta.sin());
    let mut reach = base;
    let mut points = vec![
        (panel.px(0.0), panel.py(0.0)),
        (panel.px(base * c), panel.py(base * s)),
    ];
    for r in &sample.r {
        reach += r;
        points.push((panel.px(reach * c), panel.py(reach * s)));
    }
    points
}

/// Up to this many links per arm, every joint is kept clear of the time labels.
const JOINTS_MAX: usize = 16;

/// How many arms `arm.svg` draws at most (besides the contacts').
const SNAPSHOTS: usize = 6;

/// The samples drawn as arms: the start, the end, and samples spaced evenly along the end
/// effector's path between. Even spacing in time would crowd the arms where the motion is slow
/// (near the target and beside obstacles) and miss the passages that matter.
fn snapshot_indices(trajectory: &[Sample]) -> Vec<usize> {
    let Some(last) = trajectory.len().checked_sub(1) else {
        return Vec::new();
    };
    let mut arc = Vec::with_capacity(trajectory.len());
    let mut length = 0.0;
    for (i, s) in trajectory.iter().enumerate() {
        if i > 0 {
            let step = (s.x - trajectory[i - 1].x).hypot(s.y - trajectory[i - 1].y);
            if step.is_finite() {
                length += step;
            }
        }
        arc.push(length);
    }
    let mut indices: Vec<usize> = (0..SNAPSHOTS)
        .map(|j| {
            let target = length * j as f64 / (SNAPSHOTS - 1) as f64;
            arc.partition_point(|&a| a < target).min(last)
        })
        .collect();
    indices.push(last);
    indices.sort_unstable();
    indices.dedup();
    indices
}

/// The snapshot samples: those of [`snapshot_indices`] and the first sample of each contact.
fn snapshot_samples(run: &Run, contacts: &[Contact]) -> Vec<usize> {
    let trajectory = &run.trajectory;
    let mut indices = snapshot_indices(trajectory);
    for contact in contacts {
        if let Some(i) = trajectory.iter().position(|s| s.t >= contact.from) {
            indices.push(i);
        }
    }
    indices.sort_unstable();
    indices.dedup();
    indices
}

/// The snapshot arms, then their time labels placed clear of the disks and of each other.
fn snapshots(out: &mut String, panel: &Panel, loaded: &Loaded, run: &Run, contacts: &[Contact]) {
    let indices = snapshot_samples(run, contacts);
    let count = indices.len().max(2) as f64;
    let mut anchors = Vec::new();
    let mut segments = Vec::new();
    let mut colours = Vec::new();
    let mut corners = Vec::new();
    for (j, &index) in indices.iter().enumerate() {
        let sample = &run.trajectory[index];
        let points = joints(panel, loaded.scenario.arm.base, sample);
        let colliding = contacts.iter().any(|c| c.covers(sample.t));
        let lightness = 0.72 - 0.72 * j as f64 / (count - 1.0);
        let grey = |f: f64| {
            let v = (f * 255.0) as u8;
            format!("rgb({v},{v},{v})")
        };
        let colour = if colliding {
            CONTACT.to_string()
        } else {
            grey(lightness)
        };
        draw_arm(out, &points, &colour, sample.t, colliding);
        // The whole arm lies on one ray from the base: one segment, so that a label across it
        // counts one crossing however many links it spans, and the labels' placement costs
        // O(1) per snapshot rather than O(n) (n = 200 000 links took 15 s).
        if let (Some(&start), Some(&end)) = (points.first(), points.last()) {
            segments.push((start, end));
        }
        // The joints a label should leave visible: all of them up to JOINTS_MAX links, else the
        // revolute joint and the end effector (the cost scans every point for every candidate).
        match points.get(1..) {
            Some(joints) if joints.len() <= JOINTS_MAX + 1 => corners.extend_from_slice(joints),
            Some(joints) => corners.extend([joints[0], joints[joints.len() - 1]]),
            None => {}
        }
        anchors.push(*points.last().unwrap_or(&(0.0, 0.0)));
        // Labels darker than their arms: light grey text does not read.
        colours.push(if colliding {
            colour
        } else {
            grey(0.6 * lightness)
        });
    }
    let base = (panel.px(0.0), panel.py(0.0));
    let _ = writeln!(
        out,
        r#"<circle class="base" cx="{:.2}" cy="{:.2}" r="5" fill="black"/>"#,
        base.0, base.1
    );
    let texts: Vec<String> = indices
        .iter()
        .map(|&i| svg::at_time(run.trajectory[i].t))
        .collect();
    let obstructions = Obstructions {
        area: Bounds {
            left: panel.plot.left + 2.0,
            top: panel.plot.top + 2.0,
            width: panel.plot.width - 4.0,
            height: panel.plot.height - 4.0,
        },
        disks: disk_pixels(panel, loaded),
        segments,
        points: corners,
    };
    time_labels(out, &anchors, &texts, &colours, &obstructions);
}

/// The disks the time labels keep clear of, in pixels: the target, the base, the obstacles and
/// the waypoints with their names.
fn disk_pixels(panel: &Panel, loaded: &Loaded) -> Vec<Disk> {
    let scale = panel.plot.width / (panel.x.hi - panel.x.lo);
    let target = loaded.scenario.target;
    let mut disks = vec![
        Disk {
            cx: panel.px(target.a),
            cy: panel.py(target.b),
            r: drawn_radius(&target, scale),
        },
        Disk {
            cx: panel.px(0.0),
            cy: panel.py(0.0),
            r: 5.0,
        },
    ];
    disks.extend(loaded.scenario.obstacles.iter().map(|o| Disk {
        cx: panel.px(o.ox),
        cy: panel.py(o.oy),
        r: o.ro * scale,
    }));
    // A waypoint's disk grown to hold its name above it.
    disks.extend(loaded.scenario.waypoints.iter().map(|w| Disk {
        cx: panel.px(w.a),
        cy: panel.py(w.b),
        r: drawn_radius(w, scale) + 1.2 * SMALL,
    }));
    disks
}

fn draw_arm(out: &mut String, points: &[(f64, f64)], colour: &str, t: f64, colliding: bool) {
    let class = if colliding {
        "snapshot colliding"
    } else {
        "snapshot"
    };
    let (base, joint) = (points[0], points[1]);
    let _ = writeln!(
        out,
        r#"<g class="{class}" data-t="{t}" stroke="{colour}" stroke-linecap="round" stroke-linejoin="round">
<line class="base-link" x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke-width="6"/>
<polyline class="prismatic-links" points="{}" fill="none" stroke-width="2.5"/>
<circle class="joint revolute" cx="{:.2}" cy="{:.2}" r="4.5" fill="white" stroke-width="2"/>"#,
        base.0,
        base.1,
        joint.0,
        joint.1,
        svg::points(points[1..].iter().copied()),
        joint.0,
        joint.1,
    );
    let tip = points.len() - 1;
    for &(x, y) in points.get(2..tip).unwrap_or_default() {
        let _ = writeln!(
            out,
            r#"<rect class="joint prismatic" x="{:.2}" y="{:.2}" width="6" height="6" fill="white" stroke-width="1.5"/>"#,
            x - 3.0,
            y - 3.0
        );
    }
    let (x, y) = points[tip];
    let _ = writeln!(
        out,
        r#"<circle class="end-effector" cx="{x:.2}" cy="{y:.2}" r="3" fill="{colour}" stroke="none"/></g>"#
    );
}

fn time_labels(
    out: &mut String,
    anchors: &[(f64, f64)],
    texts: &[String],
    colours: &[String],
    obstructions: &Obstructions,
) {
    let sizes: Vec<(f64, f64)> = texts
        .iter()
        .map(|t| (text_width(t, SMALL), SMALL))
        .collect();
    let placed = labels::place(anchors, &sizes, obstructions, SMALL);
    for (i, label) in placed.iter().enumerate() {
        let b = label.bounds;
        if let Some((x, y)) = label.leader {
            let _ = writeln!(
                out,
                r#"<line class="leader" x1="{:.2}" y1="{:.2}" x2="{x:.2}" y2="{y:.2}" stroke="{}" stroke-width="1"/>"#,
                anchors[i].0, anchors[i].1, colours[i]
            );
        }
        let _ = writeln!(
            out,
            r#"<text class="snapshot-label" id="snapshot-label-{i}" x="{:.2}" y="{:.2}" fill="{}" stroke="white" stroke-width="5" stroke-linejoin="round" paint-order="stroke" data-box="{:.2} {:.2} {:.2} {:.2}">{}</text>"#,
            b.left,
            b.top + 0.8 * SMALL,
            colours[i],
            b.left,
            b.top,
            b.width,
            b.height,
            xml(&texts[i])
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbcs::simulation::{Recording, Settings, simulate};

    fn small() -> (Loaded, Run) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small.toml");
        let loaded = crate::source::load(Some(&path), None, false).unwrap();
        let settings = Settings {
            recording: Recording::Every(1.0),
            ..Settings::default()
        };
        let run = simulate(&loaded.scenario, &settings).unwrap();
        (loaded, run)
    }

    #[test]
    fn contacts_mark_their_snapshots_and_obstacle() {
        let (loaded, run) = small();
        let plain = arm_svg(&loaded, &run, &[]);
        assert!(!plain.contains("colliding") && !plain.contains("Magenta"));
        // A hand-built contact with obstacle 0 over [4.5, 6.5]: the snapshot at its first sample
        // is drawn even though the arc-length spacing would not pick it.
        let contact = Contact {
            from: 4.5,
            to: 6.5,
            obstacle: 0,
        };
        let svg = arm_svg(&loaded, &run, &[contact]);
        assert!(
            svg.contains("Magenta:"),
            "the caption says what the colour is"
        );
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let classes = |class: &str| {
            doc.descendants()
                .filter(|n| n.attribute("class") == Some(class))
                .collect::<Vec<_>>()
        };
        let colliding = classes("snapshot colliding");
        assert!(!colliding.is_empty());
        for arm in &colliding {
            let t: f64 = arm.attribute("data-t").unwrap().parse().unwrap();
            assert!(contact.covers(t), "t = {t}");
            assert_eq!(arm.attribute("stroke"), Some(CONTACT));
        }
        for arm in classes("snapshot") {
            let t: f64 = arm.attribute("data-t").unwrap().parse().unwrap();
            assert!(
                !contact.covers(t),
                "t = {t} is in the contact but not marked"
            );
        }
        let obstacle = classes("obstacle colliding");
        assert_eq!(obstacle.len(), 1);
        assert_eq!(obstacle[0].attribute("data-index"), Some("0"));
    }

    #[test]
    fn snapshots_run_from_the_start_to_the_end() {
        let (_, run) = small();
        let indices = snapshot_indices(&run.trajectory);
        assert_eq!(indices.first(), Some(&0));
        assert_eq!(indices.last(), Some(&(run.trajectory.len() - 1)));
        assert!(indices.len() >= 3 && indices.len() <= SNAPSHOTS);
        assert!(indices.windows(2).all(|w| w[0] < w[1]));
        assert!(snapshot_indices(&[]).is_empty());
    }

    #[test]
    fn the_arm_starts_at_the_base_and_ends_at_the_end_effector() {
        let (loaded, run) = small();
        let panel = layout(extent(&loaded, &run.trajectory), 40.0);
        let sample = &run.trajectory[run.trajectory.len() / 2];
        let points = joints(&panel, loaded.scenario.arm.base, sample);
        assert_eq!(points.len(), loaded.scenario.links() + 2);
        assert_eq!(points[0], (panel.px(0.0), panel.py(0.0)));
        let tip = points[points.len() - 1];
        assert!((tip.0 - panel.px(sample.x)).abs() < 1e-6);
        assert!((tip.1 - panel.py(sample.y)).abs() < 1e-6);
    }
}
