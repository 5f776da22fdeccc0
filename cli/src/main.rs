//! `lbcs`: simulate scenarios of the Lyapunov-based RPⁿ arm controller, evaluate the controller at
//! a state, validate scenario files and print the build-time generated kernels.
#![forbid(unsafe_code)]
#![warn(clippy::too_many_lines)]
// Output goes through `stdout::{outln, errln}`: a closed pipe ends it quietly, and control
// characters from a file are shown escaped.
#![warn(clippy::print_stdout, clippy::print_stderr)]

mod analyze;
mod commands;
mod error;
mod eval;
mod figures;
mod leg;
mod output;
mod output_dir;
mod simulate;
mod source;
mod stdout;
mod sweep;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use crate::simulate::SimulationOverrides;
use crate::stdout::errln;

/// Lyapunov-based control of an RPⁿ robot arm: simulate, evaluate, validate, generate.
#[derive(Debug, Parser)]
#[command(name = "lbcs", version, about, propagate_version = true)]
#[command(
    after_help = "Examples:\n  lbcs                                # = lbcs simulate: paper-rp3 into out/\n  lbcs simulate                       # the default built-in, paper-rp3, into out/\n  lbcs simulate my.toml --out runs/a\n  lbcs scenarios --show paper-rp4 > rp4.toml\n  lbcs check rp4.toml"
)]
struct Cli {
    /// Without a subcommand, lbcs runs `simulate` on the default built-in (so that `cargo run
    /// --release` shows the method at work).
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate a scenario and write trajectory.csv, summary.json and figures.
    #[command(allow_negative_numbers = true)]
    #[command(
        after_help = "Examples:\n  lbcs simulate                              # paper-rp3 into out/\n  lbcs simulate --builtin paper-rp4 --out /tmp/rp4 --force\n  lbcs simulate my.toml --integrator rk4 --step 0.5 --t-final 2000\n\nExit codes:\n  0  arrived: the end effector reached the target disk (anywhere on the path, also inside a step), and no part of the arm touched an obstacle; with continue_after_arrival, whatever ended the run later short of a failure\n  1  an input error: the scenario, its settings or the output folder\n  2  a usage error on the command line\n  3  ended without arriving, or without a result the arm can follow: trapped in a verified local minimum, stalled, a time or step limit, or the integration failed (the step size underflowed, steps raised L over a stall window, a step left the domain, or the path between steps took a link beyond its travel)\n  4  unsafe: a part of the physical arm collided with an obstacle, or a contact could not be ruled out"
    )]
    Simulate(SimulateArgs),
    /// Evaluate L, its gradient and the controller at one state (JSON out).
    #[command(
        after_help = "Examples:\n  lbcs eval my.toml                          # at the scenario's initial state\n  lbcs eval my.toml --theta 0.3 --r 1,1.2,0.8\n  echo '{\"theta\":0.3,\"r\":[1,1.2,0.8]}' | lbcs eval my.toml --stdin"
    )]
    Eval(EvalArgs),
    /// Find the critical point of L that Newton reaches from a state, and classify it.
    #[command(
        after_help = "Examples:\n  lbcs analyze my.toml                       # from the end of a simulation run\n  lbcs analyze --builtin paper-rp3 --at-start\n  lbcs analyze my.toml --theta 3.9 --r 0.3,0.3,0.3 --json"
    )]
    Analyze(AnalyzeArgs),
    /// Print the generated kernel source exactly as build.rs produces it.
    #[command(allow_negative_numbers = true)]
    #[command(
        after_help = "Examples:\n  lbcs codegen --n 3\n  lbcs codegen --n 4 --stats\n  lbcs codegen --obstacles\n  lbcs codegen --n 3 --hessian"
    )]
    Codegen(CodegenArgs),
    /// List the built-in scenarios, or print one as a scenario file.
    #[command(
        after_help = "Examples:\n  lbcs scenarios\n  lbcs scenarios --show paper-rp3 > rp3.toml"
    )]
    Scenarios(ScenariosArgs),
    /// Run a scenario over a grid or a random sample of its parameters, in parallel: sweep.csv,
    /// summary.json and map.svg (the outcome of every point). Resumes an interrupted sweep.
    #[command(allow_negative_numbers = true)]
    #[command(
        after_help = "Examples:\n  lbcs sweep --base paper-rp3 --axis target.a=2:8:61 --axis target.b=2:8:61 --out /tmp/sweep\n  lbcs sweep --axis gains.mu=1e-4:1e-2:9:log --axis gains.phi=1e-4,2e-4,4e-4 --jobs 2\n  lbcs sweep my-sweep.toml --out runs/mu --fresh\n\nA sweep file:\n  base = \"paper-rp3\"            # or base_file = \"my.toml\"\n  [[axis]]\n  path = \"target.a\"\n  range = { start = 2, stop = 8, steps = 61 }   # log = true for a geometric range\n  [[axis]]\n  path = \"obstacles[0].beta\"\n  values = [0.005, 0.01, 0.02]\n  [simulation]\n  t_final = 20000\n\nExit codes:\n  0  every point ran, whatever its outcome: the outcomes are the map (sweep.csv, summary.json's counts)\n  1  an input error: the sweep, its base scenario or the output folder\n  2  a usage error on the command line\n  130  stopped by Ctrl-C, SIGTERM or SIGHUP; the finished rows are kept, and the same command resumes"
    )]
    Sweep(sweep::SweepArgs),
    /// Validate a scenario file: print every error and warning.
    #[command(after_help = "Examples:\n  lbcs check my.toml\n  lbcs check --builtin paper-rp4")]
    Check(CheckArgs),
}

