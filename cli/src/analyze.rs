//! `lbcs analyze`: the critical point of `L` that Newton finds from a state, its kind, the
//! Hessian's eigenvalues and, for a local minimum, the time constant of the final approach.

use std::process::ExitCode;

use lbcs::analysis::{self, Class, Tolerances, Verdict};
use lbcs::file::SimulationFile;
use serde::Serialize;

use crate::error::{CliError, Result};
use crate::leg::{self, Leg};
use crate::source::Loaded;
use crate::stdout::outln;

/// Where the refinement starts.
#[derive(Debug)]
pub enum Start {
    /// The given state (a missing half from the scenario's initial state).
    State {
        /// θ, or the initial θ.
        theta: Option<f64>,
        /// `r_k`, or the initial r.
        r: Option<Vec<f64>>,
    },
    /// The scenario's initial state.
    Initial,
    /// The end state of a simulation with the scenario's `[simulation]` settings, recording
    /// nothing.
    EndOfRun,
}

/// The JSON report.
#[derive(Debug, Serialize)]
struct Report {
    /// Where Newton started: `(θ, r_1, …)`.
    start: Vec<f64>,
    /// With waypoints, the leg of the route whose `L` is analysed.
    #[serde(skip_serializing_if = "Option::is_none")]
    leg: Option<Leg>,
    /// `"target"`, `"local-minimum"`, `"saddle"`, `"degenerate"` or `"not-critical"`.
    class: &'static str,
    /// For a saddle, the number of negative eigenvalues.
    unstable_directions: Option<usize>,
    theta: f64,
    r: Vec<f64>,
    #[serde(rename = "L")]
    value: f64,
    gradient_norm: f64,
    /// `ℓ` of the analysis coordinates `(θ, r_1/ℓ, …)`: a power of two near the arm's length.
    length: f64,
    /// The eigenvalues of the Hessian by the analysis coordinates, ascending.
    eigenvalues: Vec<f64>,
    /// The eigenvectors, one per eigenvalue, in the analysis coordinates.
    eigenvectors: Vec<Vec<f64>>,
    /// The eigenvalues of `K·∇²L`, `K = diag(μ, φ_k)`: the rates of the linearised closed loop.
    rates: Vec<f64>,
    /// For a local minimum, `1/(smallest rate)`.
    time_constant: Option<f64>,
    /// For a local minimum, whether the start passes the basin test (`lbcs::analysis::verdict`):
    /// evidence, not proof, that the flow from it ends there.
    start_passes_basin_test: Option<bool>,
    iterations: usize,
    converged: bool,
}

fn class_name(class: Class) -> (&'static str, Option<usize>) {
    match class {
        Class::Target => ("target", None),
        Class::LocalMinimum => ("local-minimum", None),
        Class::Saddle {
            unstable_directions,
        } => ("saddle", Some(unstable_directions)),
        Class::Degenerate => ("degenerate", None),
        Class::NotCritical => ("not-critical", None),
    }
}

/// The state to start from, and the leg of the route whose `L` is analysed there: `requested`
/// (checked against the route), else the leg a run ended on (a run trapped on its way to a
/// waypoint is trapped in that leg's `L`), else the leg a run starting at the state drives on.
fn start_state(
    loaded: &Loaded,
    start: Start,
    requested: Option<usize>,
) -> Result<(Vec<f64>, usize)> {
    let scenario = &loaded.scenario;
    let requested =
        leg::checked(scenario, requested).map_err(|e| CliError::input(format!("--{e}")))?;
    let chosen =
        |theta: f64, r: &[f64]| requested.unwrap_or_else(|| scenario.starting_leg(theta, r));
    let initial = &scenario.initial;
    let (theta, r, leg) = match start {
        Start::State { theta, r } => {
            let theta = theta.unwrap_or(initial.theta);
            let r = r.unwrap_or_else(|| initial.r.clone());
            let leg = chosen(theta, &r);
            (theta, r, leg)
        }
        Start::Initial => (
            initial.theta,
            initial.r.clone(),
            chosen(initial.theta, &initial.r),
        ),
        Start::EndOfRun => {
            // Only the end state is used: the run records nothing, so the file's recording (and
            // its memory estimate against `memory_limit`) neither costs nor refuses anything.
            let table = SimulationFile {
                record_every: None,
                ..loaded.simulation.clone()
            };
            let settings = crate::simulate::checked(&table)?;
            // The run's end is the start: a step limit that stops it early is worth a warning.
            loaded.warn(&settings.warnings());
            let run = lbcs::simulation::simulate(&loaded.scenario, &settings)
                .map_err(|e| CliError::input(format!("{}: {e}", loaded.shown_name())))?;
            let leg = requested.unwrap_or(run.summary.waypoint_times.len());
            let end = run.summary.final_state;
            (end.theta, end.r, leg)
        }
    };
    Ok((std::iter::once(theta).chain(r).collect(), leg))
}

