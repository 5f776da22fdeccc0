//! `lbcs eval`: the controller at one state, as JSON; or one state per line with `--stdin`.

use std::io::{BufRead, Read};
use std::process::ExitCode;

use lbcs::geometry::{Regime, arm_clearance, distance_to_target};
use lbcs::{DomainError, DynControl, DynController, Pose, Scenario};
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::error::{CliError, Result};
use crate::leg::{self, Leg};
use crate::source::Loaded;
use crate::stdout::{self, outln};

/// The longest input line `--stdin` accepts, so that no input can exhaust memory.
const MAX_LINE: u64 = 1 << 20;

/// One state on standard input.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateLine {
    theta: f64,
    r: Vec<f64>,
    /// The leg of the route to evaluate in (default: `--leg`, else the leg a run from the state
    /// drives on).
    #[serde(default)]
    leg: Option<usize>,
}

/// Everything the controller computes at a state.
#[derive(Debug, Serialize)]
struct Evaluation<'a> {
    theta: f64,
    r: &'a [f64],
    /// With waypoints, the leg of the route whose `L` and controller these are.
    #[serde(skip_serializing_if = "Option::is_none")]
    leg: Option<Leg>,
    #[serde(rename = "L")]
    value: f64,
    #[serde(rename = "dL_dtheta")]
    d_theta: f64,
    #[serde(rename = "dL_dr")]
    d_r: &'a [f64],
    omega: f64,
    v: &'a [f64],
    l_dot: f64,
    x: f64,
    y: f64,
    distance_to_target: f64,
    obstacles: Vec<ObstacleEvaluation>,
}

/// One obstacle's barrier quantity, physical clearance and closest-point regime.
#[derive(Debug, Serialize)]
struct ObstacleEvaluation {
    /// `W_i`, the barrier's half squared clearance of the covered segment.
    #[serde(rename = "W")]
    w: f64,
    /// The physical arm's signed distance to the obstacle's edge (all parts, any coverage).
    clearance: f64,
    /// `Ω_i`, the unclamped closest-point parameter.
    #[serde(rename = "Omega")]
    omega: f64,
    /// `λ_i = clamp(Ω_i, 0, 1)`.
    lambda: f64,
    /// `"interior"`, `"clamp0"` (the end effector) or `"clamp1"` (the start of the segment).
    regime: &'static str,
}

/// Runs `lbcs eval`: the scenario's model must be defined (its numbers); its feasibility
/// problems are warnings, and any state inside the domain is evaluated.
pub fn run(
    loaded: &Loaded,
    theta: Option<f64>,
    r: Option<Vec<f64>>,
    leg: Option<usize>,
    stdin: bool,
) -> Result<ExitCode> {
    let scenario = &loaded.scenario;
    let undefined =
        |e: lbcs::ScenarioError| CliError::input(format!("{}: {e}", loaded.shown_name()));
    let controller = scenario.controller().map_err(undefined)?;
    loaded.warn(&scenario.check().warnings);
    let leg = leg::checked(scenario, leg).map_err(|e| CliError::input(format!("--{e}")))?;
    let mut legs = Legs::new(scenario, leg, controller);
    if stdin {
        return batch(&mut legs);
    }
    let theta = theta.unwrap_or(scenario.initial.theta);
    let r = r.unwrap_or_else(|| scenario.initial.r.clone());
    let (controller, leg) = legs.at(None, theta, &r).map_err(undefined)?;
    let mut out = controller.output();
    let evaluation = evaluate(scenario, controller, leg, &mut out, theta, &r)
        .map_err(|e| CliError::state(theta, &r, &e))?;
    let text = serde_json::to_string_pretty(&evaluation)
        .map_err(|e| CliError::internal(format!("cannot write JSON: {e}")))?;
    outln!("{text}");
    Ok(ExitCode::SUCCESS)
}