/// Where a scenario comes from: a file, or a built-in by name.
#[derive(Debug, Args)]
struct SourceArgs {
    /// A scenario file (.toml or .json).
    #[arg(value_name = "FILE", conflicts_with = "builtin")]
    file: Option<PathBuf>,
    /// A built-in scenario (see `lbcs scenarios`).
    #[arg(long, value_name = "NAME")]
    builtin: Option<String>,
}

#[derive(Debug, Args)]
struct SimulateArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// The output folder (created if missing).
    #[arg(long, short, value_name = "DIR", default_value = "out")]
    out: PathBuf,
    /// Replace files in DIR that lbcs did not write, or that changed since (never a symbolic link).
    #[arg(long)]
    force: bool,
    /// Also write PNG copies of the figures (needs a TrueType font on the system).
    #[arg(long)]
    png: bool,
    /// Do not print the summary or a progress bar.
    #[arg(long, short)]
    quiet: bool,
    /// When the run ends trapped, place a waypoint past the blocking obstacle and continue, up to
    /// K times, at most 17: each attempt doubles the waypoint's margin, up to its cap
    /// (`lbcs::simulation::escape`). The outputs show the last attempt.
    #[arg(long, value_name = "K", default_value_t = 0)]
    escape: usize,
    #[command(flatten)]
    overrides: SimulationOverrides,
}

#[derive(Debug, Args)]
struct EvalArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// θ of the state (default: the scenario's initial θ).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "stdin")]
    theta: Option<f64>,
    /// r_k of the state, comma-separated (default: the scenario's initial r).
    #[arg(
        long,
        value_delimiter = ',',
        action = clap::ArgAction::Set,
        allow_hyphen_values = true,
        conflicts_with = "stdin"
    )]
    r: Option<Vec<f64>>,
    /// With waypoints, the leg of the route to evaluate in: i drives to waypoints[i], the last to
    /// the target (default: the leg a run starting at the state drives on).
    #[arg(long)]
    leg: Option<usize>,
    /// Read one JSON state per line ({"theta": .., "r": [..]}, optionally "leg": i) and write one
    /// JSON result per line.
    #[arg(long)]
    stdin: bool,
}

#[derive(Debug, Args)]
struct AnalyzeArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// θ of the start (default: the end of a simulation run; with --r alone, the initial θ).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "at_start")]
    theta: Option<f64>,
    /// r_k of the start, comma-separated (default as for --theta).
    #[arg(
        long,
        value_delimiter = ',',
        action = clap::ArgAction::Set,
        allow_hyphen_values = true,
        conflicts_with = "at_start"
    )]
    r: Option<Vec<f64>>,
    /// Start from the scenario's initial state instead of the end of a run.
    #[arg(long)]
    at_start: bool,
    /// With waypoints, the leg of the route whose L is analysed: i drives to waypoints[i], the
    /// last to the target (default: the leg the run ends on, or that a run from the given state
    /// drives on).
    #[arg(long)]
    leg: Option<usize>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct CodegenArgs {
    /// The number of prismatic links, 1 to 256 (1 to 64 with --hessian).
    #[arg(long, short, required_unless_present = "obstacles", value_parser = commands::link_count)]
    n: Option<usize>,
    /// Also print the kernels' operation counts (as comments after the source).
    #[arg(long)]
    stats: bool,
    /// Print the obstacle kernels instead (both coverage modes).
    #[arg(long, conflicts_with = "n")]
    obstacles: bool,
    /// Print the Hessian kernels (value, gradient and Hessian) instead.
    #[arg(long)]
    hessian: bool,
}

#[derive(Debug, Args)]
struct ScenariosArgs {
    /// Print this built-in as a TOML scenario file.
    #[arg(long, value_name = "NAME")]
    show: Option<String>,
}

#[derive(Debug, Args)]
struct CheckArgs {
    #[command(flatten)]
    source: SourceArgs,
}

fn main() -> ExitCode {
    let command = match Cli::parse().command {
        Some(command) => command,
        None => match Cli::parse_from(["lbcs", "simulate"]).command {
            Some(command) => command,
            None => return ExitCode::from(2),
        },
    };
    let result = match command {
        Command::Simulate(args) => source::load(
            args.source.file.as_deref(),
            args.source.builtin.as_deref(),
            true,
        )
        .and_then(|loaded| {
            simulate::run(
                &loaded,
                &simulate::Options {
                    out: args.out,
                    force: args.force,
                    png: args.png,
                    quiet: args.quiet,
                    escape: args.escape,
                    overrides: args.overrides,
                },
            )
        }),
        Command::Eval(args) => source::load(
            args.source.file.as_deref(),
            args.source.builtin.as_deref(),
            false,
        )
        .and_then(|loaded| eval::run(&loaded, args.theta, args.r, args.leg, args.stdin)),
        Command::Analyze(args) => source::load(
            args.source.file.as_deref(),
            args.source.builtin.as_deref(),
            false,
        )
        .and_then(|loaded| {
            let start = match (args.at_start, args.theta, args.r) {
                (true, ..) => analyze::Start::Initial,
                (false, None, None) => analyze::Start::EndOfRun,
                (false, theta, r) => analyze::Start::State { theta, r },
            };
            analyze::run(&loaded, start, args.leg, args.json)
        }),
        Command::Codegen(args) => {
            commands::codegen(args.n, args.stats, args.obstacles, args.hessian)
        }
        Command::Scenarios(args) => commands::scenarios(args.show.as_deref()),
        Command::Sweep(args) => sweep::run(args),
        Command::Check(args) => {
            commands::check(args.source.file.as_deref(), args.source.builtin.as_deref())
        }
    };
    match result.and_then(|code| stdout::finish().map(|()| code)) {
        Ok(code) => code,
        Err(error) => {
            errln!("lbcs: error: {error}");
            ExitCode::from(error.exit_code())
        }
    }
}
