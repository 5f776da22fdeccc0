//! Property tests of the Hessian of `L`.
//!
//! For every generated `n` (1..=`HESSIAN_N_MAX`, through [`Controller<N>`] and [`DynController`])
//! and for the path for any `n` above it (17, 18, 29, 40), on random valid scenes with
//! 0..=5 obstacles in all three closest-point regimes, both coverage modes, states near the
//! barriers included:
//!
//! 1. the Hessian is exactly symmetric, and the value and gradient that come with it equal the
//!    controller's bit for bit;
//! 2. it equals an independent second-order num-dual evaluation of the model (one `HyperDual64`
//!    pass per entry, written here), to 1e-9 relative to its max-norm (1e-6 near a barrier,
//!    where the cancellation in `W_i` or `Q_k` magnifies rounding);
//! 3. away from barriers and clamp kinks, it equals central differences of the generated
//!    gradient, to 1e-5 relative to its max-norm;
//! 4. at the target set (end effector at the target centre) `L = 0`, `∇L = 0` and the Hessian has
//!    exactly two positive eigenvalues and `n − 1` that vanish (`L = 0` on an
//!    `(n − 1)`-dimensional manifold of configurations);
//! 5. a generated kernel with one second-derivative term dropped (the generator's
//!    `HessianObstacleCross` mutant) is caught by property 2.
//!
//! `PROPTEST_CASES` sets the case count (256 when unset). A deep run:
//! `PROPTEST_CASES=20000 cargo test --release --test hessian`.

use std::f64::consts::PI;

mod common;

use approx::abs_diff_eq;
use lbcs::kernels::{self, HESSIAN_N_MAX, obstacle_hessian_sum};
use lbcs::{
    Controller, Coverage, DomainError, DynController, Globals, Link, Model, Obstacle, Pose,
};
use nalgebra::{DMatrix, SymmetricEigen};
use num_dual::HyperDual64;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Where an obstacle's centre lies relative to the covered segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Regime {
    /// The foot of the perpendicular lies on the segment.
    Interior,
    /// Beyond the end effector.
    Clamp0,
    /// Behind the start of the segment.
    Clamp1,
}

/// One random scene and state, valid by construction.
#[derive(Clone, Debug)]
struct Case {
    coverage: Coverage,
    theta: f64,
    r: Vec<f64>,
    links: Vec<Link<f64>>,
    globals: Globals<f64>,
    obstacles: Vec<Obstacle<f64>>,
    near_barrier: bool,
}

impl Case {
    fn model(&self) -> Model<'_> {
        Model {
            links: &self.links,
            globals: &self.globals,
            obstacles: &self.obstacles,
            coverage: self.coverage,
        }
    }

    fn controller(&self) -> DynController {
        let phi = vec![1.0; self.r.len()];
        DynController::from_model(&self.model(), 1.0, &phi).unwrap()
    }
}

/// `(r_max, log₁₀ gain, fraction of r_max, near)` for a link; `near = (retract, e)`, when drawn,
/// puts the link `r_max·10^e` from full retraction (`retract`) or extension.
type LinkDraw = (f64, f64, f64, Option<(bool, f64)>);

fn links(n: usize, near: bool) -> impl Strategy<Value = Vec<LinkDraw>> {
    let place = if near {
        proptest::option::weighted(0.15, (any::<bool>(), -6.0f64..-3.0)).boxed()
    } else {
        Just(None).boxed()
    };
    proptest::collection::vec((0.3f64..2.0, -4.0f64..-1.0, 0.05f64..0.95, place), n)
}

type ObstacleDraw = (Regime, f64, f64, bool, f64, f64, f64);

fn obstacles(
    near: bool,
    count: std::ops::RangeInclusive<usize>,
) -> impl Strategy<Value = Vec<ObstacleDraw>> {
    let gap = if near {
        prop_oneof![4 => 0.3f64..2.0, 1 => (-6.0f64..-3.0).prop_map(|e| -e)].boxed()
    } else {
        (0.3f64..2.0).boxed()
    };
    let regime = prop_oneof![
        Just(Regime::Interior),
        Just(Regime::Clamp0),
        Just(Regime::Clamp1)
    ];
    let draw = (
        regime,
        0.05f64..0.95,
        -1.2f64..1.2,
        any::<bool>(),
        0.1f64..1.0,
        -4.0f64..-1.0,
        gap,
    );
    proptest::collection::vec(draw, count)
}

