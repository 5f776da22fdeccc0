//! Instruction counts of the hot path under callgrind (gungraun, the successor of iai-callgrind):
//! repeatable to the instruction for a given binary whatever else the machine is doing, so a
//! regression shows where criterion's medians are noisy. For n ∈ {1, 3, 16} × q ∈ {1, 4}:
//!
//! * `kernel`: `kernels::dispatch_value_gradient` with the generated obstacle sum, per state;
//! * `control`: `Controller::<N>::control`, per state;
//! * `batch`: `Controller::<N>::control_batch`, over the same states.
//!
//! Each benchmark runs [`STATES`] states once (setup excluded). Needs valgrind and the runner,
//! `cargo install gungraun-runner --version 0.20.0` (README, "Benchmarks"); then
//! `cargo bench --bench instructions`.

use std::hint::black_box;

use gungraun::{library_benchmark, library_benchmark_group, main};
use lbcs::kernels;
use lbcs::{Controller, Globals, Link, Model, Obstacle};
use lbcs::{Coverage, Pose};

/// States per benchmark run.
const STATES: usize = 16;

/// A controller for `N` links and `q` obstacles, and `STATES` states in its domain.
struct Fixture<const N: usize> {
    controller: Controller<N>,
    states: Vec<(f64, [f64; N])>,
}

impl<const N: usize> Fixture<N> {
    /// The paper's arm with `N` links, obstacles of radius 0.5 off the arm's sweep at the states.
    fn new(q: usize) -> Self {
        let (base, r_max) = (4.0, 2.5);
        let links = [Link {
            r_max,
            gamma: 4e-4,
            upsilon: 4e-4,
        }; N];
        let distance = base + 0.5 * r_max * N as f64;
        let globals = Globals {
            base,
            alpha: 0.5,
            a: distance * 0.6,
            b: distance * 0.8,
        };
        // On the far side of the base: the states below sweep θ ∈ [0, 1.5), the obstacles sit
        // at θ ≈ π ± 0.5, never touched.
        let obstacles: Vec<Obstacle<f64>> = (0..q)
            .map(|i| {
                let phi = std::f64::consts::PI + 0.3 * i as f64 - 0.5;
                Obstacle {
                    ox: (base + 1.0) * phi.cos(),
                    oy: (base + 1.0) * phi.sin(),
                    ro: 0.5,
                    beta: 0.01,
                }
            })
            .collect();
        let model = Model {
            links: &links,
            globals: &globals,
            obstacles: &obstacles,
            coverage: Coverage::Prismatic,
        };
        let controller = Controller::<N>::from_model(&model, 1e-3, &[2e-4; N])
            .expect("the fixture's parameters are valid");
        let states: Vec<(f64, [f64; N])> = (0..STATES)
            .map(|i| {
                let r = std::array::from_fn(|k| r_max * (0.2 + 0.6 * ((i + k) % 7) as f64 / 7.0));
                (0.09 * i as f64, r)
            })
            .collect();
        for (theta, r) in &states {
            controller
                .control(*theta, r)
                .expect("every fixture state is in the domain");
        }
        Fixture { controller, states }
    }

    fn kernel(&self) -> f64 {
        let model = self.controller.model();
        let mut sum = 0.0;
        for (theta, r) in &self.states {
            let mut d_r = [0.0; N];
            let obstacles =
                |pose: &Pose<f64>| kernels::obstacle_sum(pose, model.obstacles, model.coverage);
            let result = kernels::dispatch_value_gradient(
                black_box(*theta),
                black_box(r),
                model.links,
                model.globals,
                obstacles,
                &mut d_r,
            );
            black_box(&d_r);
            sum += black_box(&result).map_or(f64::NAN, |r| r.map_or(f64::NAN, |(value, _)| value));
        }
        sum
    }

    fn control(&self) -> f64 {
        let mut sum = 0.0;
        for (theta, r) in &self.states {
            let control = self.controller.control(black_box(*theta), black_box(r));
            sum += black_box(&control)
                .as_ref()
                .map_or(f64::NAN, |c| c.scalars.l_dot);
        }
        sum
    }

    fn batch(&self) -> f64 {
        let mut sum = 0.0;
        for control in self.controller.control_batch(black_box(&self.states)) {
            sum += black_box(&control)
                .as_ref()
                .map_or(f64::NAN, |c| c.scalars.l_dot);
        }
        sum
    }
}

/// One `#[library_benchmark]` per variant and `n`, each run for q = 1 and 4.
macro_rules! benchmarks {
    ($($n:literal => $kernel:ident, $control:ident, $batch:ident;)*) => {$(
        #[library_benchmark]
        #[benches::q(args = [1, 4], setup = Fixture::<$n>::new)]
        fn $kernel(fixture: Fixture<$n>) -> f64 {
            black_box(fixture.kernel())
        }

        #[library_benchmark]
        #[benches::q(args = [1, 4], setup = Fixture::<$n>::new)]
        fn $control(fixture: Fixture<$n>) -> f64 {
            black_box(fixture.control())
        }

        #[library_benchmark]
        #[benches::q(args = [1, 4], setup = Fixture::<$n>::new)]
        fn $batch(fixture: Fixture<$n>) -> f64 {
            black_box(fixture.batch())
        }
    )*};
}

benchmarks! {
    1 => kernel_n1, control_n1, batch_n1;
    3 => kernel_n3, control_n3, batch_n3;
    16 => kernel_n16, control_n16, batch_n16;
}

library_benchmark_group!(
    name = hot_path,
    benchmarks = [
        kernel_n1,
        control_n1,
        batch_n1,
        kernel_n3,
        control_n3,
        batch_n3,
        kernel_n16,
        control_n16,
        batch_n16
    ]
);

main!(library_benchmark_groups = hot_path);