/// One JSON line per input line, in order: the evaluation, or `{"error": {...}}` for a line that
/// is not a state (blank, not a JSON object, not UTF-8, longer than [`MAX_LINE`]) or a state
/// outside the domain, so that output line `i` always answers input line `i`. Exit 1 if any line
/// failed. Reads bytes, one bounded line at a time, so memory stays constant however long the
/// input and a bad line ends only itself.
fn batch(legs: &mut Legs) -> Result<ExitCode> {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let mut control = legs.controller.output();
    let (mut bytes, mut line_number, mut failed) = (Vec::new(), 0usize, false);
    while let Some(line) = next_line(&mut input, &mut bytes)? {
        line_number += 1;
        let (answer, ok) = match line {
            Line::Text(text) => answer(legs, &mut control, line_number, text),
            Line::TooLong => not_a_state(
                line_number,
                "too_long",
                format!("longer than {MAX_LINE} bytes (skipped)"),
            ),
            Line::NotUtf8(e) => {
                not_a_state(line_number, "encoding", format!("not valid UTF-8: {e}"))
            }
        };
        failed |= !ok;
        // Standard output is line-buffered, so a pipeline can interleave requests and answers.
        outln!("{answer}");
        if stdout::stopped() {
            break; // the reader has gone, or the answers cannot be written ([`stdout::finish`])
        }
    }
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// One input line, without its `\n`.
enum Line<'a> {
    /// The line, as text.
    Text(&'a str),
    /// Longer than [`MAX_LINE`] bytes: the rest of it has been read past, not kept.
    TooLong,
    /// Its bytes are not UTF-8.
    NotUtf8(std::str::Utf8Error),
}

/// Reads the next line into `bytes`: at most [`MAX_LINE`] bytes of it and its newline (a last
/// line may lack one). `None` at the end of the input; an error only when reading fails.
fn next_line<'a>(input: &mut impl BufRead, bytes: &'a mut Vec<u8>) -> Result<Option<Line<'a>>> {
    bytes.clear();
    // The limit, and a `\r\n` after it: the line's own bytes are what it bounds.
    let read = input
        .by_ref()
        .take(MAX_LINE + 2)
        .read_until(b'\n', bytes)
        .map_err(read_error)?;
    if read == 0 {
        return Ok(None);
    }
    let ended = bytes.last() == Some(&b'\n');
    if ended {
        bytes.pop();
    }
    let carriage_return = ended && bytes.last() == Some(&b'\r');
    if (bytes.len() - usize::from(carriage_return)) as u64 > MAX_LINE {
        if !ended {
            skip_line(input)?;
        }
        return Ok(Some(Line::TooLong));
    }
    Ok(Some(match std::str::from_utf8(bytes) {
        Ok(text) => Line::Text(text),
        Err(e) => Line::NotUtf8(e),
    }))
}

/// Reads past the rest of the current line and its newline, one buffer at a time.
fn skip_line(input: &mut impl BufRead) -> Result<()> {
    loop {
        let buffer = input.fill_buf().map_err(read_error)?;
        if buffer.is_empty() {
            return Ok(());
        }
        let (used, done) = match buffer.iter().position(|&b| b == b'\n') {
            Some(newline) => (newline + 1, true),
            None => (buffer.len(), false),
        };
        input.consume(used);
        if done {
            return Ok(());
        }
    }
}

fn read_error(e: std::io::Error) -> CliError {
    CliError::input(format!("cannot read stdin: {e}"))
}

/// `{"error": {"kind": kind, "message": "stdin line N: reason"}}`, failed.
fn not_a_state(line_number: usize, kind: &str, reason: String) -> (String, bool) {
    let error = json!({"error": {"kind": kind, "message": line_message(line_number, &reason)}});
    (error.to_string(), false)
}

/// The message of an error on input line `line_number`: every one starts `stdin line N: `, so
/// that an error read apart from the stream still says which line it answers.
fn line_message(line_number: usize, reason: &impl std::fmt::Display) -> String {
    format!("stdin line {line_number}: {reason}")
}

/// The JSON answer to one input line.
fn answer(
    legs: &mut Legs,
    control: &mut DynControl,
    line_number: usize,
    line: &str,
) -> (String, bool) {
    let state = match parse_state(line) {
        Ok(state) => state,
        Err(reason) => {
            let reason = format!("not a state {{\"theta\": .., \"r\": [..]}}: {reason}");
            return not_a_state(line_number, "parse", reason);
        }
    };
    let asked = match leg::checked(legs.scenario, state.leg) {
        Ok(asked) => asked,
        Err(reason) => return not_a_state(line_number, "leg", reason),
    };
    let scenario = legs.scenario;
    let (controller, leg) = match legs.at(asked, state.theta, &state.r) {
        Ok(found) => found,
        Err(e) => return not_a_state(line_number, "leg", e.to_string()),
    };
    match evaluate(scenario, controller, leg, control, state.theta, &state.r) {
        Ok(evaluation) => match serde_json::to_string(&evaluation) {
            Ok(text) => (text, true),
            Err(e) => not_a_state(line_number, "internal", format!("cannot write JSON: {e}")),
        },
        Err(error) => (
            json!({"error": domain_error_json(&error, line_number)}).to_string(),
            false,
        ),
    }
}

