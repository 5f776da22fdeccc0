//! `lbcs simulate`: run a scenario, print a summary, write data and figures.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use crate::error::{CliError, Result};
use crate::figures;
use crate::output;
use crate::output_dir::{self, OutputDir};
use crate::source::Loaded;
use crate::stdout::{errln, outln};
use lbcs::file::{IntegratorName, SimulationFile};
use lbcs::simulation::{Escape, Integrator, OutcomeClass, Run, Settings, Time};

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
    /// Escape attempts from a trapped state (0: none).
    pub escape: usize,
    /// Overrides of the file's `[simulation]`.
    pub overrides: SimulationOverrides,
}

/// Command-line overrides of the scenario file's `[simulation]` table.
#[derive(Debug, Default, clap::Args)]
pub struct SimulationOverrides {
    /// The integrator.
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// RK4's fixed step (picks rk4; an error with --integrator dormand_prince).
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["rtol", "atol", "max_step"])]
    pub step: Option<f64>,
    /// Dormand–Prince relative tolerance (picks dormand_prince; an error with --integrator rk4).
    #[arg(long, allow_hyphen_values = true)]
    pub rtol: Option<f64>,
    /// Dormand–Prince absolute tolerance (picks dormand_prince; an error with --integrator rk4).
    #[arg(long, allow_hyphen_values = true)]
    pub atol: Option<f64>,
    /// Dormand–Prince largest step (picks dormand_prince; an error with --integrator rk4).
    #[arg(long, allow_hyphen_values = true)]
    pub max_step: Option<f64>,
    /// The model time at which the run stops.
    #[arg(long, allow_hyphen_values = true)]
    pub t_final: Option<f64>,
    /// The most accepted integrator steps.
    #[arg(long)]
    pub max_steps: Option<u64>,
    /// Model time between recorded samples (0: every step).
    #[arg(long, allow_hyphen_values = true)]
    pub record_every: Option<f64>,
    /// Keep integrating after arrival, up to t_final.
    #[arg(long)]
    pub continue_after_arrival: bool,
    /// The most bytes the run may hold: its recording, working memory and outputs (default 4 GiB;
    /// estimated before the run).
    #[arg(long, value_name = "BYTES")]
    pub memory_limit: Option<u64>,
}

/// `--integrator`: the file's integrator names, with `dp` for short.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum IntegratorArg {
    /// Adaptive Dormand–Prince 5(4), with `rtol`, `atol`, `initial_step`, `max_step`.
    #[value(name = "dormand_prince", alias = "dp")]
    DormandPrince,
    /// Classical fixed-step Runge–Kutta 4, with `step`.
    #[value(name = "rk4")]
    Rk4,
}

impl From<IntegratorArg> for IntegratorName {
    fn from(arg: IntegratorArg) -> Self {
        match arg {
            IntegratorArg::DormandPrince => IntegratorName::DormandPrince,
            IntegratorArg::Rk4 => IntegratorName::Rk4,
        }
    }
}

/// The library's settings from the file's `[simulation]` table and the command line
/// ([`overridden`]). Unset fields keep the library's defaults, except that a run records a sample
/// every [`DEFAULT_RECORD_EVERY`].
pub fn settings(file: &SimulationFile, overrides: &SimulationOverrides) -> Result<Settings> {
    let settings = unvalidated(file, overrides)?;
    validated(settings)
}

/// [`settings`] before its numbers are checked ([`Settings::errors`]): the table read into
/// settings, which fails only where the table contradicts itself or a field has no meaning.
pub fn unvalidated(file: &SimulationFile, overrides: &SimulationOverrides) -> Result<Settings> {
    let mut table = overridden(file, overrides, "the file")?;
    // The figures and the CSV need samples (the library's default records none), and at one per
    // time unit the fast start and the path around obstacles are smooth.
    table.record_every = table.record_every.or(Some(DEFAULT_RECORD_EVERY));
    read(&table)
}

