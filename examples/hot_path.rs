//! Runs the hot path a given number of times, for instruction counts under callgrind
//! (`benches/instructions.sh`): deterministic where wall-clock medians on a shared machine are not.
//!
//! `cargo run --release --example hot_path -- CASE MODE CALLS`, with CASE one of `n1q1`, `n3q1`,
//! `n16q0`, `n16q1`, `n16q4` (generated kernels), `n17q1`, `n20q1`, `n20q4`, `n100q1`, `n1000q1`, `n1000q4`
//! (the kernels for any `n`) and MODE `control` (one `Controller::control` per call) or `batch` (`control_batch`
//! over CALLS states).

use std::hint::black_box;
use std::process::ExitCode;

use lbcs::{Controller, Coverage, Globals, Link, Model, Obstacle};

/// The paper's gains on `N` links of travel 2.5 and `q` obstacles behind the base (clear of every
/// state below), so that every call takes the full path: links, obstacles, control law.
fn controller<const N: usize>(q: usize) -> Controller<N> {
    let links = [Link {
        r_max: 2.5,
        gamma: 4e-4,
        upsilon: 4e-4,
    }; N];
    let globals = Globals {
        base: 4.0,
        alpha: 0.5,
        a: 0.0,
        b: 6.5,
    };
    let obstacles: Vec<Obstacle<f64>> = (0..q)
        .map(|i| Obstacle {
            ox: -6.0 + 0.3 * i as f64,
            oy: -5.0 - 0.7 * i as f64,
            ro: 0.5,
            beta: 0.01,
        })
        .collect();
    let model = Model {
        links: &links,
        globals: &globals,
        obstacles: &obstacles,
        coverage: Coverage::Prismatic,
    };
    Controller::from_model(&model, 1e-3, &[2e-4; N]).expect("valid parameters")
}

fn run<const N: usize>(q: usize, batch: bool, calls: usize) {
    let controller = controller::<N>(q);
    let states: Vec<(f64, [f64; N])> = (0..calls)
        .map(|i| {
            (
                0.3 + 0.4 * i as f64 / calls as f64,
                [0.2 + 2.0 * ((i * 7919) % 2048) as f64 / 2048.0; N],
            )
        })
        .collect();
    let sum = measured_loop(&controller, black_box(&states), batch);
    assert!(sum.is_finite(), "every state is inside the domain");
}

/// The measured part (callgrind's `--toggle-collect` names it; no function of lbcs has this name):
/// `Σ L̇` over the states, each whole `Control` passed through `black_box` (by reference, so that
/// it is not copied) as a real loop would use every velocity.
#[inline(never)]
fn measured_loop<const N: usize>(
    controller: &Controller<N>,
    states: &[(f64, [f64; N])],
    batch: bool,
) -> f64 {
    let mut sum = 0.0;
    if batch {
        for control in controller.control_batch(states) {
            sum += black_box(&control)
                .as_ref()
                .map_or(f64::NAN, |c| c.scalars.l_dot);
        }
    } else {
        for (theta, r) in states {
            let control = controller.control(black_box(*theta), black_box(r));
            sum += black_box(&control)
                .as_ref()
                .map_or(f64::NAN, |c| c.scalars.l_dot);
        }
    }
    sum
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [case, mode, calls] = args.as_slice() else {
        eprintln!(
            "usage: hot_path n1q1|n3q1|n16q0|n16q1|n16q4|n17q1|n20q1|n20q4|n100q1|n1000q1|n1000q4 control|batch CALLS"
        );
        return ExitCode::from(2);
    };
    let (Ok(calls), batch) = (calls.parse::<usize>(), mode == "batch") else {
        eprintln!("hot_path: CALLS must be a number, got {calls:?}");
        return ExitCode::from(2);
    };
    match case.as_str() {
        "n1q1" => run::<1>(1, batch, calls),
        "n3q1" => run::<3>(1, batch, calls),
        "n16q0" => run::<16>(0, batch, calls),
        "n16q1" => run::<16>(1, batch, calls),
        "n16q4" => run::<16>(4, batch, calls),
        // Above N_MAX: the kernels for any n.
        "n17q1" => run::<17>(1, batch, calls),
        "n20q1" => run::<20>(1, batch, calls),
        "n20q4" => run::<20>(4, batch, calls),
        "n100q1" => run::<100>(1, batch, calls),
        "n1000q1" => run::<1000>(1, batch, calls),
        "n1000q4" => run::<1000>(4, batch, calls),
        _ => {
            eprintln!("hot_path: unknown case {case:?}");
            return ExitCode::from(2);
        }
    }
    ExitCode::SUCCESS
}
