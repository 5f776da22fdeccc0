//! The figures' structure, read back with roxmltree (and, for the text, laid out with the system
//! font by usvg): axis labels with units, at least three ticks on every axis, joint markers on
//! every snapshot arm, snapshot labels whose boxes overlap neither each other nor the disks, text
//! inside the figure, fonts of at least 8 pt at 85 mm, sub-pixel curves, the outcome marked.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use common::{command, data, lbcs, p, simulate_rk4_through_the_obstacle, stderr, stdout, temp_dir};
use resvg::usvg;
use roxmltree::{Document, Node};

fn small() -> String {
    std::fs::read_to_string(data("small.toml")).unwrap()
}

/// Simulates `scenario` (TOML text) into a fresh folder.
fn simulate(tag: &str, scenario: &str) -> PathBuf {
    simulate_with(tag, scenario, &[])
}

/// Simulates `scenario` (TOML text) into a fresh folder, with `extra` options.
fn simulate_with(tag: &str, scenario: &str, extra: &[&str]) -> PathBuf {
    let dir = temp_dir(tag);
    let file = dir.join("scenario.toml");
    std::fs::write(&file, scenario).unwrap();
    let out = dir.join("out");
    let mut args = vec!["simulate", "-q", p(&file), "--out", p(&out)];
    args.extend_from_slice(extra);
    let output = command(&args).output().unwrap();
    // Arrived (0) or ended short of the target (3): either way a finished run with figures.
    assert!(
        matches!(output.status.code(), Some(0 | 3)),
        "{}",
        stderr(&output)
    );
    out
}

/// The small scenario with `n` equal links.
fn many_links(n: usize) -> String {
    let list = |v: &str| format!("[{}]", vec![v; n].join(", "));
    small()
        .replace("r_max = [1.0, 1.0]", &format!("r_max = {}", list("0.1")))
        .replace("r = [0.5, 0.5]", &format!("r = {}", list("0.05")))
        .replace("upsilon = [0.001, 0.001]", "upsilon = 0.001")
        .replace("phi = [0.05, 0.04]", "phi = 0.05")
}

fn has_class(node: &Node, class: &str) -> bool {
    node.attribute("class")
        .is_some_and(|c| c.split_whitespace().any(|w| w == class))
}

fn number(node: &Node, name: &str) -> f64 {
    node.attribute(name)
        .unwrap_or_else(|| panic!("no {name} on {node:?}"))
        .parse()
        .unwrap()
}

fn by_class<'a, 'i>(doc: &'a Document<'i>, class: &str) -> Vec<Node<'a, 'i>> {
    doc.descendants().filter(|n| has_class(n, class)).collect()
}

/// Axes: every frame has an x and a y axis, each with ≥ 3 tick labels and one axis label with
/// units in brackets (θ's is `[rad]`; L's `[length²]`).
fn check_axes(name: &str, doc: &Document) {
    let frames = by_class(doc, "frame");
    assert!(!frames.is_empty(), "{name}: no chart frame");
    for frame in frames {
        for axis in ["x", "y"] {
            let group = frame
                .children()
                .find(|n| has_class(n, "axis") && has_class(n, axis))
                .unwrap_or_else(|| panic!("{name}: a frame without its {axis} axis"));
            let ticks = group
                .children()
                .filter(|n| has_class(n, "tick-label"))
                .count();
            assert!(ticks >= 3, "{name}: {axis} axis has {ticks} tick labels");
            let labels: Vec<_> = group
                .children()
                .filter(|n| has_class(n, "axis-label"))
                .collect();
            assert_eq!(labels.len(), 1, "{name}: {axis} axis label");
            let text = labels[0].text().unwrap_or("");
            assert!(
                text.contains('[') && text.ends_with(']'),
                "{name}: `{text}` has no unit"
            );
        }
    }
}

