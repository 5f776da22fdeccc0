//! `lbcs sweep`: a scenario over a grid (or a random sample) of its parameters, in parallel, into
//! `sweep.csv`, `summary.json` and `map.svg`. Interrupted sweeps resume where they stopped.

mod definition;
mod map;
mod record;
mod table;

use std::io::IsTerminal;
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::Args;
use lbcs::sweep::{MAX_POINTS, RunOptions, Sampling, Sweep, SweepError, Values};

use crate::error::{CliError, Result};
use crate::figures;
use crate::output_dir::{Journal, OutputDir};
use crate::simulate::SimulationOverrides;
use crate::stdout::{errln, outln};
use definition::Resolved;
use table::Row;

/// The sweep's journal of results, in the output folder.
const CSV: &str = "sweep.csv";

/// The exit code of a sweep stopped by Ctrl-C (128 + SIGINT, as shells report it).
pub const INTERRUPTED: u8 = 130;

/// `lbcs sweep`'s arguments.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// A sweep file (TOML): `base` or `base_file`, `[[axis]]` tables, optional `samples`, `seed`
    /// and `[simulation]`.
    #[arg(value_name = "FILE", conflicts_with_all = ["base", "base_file", "axes", "samples", "seed"])]
    pub file: Option<PathBuf>,
    /// A built-in scenario as the base (default: paper-rp3).
    #[arg(long, value_name = "NAME", conflicts_with = "base_file")]
    pub base: Option<String>,
    /// A scenario file as the base.
    #[arg(long, value_name = "FILE")]
    pub base_file: Option<PathBuf>,
    /// An axis: PATH=START:STOP:STEPS (add :log for a geometric range) or PATH=V1,V2,….
    #[arg(long = "axis", value_name = "PATH=SPEC", allow_hyphen_values = true)]
    pub axes: Vec<String>,
    /// Random points instead of the grid.
    #[arg(long, value_name = "N")]
    pub samples: Option<usize>,
    /// The seed of --samples (default 0x5EED = 24301).
    #[arg(long, requires = "samples")]
    pub seed: Option<u64>,
    /// The output folder (created if missing).
    #[arg(long, short, value_name = "DIR", default_value = "out/sweep")]
    pub out: PathBuf,
    /// Worker threads, at most 1024 (default: every core; never more than the points).
    #[arg(long, short)]
    pub jobs: Option<NonZeroUsize>,
    /// Overwrite files in DIR even if lbcs did not write them.
    #[arg(long)]
    pub force: bool,
    /// Start over instead of resuming from DIR/sweep.csv.
    #[arg(long)]
    pub fresh: bool,
    /// The most points allowed.
    #[arg(long, value_name = "N", default_value_t = MAX_POINTS)]
    pub max_points: usize,
    /// Also write map.png (needs a TrueType font on the system).
    #[arg(long)]
    pub png: bool,
    /// No progress bar and no summary.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub overrides: SimulationOverrides,
}