/// Runs `lbcs analyze`.
pub fn run(loaded: &Loaded, start: Start, leg: Option<usize>, json: bool) -> Result<ExitCode> {
    check(loaded, &start)?;
    let (state, leg) = start_state(loaded, start, leg)?;
    let controller = leg::controller(&loaded.scenario, leg)
        .map_err(|e| CliError::input(format!("{}: {e}", loaded.shown_name())))?;
    let verdict =
        analysis::verdict(&controller, &state, &Tolerances::default()).map_err(|e| match e {
            analysis::AnalysisError::Domain(e) => CliError::state(state[0], &state[1..], &e),
            e @ analysis::AnalysisError::Underflow { .. } => {
                CliError::input(format!("{}: {e}", loaded.shown_name()))
            }
            other => CliError::internal(other.to_string()),
        })?;
    let report = to_report(state, Leg::of(&loaded.scenario, leg), &verdict);
    if json {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| CliError::internal(format!("cannot write JSON: {e}")))?;
        outln!("{text}");
    } else {
        print_text(&report);
    }
    Ok(ExitCode::SUCCESS)
}

/// Checks that the scenario is fit for `start`: an arm the Hessian is computed for, and for the
/// initial state and a simulation from it the whole scenario valid. A given state needs only the
/// model defined, as for `eval`: the file's start pose may then touch an obstacle or pass a link
/// limit, its problems are warnings, and the given state is checked by the analysis itself (a
/// state outside the domain is an error that names the barrier).
fn check(loaded: &Loaded, start: &Start) -> Result<()> {
    // Before a run from the start, which would be wasted.
    let links = loaded.scenario.links();
    if links > lbcs::DYN_HESSIAN_N_MAX {
        let error = lbcs::DomainError::HessianTooLarge {
            links,
            max: lbcs::DYN_HESSIAN_N_MAX,
        };
        return Err(CliError::input(format!("{}: {error}", loaded.shown_name())));
    }
    if let Start::State { .. } = start {
        let undefined =
            |e: lbcs::ScenarioError| CliError::input(format!("{}: {e}", loaded.shown_name()));
        loaded.scenario.controller().map_err(undefined)?;
        loaded.warn(&loaded.scenario.check().warnings);
        return Ok(());
    }
    let report = loaded.validate()?;
    loaded.warn(&report.warnings);
    Ok(())
}

fn to_report(start: Vec<f64>, leg: Option<Leg>, verdict: &Verdict) -> Report {
    let critical = &verdict.critical;
    let (class, unstable_directions) = class_name(verdict.class);
    Report {
        start,
        leg,
        class,
        unstable_directions,
        theta: critical.point[0],
        r: critical.point[1..].to_vec(),
        value: critical.value,
        gradient_norm: critical.gradient_norm,
        length: critical.length,
        eigenvalues: critical.eigenvalues.iter().copied().collect(),
        eigenvectors: critical
            .eigenvectors
            .column_iter()
            .map(|column| column.iter().copied().collect())
            .collect(),
        rates: verdict.rates.iter().copied().collect(),
        time_constant: verdict.time_constant,
        start_passes_basin_test: (verdict.class == Class::LocalMinimum)
            .then_some(verdict.passes_basin_test),
        iterations: critical.iterations,
        converged: critical.converged,
    }
}