/// Fonts: at 85 mm across, every text is at least 8 pt (2.82 mm).
fn check_fonts(name: &str, doc: &Document) {
    let root = doc.root_element();
    let width = number(&root, "width");
    let inherited = number(&root, "font-size");
    for text in doc.descendants().filter(|n| n.has_tag_name("text")) {
        let size = text
            .attribute("font-size")
            .map_or(inherited, |s| s.parse().unwrap());
        let points = size * 85.0 / width / 25.4 * 72.0;
        assert!(points >= 8.0, "{name}: {:?} is {points:.1} pt", text.text());
    }
    let title = root.children().find(|n| n.has_tag_name("title"));
    assert!(
        title.and_then(|t| t.text()).is_some_and(|t| t.len() > 10),
        "{name}: <title>"
    );
}

/// Curves on sub-pixel coordinates: some polyline point has a fraction.
fn check_float_coordinates(name: &str, doc: &Document) {
    let fractional = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .flat_map(|n| {
            n.attribute("points")
                .unwrap_or("")
                .split([' ', ','])
                .map(str::to_string)
                .collect::<Vec<_>>()
        })
        .filter_map(|v| v.parse::<f64>().ok())
        .any(|v| v.fract().abs() > 1e-9);
    assert!(fractional, "{name}: every curve point is an integer");
}

/// The system's fonts as the PNG export sees them, or None when there are none.
fn fonts() -> Option<Arc<usvg::fontdb::Database>> {
    let mut fonts = usvg::fontdb::Database::new();
    fonts.load_system_fonts();
    if fonts.is_empty() {
        return None;
    }
    fonts.set_sans_serif_family("DejaVu Sans");
    Some(Arc::new(fonts))
}

