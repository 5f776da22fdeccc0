//! `report.html`: one self-contained page per run (inline SVG, an inline script, no network) that
//! animates the arm along the trajectory with play/pause and a time scrubber, moves a cursor over
//! the L, L̇ and joint charts, and shows the outcome, the warnings and the scenario.

use std::fmt::Write as _;
use std::io::Write;

use lbcs::simulation::{Run, Settings};
use serde_json::json;

use super::arm::Contact;
use super::charts::plotted;
use super::svg::xml;
use crate::output;
use crate::source::Loaded;

/// The most animation frames: samples are thinned evenly (the last one is kept) to stay below it,
/// which keeps a long run's page small.
const FRAMES: usize = 2000;

/// The most numbers the frames hold together (`n + 4` per frame): an arm of many links gets
/// fewer frames, so that the page (and the JSON built for it) stays within a few tens of MB.
const FRAME_NUMBERS: usize = 1 << 20;

/// How many frames of an arm of `n` links the page holds at most.
pub fn frames_max(n: usize) -> usize {
    (FRAME_NUMBERS / (n + 4)).clamp(2, FRAMES)
}

const SCRIPT: &str = include_str!("report.js");
const STYLE: &str = include_str!("report.css");

/// A figure's `<svg>` element, without the XML head, for inlining.
fn inline(svg: &str) -> &str {
    svg.find("<svg").map_or(svg, |start| &svg[start..])
}