/// Runs `lbcs sweep`.
pub fn run(args: SweepArgs) -> Result<ExitCode> {
    let resolved = definition::resolve(&args)?;
    // Before anything is written: a refused run leaves the folder as it was.
    check_it_can_run(&args, &resolved)?;
    let fonts = if args.png {
        Some(figures::png_support()?)
    } else {
        None
    };
    let sweep = &resolved.sweep;
    // The settings are the same at every point: their warnings, once, as `simulate` prints them.
    for warning in sweep.settings().warnings() {
        errln!("lbcs: warning: {}: {warning}", resolved.base.shown_name());
    }
    let csv_path = args.out.join(CSV);
    // sweep.csv is the sweep's own journal, appended as points finish (see `previous_rows`); it,
    // the summary and the map all go through the output folder's rules.
    let map = sweep.axes().len() <= 2;
    if !map {
        let axes = sweep.axes().len();
        errln!("lbcs: note: no map.svg for {axes} axes (a map shows one or two); see sweep.csv");
    }
    let names: Vec<String> = ["summary.json", "map.svg", "map.png"]
        .iter()
        .filter(|n| (map || !n.starts_with("map")) && (fonts.is_some() || !n.ends_with("png")))
        .map(|n| n.to_string())
        .collect();
    let mut out = OutputDir::plan_with_journals(&args.out, &names, &[CSV.to_string()], args.force)?;
    for note in out.notes() {
        errln!("lbcs: note: {note}");
    }
    let previous = previous_rows(&args, &resolved, &out)?;
    // The journal before the record: a run stopped between the two leaves either the old rows
    // beside their own record, or a journal with no rows.
    let (kept, mut rows) = match previous {
        Some(Previous { rows, kept }) => (Some(kept), rows),
        None => (None, Vec::new()),
    };
    let todo = missing_points(sweep.len(), &mut rows, args.max_points)?;
    let mut journal = match kept {
        Some(kept) => out.resume_journal(CSV, kept.as_bytes())?,
        None => out.start_journal(CSV, table::header_line(sweep)?.as_bytes())?,
    };
    let already = rows.len();
    let started = Instant::now();
    // The record `record::check` compares a resumed sweep with: written before the first row.
    let context = |complete, ran| table::Context {
        definition: record::definition(&resolved),
        base_name: &resolved.base.name,
        base_scenario: record::base_scenario(&resolved),
        complete,
        ran,
        wall_time: started.elapsed().as_secs_f64(),
    };
    let summary = table::summary(sweep, &rows, &context(false, 0))?;
    out.write("summary.json", summary.as_bytes())?;

    evaluate(&args, sweep, todo, &mut journal, &mut rows, started)?;
    let ran = rows.len() - already;
    let complete = rows.len() == sweep.len();
    rows.sort_by_key(|r| r.index);

    let summary = table::summary(sweep, &rows, &context(complete, ran))?;
    let title = format!("{}: outcome of {} points", resolved.base.name, sweep.len());
    let map = map::map_svg(sweep, &rows, &title);
    let written = finish(out, &journal, &summary, map, fonts.as_ref())?;
    if !args.quiet {
        report(sweep, &rows, ran, already, started.elapsed().as_secs_f64());
        outln!("wrote {} and {}", csv_path.display(), written);
    }
    if complete {
        Ok(ExitCode::SUCCESS)
    } else {
        errln!(
            "lbcs: interrupted: {} of {} points done; run the same command again to resume",
            rows.len(),
            sweep.len()
        );
        Ok(ExitCode::from(INTERRUPTED))
    }
}

/// What refuses a sweep before anything is written: more points at once than the memory limit
/// holds (a default that is only lowered gets a note), or no valid point at all.
fn check_it_can_run(args: &SweepArgs, resolved: &definition::Resolved) -> Result<()> {
    let sweep = &resolved.sweep;
    let (options, points) = (run_options(args, sweep, Arc::default()), sweep.len());
    let threads = (sweep.threads(points, &options)).map_err(|e| sweep_error(args, e))?;
    if let Err(error) = sweep.first_valid_point() {
        return Err(CliError::input(format!(
            "{}: no point of the sweep is a valid scenario; point 0: {error}",
            resolved.base.shown_name()
        )));
    }
    for axis in sweep.axes() {
        if let Values::List(list) = axis.values()
            && let Some(twice) = repeated(list)
        {
            let effect = match sweep.sampling() {
                Sampling::Grid => "each runs, as its own point, and the map draws them in one cell",
                Sampling::Random { .. } => "random points draw it more often than the others",
            };
            errln!(
                "lbcs: note: {} lists {twice} more than once: {effect}",
                axis.path()
            );
        }
    }
    let default = options.threads(points).unwrap_or(threads);
    if threads < default {
        errln!(
            "lbcs: note: {threads} at a time, not {default} (one point per thread): \
             simulation.memory_limit = {} bytes holds {threads} runs of about {:.0} bytes \
             beside the sweep's table (about {:.0} bytes)",
            sweep.settings().memory_limit,
            sweep.point_bytes().ceil(),
            sweep.kept_bytes(&options).ceil()
        );
    }
    Ok(())
}

/// A value that `list` holds more than once, if any.
fn repeated(list: &[f64]) -> Option<f64> {
    let mut sorted = list.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.windows(2).find(|w| w[0] == w[1]).map(|w| w[0])
}

/// Writes the final summary and the map (and its PNG), records the journal as it stands, and
/// marks the folder complete: returns what was written.
fn finish(
    mut out: OutputDir,
    journal: &Journal,
    summary: &str,
    map: Option<String>,
    fonts: Option<&Arc<resvg::usvg::fontdb::Database>>,
) -> Result<String> {
    out.write("summary.json", summary.as_bytes())?;
    if let Some(svg) = map {
        out.write("map.svg", svg.as_bytes())?;
        if let Some(fonts) = fonts {
            out.write("map.png", &figures::svg_to_png(&svg, fonts)?)?;
        }
    }
    out.record(CSV, journal)?;
    out.finish()
}

