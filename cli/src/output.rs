//! The data files `trajectory.csv` and `summary.json` (the folder they go into is
//! [`crate::output_dir`]'s).

use std::fmt::Write as _;
use std::time::Duration;

use lbcs::Scenario;
use serde_json::json;

use crate::error::{CliError, Result};
use crate::source::Loaded;
use lbcs::simulation::{Integrator, Outcome, Recording, Run, Settings};

/// One row per recorded sample: `t, theta, r_1..r_n, x, y, L, L_dot, clearance_1..m, step`
/// (clearance: the signed distance from the covered arm to obstacle i's edge).
pub fn trajectory_csv(scenario: &Scenario, run: &Run) -> String {
    let n = scenario.links();
    let m = scenario.obstacles.len();
    let mut text = String::from("t,theta");
    for k in 1..=n {
        let _ = write!(text, ",r_{k}");
    }
    text.push_str(",x,y,L,L_dot");
    for i in 1..=m {
        let _ = write!(text, ",clearance_{i}");
    }
    text.push_str(",step\n");
    for s in &run.trajectory {
        let _ = write!(text, "{},{}", s.t, s.theta);
        for r in &s.r {
            let _ = write!(text, ",{r}");
        }
        let _ = write!(text, ",{},{},{},{}", s.x, s.y, s.value, s.l_dot);
        for w in &s.clearance {
            let _ = write!(text, ",{w}");
        }
        let _ = writeln!(text, ",{}", s.step);
    }
    text
}

/// Replaces non-finite numbers, which JSON cannot hold, by `null`.
fn number(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

/// The run's outcome, statistics and summary, with the scenario and settings that produced it.
pub fn summary_json(
    loaded: &Loaded,
    settings: &Settings,
    run: &Run,
    elapsed: Duration,
) -> Result<String> {
    let s = &run.summary;
    let outcome = match &run.outcome {
        Outcome::Arrived { time } => json!({"kind": "arrived", "time": number(*time)}),
        Outcome::Converged { time } => json!({"kind": "converged", "time": number(*time)}),
        Outcome::LocalMinimum {
            time,
            theta,
            r,
            value,
            gradient_norm,
        } => json!({
            "kind": "local_minimum", "time": number(*time), "theta": number(*theta),
            "r": r.iter().map(|&x| number(x)).collect::<Vec<_>>(),
            "value": number(*value), "gradient_norm": number(*gradient_norm),
        }),
        Outcome::StepLimit { steps, time } => {
            json!({"kind": "step_limit", "steps": steps, "time": number(*time)})
        }
        Outcome::TimeLimit { time } => json!({"kind": "time_limit", "time": number(*time)}),
        Outcome::LeftDomain { time, error } => {
            json!({"kind": "left_domain", "time": number(*time), "error": error.to_string()})
        }
    };
    let integrator = match settings.integrator {
        Integrator::Rk4 { step } => json!({"method": "rk4", "step": step}),
        Integrator::DormandPrince {
            rtol,
            atol,
            initial_step,
            max_step,
        } => json!({
            "method": "dormand_prince", "rtol": rtol, "atol": atol,
            "initial_step": number(initial_step), "max_step": number(max_step),
        }),
    };
    let recording = match settings.recording {
        Recording::Nothing => json!("nothing"),
        Recording::EveryStep => json!("every_step"),
        Recording::Every(dt) => json!({"every": dt}),
    };
    let scenario_file =
        crate::file::ScenarioFile::from_scenario(&loaded.scenario, Some(&loaded.name), None);
    let value = json!({
        "generator": format!("lbcs {}", env!("CARGO_PKG_VERSION")),
        "scenario_name": loaded.name,
        "builtin": loaded.builtin,
        "geometry": if loaded.builtin { "reconstructed" } else { "user" },
        "outcome": outcome,
        "arrival_time": s.arrival_time.map(number),
        "final_state": {"theta": number(s.final_state.theta), "r": s.final_state.r.iter().map(|&x| number(x)).collect::<Vec<_>>()},
        "final_value": number(s.final_value),
        "final_distance": number(s.final_distance),
        "min_clearance": s.min_clearance.iter().map(|&x| number(x)).collect::<Vec<_>>(),
        "final_time": number(s.final_time),
        "min_retraction": number(s.min_retraction),
        "min_extension": number(s.min_extension),
        "stats": {
            "gradient_evaluations": run.stats.gradient_evaluations,
            "accepted_steps": run.stats.accepted_steps,
            "rejected_steps": run.stats.rejected_steps,
            "value_rises": run.stats.value_rises,
            "sample_evaluations": run.stats.sample_evaluations,
        },
        "samples": run.trajectory.len(),
        "wall_time_s": elapsed.as_secs_f64(),
        "settings": {
            "integrator": integrator,
            "t_final": settings.t_final,
            "max_steps": settings.max_steps,
            "recording": recording,
            "continue_after_arrival": settings.continue_after_arrival,
            "converged_value": settings.converged_value,
            "converged_gradient": settings.converged_gradient,
            "stall_window": number(settings.stall_window),
            "stall_tolerance": settings.stall_tolerance,
            "value_rise_tolerance": settings.value_rise_tolerance,
        },
        "scenario": scenario_file,
    });
    serde_json::to_string_pretty(&value)
        .map(|mut text| {
            text.push('\n');
            text
        })
        .map_err(|e| CliError::internal(format!("cannot write JSON: {e}")))
}