fn print_text(report: &Report) {
    let kind = match report.unstable_directions {
        Some(k) => format!(
            "{} ({k} unstable direction{})",
            report.class,
            if k == 1 { "" } else { "s" }
        ),
        None => report.class.to_string(),
    };
    if let Some(leg) = &report.leg {
        outln!(
            "L of leg {} (to {} at ({}, {}))",
            leg.index,
            leg.to,
            leg.a,
            leg.b
        );
    }
    outln!("critical point: {kind}");
    let r: Vec<String> = report.r.iter().map(|&r| coordinate(r)).collect();
    outln!("  θ = {}, r = [{}]", coordinate(report.theta), r.join(", "));
    outln!(
        "  L = {:.6e}, |∇L| = {:.3e}",
        report.value,
        report.gradient_norm
    );
    outln!(
        "  Newton: {} iterations, {}",
        report.iterations,
        match (report.converged, report.class) {
            (true, _) => "converged",
            // Every point of the target set is critical; its Hessian is singular along it.
            (false, "target") => {
                "did not converge along the target set (on the set, so critical; the values \
                 here are of its last iterate)"
            }
            (false, _) => "did not converge",
        }
    );
    outln!(
        "  eigenvalues of ∇²L by (θ, r/ℓ), ℓ = {}: {}",
        coordinate(report.length),
        eigenvalue_list(&report.eigenvalues)
    );
    outln!("  rates of K·∇²L:     {}", eigenvalue_list(&report.rates));
    if let Some(time_constant) = report.time_constant {
        outln!("  time constant of the approach: {time_constant:.6e}");
        outln!(
            "  basin test at the start: {}",
            if report.start_passes_basin_test == Some(true) {
                "passed (∇²L positive definite there, Newton leads from it to this minimum, \
                 and the flow contracts there); evidence, not proof, that the flow from the \
                 start ends here"
            } else {
                "not passed; the flow from the start may still end here (a run shows where it goes)"
            }
        );
    }
}

/// A coordinate in the shortest form that reads back as the same f64 (Rust's `{:?}`: exponent
/// form for 1e300 or 5e-11), so that a state a rounding step inside a barrier
/// (r = 2.4999999999999996 at r_max = 2.5) does not print as one on it.
fn coordinate(x: f64) -> String {
    format!("{x:?}")
}

/// Eigenvalues as `[a, b, …]` in scientific notation; those within the decomposition's rounding
/// of zero (`(n + 1)·ε·max|λ|`, its absolute accuracy) as `0 ± bound`, since their digits are
/// noise.
fn eigenvalue_list(values: &[f64]) -> String {
    let bound = lbcs::analysis::eigenvalue_resolution(values);
    let items: Vec<String> = values
        .iter()
        .map(|v| {
            if v.abs() < bound {
                format!("0 ± {bound:.1e}")
            } else {
                format!("{v:.6e}")
            }
        })
        .collect();
    format!("[{}]", items.join(", "))
}

#[cfg(test)]
mod tests {
    use super::eigenvalue_list;

    #[test]
    fn eigenvalues_within_rounding_of_zero_print_as_unresolved() {
        // The θ eigenvalue 1e14 beside three of 8.9e46: below 4·ε·8.9e46 ≈ 7.9e31, so noise.
        assert_eq!(
            eigenvalue_list(&[1.087619e14, 8.9e46, 8.9e46, 8.9e46]),
            "[0 ± 7.9e31, 8.900000e46, 8.900000e46, 8.900000e46]"
        );
        assert_eq!(eigenvalue_list(&[-2.5, 1.0]), "[-2.500000e0, 1.000000e0]");
        assert_eq!(eigenvalue_list(&[0.0, 0.0]), "[0.000000e0, 0.000000e0]");
    }
}