/// The points of a sweep of `len` points that `rows` (sorted here by point) lacks, in order.
/// This list is the only allocation sized by the sweep rather than by the work done, so it is
/// reserved fallibly: a sweep whose list does not fit in memory is an error naming `--max-points`
/// (the cap that let it through), not an abort.
fn missing_points(len: usize, rows: &mut [Row], max_points: usize) -> Result<Vec<usize>> {
    rows.sort_by_key(|r| r.index);
    let count = len.saturating_sub(rows.len());
    let mut todo = Vec::new();
    todo.try_reserve_exact(count).map_err(|_| {
        CliError::input(format!(
            "--max-points {max_points}: the {count} points still to run need a list of {} bytes, \
             more than can be allocated; make the sweep smaller (fewer steps or samples)",
            u128::from(count as u64) * std::mem::size_of::<usize>() as u128
        ))
    })?;
    let mut done = rows.iter().map(|r| r.index).peekable();
    for i in 0..len {
        if done.next_if_eq(&i).is_none() {
            todo.push(i);
        }
    }
    Ok(todo)
}

/// Runs the points `todo` and appends each to `journal` (and to `rows`) as it finishes, with a
/// progress bar; Ctrl-C ends it early.
fn evaluate(
    args: &SweepArgs,
    sweep: &Sweep,
    todo: Vec<usize>,
    journal: &mut Journal,
    rows: &mut Vec<Row>,
    started: Instant,
) -> Result<()> {
    let already = rows.len();
    let cancel = Arc::new(AtomicBool::new(false));
    watch_ctrl_c(&cancel, args.quiet);
    let bar = progress_bar(sweep.len(), already, args.quiet);
    let results = sweep
        .run_points(todo, run_options(args, sweep, cancel))
        .map_err(|e| sweep_error(args, e))?;
    for result in results {
        let row = Row::of(&result);
        table::append(journal, &row)?;
        rows.push(row);
        if let Some(bar) = &bar {
            // indicatif's own rate and ETA would count the resumed rows as instant progress.
            let rate = (rows.len() - already) as f64 / started.elapsed().as_secs_f64();
            let eta = (sweep.len() - rows.len()) as f64 / rate;
            bar.inc(1);
            bar.set_message(format!(
                "{rate:.0} points/s · ETA {} · {}",
                indicatif::HumanDuration(std::time::Duration::from_secs_f64(eta.min(1e9))),
                count_line(rows)
            ));
        }
    }
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    Ok(())
}

fn run_options(args: &SweepArgs, sweep: &Sweep, cancel: Arc<AtomicBool>) -> RunOptions {
    RunOptions {
        jobs: args.jobs,
        cancel,
        kept_per_point: table::row_bytes(sweep),
    }
}

/// A refused run: too many threads asked for by `--jobs` is a usage error naming the flag (the
/// library names its own field), and from `RAYON_NUM_THREADS` an input error naming that; more
/// points at once than `simulation.memory_limit` holds is an input error. Any other error of a
/// sweep that [`definition::resolve`] accepted is a bug.
fn sweep_error(args: &SweepArgs, error: SweepError) -> CliError {
    match error {
        SweepError::TooManyJobs { jobs, max, .. } if args.jobs.is_some() => {
            CliError::usage(format!(
                "--jobs {jobs}: more than the {max} worker threads a sweep may run; a point is \
                 CPU-bound, so threads beyond the cores only cost memory and switching: give at \
                 most {max}, or \
                 leave --jobs out for one per core"
            ))
        }
        // More jobs than fit: the flag that asked for them.
        SweepError::MemoryLimit { fit, .. } => match args.jobs.filter(|_| fit > 0) {
            Some(jobs) => CliError::input(format!("--jobs {jobs}: {error}")),
            None => CliError::input(error.to_string()),
        },
        SweepError::TooManyJobs { .. } => CliError::input(error.to_string()),
        SweepError::TableTooLarge { .. } => match args.max_points {
            MAX_POINTS => CliError::input(error.to_string()),
            raised => CliError::input(format!("--max-points {raised}: {error}")),
        },
        _ => CliError::internal(error.to_string()),
    }
}