/// The file's `[simulation]` table with the command line's on top ([`layer`]), noting what the
/// command line's integrator sets aside. A file that contradicts itself (settings of the
/// integrator it does not pick) is an input error whatever the command line says; a command
/// line that contradicts itself (`--integrator rk4 --rtol 1e-6`, or `--integrator rk4` with no
/// step in either) is a usage error. `lbcs sweep` layers its tables through this as well
/// (`under` names what the file is there), so that a sweep runs what `simulate` would.
pub fn overridden(
    file: &SimulationFile,
    overrides: &SimulationOverrides,
    under: &str,
) -> Result<SimulationFile> {
    own_integrator(file, Some(file.integrator.unwrap_or_default()))?;
    let over = overrides.table()?;
    let layered = layer((&over, "the command line"), (file, under));
    if overrides.integrator == Some(IntegratorArg::Rk4) && layered.table.step.is_none() {
        return Err(CliError::usage(
            "--integrator rk4 needs --step (the file sets no step)",
        ));
    }
    if let Some(note) = layered.note {
        errln!("lbcs: note: {note}");
    }
    Ok(layered.table)
}

/// A table's own contradiction, an input error worded as the library words it: settings of
/// another integrator than `picked` (a scenario file's table picks its `integrator` or
/// Dormand–Prince, as the library reads it; a table layered over another picks as
/// [`picked_integrator`] says), or, with `picked` none, settings of both.
pub fn own_integrator(table: &SimulationFile, picked: Option<IntegratorName>) -> Result<()> {
    match picked {
        Some(picked) => table
            .check_fields_of(picked)
            .map_err(|e| CliError::input(e.to_string())),
        None if table.step.is_some() && picked_integrator(table).is_none() => Err(CliError::input(
            "simulation.step and the tolerances belong to different integrators: name one with \
             `integrator`",
        )),
        None => Ok(()),
    }
}

impl SimulationOverrides {
    /// The command line's settings as a `[simulation]` table, or a usage error where
    /// `--integrator` names one integrator and other flags set the other's step or tolerances
    /// (both kinds without `--integrator` are clap's conflict).
    fn table(&self) -> Result<SimulationFile> {
        let (others, hint) = match self.integrator {
            Some(IntegratorArg::Rk4) => (
                vec![
                    ("--rtol", self.rtol.is_some()),
                    ("--atol", self.atol.is_some()),
                    ("--max-step", self.max_step.is_some()),
                ],
                "rk4 (it takes --step)",
            ),
            Some(IntegratorArg::DormandPrince) => (
                vec![("--step", self.step.is_some())],
                "dormand_prince (it takes --rtol, --atol and --max-step)",
            ),
            None => (Vec::new(), ""),
        };
        let given: Vec<&str> = others
            .iter()
            .filter(|(_, on)| *on)
            .map(|(f, _)| *f)
            .collect();
        if !given.is_empty() {
            return Err(CliError::usage(format!(
                "{} not apply to --integrator {hint}",
                do_or_does(&given)
            )));
        }
        Ok(SimulationFile {
            integrator: self.integrator.map(IntegratorName::from),
            step: self.step,
            rtol: self.rtol,
            atol: self.atol,
            max_step: self.max_step,
            t_final: self.t_final,
            max_steps: self.max_steps,
            memory_limit: self.memory_limit,
            record_every: self.record_every,
            continue_after_arrival: self.continue_after_arrival.then_some(true),
            ..SimulationFile::default()
        })
    }
}

/// A table layered over another, and the note on what it set aside.
pub struct Layered {
    /// The merged table.
    pub table: SimulationFile,
    /// "`over` picks rk4: `under`'s simulation.rtol does not apply", where it set fields aside.
    pub note: Option<String>,
}