/// Every text's glyph outline box in the figure, with its element id.
fn glyph_boxes(
    svg: &str,
    fonts: &Arc<usvg::fontdb::Database>,
) -> (usvg::Size, Vec<(String, usvg::Rect)>) {
    let options = usvg::Options {
        fontdb: fonts.clone(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).unwrap();
    let mut boxes = Vec::new();
    let mut stack = vec![tree.root()];
    while let Some(group) = stack.pop() {
        for node in group.children() {
            match node {
                usvg::Node::Group(g) => stack.push(g),
                usvg::Node::Text(text) => {
                    // The flattened glyphs are in the text's own coordinates.
                    let glyphs = text
                        .flattened()
                        .bounding_box()
                        .transform(text.abs_transform());
                    if let Some(b) = glyphs {
                        boxes.push((text.id().to_string(), b));
                    }
                }
                _ => {}
            }
        }
    }
    (tree.size(), boxes)
}

/// No text is clipped: every glyph box lies inside the figure; each snapshot label's glyphs lie
/// inside the box the placement used (`data-box`), so the placement's boxes are honest.
fn check_text_inside(name: &str, svg: &str, doc: &Document) {
    let Some(fonts) = fonts() else {
        eprintln!("{name}: no system font: glyph boxes not checked");
        return;
    };
    let (size, boxes) = glyph_boxes(svg, &fonts);
    assert!(boxes.len() > 10, "{name}: {} texts laid out", boxes.len());
    for (id, b) in &boxes {
        assert!(
            b.left() >= 0.0
                && b.top() >= 0.0
                && b.right() <= size.width()
                && b.bottom() <= size.height(),
            "{name}: text {id} at {b:?} leaves the {size:?} figure"
        );
    }
    for label in by_class(doc, "snapshot-label") {
        let [x, y, w, h] = data_box(&label);
        let id = label.attribute("id").unwrap();
        let (_, glyphs) = boxes
            .iter()
            .find(|(i, _)| i == id)
            .expect("a laid-out label");
        let slack = 1.5;
        assert!(
            glyphs.left() as f64 >= x - slack
                && glyphs.top() as f64 >= y - slack
                && glyphs.right() as f64 <= x + w + slack
                && glyphs.bottom() as f64 <= y + h + slack,
            "{name}: {id}'s glyphs {glyphs:?} overflow its box {:?}",
            [x, y, w, h]
        );
    }
}

fn data_box(label: &Node) -> [f64; 4] {
    let values: Vec<f64> = label
        .attribute("data-box")
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    values.try_into().unwrap()
}

/// Every snapshot arm: a base link ending at the revolute joint at distance l, n − 1 link joints,
/// n + 1 points on the prismatic polyline, and an end effector.
fn check_arms(doc: &Document, links: usize, base: f64) {
    let frame = by_class(doc, "frame")[0];
    let scale =
        number(&frame, "data-width") / (number(&frame, "data-x-hi") - number(&frame, "data-x-lo"));
    let snapshots = by_class(doc, "snapshot");
    assert!(snapshots.len() >= 3, "only {} snapshots", snapshots.len());
    for arm in snapshots {
        assert!(number(&arm, "data-t").is_finite());
        let child = |class: &str| {
            arm.children()
                .filter(|n| has_class(n, class))
                .collect::<Vec<_>>()
        };
        let base_link = child("base-link");
        let revolute = child("revolute");
        assert_eq!((base_link.len(), revolute.len()), (1, 1));
        let (line, joint) = (base_link[0], revolute[0]);
        assert!((number(&line, "x2") - number(&joint, "cx")).abs() < 0.01);
        assert!((number(&line, "y2") - number(&joint, "cy")).abs() < 0.01);
        let length = (number(&line, "x2") - number(&line, "x1"))
            .hypot(number(&line, "y2") - number(&line, "y1"));
        assert!(
            (length - base * scale).abs() < 0.05,
            "base link {length} px, not l = {base}"
        );
        assert_eq!(child("prismatic").len(), links - 1, "link joints");
        assert_eq!(child("end-effector").len(), 1);
        let polyline = child("prismatic-links");
        assert_eq!(
            polyline[0].attribute("points").unwrap().split(' ').count(),
            links + 1
        );
    }
}

/// One time format: `t = 12.3` (one decimal, no-break spaces) on every snapshot and marker;
/// returns how many times the figure writes.
fn check_time_format(name: &str, doc: &Document) -> usize {
    let times = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text());
    let mut found = 0;
    for text in times.filter(|t| t.contains("t\u{a0}=")) {
        found += 1;
        let value = text.rsplit("t\u{a0}=\u{a0}").next().unwrap();
        let (whole, decimals) = value.split_once('.').unwrap_or((value, ""));
        assert!(
            whole.chars().all(|c| c.is_ascii_digit()) && decimals.len() == 1,
            "{name}: time `{text}`"
        );
    }
    let count = doc
        .descendants()
        .filter_map(|n| n.text())
        .filter(|t| t.contains("t = "))
        .count();
    assert_eq!(count, 0, "{name}: a time with breaking spaces");
    found
}

/// Snapshot labels: pairwise disjoint boxes, clear of the target and obstacle disks, inside the
/// plot.
fn check_labels(doc: &Document) {
    let boxes: Vec<[f64; 4]> = by_class(doc, "snapshot-label")
        .iter()
        .map(data_box)
        .collect();
    assert!(boxes.len() >= 3);
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            let apart = a[0] + a[2] <= b[0]
                || b[0] + b[2] <= a[0]
                || a[1] + a[3] <= b[1]
                || b[1] + b[3] <= a[1];
            assert!(apart, "labels overlap: {a:?} {b:?}");
        }
    }
    let disks = doc.descendants().filter(|n| {
        n.has_tag_name("circle") && (has_class(n, "target") || has_class(n, "obstacle"))
    });
    for disk in disks {
        let (cx, cy, r) = (number(&disk, "cx"), number(&disk, "cy"), number(&disk, "r"));
        for b in &boxes {
            let (nx, ny) = (cx.clamp(b[0], b[0] + b[2]), cy.clamp(b[1], b[1] + b[3]));
            assert!(
                (nx - cx).hypot(ny - cy) >= r,
                "label {b:?} on the disk at ({cx}, {cy})"
            );
        }
    }
    let frame = by_class(doc, "frame")[0];
    let (left, top) = (number(&frame, "data-left"), number(&frame, "data-top"));
    let (right, bottom) = (
        left + number(&frame, "data-width"),
        top + number(&frame, "data-height"),
    );
    for b in &boxes {
        assert!(
            b[0] >= left && b[1] >= top && b[0] + b[2] <= right && b[1] + b[3] <= bottom,
            "{b:?}"
        );
    }
}