/// A case for `n` links; `near` allows states near the barriers; at least `min_obstacles`.
fn cases(n: usize, near: bool, min_obstacles: usize) -> BoxedStrategy<Case> {
    (
        (
            prop_oneof![Just(Coverage::Prismatic), Just(Coverage::WholeArm)],
            -PI..PI,
            0.5f64..3.0,
            0.1f64..2.0,
            -PI..PI,
            0.05f64..0.95,
        ),
        links(n, near),
        obstacles(near, min_obstacles..=5),
    )
        .prop_map(
            |((coverage, theta, base, alpha, dir, frac), links, obstacles)| {
                build(
                    coverage,
                    theta,
                    base,
                    alpha,
                    (dir, frac),
                    &links,
                    &obstacles,
                )
            },
        )
        .boxed()
}

fn build(
    coverage: Coverage,
    theta: f64,
    base: f64,
    alpha: f64,
    (dir, frac): (f64, f64),
    link_draws: &[LinkDraw],
    obstacle_draws: &[ObstacleDraw],
) -> Case {
    let mut near_barrier = false;
    let mut r = Vec::new();
    let mut links = Vec::new();
    for &(r_max, gain, place, near) in link_draws {
        r.push(match near {
            None => place * r_max,
            Some((retract, e)) => {
                near_barrier = true;
                let slack = r_max * 10f64.powf(e);
                if retract { slack } else { r_max - slack }
            }
        });
        let gain = 10f64.powf(gain);
        links.push(Link {
            r_max,
            gamma: gain,
            upsilon: 0.7 * gain,
        });
    }
    let prismatic: f64 = r.iter().sum();
    let reach = base + prismatic;
    let distance = base + frac * links.iter().map(|l| l.r_max).sum::<f64>();
    let globals = Globals {
        base,
        alpha,
        a: distance * dir.cos(),
        b: distance * dir.sin(),
    };
    let (sin, cos) = theta.sin_cos();
    let (start, length) = match coverage {
        Coverage::Prismatic => (base, prismatic),
        Coverage::WholeArm => (0.0, reach),
    };
    let mut obstacles = Vec::new();
    for &(regime, along, angle, left, ro, beta, gap) in obstacle_draws {
        // `gap` above 3 encodes a near-barrier exponent: clearance `ro·10^−gap`.
        let clearance = if gap > 3.0 {
            near_barrier = true;
            ro * 10f64.powf(-gap)
        } else {
            ro * gap
        };
        let d = ro + clearance;
        let side = if left { 1.0 } else { -1.0 };
        let (u, w) = match regime {
            Regime::Interior => (start + along * length, side * d),
            Regime::Clamp0 => (reach + d * angle.cos(), side * d * angle.sin()),
            Regime::Clamp1 => (start - d * angle.cos(), side * d * angle.sin()),
        };
        obstacles.push(Obstacle {
            ox: u * cos - w * sin,
            oy: u * sin + w * cos,
            ro,
            beta: 10f64.powf(beta),
        });
    }
    Case {
        coverage,
        theta,
        r,
        links,
        globals,
        obstacles,
        near_barrier,
    }
}

/// The Hessian of `L` by num-dual, independent of the runtime: one hyper-dual pass of
/// `lbcs_model::lyapunov` per entry.
fn num_dual_hessian(case: &Case) -> DMatrix<f64> {
    let h = HyperDual64::from_re;
    let links: Vec<_> = case.links.iter().map(|l| l.map(h)).collect();
    let obstacles: Vec<_> = case.obstacles.iter().map(|o| o.map(h)).collect();
    let globals = case.globals.map(h);
    let m = case.r.len() + 1;
    DMatrix::from_fn(m, m, |i, j| {
        let mut z: Vec<HyperDual64> = std::iter::once(case.theta)
            .chain(case.r.iter().copied())
            .map(h)
            .collect();
        z[i].eps1 = 1.0;
        z[j].eps2 = 1.0;
        lbcs_model::lyapunov(z[0], &z[1..], &links, &globals, &obstacles, case.coverage).eps1eps2
    })
}

/// The generated gradient `(∂L/∂θ, ∂L/∂r…)` at `z`.
fn gradient(controller: &DynController, z: &[f64]) -> Result<Vec<f64>, DomainError> {
    let control = controller.control(z[0], &z[1..])?;
    Ok(std::iter::once(control.scalars.d_theta)
        .chain(control.d_r)
        .collect())
}

fn max_norm(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |acc, x| acc.max(x.abs()))
}

