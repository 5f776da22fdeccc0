//! The data files `trajectory.csv` and `summary.json` (the folder they go into is
//! [`crate::output_dir`]'s).

use std::time::Duration;

use lbcs::Scenario;
use serde_json::json;

use crate::error::{CliError, Result};
use crate::source::Loaded;
use lbcs::simulation::{Outcome, Run, Settings, StallReason};

/// One row per recorded sample: `t, theta, r_1..r_n, x, y, L, L_dot, clearance_0..q-1, step, leg`
/// (`clearance_i`: the signed distance from the physical arm to the edge of `obstacles[i]`, as
/// the figures' `Oi`, negative inside; `r_k` keeps the paper's subscripts;
/// `L` and `L_dot` empty where the state is outside the model's domain, [`lbcs::simulation::Sample`]).
pub fn write_trajectory_csv(
    out: &mut dyn std::io::Write,
    scenario: &Scenario,
    run: &Run,
) -> std::io::Result<()> {
    let n = scenario.links();
    let m = scenario.obstacles.len();
    write!(out, "t,theta")?;
    for k in 1..=n {
        write!(out, ",r_{k}")?;
    }
    write!(out, ",x,y,L,L_dot")?;
    for i in 0..m {
        write!(out, ",clearance_{i}")?;
    }
    writeln!(out, ",step,leg")?;
    let number = |x: f64| CsvNumber(x);
    for s in &run.trajectory {
        write!(out, "{},{}", number(s.t), number(s.theta))?;
        for &r in &s.r {
            write!(out, ",{}", number(r))?;
        }
        write!(
            out,
            ",{},{},{},{}",
            number(s.x),
            number(s.y),
            OptionalCsvNumber(s.value),
            OptionalCsvNumber(s.l_dot)
        )?;
        for &w in &s.clearance {
            write!(out, ",{}", number(w))?;
        }
        writeln!(out, ",{},{}", number(s.step), s.leg)?;
    }
    Ok(())
}

/// A number as the CSV files write it: the shortest digits that read back exactly, with an
/// exponent when very small or large (an arm 1e-9 long writes `6.283385547201449e-22`, not 43
/// characters of zeros; 1e308 is `1e308`, not 309 digits), else positional (`2.1`, `3`).
pub struct CsvNumber(pub f64);

impl std::fmt::Display for CsvNumber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if x != 0.0 && x.is_finite() && !(1e-5..1e16).contains(&x.abs()) {
            write!(f, "{x:e}")
        } else {
            write!(f, "{x}")
        }
    }
}

/// A [`CsvNumber`], or an empty field for `None`.
struct OptionalCsvNumber(Option<f64>);

impl std::fmt::Display for OptionalCsvNumber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.map_or(Ok(()), |x| CsvNumber(x).fmt(f))
    }
}

