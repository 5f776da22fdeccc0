//! `lbcs simulate`: run a scenario, print a summary, write data and figures.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use crate::error::{CliError, Result};
use crate::file::{IntegratorName, SimulationFile};
use crate::output::OutputDir;
use crate::source::Loaded;
use crate::{SimulationOverrides, figures};
use lbcs::simulation::{Integrator, Outcome, Recording, Run, Settings};

/// Model time between recorded samples unless the file or the command line says otherwise.
pub const DEFAULT_RECORD_EVERY: f64 = 1.0;

/// The options of `lbcs simulate` besides the scenario.
#[derive(Debug)]
pub struct Options {
    /// The output folder.
    pub out: PathBuf,
    /// Overwrite files that lbcs did not write.
    pub force: bool,
    /// Also write PNG copies.
    pub png: bool,
    /// No summary, no progress bar.
    pub quiet: bool,
    /// Overrides of the file's `[simulation]`.
    pub overrides: SimulationOverrides,
}

/// The library's settings from the file's `[simulation]` table and the command line (which wins).
/// Unset fields keep the library's defaults.
pub fn settings(file: &SimulationFile, overrides: &SimulationOverrides) -> Result<Settings> {
    let mut settings = Settings::default();
    let pick = |cli: Option<f64>, file: Option<f64>| cli.or(file);
    let step = pick(overrides.step, file.step);
    let integrator =
        overrides
            .integrator
            .or(file.integrator)
            .unwrap_or(if overrides.step.is_some() {
                IntegratorName::Rk4
            } else {
                IntegratorName::default()
            });
    let positive = |field: &str, value: f64| -> Result<f64> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(CliError::input(format!(
                "simulation.{field} = {value} must be a positive number"
            )))
        }
    };
    match integrator {
        IntegratorName::Rk4 => {
            let dp_only = [
                ("rtol", pick(overrides.rtol, file.rtol)),
                ("atol", pick(overrides.atol, file.atol)),
                ("initial_step", file.initial_step),
                ("max_step", pick(overrides.max_step, file.max_step)),
            ];
            if let Some((field, _)) = dp_only.iter().find(|(_, v)| v.is_some()) {
                return Err(CliError::input(format!(
                    "simulation.{field} applies to the dormand_prince integrator, not rk4 (rk4 takes `step`)"
                )));
            }
            let step = step.ok_or_else(|| {
                CliError::input("simulation.step is required with integrator = \"rk4\"")
            })?;
            settings.integrator = Integrator::Rk4 {
                step: positive("step", step)?,
            };
        }
        IntegratorName::DormandPrince => {
            if step.is_some() {
                return Err(CliError::input(
                    "simulation.step applies to the rk4 integrator; dormand_prince takes initial_step and max_step",
                ));
            }
            let (mut rtol, mut atol, mut initial_step, mut max_step) = match settings.integrator {
                Integrator::DormandPrince {
                    rtol,
                    atol,
                    initial_step,
                    max_step,
                } => (rtol, atol, initial_step, max_step),
                Integrator::Rk4 { .. } => (1e-8, 1e-10, 0.1, 100.0),
            };
            if let Some(v) = pick(overrides.rtol, file.rtol) {
                rtol = positive("rtol", v)?;
            }
            if let Some(v) = pick(overrides.atol, file.atol) {
                atol = positive("atol", v)?;
            }
            if let Some(v) = file.initial_step {
                initial_step = positive("initial_step", v)?;
            }
            if let Some(v) = pick(overrides.max_step, file.max_step) {
                max_step = positive("max_step", v)?;
            }
            settings.integrator = Integrator::DormandPrince {
                rtol,
                atol,
                initial_step,
                max_step,
            };
        }
    }
    if let Some(t) = pick(overrides.t_final, file.t_final) {
        settings.t_final = positive("t_final", t)?;
    }
    if let Some(steps) = overrides.max_steps.or(file.max_steps) {
        if steps == 0 {
            return Err(CliError::input("simulation.max_steps must be at least 1"));
        }
        settings.max_steps = steps;
    }
    match pick(overrides.record_every, file.record_every) {
        Some(0.0) => settings.recording = Recording::EveryStep,
        Some(dt) => settings.recording = Recording::Every(positive("record_every", dt)?),
        // The figures and the CSV need samples (the library's default records none), and at one
        // per time unit the fast start and the path around obstacles are smooth.
        None => settings.recording = Recording::Every(DEFAULT_RECORD_EVERY),
    }
    settings.continue_after_arrival = overrides.continue_after_arrival
        || file
            .continue_after_arrival
            .unwrap_or(settings.continue_after_arrival);
    if let Some(v) = file.converged_value {
        settings.converged_value = positive("converged_value", v)?;
    }
    if let Some(v) = file.converged_gradient {
        settings.converged_gradient = positive("converged_gradient", v)?;
    }
    if let Some(v) = file.stall_window {
        settings.stall_window = if v == f64::INFINITY {
            v
        } else {
            positive("stall_window", v)?
        };
    }
    if let Some(v) = file.stall_tolerance {
        settings.stall_tolerance = positive("stall_tolerance", v)?;
    }
    if let Some(v) = file.value_rise_tolerance {
        settings.value_rise_tolerance = positive("value_rise_tolerance", v)?;
    }
    // The library checks the whole set too (and names the field if we missed one).
    settings
        .validate()
        .map_err(|e| CliError::input(format!("invalid simulation settings: {e}")))?;
    Ok(settings)
}