/// Properties 1–3 for one case, on the Hessian `hessian` from the path under test.
fn check(case: &Case, hessian: &DMatrix<f64>) -> Result<(), TestCaseError> {
    prop_assert_eq!(hessian, &hessian.transpose(), "not exactly symmetric");
    let scale = max_norm(hessian);
    let oracle = num_dual_hessian(case);
    let tol = if case.near_barrier { 1e-6 } else { 1e-9 };
    for (got, want) in hessian.iter().zip(oracle.iter()) {
        prop_assert!(
            abs_diff_eq!(got, want, epsilon = tol * scale),
            "vs num-dual: {got:e} vs {want:e} (scale {scale:e})"
        );
    }
    if !case.near_barrier {
        let controller = case.controller();
        let z: Vec<f64> = std::iter::once(case.theta)
            .chain(case.r.iter().copied())
            .collect();
        for j in 0..z.len() {
            let h = f64::EPSILON.cbrt() * z[j].abs().max(1.0) * 0.1;
            let (mut plus, mut minus) = (z.clone(), z.clone());
            plus[j] += h;
            minus[j] -= h;
            let (Ok(gp), Ok(gm)) = (gradient(&controller, &plus), gradient(&controller, &minus))
            else {
                continue; // a step across a barrier (the draws keep them further than this)
            };
            for i in 0..z.len() {
                let difference = (gp[i] - gm[i]) / (2.0 * h);
                prop_assert!(
                    abs_diff_eq!(hessian[(i, j)], difference, epsilon = 1e-5 * scale + 1e-9),
                    "vs central differences at ({i}, {j}): {:e} vs {difference:e}",
                    hessian[(i, j)]
                );
            }
        }
    }
    Ok(())
}

/// Property 1's second half and 1–3 through [`DynController`].
fn check_dyn(case: &Case) -> Result<(), TestCaseError> {
    let controller = case.controller();
    let second = controller.hessian(case.theta, &case.r).unwrap();
    let control = controller.control(case.theta, &case.r).unwrap();
    let first = std::iter::once(control.scalars.d_theta).chain(control.d_r.iter().copied());
    prop_assert_eq!(second.value, control.scalars.value);
    prop_assert!(second.gradient.iter().copied().eq(first));
    check(case, &second.hessian)
}

/// Runs `property` on `PROPTEST_CASES` cases of `strategy` (proptest's default configuration,
/// without failure files), panicking with the minimal failing case. One non-generic runner for
/// every `n` keeps the test crate quick to compile.
fn run(strategy: BoxedStrategy<Case>, property: &dyn Fn(&Case) -> Result<(), TestCaseError>) {
    let config = Config {
        failure_persistence: None,
        ..Config::default()
    };
    if let Err(error) = TestRunner::new(config).run(&strategy, |case| property(&case)) {
        panic!("{error}");
    }
}

/// Properties 1–3 through [`Controller<N>`].
fn check_fixed<const N: usize>(case: &Case) -> Result<(), TestCaseError> {
    let controller = Controller::<N>::from_model(&case.model(), 1.0, &[1.0; N]).unwrap();
    let r: [f64; N] = case.r.as_slice().try_into().unwrap();
    let second = controller.hessian(case.theta, &r).unwrap();
    let control = controller.control(case.theta, &r).unwrap();
    prop_assert_eq!(second.value, control.scalars.value);
    prop_assert_eq!(second.d_theta, control.scalars.d_theta);
    prop_assert_eq!(&second.d_r.as_slice(), &control.d_r.as_slice());
    check(case, &second.hessian())
}

macro_rules! hessian_props {
    ($($name:ident: $n:literal),* $(,)?) => {$(
        mod $name {
            use super::*;
            const N: usize = $n;

            #[test]
            fn matches_num_dual_and_differences_fixed_n() {
                run(cases(N, true, 0), &check_fixed::<N>);
            }

            #[test]
            fn matches_num_dual_and_differences_dyn() {
                run(cases(N, true, 0), &check_dyn);
            }

            #[test]
            fn matches_central_differences_away_from_barriers() {
                run(cases(N, false, 0), &check_dyn);
            }

            #[test]
            fn target_set_has_n_minus_1_zero_eigenvalues() {
                run(cases(N, false, 0), &check_target_set);
            }
        }
    )*};
}

hessian_props! {
    n01: 1, n02: 2, n03: 3, n04: 4, n05: 5, n06: 6, n07: 7, n08: 8,
    n09: 9, n10: 10, n11: 11, n12: 12, n13: 13, n14: 14, n15: 15, n16: 16,
    n17: 17, n18: 18, n29: 29, n40: 40,
}