/// `over`'s fields where set, `under`'s elsewhere, except that the integrator `over` picks (its
/// `integrator`, else the one its step or tolerances belong to) replaces `under`'s with its
/// settings: `under`'s fields of the other integrator are set aside, in a note that names both
/// tables (with `--step 1` over a file's `rtol = 1e-6` the run is RK4's, and the tolerance does
/// not apply). Every field is named, so that a field added to [`SimulationFile`] cannot be left
/// out of the merge unnoticed (this does not compile until it is added here), and numbers are
/// copied as they are: a `stall_window = inf` stays infinite.
pub fn layer(over: (&SimulationFile, &str), under: (&SimulationFile, &str)) -> Layered {
    let ((over, over_name), (under, under_name)) = (over, under);
    let picked = picked_integrator(over);
    let replaced = picked.filter(|p| *p != under.integrator.unwrap_or_default());
    let (under, set_aside) = match replaced {
        Some(replaced) => under.restricted_to(replaced),
        None => (under.clone(), Vec::new()),
    };
    let note = replaced.filter(|_| !set_aside.is_empty()).map(|replaced| {
        format!(
            "{over_name} picks {}: {under_name}'s {} not apply",
            integrator_name(replaced),
            do_or_does(&set_aside)
        )
    });
    let SimulationFile {
        integrator,
        rtol,
        atol,
        initial_step,
        max_step,
        step,
        t_final,
        max_steps,
        record_every,
        continue_after_arrival,
        converged_value,
        converged_gradient,
        stall_window,
        stall_tolerance,
        value_rise_tolerance,
        verify_below,
        memory_limit,
    } = over.clone();
    let table = SimulationFile {
        integrator: integrator.or(picked).or(under.integrator),
        rtol: rtol.or(under.rtol),
        atol: atol.or(under.atol),
        initial_step: initial_step.or(under.initial_step),
        max_step: max_step.or(under.max_step),
        step: step.or(under.step),
        t_final: t_final.or(under.t_final),
        max_steps: max_steps.or(under.max_steps),
        record_every: record_every.or(under.record_every),
        continue_after_arrival: continue_after_arrival.or(under.continue_after_arrival),
        converged_value: converged_value.or(under.converged_value),
        converged_gradient: converged_gradient.or(under.converged_gradient),
        stall_window: stall_window.or(under.stall_window),
        stall_tolerance: stall_tolerance.or(under.stall_tolerance),
        value_rise_tolerance: value_rise_tolerance.or(under.value_rise_tolerance),
        verify_below: verify_below.or(under.verify_below),
        memory_limit: memory_limit.or(under.memory_limit),
    };
    Layered { table, note }
}

/// The integrator a table picks: its `integrator`, else the one its settings belong to (`step`:
/// RK4; `rtol`, `atol`, `initial_step`, `max_step`: Dormand–Prince), else none.
pub fn picked_integrator(table: &SimulationFile) -> Option<IntegratorName> {
    let rk4 = table.step.is_some();
    let dormand_prince = table.rtol.is_some()
        || table.atol.is_some()
        || table.initial_step.is_some()
        || table.max_step.is_some();
    match (table.integrator, rk4, dormand_prince) {
        (Some(integrator), _, _) => Some(integrator),
        (None, true, false) => Some(IntegratorName::Rk4),
        (None, false, true) => Some(IntegratorName::DormandPrince),
        (None, _, _) => None,
    }
}

/// `a does` or `a, b do`: the names listed with the verb that agrees with them.
fn do_or_does(names: &[&str]) -> String {
    let verb = if names.len() == 1 { "does" } else { "do" };
    format!("{} {verb}", names.join(", "))
}

/// How a table spells an integrator.
fn integrator_name(integrator: IntegratorName) -> &'static str {
    match integrator {
        IntegratorName::Rk4 => "rk4",
        IntegratorName::DormandPrince => "dormand_prince",
    }
}

/// The settings of a whole `[simulation]` table: the library checks which fields belong to which
/// integrator and every number, and names the field (`simulation.rtol`).
pub fn checked(table: &SimulationFile) -> Result<Settings> {
    validated(read(table)?)
}

/// The settings a table holds, not yet checked: an input error where it contradicts itself or
/// a field has no meaning.
fn read(table: &SimulationFile) -> Result<Settings> {
    table.settings().map_err(|e| CliError::input(e.to_string()))
}

/// `settings` if every number is valid, else an input error naming the first invalid field.
fn validated(settings: Settings) -> Result<Settings> {
    settings
        .validate()
        .map_err(|e| CliError::input(format!("invalid simulation settings: {e}")))?;
    Ok(settings)
}

/// The exit code of a finished run: 0 arrived, 3 ended without arriving or left the domain, 4
/// collided (1 and 2 are input and usage errors).
pub fn exit_code(class: OutcomeClass) -> ExitCode {
    ExitCode::from(if class.is_success() {
        0
    } else if class.is_unsafe() {
        EXIT_UNSAFE
    } else {
        EXIT_SHORT
    })
}

/// The run ended without arriving, or left the domain: trapped in a verified local minimum,
/// stalled, a time or step limit, or the integration failed (including a path beyond a link's
/// travel between accepted steps, whatever the controller did next).
pub const EXIT_SHORT: u8 = 3;
/// A part of the arm collided with an obstacle, or the audit could not rule a contact out.
pub const EXIT_UNSAFE: u8 = 4;