/// Runs `lbcs simulate`.
pub fn run(loaded: &Loaded, options: &Options) -> Result<ExitCode> {
    let report = loaded.validate()?;
    let settings = settings(&loaded.simulation, &options.overrides)?;
    if !options.quiet {
        loaded.warn(&report);
    }
    // Fail before the run, not after it.
    let fonts = if options.png {
        Some(figures::png_support()?)
    } else {
        None
    };
    let out = OutputDir::prepare(&options.out, options.force)?;

    let started = Instant::now();
    let run = with_progress(loaded, &settings, options.quiet)?;
    let elapsed = started.elapsed();

    let mut written = Vec::new();
    written.push(out.write(
        "trajectory.csv",
        &crate::output::trajectory_csv(&loaded.scenario, &run),
    )?);
    let summary = crate::output::summary_json(loaded, &settings, &run, elapsed)?;
    written.push(out.write("summary.json", &summary)?);
    let svgs = [
        ("arm.svg", figures::arm_svg(loaded, &run, &[])),
        ("lyapunov.svg", figures::lyapunov_svg(&run)),
        ("joints.svg", figures::joints_svg(&loaded.scenario, &run)),
    ];
    for (name, svg) in &svgs {
        written.push(out.write(name, svg)?);
    }
    let warnings: Vec<String> = report.warnings.iter().map(ToString::to_string).collect();
    let outcome = describe_outcome(&run.outcome);
    let page = figures::report_html(loaded, &run, &[], &outcome, &warnings)?;
    written.push(out.write("report.html", &page)?);
    if let Some(fonts) = &fonts {
        for (name, svg) in &svgs {
            let png = figures::svg_to_png(svg, fonts)?;
            written.push(out.write_bytes(&name.replace(".svg", ".png"), &png)?);
        }
    }

    if !options.quiet {
        print_summary(loaded, &settings, &run, elapsed);
        println!("wrote {}", out.describe(&written));
    }
    // A run that ends without arriving is still a successful simulation: the outcome is the
    // result. Only a state that leaves the domain (a bug or a too-large step) is an error.
    match &run.outcome {
        Outcome::LeftDomain { time, error } => Err(CliError::input(format!(
            "the run left the domain at t = {time}: {error}; the data up to then is in {} \
             (try a smaller step or tighter tolerances)",
            options.out.display()
        ))),
        _ => Ok(ExitCode::SUCCESS),
    }
}