/// A line as a [`StateLine`]: a JSON object, and only that. (serde would also take the fields
/// as an array, `[0.9, [1, 1, 1]]`, which the documented form `{"theta": …, "r": […]}` is not.)
fn parse_state(line: &str) -> Result<StateLine, String> {
    let json = line.trim_start();
    if json.is_empty() {
        return Err("the line is blank".into());
    }
    if !json.starts_with('{') {
        return Err("not a JSON object".into());
    }
    let mut reader = serde_json::Deserializer::from_str(json);
    let state = serde_path_to_error::deserialize(&mut reader).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path == "." {
            inner.to_string()
        } else {
            format!("{path}: {inner}")
        }
    })?;
    reader.end().map_err(|e| e.to_string())?;
    Ok(state)
}

/// A domain error on input line `line_number` as JSON: its kind, the barrier's index and
/// quantity, and the message.
fn domain_error_json(error: &DomainError, line_number: usize) -> serde_json::Value {
    let mut value = match *error {
        DomainError::Retraction { link, r } => json!({"kind": "retraction", "index": link, "r": r}),
        DomainError::Extension { link, r, r_max } => {
            json!({"kind": "extension", "index": link, "r": r, "r_max": r_max})
        }
        DomainError::Obstacle { obstacle, w } => {
            json!({"kind": "obstacle", "index": obstacle, "W": w})
        }
        DomainError::Angle { theta } => json!({"kind": "angle", "theta": theta}),
        DomainError::LinkCount { got, expected } => {
            json!({"kind": "link_count", "got": got, "expected": expected})
        }
        DomainError::OutputLength { got, expected } => {
            json!({"kind": "output_length", "got": got, "expected": expected})
        }
        DomainError::HessianTooLarge { links, max } => {
            json!({"kind": "hessian_too_large", "links": links, "max": max})
        }
        DomainError::HessianNotFinite => json!({"kind": "hessian_not_finite"}),
        _ => json!({"kind": "not_finite"}),
    };
    if let Some(object) = value.as_object_mut() {
        object.insert("message".into(), json!(line_message(line_number, error)));
    }
    value
}

fn evaluate<'a>(
    scenario: &Scenario,
    controller: &DynController,
    leg: Option<Leg>,
    control: &'a mut DynControl,
    theta: f64,
    r: &'a [f64],
) -> Result<Evaluation<'a>, DomainError> {
    controller.control_into(theta, r, control)?;
    let pose = Pose::new(theta, scenario.arm.base, r);
    let (x, y) = pose.end_effector();
    let obstacles = scenario
        .obstacles
        .iter()
        .map(|obstacle| {
            let omega =
                lbcs::lbcs_model::closest_point_parameter(&pose, obstacle, scenario.coverage);
            ObstacleEvaluation {
                w: lbcs::lbcs_model::obstacle_clearance(&pose, obstacle, scenario.coverage),
                clearance: arm_clearance(&pose, obstacle, r).0,
                omega,
                lambda: omega.clamp(0.0, 1.0),
                regime: Regime::of(omega).name(),
            }
        })
        .collect();
    let control = &*control;
    Ok(Evaluation {
        theta,
        r,
        leg,
        value: control.scalars.value,
        d_theta: control.scalars.d_theta,
        d_r: &control.d_r,
        omega: control.scalars.omega,
        v: &control.v,
        l_dot: control.scalars.l_dot,
        x,
        y,
        distance_to_target: distance_to_target(scenario, theta, r),
        obstacles,
    })
}

/// The controller of one leg of the route at a time: each state is evaluated in its own leg, and
/// a stream of states on one leg builds its controller once.
struct Legs<'a> {
    scenario: &'a Scenario,
    /// `--leg`, checked against the route.
    requested: Option<usize>,
    /// The leg whose controller [`controller`](Self::controller) is.
    built: usize,
    controller: DynController,
}

impl<'a> Legs<'a> {
    /// From the controller of the scenario's target, the last leg.
    fn new(scenario: &'a Scenario, requested: Option<usize>, target: DynController) -> Self {
        let built = scenario.waypoints.len();
        Legs {
            scenario,
            requested,
            built,
            controller: target,
        }
    }

    /// The controller for `(θ, r)` and its leg's name: leg `asked` (checked), else `--leg`, else
    /// the leg a run starting there drives on.
    fn at(
        &mut self,
        asked: Option<usize>,
        theta: f64,
        r: &[f64],
    ) -> std::result::Result<(&DynController, Option<Leg>), lbcs::ScenarioError> {
        let scenario = self.scenario;
        let leg = (asked.or(self.requested)).unwrap_or_else(|| scenario.starting_leg(theta, r));
        if leg != self.built {
            self.controller = leg::controller(scenario, leg)?;
            self.built = leg;
        }
        Ok((&self.controller, Leg::of(scenario, leg)))
    }
}
