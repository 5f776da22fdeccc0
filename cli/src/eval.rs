//! `lbcs eval`: the controller at one state, as JSON; or one state per line with `--stdin`.

use std::io::{BufRead, Write};
use std::process::ExitCode;

use lbcs::{DynController, Pose, Scenario};
use serde::{Deserialize, Serialize};

use crate::error::{CliError, Result};
use crate::source::Loaded;

/// One state on standard input.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateLine {
    theta: f64,
    r: Vec<f64>,
}

/// Everything the controller computes at a state.
#[derive(Debug, Serialize)]
struct Evaluation {
    theta: f64,
    r: Vec<f64>,
    #[serde(rename = "L")]
    value: f64,
    #[serde(rename = "dL_dtheta")]
    d_theta: f64,
    #[serde(rename = "dL_dr")]
    d_r: Vec<f64>,
    omega: f64,
    v: Vec<f64>,
    l_dot: f64,
    x: f64,
    y: f64,
    distance_to_target: f64,
    obstacles: Vec<ObstacleEvaluation>,
}

/// One obstacle's clearance and closest-point regime.
#[derive(Debug, Serialize)]
struct ObstacleEvaluation {
    #[serde(rename = "W")]
    clearance: f64,
    /// `Ω_i`, the unclamped closest-point parameter.
    #[serde(rename = "Omega")]
    omega: f64,
    /// `λ_i = clamp(Ω_i, 0, 1)`.
    lambda: f64,
    /// `"interior"`, `"clamp0"` (closest point is the end effector) or `"clamp1"` (the joint at
    /// the segment's base).
    regime: &'static str,
}

/// Runs `lbcs eval`.
pub fn run(
    loaded: &Loaded,
    theta: Option<f64>,
    r: Option<Vec<f64>>,
    stdin: bool,
) -> Result<ExitCode> {
    let report = loaded.validate()?;
    loaded.warn(&report);
    let controller = DynController::new(&loaded.scenario)
        .map_err(|e| CliError::input(format!("{}: {e}", loaded.name)))?;
    if stdin {
        return batch(&loaded.scenario, &controller);
    }
    let theta = theta.unwrap_or(loaded.scenario.initial.theta);
    let r = r.unwrap_or_else(|| loaded.scenario.initial.r.clone());
    let evaluation = evaluate(&loaded.scenario, &controller, theta, r)?;
    let text = serde_json::to_string_pretty(&evaluation)
        .map_err(|e| CliError::internal(format!("cannot write JSON: {e}")))?;
    println!("{text}");
    Ok(ExitCode::SUCCESS)
}

/// One JSON result per input line. A bad line stops the batch with an error naming the line, so
/// that output lines always match input lines one to one.
fn batch(scenario: &Scenario, controller: &DynController) -> Result<ExitCode> {
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for (index, line) in stdin.lock().lines().enumerate() {
        let line_number = index + 1;
        let line = line.map_err(|e| CliError::input(format!("cannot read stdin: {e}")))?;
        if line.trim().is_empty() {
            continue;
        }
        let state: StateLine = serde_json::from_str(&line).map_err(|e| {
            CliError::input(format!(
                "stdin line {line_number}: not a state {{\"theta\": .., \"r\": [..]}}: {e}"
            ))
        })?;
        let evaluation = evaluate(scenario, controller, state.theta, state.r)
            .map_err(|e| CliError::input(format!("stdin line {line_number}: {e}")))?;
        let text = serde_json::to_string(&evaluation)
            .map_err(|e| CliError::internal(format!("cannot write JSON: {e}")))?;
        writeln!(out, "{text}").map_err(|e| CliError::internal(format!("cannot write: {e}")))?;
        // Flush per line so that a pipeline can interleave requests and answers.
        out.flush()
            .map_err(|e| CliError::internal(format!("cannot write: {e}")))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn evaluate(
    scenario: &Scenario,
    controller: &DynController,
    theta: f64,
    r: Vec<f64>,
) -> Result<Evaluation> {
    let control = controller.control(theta, &r).map_err(|e| {
        CliError::input(format!(
            "the state θ = {theta}, r = {r:?} is outside the domain: {e}"
        ))
    })?;
    let pose = Pose::new(theta, scenario.arm.base, &r);
    let (x, y) = pose.end_effector();
    let obstacles = scenario
        .obstacles
        .iter()
        .map(|obstacle| {
            let omega = lbcs::model::closest_point_parameter(&pose, obstacle, scenario.coverage);
            ObstacleEvaluation {
                clearance: lbcs::model::obstacle_clearance(&pose, obstacle, scenario.coverage),
                omega,
                lambda: omega.clamp(0.0, 1.0),
                regime: regime(omega),
            }
        })
        .collect();
    Ok(Evaluation {
        theta,
        value: control.scalars.value,
        d_theta: control.scalars.d_theta,
        d_r: control.d_r.clone(),
        omega: control.scalars.omega,
        v: control.v.clone(),
        l_dot: control.scalars.l_dot,
        x,
        y,
        distance_to_target: (x - scenario.target.a).hypot(y - scenario.target.b),
        obstacles,
        r,
    })
}

/// The closest-point regime of `Ω`.
fn regime(omega: f64) -> &'static str {
    if omega <= 0.0 {
        "clamp0"
    } else if omega >= 1.0 {
        "clamp1"
    } else {
        "interior"
    }
}