/// Every common check on one output folder, and the figure-specific ones.
fn check_folder(out: &Path, links: usize, base: f64) {
    for name in ["arm.svg", "lyapunov.svg", "joints.svg"] {
        let svg = std::fs::read_to_string(out.join(name)).unwrap();
        let doc = Document::parse(&svg).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_axes(name, &doc);
        check_fonts(name, &doc);
        check_float_coordinates(name, &doc);
        check_text_inside(name, &svg, &doc);
        // A run that did not collide (exit 0 or 3) shades nothing.
        assert!(by_class(&doc, "collision").is_empty(), "{name}");
        let times = check_time_format(name, &doc);
        match name {
            "arm.svg" => {
                // The title's outcome time and one per snapshot.
                assert!(times > 3, "{times} times in arm.svg");
                check_arms(&doc, links, base);
                check_labels(&doc);
            }
            "lyapunov.svg" => {
                assert_eq!(times, 2, "the outcome's time on both panels");
                assert_eq!(
                    by_class(&doc, "outcome-time").len(),
                    2,
                    "the outcome on both panels"
                );
                assert_eq!(by_class(&doc, "zero-line").len(), 1, "L̇'s zero");
            }
            _ => {
                let (legend, bar) = (
                    by_class(&doc, "legend").len(),
                    by_class(&doc, "colour-bar").len(),
                );
                assert_eq!((legend, bar), if links <= 6 { (1, 0) } else { (0, 1) });
            }
        }
    }
}

#[test]
fn figures_of_a_small_run_are_paper_ready() {
    check_folder(&simulate("small", &small()), 2, 1.0);
}

#[test]
fn figures_of_a_24_link_arm_use_a_colour_bar() {
    check_folder(&simulate("many", &many_links(24)), 24, 1.0);
}

#[test]
fn figures_of_a_stuck_run_are_paper_ready() {
    // paper-rp3 with the target at bearing 45°, distance 6.6: the obstacle traps the arm, L
    // stalls within a decade (a linear L axis) and the stall time is marked.
    let output = lbcs(&["scenarios", "--show", "paper-rp3"]);
    let scenario = stdout(&output).replace("a = 3.5\nb = 3.5", "a = 4.667\nb = 4.667");
    assert!(scenario.contains("a = 4.667"));
    let out = simulate("stuck", &scenario);
    check_folder(&out, 3, 4.0);
    let svg = std::fs::read_to_string(out.join("lyapunov.svg")).unwrap();
    assert!(
        svg.contains("local minimum, t"),
        "the verified minimum's time is marked"
    );
}