/// The rows a resumed sweep reuses, and the journal's text to keep.
struct Previous {
    rows: Vec<Row>,
    /// `sweep.csv` as it was, less a last line cut off by an interruption (it is run again).
    kept: String,
}

/// The rows already in `DIR/sweep.csv` when resuming: none with `--fresh`, without a journal of
/// lbcs's, or with one that holds no row. Rows are reused only from the same sweep
/// ([`record::check`]) and only if each is its point's ([`table::read`]). Nothing is written.
fn previous_rows(
    args: &SweepArgs,
    resolved: &Resolved,
    out: &OutputDir,
) -> Result<Option<Previous>> {
    if args.fresh {
        return Ok(None);
    }
    let Some(mut text) = out.read_journal(CSV)? else {
        return Ok(None);
    };
    if !has_rows(&text) {
        return Ok(None);
    }
    record::check(&args.out, out, resolved)?;
    let origin = args.out.join(CSV).display().to_string();
    let (rows, whole) = table::read(&text, &resolved.sweep, &origin)?;
    if !whole {
        text.truncate(text.rfind('\n').map_or(0, |i| i + 1));
    }
    Ok(Some(Previous { rows, kept: text }))
}

/// Whether `text` (a `sweep.csv`) holds anything past its header line: rows, which may be
/// reused only by the sweep that produced them.
fn has_rows(text: &str) -> bool {
    text.split_once('\n')
        .is_some_and(|(_, rest)| !rest.trim().is_empty())
}

/// Ctrl-C (or SIGTERM, SIGHUP: a scheduler's stop) sets `cancel` (the runs in progress finish,
/// and their rows are kept); a second one quits at once (every finished row is already on disk).
/// A repeat within [`SAME_STOP`] of the first is the same stop: `timeout` and job schedulers
/// signal the process and then its whole group, so one stop arrives twice.
fn watch_ctrl_c(cancel: &Arc<AtomicBool>, quiet: bool) {
    let flag = cancel.clone();
    let first = std::sync::OnceLock::new();
    let handler = move || {
        let now = Instant::now();
        let first = *first.get_or_init(|| now);
        if flag.swap(true, Ordering::SeqCst) {
            if now.duration_since(first) >= SAME_STOP {
                std::process::exit(i32::from(INTERRUPTED));
            }
            return;
        }
        if !quiet {
            errln!("\nlbcs: stopping after the runs in progress (Ctrl-C again to quit now)");
        }
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        errln!("lbcs: warning: Ctrl-C will not stop the sweep cleanly: {e}");
    }
}

/// How soon after a stop a second signal is still that stop, not a second Ctrl-C: far longer
/// than a process group's signals take to arrive, far shorter than a person's second press.
const SAME_STOP: std::time::Duration = std::time::Duration::from_millis(250);

fn progress_bar(total: usize, done: usize, quiet: bool) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(total as u64).with_position(done as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "[{elapsed_precise}] {wide_bar} {pos}/{len} · {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(bar)
}

/// `arrived 120, stalled 3, invalid 12`: the classes seen so far.
fn count_line(rows: &[Row]) -> String {
    let counts = table::counts(rows);
    let seen: Vec<String> = counts
        .iter()
        .filter(|&(_, &n)| n > 0)
        .map(|(name, n)| format!("{name} {n}"))
        .collect();
    seen.join(", ")
}

fn report(sweep: &Sweep, rows: &[Row], ran: usize, already: usize, seconds: f64) {
    let shape = match sweep.sampling() {
        Sampling::Grid => sweep
            .axes()
            .iter()
            .map(|a| format!("{} × {}", a.path(), a.len()))
            .collect::<Vec<_>>()
            .join(", "),
        Sampling::Random { count, seed } => format!("{count} random points, seed {seed}"),
    };
    outln!("sweep:    {} points ({shape})", sweep.len());
    let rate = if seconds > 0.0 {
        ran as f64 / seconds
    } else {
        0.0
    };
    outln!(
        "ran:      {ran} points in {seconds:.2} s ({rate:.1} points/s){}",
        if already > 0 {
            format!("; {already} were already done")
        } else {
            String::new()
        }
    );
    outln!("outcomes: {}", count_line(rows));
}
