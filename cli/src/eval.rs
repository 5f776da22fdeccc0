//! `lbcs eval`: the controller at one state, as JSON; or one state per line with `--stdin`.

use std::io::BufRead;
use std::process::ExitCode;

use lbcs::geometry::{Regime, arm_clearance, distance_to_target};
use lbcs::{DomainError, DynControl, DynController, Pose, Scenario};
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::error::{CliError, Result};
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
}

/// Everything the controller computes at a state.
#[derive(Debug, Serialize)]
struct Evaluation<'a> {
    theta: f64,
    r: &'a [f64],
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
    stdin: bool,
) -> Result<ExitCode> {
    let controller = loaded
        .scenario
        .controller()
        .map_err(|e| CliError::input(format!("{}: {e}", loaded.name)))?;
    loaded.warn(&loaded.scenario.check());
    if stdin {
        return batch(&loaded.scenario, &controller);
    }
    let theta = theta.unwrap_or(loaded.scenario.initial.theta);
    let r = r.unwrap_or_else(|| loaded.scenario.initial.r.clone());
    let mut out = controller.output();
    let evaluation = evaluate(&loaded.scenario, &controller, &mut out, theta, &r)
        .map_err(|e| CliError::state(theta, &r, &e))?;
    let text = serde_json::to_string_pretty(&evaluation)
        .map_err(|e| CliError::internal(format!("cannot write JSON: {e}")))?;
    outln!("{text}");
    Ok(ExitCode::SUCCESS)
}

/// One JSON line per input line, in order: the evaluation, or `{"error": {...}}` for a line that
/// is not a state or a state outside the domain. Exit 1 if any line failed. Reads one bounded line
/// at a time, so memory stays constant however long the input.
fn batch(scenario: &Scenario, controller: &DynController) -> Result<ExitCode> {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let mut control = controller.output();
    let (mut line, mut line_number, mut failed) = (String::new(), 0usize, false);
    loop {
        line.clear();
        let read = std::io::Read::take(&mut input, MAX_LINE)
            .read_line(&mut line)
            .map_err(|e| CliError::input(format!("cannot read stdin: {e}")))?;
        if read == 0 {
            break;
        }
        line_number += 1;
        if !line.ends_with('\n') && read as u64 == MAX_LINE {
            return Err(CliError::input(format!(
                "stdin line {line_number}: longer than {MAX_LINE} bytes"
            )));
        }
        if line.trim().is_empty() {
            continue;
        }
        let (answer, ok) = answer(scenario, controller, &mut control, &line);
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

/// The JSON answer to one input line.
fn answer(
    scenario: &Scenario,
    controller: &DynController,
    control: &mut DynControl,
    line: &str,
) -> (String, bool) {
    let state: StateLine = match serde_json::from_str(line) {
        Ok(state) => state,
        Err(e) => {
            let message = format!("not a state {{\"theta\": .., \"r\": [..]}}: {e}");
            let error = json!({"error": {"kind": "parse", "message": message}});
            return (error.to_string(), false);
        }
    };
    match evaluate(scenario, controller, control, state.theta, &state.r) {
        Ok(evaluation) => match serde_json::to_string(&evaluation) {
            Ok(text) => (text, true),
            Err(e) => (
                json!({"error": {"kind": "internal", "message": e.to_string()}}).to_string(),
                false,
            ),
        },
        Err(error) => (
            json!({"error": domain_error_json(&error)}).to_string(),
            false,
        ),
    }
}

/// A domain error as JSON: its kind, the barrier's index and quantity, and the message.
fn domain_error_json(error: &DomainError) -> serde_json::Value {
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
        _ => json!({"kind": "not_finite"}),
    };
    if let Some(object) = value.as_object_mut() {
        object.insert("message".into(), json!(error.to_string()));
    }
    value
}

fn evaluate<'a>(
    scenario: &Scenario,
    controller: &DynController,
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