/// Runs `lbcs simulate`.
pub fn run(loaded: &Loaded, options: &Options) -> Result<ExitCode> {
    let mut report = loaded.validate()?;
    let settings = settings(&loaded.simulation, &options.overrides)?;
    report.warnings.extend(settings.warnings());
    check_memory(loaded, &settings, options.png, options.escape)?;
    // Warnings are printed whatever --quiet says, as a compiler prints them.
    loaded.warn(&report.warnings);
    // Fail before the run, not after it.
    let fonts = if options.png {
        Some(figures::png_support()?)
    } else {
        None
    };
    // Every name and conflict is decided, and the folder proven writable, before the run.
    let mut out = OutputDir::plan(&options.out, &output_names(options.png), options.force)?;
    // Like warnings, printed whatever --quiet says.
    for note in out.notes() {
        errln!("lbcs: note: {note}");
    }
    watch_ctrl_c(&out);

    let started = Instant::now();
    let (run, escaped) = if options.escape > 0 {
        escape(loaded, &settings, options.escape)?
    } else {
        (with_progress(loaded, &settings, options.quiet)?, None)
    };
    let elapsed = started.elapsed();
    // The warnings only the run could find; the rest were printed before it.
    let found = (run.warnings.iter()).filter(|w| w.found_by_run());
    loaded.warn(&found.cloned().collect::<Vec<_>>());
    // After an escape the outputs show the last attempt: its start, its waypoint.
    let shown;
    let loaded = match &escaped {
        Some((scenario, escaped)) => {
            if !options.quiet {
                print_attempts(escaped);
            }
            shown = Loaded {
                scenario: scenario.clone(),
                simulation: loaded.simulation.clone(),
                name: format!(
                    "{} (escape attempt {})",
                    loaded.name,
                    escaped.attempts.len() - 1
                ),
                description: loaded.description.clone(),
                builtin: loaded.builtin,
            };
            &shown
        }
        None => loaded,
    };

    let escaped = escaped.as_ref().map(|(_, escaped)| escaped);
    let contacts = contacts(&run);
    let made = output_files(
        loaded,
        &settings,
        &run,
        escaped,
        elapsed,
        &contacts,
        fonts.as_ref(),
    )?;
    out.write_with(TRAJECTORY, |csv| {
        crate::output::write_trajectory_csv(csv, &loaded.scenario, &run)
    })?;
    made.write(&mut out, loaded, &settings, &run, &contacts)?;
    let written = out.finish()?;

    if !options.quiet {
        print_summary(loaded, &settings, &run, elapsed);
        outln!("wrote {written}");
    }
    Ok(exit_code(run.class()))
}

/// Ctrl-C (or SIGTERM, SIGHUP) ends the run at once, as without a handler, with the exit code a
/// shell reports for Ctrl-C, but first removes the folders the plan created while they are still
/// empty: the marker comes with the first write, so a run stopped while it simulates leaves
/// nothing, as a refused one.
fn watch_ctrl_c(out: &OutputDir) {
    let created = out.created().to_vec();
    // Without a handler Ctrl-C still ends the run, leaving the folders.
    let _ = ctrlc::set_handler(move || {
        output_dir::remove_empty_folders(&created);
        std::process::exit(i32::from(crate::sweep::INTERRUPTED));
    });
}

/// Refuses, before the run, a run whose peak memory could exceed `simulation.memory_limit`: its
/// recording (which the library checks alone) and [`memory_beside_recording`]. `png` and
/// `attempts` are `--png` and `--escape`.
pub fn check_memory(
    loaded: &Loaded,
    settings: &Settings,
    png: bool,
    attempts: usize,
) -> Result<()> {
    let scenario = &loaded.scenario;
    let beside = memory_beside_recording(loaded, settings, png, attempts);
    let pngs = if png { " and PNG copies" } else { "" };
    settings
        .check_memory_beside(scenario.links(), scenario.obstacles.len(), beside)
        .map_err(|e| {
            let name = loaded.shown_name();
            CliError::input(format!(
                "{name}: with the run's working memory, its figures and report{pngs}, {e}"
            ))
        })
}

/// An upper bound of the bytes of the program itself: its code and libraries, its stacks, the
/// command line's parser (6 MB peak RSS measured for a run of 3 links).
const PROGRAM_BYTES: f64 = (16 << 20) as f64;