/// Runs the simulation, with a progress bar on stderr if it is a terminal and the run takes more
/// than a moment.
fn with_progress(loaded: &Loaded, settings: &Settings, quiet: bool) -> Result<Run> {
    let invalid = |e: lbcs::ScenarioError| CliError::input(format!("{}: {e}", loaded.name));
    if quiet || !std::io::stderr().is_terminal() {
        return lbcs::simulation::simulate_with(&loaded.scenario, settings, |_| {})
            .map_err(invalid);
    }
    let started = Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let t_final = settings.t_final;
    let run = lbcs::simulation::simulate_with(&loaded.scenario, settings, |t| {
        if bar.is_none() && started.elapsed() > Duration::from_millis(300) {
            let new = indicatif::ProgressBar::new(1000);
            new.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} model time {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar = Some(new);
        }
        if let Some(bar) = &bar {
            bar.set_position(((t / t_final).clamp(0.0, 1.0) * 1000.0) as u64);
            bar.set_message(format!("{t:.0} / {t_final}"));
        }
    })
    .map_err(invalid);
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    run
}

/// A one-line description of the outcome.
pub fn describe_outcome(outcome: &Outcome) -> String {
    match outcome {
        Outcome::Arrived { time } => format!("arrived in the target disk at t = {time:.2}"),
        Outcome::Converged { time } => format!("converged at t = {time:.2}"),
        Outcome::LocalMinimum {
            time,
            value,
            gradient_norm,
            ..
        } => format!(
            "stuck in a local minimum of L at t = {time:.2} (L = {value:.3e}, |∇L| = {gradient_norm:.2e})"
        ),
        Outcome::StepLimit { steps, time } => {
            format!("stopped at the step limit ({steps} steps) at t = {time:.2}")
        }
        Outcome::TimeLimit { time } => format!("reached t_final = {time:.2} without arriving"),
        Outcome::LeftDomain { time, error } => format!("left the domain at t = {time:.2}: {error}"),
    }
}

fn print_summary(loaded: &Loaded, settings: &Settings, run: &Run, elapsed: Duration) {
    let s = &run.summary;
    let geometry = if loaded.builtin {
        " (built-in; start angle, target and obstacles reconstructed)"
    } else {
        ""
    };
    println!("scenario:        {}{geometry}", loaded.name);
    println!(
        "integrator:      {}",
        match settings.integrator {
            Integrator::Rk4 { step } => format!("RK4, step {step}"),
            Integrator::DormandPrince { rtol, atol, .. } =>
                format!("Dormand–Prince 5(4), rtol {rtol:e}, atol {atol:e}"),
        }
    );
    println!("outcome:         {}", describe_outcome(&run.outcome));
    match s.arrival_time {
        Some(t) => println!("arrival time:    {t:.2}"),
        None => println!("arrival time:    — (did not arrive)"),
    }
    println!(
        "final distance:  {:.4e} to the target centre",
        s.final_distance
    );
    println!("final L:         {:.4e}", s.final_value);
    let clearances: Vec<String> = s
        .min_clearance
        .iter()
        .enumerate()
        .map(|(i, d)| format!("obstacle {i}: {d:.4}"))
        .collect();
    if !clearances.is_empty() {
        println!(
            "min clearance:   {} (closest approach of the covered arm to the edge)",
            clearances.join(", ")
        );
    }
    println!(
        "min link slack:  retraction S = {:.4e}, extension Q = {:.4e}",
        s.min_retraction, s.min_extension
    );
    println!(
        "work:            {} gradient evaluations, {} accepted and {} rejected steps, {:.2} s",
        run.stats.gradient_evaluations,
        run.stats.accepted_steps,
        run.stats.rejected_steps,
        elapsed.as_secs_f64()
    );
    if run.stats.value_rises > 0 {
        println!(
            "note:            L rose across {} accepted steps (integration error)",
            run.stats.value_rises
        );
    }
}