// The macro above covers every generated n and the path for any n above it.
const _: () = assert!(HESSIAN_N_MAX >= 1 && HESSIAN_N_MAX < 18);

/// Property 4: the case's target moved to its end effector.
fn check_target_set(case: &Case) -> Result<(), TestCaseError> {
    let pose = Pose::new(case.theta, case.globals.base, &case.r);
    let (x, y) = pose.end_effector();
    let on_target = Case {
        globals: Globals {
            a: x,
            b: y,
            ..case.globals
        },
        ..case.clone()
    };
    let second = on_target.controller().hessian(case.theta, &case.r).unwrap();
    let scale = max_norm(&second.hessian);
    prop_assert!(second.value.abs() <= 1e-20, "L = {:e}", second.value);
    // The end effector misses the moved target by rounding, `|(dx, dy)| ≲ ε ρ`, so
    // `|∇L| ≲ ε ρ²·(bracket) ≈ ε ‖∇²L‖`.
    prop_assert!(
        second.gradient.amax() <= 16.0 * f64::EPSILON * scale,
        "∇L = {} (scale {scale:e})",
        second.gradient
    );
    let eigenvalues = SymmetricEigen::new(second.hessian).eigenvalues;
    let zero = eigenvalues
        .iter()
        .filter(|e| e.abs() <= 1e-12 * scale)
        .count();
    let positive = eigenvalues.iter().filter(|e| **e > 1e-12 * scale).count();
    prop_assert_eq!(zero, case.r.len() - 1, "eigenvalues {}", eigenvalues);
    prop_assert_eq!(positive, 2, "eigenvalues {}", eigenvalues);
    Ok(())
}

/// Property 5: the generator's mutant with `∂²(obstacle sum)/∂θ∂R` dropped fails property 2,
/// and the same harness passes with the real kernel.
#[test]
fn a_dropped_second_derivative_term_is_caught() {
    use lbcs_mutants::hessian_obstacle_cross;

    let run = |kernel: &dyn Fn(&Case) -> DMatrix<f64>| {
        let mut runner = TestRunner::new_with_rng(
            Config {
                failure_persistence: None,
                ..Config::default()
            },
            TestRng::deterministic_rng(RngAlgorithm::ChaCha),
        );
        runner
            .run(&cases(3, false, 1), |case| check(&case, &kernel(&case)))
            .map_err(|error| error.to_string())
    };
    let via = |generated: bool| {
        move |case: &Case| {
            let r: &[f64; 3] = case.r.as_slice().try_into().unwrap();
            let links: &[Link<f64>; 3] = case.links.as_slice().try_into().unwrap();
            let sum = |pose: &Pose<f64>| obstacle_hessian_sum(pose, &case.obstacles, case.coverage);
            let h = if generated {
                kernels::value_gradient_hessian_3(case.theta, r, links, &case.globals, sum)
            } else {
                hessian_obstacle_cross::value_gradient_hessian_3(
                    case.theta,
                    r,
                    links,
                    &case.globals,
                    sum,
                )
            }
            .unwrap();
            DMatrix::from_fn(4, 4, |i, j| match (i, j) {
                (0, 0) => h.d_theta_theta,
                (0, k) | (k, 0) => h.d_theta_r[k - 1],
                (j, k) => h.d_r_r[j - 1][k - 1],
            })
        }
    };
    run(&via(true)).expect("the real kernel passes the harness");
    let error = run(&via(false)).expect_err("the mutant is caught");
    assert!(error.contains("vs num-dual"), "{error}");
}

/// The strategy's cases reach every regime, both coverage modes and the near-barrier draws.
#[test]
fn the_strategy_covers_every_regime() {
    let mut runner = TestRunner::deterministic();
    let mut seen = [false; 3];
    let mut near = false;
    for _ in 0..200 {
        let case = cases(2, true, 1).new_tree(&mut runner).unwrap().current();
        near |= case.near_barrier;
        let pose = Pose::new(case.theta, case.globals.base, &case.r);
        for o in &case.obstacles {
            let omega = lbcs_model::closest_point_parameter(&pose, o, case.coverage);
            seen[if omega < 0.0 {
                1
            } else if omega > 1.0 {
                2
            } else {
                0
            }] = true;
        }
    }
    assert!(
        near && seen.iter().all(|s| *s),
        "regimes {seen:?}, near {near}"
    );
}