/// An upper bound of the bytes `simulate` holds at once beside the recording: the program, the
/// scenario (and with `--escape attempts` three copies more, and per attempt its states), the
/// run's working memory, and the outputs, all made before the first is written: summary.json,
/// the figures, their PNG copies, and the report's own parts (the page is written from the
/// figures, never whole in memory, as the CSV is from the samples). A sum, although the run's
/// working memory is freed before the outputs are made, so that it holds whatever the allocator
/// reuses.
fn memory_beside_recording(
    loaded: &Loaded,
    settings: &Settings,
    png: bool,
    attempts: usize,
) -> f64 {
    let scenario = &loaded.scenario;
    let (n, q) = (scenario.links(), scenario.obstacles.len());
    let w = scenario.waypoints.len();
    // The first run and the attempts the escape makes, whatever it is asked.
    let attempts = match attempts {
        0 => 0,
        asked => 1 + asked.min(lbcs::simulation::MAX_ESCAPE_ATTEMPTS),
    };
    let copies = if attempts > 0 { 4.0 } else { 1.0 };
    let states = attempts * (3 * (n + 1) + 3 * (w + 1));
    let held = copies * scenario.size_bytes() + 8.0 * states as f64;
    let samples = settings.max_samples();
    let pngs = if png {
        figures::png_bytes_max(loaded, samples)
    } else {
        0.0
    };
    let outputs = output::summary_bytes_max(loaded, attempts)
        + figures::bytes_max(loaded, samples)
        + figures::page_bytes_max(loaded, samples)
        + pngs;
    PROGRAM_BYTES + held + settings.working_bytes(n, q) + outputs
}

/// The trajectory, written first, straight from the samples ([`OutputDir::write_with`]).
const TRAJECTORY: &str = "trajectory.csv";

/// The data file `simulate` writes after the trajectory, before its figures.
const SUMMARY: &str = "summary.json";

/// The figures, each also written as PNG with `--png`.
const FIGURES: [&str; 3] = ["arm.svg", "lyapunov.svg", "joints.svg"];

/// The animated page, after the figures.
const REPORT: &str = "report.html";

/// Every file `simulate` writes, in the order [`output_files`] makes them.
fn output_names(png: bool) -> Vec<String> {
    let pngs = FIGURES
        .iter()
        .filter(|_| png)
        .map(|f| f.replace(".svg", ".png"));
    let names = [TRAJECTORY, SUMMARY]
        .iter()
        .chain(&FIGURES)
        .chain([&REPORT]);
    names.map(|n| n.to_string()).chain(pngs).collect()
}

/// The files `simulate` makes before it writes the first; the trajectory and the report are
/// written straight from the samples and from these figures.
struct Made {
    summary: String,
    /// [`FIGURES`]'s contents.
    figures: [String; 3],
    /// Their PNG copies, with `--png`.
    pngs: Vec<(String, Vec<u8>)>,
}

impl Made {
    /// Writes them after the trajectory, in [`output_names`]' order, with the report between the
    /// figures and the PNGs.
    fn write(
        &self,
        out: &mut OutputDir,
        loaded: &Loaded,
        settings: &Settings,
        run: &Run,
        contacts: &[figures::arm::Contact],
    ) -> Result<()> {
        out.write(SUMMARY, self.summary.as_bytes())?;
        for (name, svg) in FIGURES.iter().zip(&self.figures) {
            out.write(name, svg.as_bytes())?;
        }
        let warnings: Vec<String> = run.warnings.iter().map(ToString::to_string).collect();
        let headline = run.headline();
        let parts = figures::Page {
            outcome: &headline,
            warnings: &warnings,
            figures: &self.figures,
            settings,
        };
        out.write_with(REPORT, |page| {
            figures::write_report(page, loaded, run, contacts, &parts)
        })?;
        for (name, png) in &self.pngs {
            out.write(name, png)?;
        }
        Ok(())
    }
}

/// Every file in [`output_names`] but the trajectory and the report, all made before the first
/// is written.
fn output_files(
    loaded: &Loaded,
    settings: &Settings,
    run: &Run,
    escaped: Option<&Escape>,
    elapsed: Duration,
    contacts: &[figures::arm::Contact],
    fonts: Option<&std::sync::Arc<resvg::usvg::fontdb::Database>>,
) -> Result<Made> {
    let summary = crate::output::summary_json(loaded, settings, run, escaped, elapsed)?;
    let figures = [
        figures::arm_svg(loaded, run, contacts),
        figures::lyapunov_svg(run),
        figures::joints_svg(&loaded.scenario, run),
    ];
    let mut pngs = Vec::new();
    if let Some(fonts) = fonts {
        for (name, svg) in FIGURES.iter().zip(&figures) {
            pngs.push((
                name.replace(".svg", ".png"),
                figures::svg_to_png(svg, fonts)?,
            ));
        }
    }
    Ok(Made {
        summary,
        figures,
        pngs,
    })
}

