//! Value+gradient of `L` per state, for n ∈ {1, 2, 3, 4, 6, 8, 12, 16} links × q ∈ {0, 1, 2, 4}
//! obstacles, over a pre-built array of valid states (throughput: one element = one state).
//!
//! Variants, side by side for each `(n, q)`:
//!
//! * `generated`: `Controller::<N>::control` — the generated kernel plus the domain checks, the
//!   obstacle loop and the control law: what a real-time loop pays;
//! * `batch`: `Controller::<N>::control_batch` over the same states, in lanes of
//!   `lbcs::batch::LANES` states (the same results, bit for bit);
//! * `kernel`: the raw generated `kernels::value_gradient_{n}` with the library's obstacle loop
//!   (`kernels::obstacle_sum`);
//! * `value_only`: `Controller::<N>::value`, the generated value-only kernel (plus checks);
//! * `kernel_value`: the raw generated `kernels::value_{n}` (with `kernels::obstacle_value_sum`);
//! * `reference_value`: `reference::value`, the f64 model (with its domain checks), no derivatives;
//! * `num_dual`: `reference::value_gradient`, forward-mode num-dual over the model, `n + 1` passes.
//!   It allocates its result and scratch (three small `Vec`s) on every call: acceptable for a
//!   baseline, and `BENCHMARKS.md` says so beside its figures;
//! * `central_diff`: central differences of `reference::value`, `2(n + 1)` evaluations;
//! * `sin_cos`: `f64::sin_cos` over the same states' θ, the hardware yardstick;
//! * `polynomial_sin_cos`: `lbcs::trig::sin_cos`, the kernels' own (the generator's default).
//!
//! A second group, `any_n`, times the path above `N_MAX` (the kernels for any `n`, one per link
//! and one per pose) for n ∈ {16, 17, 20, 40, 100, 1000} × q ∈ {1, 4}, beside the generated
//! `n = 16`, so that its cost at the boundary and its growth in `n` can be read off:
//!
//! * `control`: `Controller::<N>::control` (generated for n = 16, any-n above);
//! * `kernel`: the raw `kernels::value_gradient_any_n` with the minimal obstacle loop;
//! * `num_dual`: `reference::value_gradient`, the previous path above `N_MAX` (n = 20 only).
//!
//! `cargo bench --bench gradient -- any_n` runs it alone.
//!
//! Every result goes to `black_box` by reference, so that the optimiser neither drops it nor
//! copies it. `benches/summarize.py` turns criterion's estimates into a markdown table.
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > 0.0)` is the domain test that also rejects NaN"
)]

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{
    BenchmarkGroup, BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group,
    criterion_main,
};
use lbcs::kernels::{self, ValueGradient};
use lbcs::{
    Arm, Controller, Coverage, Gains, Globals, JointState, Link, Model, Obstacle, Scenario, Target,
    reference,
};

/// States per configuration.
const STATES: usize = 2048;

/// xorshift64*: small, seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// A random valid scenario with `n` links and `q` obstacles, and `STATES` states in its domain.
struct Case<const N: usize> {
    controller: Controller<N>,
    links: [Link<f64>; N],
    globals: Globals<f64>,
    obstacles: Vec<Obstacle<f64>>,
    states: Vec<(f64, [f64; N])>,
}

impl<const N: usize> Case<N> {
    fn new(q: usize) -> Self {
        let mut rng = Rng::new(0x1bc5 + 1000 * N as u64 + q as u64);
        // The paper's arm and gains (see `lbcs::builtin`), with N links.
        let (base, r_max) = (4.0, 2.5);
        let reach = base + r_max * N as f64;
        let links = [Link {
            r_max,
            gamma: 4e-4,
            upsilon: 4e-4,
        }; N];
        let angle = std::f64::consts::FRAC_PI_4;
        let distance = base + 0.5 * r_max * N as f64;
        let globals = Globals {
            base,
            alpha: 0.5,
            a: distance * angle.cos(),
            b: distance * angle.sin(),
        };
        for _attempt in 0..1000 {
            // Obstacles of radius 0.5 in the arm's workspace, away from the base and the target.
            let obstacles: Vec<Obstacle<f64>> = (0..q)
                .map(|_| {
                    let (rho, phi) = (
                        rng.range(base + 0.6, reach),
                        rng.range(-std::f64::consts::PI, std::f64::consts::PI),
                    );
                    Obstacle {
                        ox: rho * phi.cos(),
                        oy: rho * phi.sin(),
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
            // Rejection sampling with the library's own domain check.
            let mut states = Vec::with_capacity(STATES);
            let mut tries = 0;
            while states.len() < STATES && tries < 100 * STATES {
                tries += 1;
                let theta = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
                let r: [f64; N] = std::array::from_fn(|_| rng.range(0.02 * r_max, 0.98 * r_max));
                if model.check_domain(theta, &r).is_ok()
                    && reference::value(&model, theta, &r).is_ok()
                {
                    states.push((theta, r));
                }
            }
            if states.len() < STATES {
                continue;
            }
            let (theta, r) = states[0];
            let scenario = Scenario {
                waypoints: Vec::new(),
                arm: Arm {
                    base,
                    r_max: vec![r_max; N],
                },
                gains: Gains {
                    alpha: globals.alpha,
                    mu: 0.001,
                    gamma: vec![4e-4; N],
                    upsilon: vec![4e-4; N],
                    phi: vec![2e-4; N],
                },
                target: Target {
                    a: globals.a,
                    b: globals.b,
                    radius: 0.1,
                },
                obstacles: obstacles.clone(),
                coverage: Coverage::Prismatic,
                initial: JointState {
                    theta,
                    r: r.to_vec(),
                },
            };
            let Ok(controller) = Controller::<N>::new(&scenario) else {
                continue;
            };
            // Every state must be accepted by the generated path too.
            if states
                .iter()
                .all(|(t, r)| controller.control(*t, r).is_ok())
            {
                return Case {
                    controller,
                    links,
                    globals,
                    obstacles,
                    states,
                };
            }
        }
        panic!("no valid scenario found for n = {N}, q = {q}");
    }

    fn model(&self) -> Model<'_> {
        self.controller.model()
    }
}

/// Central differences of the f64 reference: `2(n + 1)` evaluations of `reference::value`.
#[inline(always)]
fn central_diff<const N: usize>(model: &Model<'_>, theta: f64, r: &[f64; N]) -> (f64, [f64; N]) {
    let eval = |theta: f64, r: &[f64; N]| reference::value(model, theta, r).unwrap_or(f64::NAN);
    let h = 1e-6;
    let d_theta = (eval(theta + h, r) - eval(theta - h, r)) / (2.0 * h);
    let mut d_r = [0.0; N];
    for (k, d) in d_r.iter_mut().enumerate() {
        let (mut plus, mut minus) = (*r, *r);
        plus[k] += h;
        minus[k] -= h;
        *d = (eval(theta, &plus) - eval(theta, &minus)) / (2.0 * h);
    }
    (d_theta, d_r)
}

/// `Controller::control` at each of `case`'s states, as benchmark `name/id` of `group`.
fn bench_control<const N: usize>(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    id: &str,
    case: &Case<N>,
) {
    group.bench_function(BenchmarkId::new(name, id), |b| {
        b.iter(|| {
            for (theta, r) in &case.states {
                black_box(
                    &case
                        .controller
                        .control(black_box(*theta), black_box(r))
                        .ok(),
                );
            }
        })
    });
}

/// Every variant for one `(n, q)`. The raw kernels come in as closures (static dispatch, inlined).
fn bench_config<const N: usize>(
    c: &mut Criterion,
    q: usize,
    raw_gradient: impl Fn(
        f64,
        &[f64; N],
        &[Link<f64>; N],
        &Globals<f64>,
        &[Obstacle<f64>],
    ) -> Option<ValueGradient<N>>,
    raw_value: impl Fn(f64, &[f64; N], &[Link<f64>; N], &Globals<f64>, &[Obstacle<f64>]) -> Option<f64>,
) {
    let case = Case::<N>::new(q);
    let id = format!("n{N:02}_q{q}");
    let mut group = c.benchmark_group("gradient");
    group.throughput(Throughput::Elements(STATES as u64));
    let states = &case.states;

    bench_control(&mut group, "generated", &id, &case);
    group.bench_function(BenchmarkId::new("batch", &id), |b| {
        b.iter(|| {
            for control in case.controller.control_batch(black_box(states)) {
                black_box(&control.ok());
            }
        })
    });
    group.bench_function(BenchmarkId::new("kernel", &id), |b| {
        b.iter(|| {
            for (theta, r) in states {
                black_box(&raw_gradient(
                    black_box(*theta),
                    black_box(r),
                    &case.links,
                    &case.globals,
                    &case.obstacles,
                ));
            }
        })
    });
    group.bench_function(BenchmarkId::new("value_only", &id), |b| {
        b.iter(|| {
            for (theta, r) in states {
                black_box(&case.controller.value(black_box(*theta), black_box(r)).ok());
            }
        })
    });
    group.bench_function(BenchmarkId::new("kernel_value", &id), |b| {
        b.iter(|| {
            for (theta, r) in states {
                black_box(&raw_value(
                    black_box(*theta),
                    black_box(r),
                    &case.links,
                    &case.globals,
                    &case.obstacles,
                ));
            }
        })
    });
    group.bench_function(BenchmarkId::new("sin_cos", &id), |b| {
        b.iter(|| {
            for (theta, _) in states {
                black_box(&black_box(*theta).sin_cos());
            }
        })
    });
    group.bench_function(BenchmarkId::new("polynomial_sin_cos", &id), |b| {
        b.iter(|| {
            for (theta, _) in states {
                black_box(&lbcs::trig::sin_cos(black_box(*theta)));
            }
        })
    });
    let model = case.model();
    group.bench_function(BenchmarkId::new("reference_value", &id), |b| {
        b.iter(|| {
            for (theta, r) in states {
                black_box(&reference::value(&model, black_box(*theta), black_box(r)).ok());
            }
        })
    });

    // The slow baselines: one iteration is up to a few milliseconds, so sample flat.
    group.sampling_mode(SamplingMode::Flat);
    group.bench_function(BenchmarkId::new("num_dual", &id), |b| {
        b.iter(|| {
            for (theta, r) in states {
                black_box(&reference::value_gradient(&model, black_box(*theta), black_box(r)).ok());
            }
        })
    });
    group.bench_function(BenchmarkId::new("central_diff", &id), |b| {
        b.iter(|| {
            for (theta, r) in states {
                black_box(&central_diff(&model, black_box(*theta), black_box(r)));
            }
        })
    });
    group.finish();
}

/// Stamps `bench_config` for each `n` (a const generic, hence a macro) and each `q`.
macro_rules! configs {
    ($c:ident; $($n:literal => $gradient:ident, $value:ident;)*) => {
        $(
            for q in [0, 1, 2, 4] {
                bench_config::<$n>(
                    $c,
                    q,
                    |theta, r, links, globals, obstacles| {
                        kernels::$gradient(theta, r, links, globals, |pose| {
                            kernels::obstacle_sum(pose, obstacles, Coverage::Prismatic)
                        })
                        .ok()
                    },
                    |theta, r, links, globals, obstacles| {
                        kernels::$value(theta, r, links, globals, |pose| {
                            kernels::obstacle_value_sum(pose, obstacles, Coverage::Prismatic)
                        })
                        .ok()
                    },
                );
            }
        )*
    };
}

fn gradient(c: &mut Criterion) {
    configs! { c;
        1 => value_gradient_1, value_1;
        2 => value_gradient_2, value_2;
        3 => value_gradient_3, value_3;
        4 => value_gradient_4, value_4;
        6 => value_gradient_6, value_6;
        8 => value_gradient_8, value_8;
        12 => value_gradient_12, value_12;
        16 => value_gradient_16, value_16;
    }
}

/// The `any_n` group for one `(n, q)`.
fn bench_any_n<const N: usize>(c: &mut Criterion, q: usize) {
    let case = Case::<N>::new(q);
    let id = format!("n{N:04}_q{q}");
    let mut group = c.benchmark_group("any_n");
    group.throughput(Throughput::Elements(STATES as u64));
    let states = &case.states;
    bench_control(&mut group, "control", &id, &case);
    group.bench_function(BenchmarkId::new("kernel", &id), |b| {
        b.iter(|| {
            let mut d_r = [0.0; N];
            for (theta, r) in states {
                let result = kernels::value_gradient_any_n(
                    black_box(*theta),
                    black_box(r),
                    &case.links,
                    &case.globals,
                    |pose| kernels::obstacle_sum(pose, &case.obstacles, Coverage::Prismatic),
                    &mut d_r,
                );
                black_box(&result.ok());
                black_box(&d_r);
            }
        })
    });
    if N == 20 {
        let model = case.model();
        group.sampling_mode(SamplingMode::Flat);
        group.bench_function(BenchmarkId::new("num_dual", &id), |b| {
            b.iter(|| {
                for (theta, r) in states {
                    black_box(
                        &reference::value_gradient(&model, black_box(*theta), black_box(r)).ok(),
                    );
                }
            })
        });
    }
    group.finish();
}

fn any_n(c: &mut Criterion) {
    for q in [1, 4] {
        bench_any_n::<16>(c, q);
        bench_any_n::<17>(c, q);
        bench_any_n::<20>(c, q);
        bench_any_n::<40>(c, q);
        bench_any_n::<100>(c, q);
        bench_any_n::<1000>(c, q);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(1))
        .sample_size(30)
        // 256 benchmarks: criterion's default 100 000 bootstrap resamples and the plots would
        // take longer than the measurements themselves.
        .nresamples(10_000)
        .without_plots();
    targets = gradient, any_n
}
criterion_main!(benches);