#[test]
fn a_crowd_of_obstacles_shows_the_names_that_fit() {
    // paper-rp3 with a 6 × 5 block of small obstacles, 0.35 apart, beside its own obstacle.
    let output = lbcs(&["scenarios", "--show", "paper-rp3"]);
    let mut scenario = stdout(&output);
    for i in 0..30 {
        let (ox, oy) = (7.0 + 0.35 * (i % 6) as f64, -2.0 + 0.35 * (i / 6) as f64);
        scenario += &format!("\n[[obstacles]]\nox = {ox}\noy = {oy}\nro = 0.12\nbeta = 0.01\n");
    }
    let out = simulate("crowd", &scenario);
    let svg = std::fs::read_to_string(out.join("arm.svg")).unwrap();
    let doc = Document::parse(&svg).unwrap();
    assert_eq!(by_class(&doc, "obstacle").len(), 31, "every disk is drawn");
    let names: Vec<String> = by_class(&doc, "obstacle-label")
        .iter()
        .map(|n| n.text().unwrap().to_string())
        .collect();
    // Numbered as the file and every message number them: O0 is obstacles[0], paper-rp3's own.
    assert!(names.contains(&"O0".to_string()), "{names:?}");
    assert!(!names.contains(&"O31".to_string()), "{names:?}");
    let first = by_class(&doc, "obstacle-label")
        .into_iter()
        .find(|n| n.text() == Some("O0"))
        .unwrap();
    let disk = by_class(&doc, "obstacle")
        .into_iter()
        .find(|n| n.attribute("data-index") == Some("0"))
        .unwrap();
    assert!((number(&first, "x") - number(&disk, "cx")).abs() < 0.01);
    assert!(
        (4..31).contains(&names.len()),
        "a readable subset of the 31 names: {names:?}"
    );
}

/// A figure that any viewer can show: well-formed XML, a positive finite size and view box, no
/// number that is not one, no negative radius, and tick labels a few characters long.
fn check_drawable(name: &str, svg: &str) {
    let doc = Document::parse(svg).unwrap_or_else(|e| panic!("{name}: {e}"));
    let root = doc.root_element();
    let positive = |v: f64| v.is_finite() && v > 0.0;
    assert!(positive(number(&root, "width")), "{name}: width");
    assert!(positive(number(&root, "height")), "{name}: height");
    let view: Vec<f64> = root
        .attribute("viewBox")
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(
        view.len() == 4 && positive(view[2]) && positive(view[3]),
        "{name}: viewBox {view:?}"
    );
    for bad in ["NaN", "inf"] {
        assert!(!svg.contains(bad), "{name} contains {bad}");
    }
    for circle in doc.descendants().filter(|n| n.has_tag_name("circle")) {
        let r = circle.attribute("r").unwrap();
        assert!(!r.starts_with('-'), "{name}: a circle of radius {r}");
    }
    for tick in by_class(&doc, "tick-label") {
        let label = tick.text().unwrap_or("");
        assert!(label.chars().count() <= 12, "{name}: tick label {label}");
    }
}

#[test]
fn figures_of_huge_coordinates_have_a_positive_size() {
    let rp3 = stdout(&lbcs(&["scenarios", "--show", "paper-rp3"]));
    let obstacle = "ox = 5.2\noy = 2.1\nro = 0.5";
    // With fonts, the PNG copies too: usvg refuses a figure of negative size.
    let png: &[&str] = if fonts().is_some() { &["--png"] } else { &[] };
    let no_obstacle = (
        "[[obstacles]]\nox = 5.2\noy = 2.1\nro = 0.5\nbeta = 0.01",
        "",
    );
    for (tag, changes) in [
        ("radius-1e40", &[("radius = 0.1", "radius = 1e40")][..]),
        ("radius-1e300", &[("radius = 0.1", "radius = 1e300")]),
        // As far as validation lets an obstacle be (W finite within reach: below 2^510).
        (
            "far-obstacle",
            &[(obstacle, "ox = 1e153\noy = -1e153\nro = 1.0")],
        ),
        // joints.svg's r axis, padded past f64::MAX, ends finite (no data-y-hi="inf"); an arm
        // that long has no obstacle (its W would overflow within reach).
        (
            "r-max-1.7e308",
            &[
                ("r_max = [2.5, 2.5, 2.5]", "r_max = [1.7e308, 2.5, 2.5]"),
                no_obstacle,
            ],
        ),
    ] {
        let mut scenario = rp3.clone();
        for (from, to) in changes {
            assert!(scenario.contains(from), "{tag}: paper-rp3 has no `{from}`");
            scenario = scenario.replace(from, to);
        }
        let out = simulate_with(tag, &scenario, png);
        for figure in ["arm", "joints", "lyapunov"] {
            let svg = std::fs::read_to_string(out.join(format!("{figure}.svg"))).unwrap();
            check_drawable(&format!("{tag}: {figure}.svg"), &svg);
            if !png.is_empty() {
                assert!(
                    out.join(format!("{figure}.png")).is_file(),
                    "{tag}: {figure}.png"
                );
            }
        }
    }
}