/// What an escape adds to its last run: the scenario that run ran (its start and waypoint), and
/// every attempt, with why it made no more.
type Escaped = (lbcs::Scenario, Escape);

/// The escape attempts: the last run, with what the escape adds.
fn escape(loaded: &Loaded, settings: &Settings, attempts: usize) -> Result<(Run, Option<Escaped>)> {
    let invalid = |e: lbcs::ScenarioError| CliError::input(format!("{}: {e}", loaded.shown_name()));
    let mut escaped =
        lbcs::simulation::escape(&loaded.scenario, settings, attempts).map_err(invalid)?;
    let mut scenario = loaded.scenario.clone();
    if let [.., previous, last] = &escaped.attempts[..] {
        scenario.initial = previous.run.summary.final_state.clone();
        scenario.waypoints = last.waypoints.clone();
    }
    // The attempts keep their summaries; the one trajectory moves to the run shown, not copied.
    let last = &mut escaped
        .attempts
        .last_mut()
        .expect("one attempt at least")
        .run;
    let trajectory = std::mem::take(&mut last.trajectory);
    let run = Run {
        trajectory,
        ..last.clone()
    };
    Ok((run, Some((scenario, escaped))))
}

/// One line per escape attempt, and why there was no other.
fn print_attempts(escaped: &Escape) {
    for (k, attempt) in escaped.attempts.iter().enumerate() {
        let waypoint = attempt
            .waypoint
            .map_or("the scenario as given".to_string(), |w| {
                format!("waypoint ({:.3}, {:.3}), radius {}", w.a, w.b, w.radius)
            });
        let (start, end) = (attempt.start_time, attempt.run.summary.final_time);
        outln!(
            "attempt {k}:       t = {} to {} with {waypoint}: {} (on the attempt's own clock)",
            Time(start),
            Time(start + end),
            attempt.run.headline()
        );
    }
    outln!("escape ended:    {}", escaped.end);
}

/// The audit's collisions, as the stretches of time the figures mark.
fn contacts(run: &Run) -> Vec<figures::arm::Contact> {
    (run.summary.collisions.iter())
        .map(|c| figures::arm::Contact {
            from: c.start,
            to: c.end,
            obstacle: c.obstacle,
        })
        .collect()
}