/// The animation's data: per frame t, θ, r, L and L̇; the base link length; the contacts as
/// `[from, to, obstacle]`.
fn frames_json(loaded: &Loaded, run: &Run, contacts: &[Contact]) -> String {
    let samples = &run.trajectory;
    let stride = samples
        .len()
        .div_ceil(frames_max(loaded.scenario.links()))
        .max(1);
    let mut picked: Vec<_> = samples.iter().step_by(stride).collect();
    if let Some(last) = samples.last()
        && picked.last().is_none_or(|s| !std::ptr::eq(*s, last))
    {
        picked.push(last);
    }
    let column = |f: fn(&lbcs::simulation::Sample) -> f64| -> Vec<serde_json::Value> {
        picked.iter().map(|s| finite(f(s))).collect()
    };
    let value = json!({
        "base": loaded.scenario.arm.base,
        "t": column(|s| s.t),
        "theta": column(|s| s.theta),
        "r": picked.iter().map(|s| s.r.iter().map(|&r| finite(r)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "L": column(|s| plotted(s.value)),
        "Ldot": column(|s| plotted(s.l_dot)),
        "contacts": contacts.iter().map(|c| json!([finite(c.from), finite(c.to), c.obstacle])).collect::<Vec<_>>(),
    });
    // `</` cannot close the script element once escaped.
    value.to_string().replace("</", "<\\/")
}

fn finite(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

/// What `report.html` shows beside the run's own data, made before the page is written.
pub struct Page<'a> {
    /// The outcome line, shown as given.
    pub outcome: &'a str,
    /// The warnings, shown as given.
    pub warnings: &'a [String],
    /// `arm.svg`, `lyapunov.svg` and `joints.svg` as made for their own files (the arm's with
    /// the contacts), inlined rather than drawn again, so that the page is never whole in memory.
    pub figures: &'a [String; 3],
    /// The settings the run ran with: the scenario file's `[simulation]` table on the page.
    pub settings: &'a Settings,
}

/// `report.html` for `run`, written to `out` piece by piece: `page`'s parts, the frames of the
/// run and the scenario file that reproduces it, `[simulation]` included.
pub fn write_report(
    out: &mut dyn Write,
    loaded: &Loaded,
    run: &Run,
    contacts: &[Contact],
    page: &Page<'_>,
) -> std::io::Result<()> {
    let scenario = lbcs::file::ScenarioFile {
        simulation: (*page.settings).into(),
        ..loaded.file(&loaded.scenario)
    }
    .to_toml();
    write!(
        out,
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="generator" content="lbcs {version}">
<title>lbcs report: {name}</title>
<style>
{STYLE}</style>
</head>
<body data-status="loading">
<h1>{name}</h1>
<p class="outcome" id="outcome">Outcome: {outcome}</p>
"#,
        version = env!("CARGO_PKG_VERSION"),
        name = xml(&loaded.name),
        outcome = xml(page.outcome),
    )?;
    out.write_all(warnings_section(page.warnings).as_bytes())?;
    let [arm, lyapunov, joints] = page.figures.each_ref().map(|svg| inline(svg));
    write!(
        out,
        r#"<div class="controls"><button id="play" type="button">Play</button><input id="scrubber" type="range" min="0" max="0" step="1" value="0" aria-label="time"><span id="readout"></span></div>
<section class="player">
<div id="arm-view">
{arm}</div>
<div id="charts">
{lyapunov}{joints}</div>
</section>
<h2>Scenario</h2>
<pre id="scenario">{scenario}</pre>
<p id="status">the script did not run</p>
<script type="application/json" id="trajectory">{data}</script>
<script>
{SCRIPT}</script>
</body>
</html>
"#,
        scenario = xml(&scenario),
        data = frames_json(loaded, run, contacts),
    )
}

/// The fields of a `[simulation]` table, every one written ([`lbcs::file::SimulationFile`] from
/// the settings), with room to spare.
const SIMULATION_NUMBERS: f64 = 24.0;

/// An upper bound of the bytes [`write_report`] holds beside the figures for `loaded` and at most
/// `samples` samples: the scenario file as TOML (and escaped), `[simulation]` included, the
/// frames as JSON (at most [`frames_max`] and the last sample, of `n + 4` numbers each), the
/// contacts, the warnings.
pub fn page_bytes_max(loaded: &Loaded, samples: f64) -> f64 {
    let scenario = &loaded.scenario;
    let frames = samples.min((frames_max(scenario.links()) + 1) as f64);
    let contacts = output::collisions_max(scenario) as f64;
    let numbers = output::scenario_numbers(scenario)
        + SIMULATION_NUMBERS
        + frames * (scenario.links() + 4) as f64
        + 3.0 * contacts;
    numbers * output::BYTES_PER_NUMBER + output::text_bytes_max(loaded)
}

fn warnings_section(warnings: &[String]) -> String {
    if warnings.is_empty() {
        return "<p class=\"warnings\" id=\"warnings\">Warnings: none.</p>\n".to_string();
    }
    let mut section = "<h2>Warnings</h2>\n<ul class=\"warnings\" id=\"warnings\">\n".to_string();
    for warning in warnings {
        let _ = writeln!(section, "<li>{}</li>", xml(warning));
    }
    section.push_str("</ul>\n");
    section
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbcs::simulation::{Recording, simulate};

    /// The page, with its figures drawn as `simulate` draws them.
    fn report_html(
        loaded: &Loaded,
        run: &Run,
        contacts: &[Contact],
        outcome: &str,
        warnings: &[String],
    ) -> String {
        let figures = [
            super::super::arm_svg(loaded, run, contacts),
            super::super::lyapunov_svg(run),
            super::super::joints_svg(&loaded.scenario, run),
        ];
        let parts = Page {
            outcome,
            warnings,
            figures: &figures,
            settings: &Settings::default(),
        };
        let mut page = Vec::new();
        write_report(&mut page, loaded, run, contacts, &parts).unwrap();
        String::from_utf8(page).unwrap()
    }

    fn trajectory(page: &str) -> serde_json::Value {
        let start = page.find(r#"id="trajectory">"#).unwrap() + r#"id="trajectory">"#.len();
        let end = start + page[start..].find("</script>").unwrap();
        serde_json::from_str(&page[start..end].replace("<\\/", "</")).unwrap()
    }

    #[test]
    fn the_page_holds_the_given_outcome_warnings_and_contacts() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small.toml");
        let loaded = crate::source::load(Some(&path), None, false).unwrap();
        let settings = Settings {
            recording: Recording::EveryStep,
            ..Settings::default()
        };
        let run = simulate(&loaded.scenario, &settings).unwrap();
        let contacts = [Contact {
            from: 1.0,
            to: 2.0,
            obstacle: 0,
        }];
        let warnings = ["obstacles[0] is <close>".to_string(), "second".to_string()];
        let page = report_html(&loaded, &run, &contacts, "collided & stopped", &warnings);
        assert!(page.contains("Outcome: collided &amp; stopped"));
        assert!(page.contains("<li>obstacles[0] is &lt;close&gt;</li>"));
        assert!(page.contains("<li>second</li>"));
        assert!(page.contains("snapshot colliding"));
        let data = trajectory(&page);
        let frames = data["t"].as_array().unwrap();
        assert!(frames.len() <= FRAMES + 1 && frames.len() > 2);
        // The last frame is the last sample, and every frame has n link lengths.
        assert_eq!(
            frames.last().unwrap().as_f64(),
            run.trajectory.last().map(|s| s.t)
        );
        assert!(
            data["r"]
                .as_array()
                .unwrap()
                .iter()
                .all(|r| r.as_array().unwrap().len() == 2)
        );
        assert_eq!(data["contacts"][0][2], 0);
        let none = report_html(&loaded, &run, &[], "arrived", &[]);
        assert!(none.contains("Warnings: none."));
    }

    #[test]
    fn long_runs_are_thinned_to_the_frame_limit() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small.toml");
        let loaded = crate::source::load(Some(&path), None, false).unwrap();
        let settings = Settings {
            recording: Recording::Every(0.01),
            ..Settings::default()
        };
        let run = simulate(&loaded.scenario, &settings).unwrap();
        assert!(run.trajectory.len() > FRAMES);
        let data = trajectory(&frames_json_page(&loaded, &run));
        let frames = data["t"].as_array().unwrap();
        assert!(frames.len() <= FRAMES + 1, "{} frames", frames.len());
        assert_eq!(
            frames.last().unwrap().as_f64(),
            run.trajectory.last().map(|s| s.t)
        );
    }

    fn frames_json_page(loaded: &Loaded, run: &Run) -> String {
        format!(
            r#"<script id="trajectory">{}</script>"#,
            frames_json(loaded, run, &[])
        )
    }
}