/// paper-rp3 with `extra` TOML appended (waypoints) and the target moved by `replace`.
fn rp3_with(extra: &str, replace: (&str, &str)) -> String {
    let rp3 = stdout(&lbcs(&["scenarios", "--show", "paper-rp3"]));
    assert!(rp3.contains(replace.0), "paper-rp3 has no `{}`", replace.0);
    rp3.replace(replace.0, replace.1) + extra
}

/// The marker labels of `lyapunov.svg`: inside their plot, and no two overlapping.
fn check_marker_labels(name: &str, svg: &str) {
    let doc = Document::parse(svg).unwrap();
    check_text_inside(name, svg, &doc);
    for frame in by_class(&doc, "frame") {
        let left = number(&frame, "data-left");
        let right = left + number(&frame, "data-width");
        let (top, bottom) = (number(&frame, "data-top"), 0.0);
        let bottom = bottom + top + number(&frame, "data-height");
        let texts: Vec<[f64; 4]> = doc
            .descendants()
            .filter(|n| has_class(n, "switch-time") || has_class(n, "outcome-time"))
            .filter_map(|g| g.children().find(|n| n.has_tag_name("text")))
            .filter(|t| (top..bottom).contains(&number(t, "y")))
            .map(|t| {
                let (x, y) = (number(&t, "x"), number(&t, "y"));
                [x, y - 0.8 * 18.0, number(&t, "data-width"), 18.0]
            })
            .collect();
        assert!(texts.len() >= 2, "{name}: {texts:?}");
        for (i, a) in texts.iter().enumerate() {
            assert!(
                a[0] >= left && a[0] + a[2] <= right,
                "{name}: {a:?} leaves the plot"
            );
            for b in &texts[i + 1..] {
                let apart = a[0] + a[2] <= b[0]
                    || b[0] + b[2] <= a[0]
                    || a[1] + a[3] <= b[1]
                    || b[1] + b[3] <= a[1];
                assert!(apart, "{name}: marker labels overlap: {a:?} {b:?}");
            }
        }
    }
}

#[test]
fn waypoint_labels_stay_inside_and_apart() {
    let waypoints = "\n[[waypoints]]\na = 6\nb = 0.5\nradius = 0.2\n\n[[waypoints]]\na = 4\nb = 4.5\nradius = 0.2\n";
    let out = simulate("waypoints", &rp3_with(waypoints, ("a = 3.5", "a = 3.5")));
    let svg = std::fs::read_to_string(out.join("lyapunov.svg")).unwrap();
    assert_eq!(
        by_class(&Document::parse(&svg).unwrap(), "switch-time").len(),
        4
    );
    check_marker_labels("waypoints", &svg);
    let trapped = rp3_with("", ("a = 3.5\nb = 3.5", "a = 4.667\nb = 4.667"));
    let out = simulate_with("escaped", &trapped, &["--escape", "3"]);
    let svg = std::fs::read_to_string(out.join("lyapunov.svg")).unwrap();
    check_marker_labels("escaped", &svg);
}