/// Runs the simulation, with a progress bar on stderr if it is a terminal and the run takes more
/// than a moment.
fn with_progress(loaded: &Loaded, settings: &Settings, quiet: bool) -> Result<Run> {
    let invalid = |e: lbcs::ScenarioError| CliError::input(format!("{}: {e}", loaded.shown_name()));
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

fn print_summary(loaded: &Loaded, settings: &Settings, run: &Run, elapsed: Duration) {
    let s = &run.summary;
    let geometry = if loaded.builtin {
        " (built-in; start angle, target and obstacles reconstructed)"
    } else {
        ""
    };
    // What happened to the arm comes first.
    outln!("verdict:         {}", run.class());
    outln!("outcome:         {}", run.headline());
    for collision in &s.collisions {
        outln!("collision:       {collision}");
    }
    // The headline leads with it unless a collision does.
    if let (Some(beyond), false) = (s.beyond_travel, s.collisions.is_empty()) {
        outln!("beyond travel:   {beyond}");
    }
    outln!("scenario:        {}{geometry}", loaded.shown_name());
    outln!(
        "integrator:      {}",
        match settings.integrator {
            Integrator::Rk4 { step } => format!("RK4, step {step}"),
            Integrator::DormandPrince { rtol, atol, .. } =>
                format!("Dormand–Prince 5(4), rtol {rtol:e}, atol {atol:e}"),
            _ => settings.integrator.name().to_string(),
        }
    );
    match s.arrival_time {
        Some(t) => outln!("arrival time:    {}", Time(t)),
        None => outln!("arrival time:    — (did not arrive)"),
    }
    outln!(
        "final distance:  {:.4e} to the target centre",
        s.final_distance
    );
    outln!("final L:         {:.4e}", s.final_value);
    for (i, closest) in s.min_clearance.iter().enumerate() {
        outln!(
            "min clearance:   obstacle {i}: {:.4e} ({} at t = {}; the physical arm's closest approach to the edge)",
            closest.clearance,
            closest.part,
            Time(closest.time)
        );
    }
    outln!(
        "min link slack:  retraction S = {:.4e}, extension Q = {:.4e}",
        s.min_retraction,
        s.min_extension
    );
    outln!(
        "work:            {} gradient evaluations, {} accepted and {} rejected steps, {:.2} s",
        run.stats.gradient_evaluations,
        run.stats.accepted_steps,
        run.stats.rejected_steps,
        elapsed.as_secs_f64()
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbcs::simulation::Recording;

    /// paper-rp3's arm as `n` links of the same travel, with distinct gains per link (so that
    /// the files write every one), its obstacle (or none), a waypoint, and a name to escape.
    fn arm_of(n: usize, obstacles: bool) -> Loaded {
        let mut scenario = lbcs::builtin("paper-rp3").unwrap();
        let travel = |k: usize, total: f64| total / n as f64 * (1.0 + 1e-3 * k as f64);
        scenario.arm.r_max = (0..n).map(|k| travel(k, 7.5)).collect();
        scenario.initial.r = (0..n).map(|k| travel(k, 1.8)).collect();
        let gains = &mut scenario.gains;
        for gain in [&mut gains.gamma, &mut gains.upsilon, &mut gains.phi] {
            *gain = (0..n).map(|k| gain[0] * (1.0 + 1e-3 * k as f64)).collect();
        }
        scenario.waypoints = vec![lbcs::Target {
            a: 5.0,
            b: 4.0,
            radius: 0.3,
        }];
        if !obstacles {
            scenario.obstacles.clear();
        }
        Loaded {
            scenario,
            simulation: SimulationFile::default(),
            name: "<a & \"b\"> ".repeat(20),
            description: Some("a description\nof two lines, <&>".repeat(20)),
            builtin: false,
        }
    }

    /// The estimates are upper bounds of what the outputs actually hold, for an arm of many links
    /// (whose figures grow with the links) recorded at every step (whose curves grow with the
    /// samples, up to their thinning), with and without contacts drawn.
    #[test]
    fn the_outputs_stay_within_their_estimates() {
        for (n, obstacles) in [(200, false), (200, true), (3, true)] {
            let loaded = arm_of(n, obstacles);
            let settings = Settings {
                recording: Recording::EveryStep,
                t_final: 3000.0,
                max_steps: 20_000,
                ..Settings::default()
            };
            let run = lbcs::simulation::simulate(&loaded.scenario, &settings).unwrap();
            // Contacts starting at the first 40 samples: a snapshot arm each.
            let contacts: Vec<_> = (run.trajectory.iter().take(if obstacles { 40 } else { 0 }))
                .map(|s| figures::arm::Contact {
                    from: s.t,
                    to: s.t,
                    obstacle: 0,
                })
                .collect();
            let samples = run.trajectory.len() as f64;
            let made = output_files(
                &loaded,
                &settings,
                &run,
                None,
                Duration::ZERO,
                &contacts,
                None,
            )
            .unwrap();
            let bounds = figures::each_bytes_max(&loaded, samples);
            for ((name, svg), bound) in FIGURES.iter().zip(&made.figures).zip(bounds) {
                let size = svg.len() as f64;
                assert!(size <= bound, "n = {n}, {name}: {size} > {bound}");
            }
            let mut page = Vec::new();
            let headline = run.headline();
            let parts = figures::Page {
                outcome: &headline,
                warnings: &[],
                figures: &made.figures,
                settings: &settings,
            };
            figures::write_report(&mut page, &loaded, &run, &contacts, &parts).unwrap();
            let own = (page.len() - made.figures.iter().map(String::len).sum::<usize>()) as f64;
            let bound = figures::page_bytes_max(&loaded, samples);
            assert!(own <= bound, "n = {n}, page: {own} > {bound}");
            let (summary, bound) = (
                made.summary.len() as f64,
                output::summary_bytes_max(&loaded, 0),
            );
            assert!(summary <= bound, "n = {n}, summary: {summary} > {bound}");
        }
    }
}