/// At a clamp kink (θ = 0, an obstacle centre at `ox = l`: the foot of the perpendicular on the
/// base end of the segment) the Hessian is the clamped side's, for the generated kernels and for
/// any `n` alike: the same side of the kink, which lies between the two.
#[test]
fn at_a_clamp_kink_every_n_takes_the_clamped_side() {
    let globals = Globals {
        base: 1.0,
        alpha: 0.5,
        a: 1.3,
        b: 1.1,
    };
    let obstacles = [Obstacle {
        ox: 1.0,
        oy: 0.8,
        ro: 0.3,
        beta: 0.05,
    }];
    for n in [2, 16, 17, 20] {
        let links = vec![
            Link {
                r_max: 1.0,
                gamma: 0.01,
                upsilon: 0.02,
            };
            n
        ];
        let model = Model {
            links: &links,
            globals: &globals,
            obstacles: &obstacles,
            coverage: Coverage::Prismatic,
        };
        let controller = DynController::from_model(&model, 0.3, &vec![0.2; n]).unwrap();
        let r = vec![0.5 / n as f64; n];
        let h = |theta: f64| controller.hessian(theta, &r).unwrap().hessian[(0, 0)];
        let (clamped, at, interior) = (h(-1e-9), h(0.0), h(1e-9));
        assert!(
            (at - clamped).abs() < 1e-6 * at.abs() && (at - interior).abs() > 1e-3 * at.abs(),
            "n = {n}: {clamped} | {at} | {interior}"
        );
    }
}

/// paper-rp3's trapped scene (the target at bearing 45°, distance 6.6) with its arm split into
/// `n` links of the same total travel.
fn trapped_with_links(n: usize) -> lbcs::Scenario {
    let mut scenario = lbcs::builtin("paper-rp3").unwrap();
    let bearing = std::f64::consts::FRAC_PI_4;
    (scenario.target.a, scenario.target.b) = (6.6 * bearing.cos(), 6.6 * bearing.sin());
    let split = |total: f64| vec![total / n as f64; n];
    let (travel, start) = (scenario.arm.r_max.iter().sum(), 1.65);
    scenario.arm.r_max = split(travel);
    scenario.initial.r = split(start);
    let gains = &mut scenario.gains;
    for gain in [&mut gains.gamma, &mut gains.upsilon, &mut gains.phi] {
        *gain = vec![gain[0]; n];
    }
    scenario
}

/// The same scene in any units has the same Hessian, scaled as `L` is (`∂²L/∂θ²` by `s²`,
/// `∂²L/∂θ∂r_k` by `s`, `∂²L/∂r_j∂r_k` not at all), for lengths from 1e-150 to 1e140 times the
/// paper's: the generated kernels (1, 3 and 16 links) and the path for any `n` (17). (`(1/2W)²`
/// underflowed to 0 past `2W ≈ 1e154`, which dropped the obstacle's second-order terms and
/// flipped the sign of `∂²L/∂θ²`; the path for any `n` overflowed in num-dual's `β/W` there;
/// beyond 1e±100 a barrier's third power left f64's range, a wrong number from the generated
/// kernels (5.45 for 5.53 at 1e-108) or an overflow, until the Hessian was rescaled there.)
#[test]
fn the_hessian_is_the_same_in_any_units() {
    for n in [1, 3, 16, 17] {
        let scene = trapped_with_links(n);
        let at = |s: f64| {
            let scaled = common::in_units(&scene, s);
            let controller = DynController::new(&scaled).unwrap();
            let r: Vec<f64> = scaled.initial.r.iter().map(|r| r * 0.9).collect();
            let h = match controller.hessian(0.2, &r) {
                Ok(h) => h.hessian,
                Err(e) => panic!("n = {n}, s = {s}: {e:?}"),
            };
            DMatrix::from_fn(n + 1, n + 1, |i, j| {
                h[(i, j)] / s.powi(2 - i32::from(i > 0) - i32::from(j > 0))
            })
        };
        let reference = at(1.0);
        let scales = [
            1e-150, 1e-120, 1e-108, 1e-100, 1e-60, 1e-30, 1e30, 1e60, 1e100, 1e110, 1e140,
        ];
        for s in scales {
            let scaled = at(s);
            let error = max_norm(&(&scaled - &reference)) / max_norm(&reference);
            assert!(
                error < 1e-12,
                "n = {n}, s = {s}: {error:e}\n{scaled}{reference}"
            );
        }
    }
}