#[test]
fn a_run_that_ends_at_the_start_shows_its_one_sample() {
    // paper-rp3 with the target at the start pose's end effector (4 + 0.7 + 0.6 + 0.5, 0).
    let scenario = rp3_with("", ("a = 3.5\nb = 3.5", "a = 5.8\nb = 0.0"));
    let out = simulate("at-start", &scenario);
    for (name, curves) in [("lyapunov.svg", 2), ("joints.svg", 4)] {
        let svg = std::fs::read_to_string(out.join(name)).unwrap();
        let doc = Document::parse(&svg).unwrap();
        assert_eq!(by_class(&doc, "single-sample").len(), curves, "{name}");
        check_axes(name, &doc);
    }
    let svg = std::fs::read_to_string(out.join("lyapunov.svg")).unwrap();
    let doc = Document::parse(&svg).unwrap();
    let value = by_class(&doc, "lyapunov-L")[0];
    assert!(number(&value, "data-y-lo") >= 0.0, "L's axis goes below 0");
}

/// Where the path leaves the model's domain, `L` has no value: RK4 steps of 150 carry paper-rp3
/// through its obstacle between t = 46 and 132. The curves of `L` and `L̇` break there, rather
/// than draw a line across values `L` never had.
#[test]
fn the_lyapunov_curves_break_where_l_is_undefined() {
    let out = temp_dir("no-l").join("out");
    simulate_rk4_through_the_obstacle(&out);
    let svg = std::fs::read_to_string(out.join("lyapunov.svg")).unwrap();
    let doc = Document::parse(&svg).unwrap();
    for class in ["value", "rate"] {
        let pieces: Vec<(f64, f64)> = (by_class(&doc, class).iter())
            .filter(|n| n.has_tag_name("polyline"))
            .map(|n| {
                let xs = n.attribute("points").unwrap().split(' ');
                let xs: Vec<f64> = xs
                    .map(|p| p.split(',').next().unwrap().parse().unwrap())
                    .collect();
                (xs[0], xs[xs.len() - 1])
            })
            .collect();
        assert!(
            pieces.len() >= 2,
            "{class}: one line across the gap: {pieces:?}"
        );
        // In time order, and apart: about 86 of the run's 1500 or so time units, over 1000 px.
        for pair in pieces.windows(2) {
            assert!(pair[1].0 - pair[0].1 > 20.0, "{class}: {pieces:?}");
        }
    }
    // The two collisions, link 2's (t = 45.06 to 132.80) and link 1's, shaded on every panel,
    // and named in the title.
    for (name, panels) in [("lyapunov.svg", 2), ("joints.svg", 2)] {
        let svg = std::fs::read_to_string(out.join(name)).unwrap();
        let doc = Document::parse(&svg).unwrap();
        assert_eq!(by_class(&doc, "collision").len(), 2 * panels, "{name}");
        let title = doc.descendants().find(|n| n.has_tag_name("title")).unwrap();
        assert!(title.text().unwrap().contains("COLLIDED 2 times"), "{name}");
        check_axes(name, &doc);
        check_text_inside(name, &svg, &doc);
    }
}

#[test]
fn snapshot_labels_leave_the_joints_visible() {
    // The default run: "t = 1282.0" sat on another snapshot's joints.
    let out = temp_dir("default").join("out");
    let output = command(&["simulate", "-q", "--out", p(&out)])
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    let svg = std::fs::read_to_string(out.join("arm.svg")).unwrap();
    let doc = Document::parse(&svg).unwrap();
    let mut joints: Vec<(f64, f64)> = doc
        .descendants()
        .filter(|n| has_class(n, "revolute") || has_class(n, "end-effector"))
        .map(|n| (number(&n, "cx"), number(&n, "cy")))
        .collect();
    joints.extend(
        by_class(&doc, "prismatic")
            .iter()
            .map(|n| (number(n, "x") + 3.0, number(n, "y") + 3.0)),
    );
    for label in by_class(&doc, "snapshot-label") {
        // The box grown by the text's white halo (half its 5 px stroke).
        let [x, y, w, h] = data_box(&label);
        let covered = joints.iter().filter(|&&(jx, jy)| {
            jx > x - 2.5 && jx < x + w + 2.5 && jy > y - 2.5 && jy < y + h + 2.5
        });
        assert_eq!(covered.count(), 0, "{:?} covers a joint", label.text());
    }
}