/// Replaces non-finite numbers, which JSON cannot hold, by `null`.
fn number(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

/// The outcome as JSON: its kind, its time and its own fields.
fn outcome_json(outcome: &Outcome) -> serde_json::Value {
    let mut value = json!({"kind": outcome.name(), "time": number(outcome.time())});
    let extra = match outcome {
        Outcome::Stalled {
            state,
            value,
            gradient_norm,
            reason,
            ..
        } => json!({
            "theta": number(state.theta),
            "r": state.r.iter().map(|&x| number(x)).collect::<Vec<_>>(),
            "value": number(*value), "gradient_norm": number(*gradient_norm),
            "reason": reason.name(),
            "saddle": match reason {
                StallReason::BesideSaddle { unstable_directions, escape_time } => json!({
                    "unstable_directions": unstable_directions, "escape_time": number(*escape_time),
                }),
                _ => serde_json::Value::Null,
            },
        }),
        Outcome::LocalMinimum {
            point,
            value,
            eigenvalues,
            time_constant,
            ..
        } => json!({
            "theta": number(point.theta),
            "r": point.r.iter().map(|&x| number(x)).collect::<Vec<_>>(),
            "value": number(*value),
            "eigenvalues": eigenvalues.iter().map(|&x| number(x)).collect::<Vec<_>>(),
            "time_constant": number(*time_constant),
        }),
        Outcome::StepLimit { steps, .. } => json!({"steps": steps}),
        Outcome::StepSizeUnderflow { step, .. } => json!({"step": number(*step)}),
        Outcome::ValueRose {
            since,
            from,
            to,
            rises,
            ..
        } => json!({
            "since": number(*since), "from": number(*from), "to": number(*to), "rises": rises,
        }),
        Outcome::LeftDomain { error, .. } => json!({"error": error.to_string()}),
        _ => json!({}),
    };
    if let (Some(value), serde_json::Value::Object(extra)) = (value.as_object_mut(), extra) {
        value.extend(extra);
    }
    value
        .as_object_mut()
        .map(|v| v.insert("message".into(), json!(outcome.to_string())));
    value
}

/// The physical audit: closest approach per obstacle and every collision interval.
fn audit_json(run: &Run) -> serde_json::Value {
    let s = &run.summary;
    json!({
        "min_clearance": s.min_clearance.iter().map(|c| json!({
            "clearance": number(c.clearance), "time": number(c.time), "part": c.part.to_string(),
        })).collect::<Vec<_>>(),
        "collisions": s.collisions.iter().map(|c| json!({
            "obstacle": c.obstacle, "part": c.part.to_string(), "start": number(c.start),
            "end": number(c.end), "ongoing": c.ongoing, "depth": number(c.depth),
            "deepest_at": number(c.deepest_at), "proven": c.proven,
        })).collect::<Vec<_>>(),
        "collisions_dropped": s.collisions_dropped,
    })
}

/// The settings as JSON: a `[simulation]` table with every field set, as the library writes it
/// (a number JSON cannot hold as its TOML spelling, `"inf"`), so that it reads back as one.
fn settings_json(settings: &Settings) -> serde_json::Value {
    serde_json::to_value(settings).unwrap_or_default()
}

/// An upper bound of the bytes a number takes in a JSON or TOML document while it is built and
/// printed: its value in the document's tree and its text (measured per number of a scenario: 75
/// bytes for summary.json, 40 for TOML, and up to 26 of text), with a copy of the text.
pub const BYTES_PER_NUMBER: f64 = 128.0;

/// An upper bound of the bytes of one line of text in a document, escaped: a warning, a
/// collision's part, an escape attempt's headline.
const LINE_BYTES: f64 = 1024.0;

/// The numbers a scenario writes as a file: per link `r_max` and `r`, a per-link gain's one
/// number or one per link (as [`PerLink::compact`](lbcs::file::PerLink::compact) writes it), per
/// obstacle four, per waypoint three, and a few more.
pub fn scenario_numbers(scenario: &Scenario) -> f64 {
    let gains = &scenario.gains;
    let written = |values: &[f64]| match values.split_first() {
        Some((first, rest)) if rest.iter().all(|v| v.to_bits() == first.to_bits()) => 1,
        _ => values.len(),
    };
    let per_link = [&gains.gamma, &gains.upsilon, &gains.phi].map(|g| written(g));
    let (q, w) = (scenario.obstacles.len(), scenario.waypoints.len());
    let lists =
        scenario.arm.r_max.len() + scenario.initial.r.len() + per_link.iter().sum::<usize>();
    (lists + 4 * q + 3 * w + 16) as f64
}

/// The most collisions a run of `scenario` records: none without obstacles, else at most
/// [`MAX_COLLISIONS`](lbcs::simulation::MAX_COLLISIONS). The outputs' memory bounds count them.
pub fn collisions_max(scenario: &Scenario) -> usize {
    if scenario.obstacles.is_empty() {
        0
    } else {
        lbcs::simulation::MAX_COLLISIONS
    }
}

/// An upper bound of the bytes of the texts a document of the run holds: the name and the
/// description, escaped (six bytes for one at most) and a few times over, the warnings (at most
/// six, four per obstacle and three per waypoint) and the collisions (at most
/// [`MAX_COLLISIONS`](lbcs::simulation::MAX_COLLISIONS)).
pub fn text_bytes_max(loaded: &Loaded) -> f64 {
    let (q, w) = (
        loaded.scenario.obstacles.len(),
        loaded.scenario.waypoints.len(),
    );
    let collisions = collisions_max(&loaded.scenario);
    let lines = 6 + 4 * q + 3 * w + collisions;
    let texts = loaded.name.len() + loaded.description.as_ref().map_or(0, String::len);
    32.0 * texts as f64 + lines as f64 * LINE_BYTES
}

/// An upper bound of the bytes [`summary_json`] holds for `loaded` after `attempts` escape
/// attempts: the scenario, the final state, the outcome's state and eigenvalues (`n + 1` each),
/// per obstacle its closest approach, per collision eight numbers, a few more per attempt, and the
/// texts.
pub fn summary_bytes_max(loaded: &Loaded, attempts: usize) -> f64 {
    let scenario = &loaded.scenario;
    let (n, q) = (scenario.links(), scenario.obstacles.len());
    let collisions = collisions_max(scenario);
    let numbers = scenario_numbers(scenario) + (3 * (n + 1) + 2 * q + 8 * collisions + 64) as f64;
    let attempts = attempts as f64 * (8.0 * BYTES_PER_NUMBER + LINE_BYTES);
    numbers * BYTES_PER_NUMBER + attempts + text_bytes_max(loaded)
}

/// The run's verdict, outcome, physical audit, warnings, statistics and summary, with the scenario
/// and settings that produced it.
pub fn summary_json(
    loaded: &Loaded,
    settings: &Settings,
    run: &Run,
    escaped: Option<&lbcs::simulation::Escape>,
    elapsed: Duration,
) -> Result<String> {
    let attempts = escaped.map_or(&[][..], |e| &e.attempts);
    let s = &run.summary;
    let scenario_file = loaded.file(&loaded.scenario);
    let value = json!({
        "generator": format!("lbcs {}", env!("CARGO_PKG_VERSION")),
        // Times on the clock of the whole escape; the headline's on the attempt's own, and says so.
        "escape_attempts": attempts.iter().map(|a| json!({
            "waypoint": a.waypoint.map(|w| json!({"a": number(w.a), "b": number(w.b), "radius": number(w.radius)})),
            "start_time": number(a.start_time),
            "end_time": number(a.start_time + a.run.summary.final_time),
            "arrival_time": a.run.summary.arrival_time.map(|t| number(a.start_time + t)),
            "verdict": a.run.class().name(),
            "headline": format!("{} (on the attempt's own clock)", a.run.headline()),
        })).collect::<Vec<_>>(),
        // Why the escape made no further attempt (null without one).
        "escape_end": escaped.map(|e| json!({"name": e.end.name(), "message": e.end.to_string()})),
        "scenario_name": loaded.name,
        "builtin": loaded.builtin,
        "geometry": if loaded.builtin { "reconstructed" } else { "user" },
        "verdict": run.class().name(),
        "headline": run.headline(),
        "outcome": outcome_json(&run.outcome),
        "warnings": run.warnings.iter().map(|w| json!({
            "field": w.field(), "message": w.to_string(),
        })).collect::<Vec<_>>(),
        "audit": audit_json(run),
        "arrival_time": s.arrival_time.map(number),
        "waypoint_times": s.waypoint_times.iter().map(|&t| number(t)).collect::<Vec<_>>(),
        "final_state": {"theta": number(s.final_state.theta), "r": s.final_state.r.iter().map(|&x| number(x)).collect::<Vec<_>>()},
        "final_value": number(s.final_value),
        "final_distance": number(s.final_distance),
        "final_time": number(s.final_time),
        "min_retraction": number(s.min_retraction),
        "min_extension": number(s.min_extension),
        // Where the path between accepted steps first took a link beyond its travel (null if
        // it never did).
        "beyond_travel": s.beyond_travel.map(|b| json!({
            "link": b.link, "time": number(b.time), "r": number(b.r), "r_max": number(b.r_max),
        })),
        "stats": {
            "gradient_evaluations": run.stats.gradient_evaluations,
            "accepted_steps": run.stats.accepted_steps,
            "rejected_steps": run.stats.rejected_steps,
            "value_rises": run.stats.value_rises,
            "sample_evaluations": run.stats.sample_evaluations,
            "audit_samples": run.stats.audit_samples,
        },
        "samples": run.trajectory.len(),
        "wall_time_s": elapsed.as_secs_f64(),
        "settings": settings_json(settings),
        "scenario": scenario_file,
    });
    serde_json::to_string_pretty(&value)
        .map(|mut text| {
            text.push('\n');
            text
        })
        .map_err(|e| CliError::internal(format!("cannot write JSON: {e}")))
}
