//! The cost of `lbcs::sweep`'s machinery against a plain loop over `simulate`, on the same 4 × 4
//! target grid of `paper-rp3` as `benches/sweep.rs`, on one worker thread.
//!
//! * `cargo run --release --example sweep_overhead` alternates the two, 21 rounds each, and prints
//!   the median wall time per run of each and their ratio.
//! * `sweep_overhead plain` or `sweep_overhead sweep` makes one pass, for an instruction count
//!   that does not depend on the machine's load:
//!   `valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/sweep_overhead sweep`
//!   (callgrind counts every thread: the sweep's worker and pool included).

use std::hint::black_box;
use std::num::NonZeroUsize;
use std::time::Instant;

use lbcs::builtin;
use lbcs::simulation::{Settings, simulate};
use lbcs::sweep::{Axis, MAX_POINTS, RunOptions, Sampling, Sweep, Values};

fn grid() -> Result<Sweep, lbcs::sweep::SweepError> {
    let range = |start, stop| Values::Range {
        start,
        stop,
        steps: 4,
        log: false,
    };
    let axes = vec![
        Axis::new("target.a", range(3.0, 6.0))?,
        Axis::new("target.b", range(3.0, 6.0))?,
    ];
    let base = builtin("paper-rp3").expect("a built-in scenario");
    Sweep::new(base, Settings::default(), axes, Sampling::Grid, MAX_POINTS)
}

/// One pass of the plain loop: the scenarios are built before, as a hand-written loop would.
fn plain(sweep: &Sweep, scenarios: &[lbcs::Scenario]) {
    for scenario in scenarios {
        let _ = black_box(simulate(black_box(scenario), sweep.settings()));
    }
}

/// One pass of the sweep on one worker thread.
fn swept(sweep: &Sweep) -> Result<usize, lbcs::sweep::SweepError> {
    let options = RunOptions {
        jobs: NonZeroUsize::new(1),
        ..RunOptions::default()
    };
    Ok(black_box(sweep.run(options)?.count()))
}

fn median(mut seconds: Vec<f64>) -> f64 {
    seconds.sort_by(f64::total_cmp);
    seconds[seconds.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sweep = grid()?;
    let scenarios: Vec<_> = (0..sweep.len())
        .filter_map(|i| sweep.scenario(&sweep.point(i)?).ok())
        .collect();
    match std::env::args().nth(1).as_deref() {
        Some("plain") => plain(&sweep, &scenarios),
        Some("sweep") => {
            swept(&sweep)?;
        }
        Some(other) => return Err(format!("unknown mode `{other}`: plain or sweep").into()),
        None => {
            let (mut loop_times, mut sweep_times) = (Vec::new(), Vec::new());
            for _ in 0..21 {
                let started = Instant::now();
                plain(&sweep, &scenarios);
                loop_times.push(started.elapsed().as_secs_f64());
                let started = Instant::now();
                swept(&sweep)?;
                sweep_times.push(started.elapsed().as_secs_f64());
            }
            let runs = sweep.len() as f64;
            let (a, b) = (median(loop_times), median(sweep_times));
            println!(
                "{} runs per pass; median per run: plain loop {:.3} ms, sweep {:.3} ms \
                 (sweep / loop = {:.3})",
                sweep.len(),
                1e3 * a / runs,
                1e3 * b / runs,
                b / a
            );
        }
    }
    Ok(())
}
