//! `lbcs::analysis`: critical points of `L` found, classified and checked against an independent
//! Newton solve.

use approx::assert_abs_diff_eq;
use lbcs::analysis::{self, AnalysisError, Class, RatesError, Tolerances};
use lbcs::simulation::{Outcome, Settings, simulate};
use lbcs::{DynController, Scenario, Target, builtin};
use nalgebra::{DMatrix, DVector};
use num_dual::HyperDual64;

mod common;

/// paper-rp3 with the target at bearing 45°, distance 6.6 from the base: the obstacle at
/// (5.2, 2.1) blocks the sweep, and the arm stops in front of it.
fn trapped() -> Scenario {
    let mut scenario = builtin("paper-rp3").unwrap();
    let bearing = std::f64::consts::FRAC_PI_4;
    scenario.target = Target {
        a: 6.6 * bearing.cos(),
        b: 6.6 * bearing.sin(),
        ..scenario.target
    };
    scenario
}

/// Gains in f64's subnormal range round the gradient to exactly 0 away from any critical point
/// (such a start read as a converged saddle): the analysis refuses them, naming the underflow.
#[test]
fn subnormal_gains_are_refused_not_read_as_critical() {
    let mut scenario = trapped();
    scenario.gains.alpha = 1e-322;
    scenario.gains.gamma = vec![5e-324; 3];
    scenario.gains.upsilon = vec![5e-324; 3];
    scenario.obstacles[0].beta = 5e-324;
    let controller = DynController::new(&scenario).unwrap();
    let state = [
        1.041797157659942,
        2.2066104720198223,
        0.6967796041446279,
        1.5690756627600833,
    ];
    match analysis::verdict(&controller, &state, &Tolerances::default()) {
        Err(AnalysisError::Underflow { largest }) => assert!(largest < 1e-300),
        other => panic!("{other:?}"),
    }
    // The same arm with its gains scaled up has the same critical points, and is analysed.
    for gain in [&mut scenario.gains.gamma, &mut scenario.gains.upsilon] {
        *gain = vec![1e-290; 3];
    }
    (scenario.gains.alpha, scenario.obstacles[0].beta) = (2e-290, 1e-290);
    let controller = DynController::new(&scenario).unwrap();
    assert!(analysis::verdict(&controller, &state, &Tolerances::default()).is_ok());
}

/// `∇L` and `∇²L` of the model itself by hyper-dual numbers (not through the runtime).
fn model_derivatives(scenario: &Scenario, z: &[f64]) -> (DVector<f64>, DMatrix<f64>) {
    let controller = DynController::new(scenario).unwrap();
    let m = controller.model();
    let h = HyperDual64::from_re;
    let links: Vec<_> = m.links.iter().map(|l| l.map(h)).collect();
    let obstacles: Vec<_> = m.obstacles.iter().map(|o| o.map(h)).collect();
    let globals = m.globals.map(h);
    let at = |i: usize, j: usize| {
        let mut w: Vec<HyperDual64> = z.iter().copied().map(h).collect();
        w[i].eps1 = 1.0;
        w[j].eps2 = 1.0;
        lbcs_model::lyapunov(w[0], &w[1..], &links, &globals, &obstacles, m.coverage)
    };
    let gradient = DVector::from_fn(z.len(), |i, _| at(i, i).eps1);
    let hessian = DMatrix::from_fn(z.len(), z.len(), |i, j| at(i, j).eps1eps2);
    (gradient, hessian)
}

/// Plain Newton on the model's own derivatives, to a gradient at the rounding floor.
fn independent_newton(scenario: &Scenario, start: &[f64]) -> Vec<f64> {
    let mut z = DVector::from_column_slice(start);
    for _ in 0..50 {
        let (g, hessian) = model_derivatives(scenario, z.as_slice());
        let step = hessian.lu().solve(&g).expect("a regular Hessian");
        z -= &step;
        if step.amax() < 1e-15 * z.amax() {
            break;
        }
    }
    z.as_slice().to_vec()
}

/// The trapped arm in micrometres and in megametres has the same critical point, of the same
/// class, as in the paper's units: Newton works by `(θ, r/ℓ)`, where `L`'s partials are all in
/// the units of `L`. (By `(θ, r)` the Hessian's `θθ` entry scales as a length squared and the
/// others do not: the micrometre arm's minimum read degenerate, and its run "stalled".)
#[test]
fn the_same_arm_in_other_units_has_the_same_critical_point() {
    let scenario = trapped();
    let start = [0.2, 0.5, 0.6, 0.55];
    let reference = analysis::verdict(
        &DynController::new(&scenario).unwrap(),
        &start,
        &Tolerances::default(),
    )
    .unwrap();
    assert_eq!(reference.class, Class::LocalMinimum);
    for s in [1e-9, 1e-6, 1e-3, 1e3, 1e6, 1e9] {
        let scaled = common::in_units(&scenario, s);
        let controller = DynController::new(&scaled).unwrap();
        let state: Vec<f64> = (start.iter().enumerate())
            .map(|(i, z)| if i == 0 { *z } else { s * z })
            .collect();
        let verdict = analysis::verdict(&controller, &state, &Tolerances::default()).unwrap();
        assert_eq!(
            verdict.class,
            Class::LocalMinimum,
            "at scale {s}: {verdict:?}"
        );
        assert_eq!(
            verdict.passes_basin_test, reference.passes_basin_test,
            "at scale {s}"
        );
        let (got, want) = (&verdict.critical.point, &reference.critical.point);
        assert_abs_diff_eq!(got[0], want[0], epsilon = 1e-9);
        for (got, want) in got[1..].iter().zip(&want[1..]) {
            assert_abs_diff_eq!(got / s, *want, epsilon = 1e-9);
        }
        let (tau, want) = (
            verdict.time_constant.unwrap(),
            reference.time_constant.unwrap(),
        );
        assert_abs_diff_eq!(tau / want, 1.0, epsilon = 1e-6);
    }
}

/// Gains so small that the slowest rate's reciprocal overflows: no run sees that approach, so
/// the flow does not contract there, and no time constant is infinite.
#[test]
fn rates_whose_time_constant_overflows_do_not_contract() {
    let mut scenario = trapped();
    // The slowest rate is about 5e-3 times the gains: 1e-310, subnormal, 1/1e-310 overflows.
    scenario.gains.mu = 2e-308;
    scenario.gains.phi = vec![2e-308; 3];
    let controller = DynController::new(&scenario).unwrap();
    let verdict =
        analysis::verdict(&controller, &[0.2, 0.5, 0.6, 0.55], &Tolerances::default()).unwrap();
    assert_eq!(verdict.class, Class::LocalMinimum);
    assert!(verdict.rates[0] > 0.0, "{:?}", verdict.rates);
    assert_eq!(verdict.time_constant, None);
    assert!(!verdict.passes_basin_test);
}

/// A rate within the eigen-decomposition's rounding of zero beside the others (μ = 1e-300
/// against φ = 2e-4) has a sign that is noise: it is no evidence of contraction, and gives no
/// time constant (it gave 1/rate, about 1e302).
#[test]
fn a_rate_within_rounding_of_zero_does_not_contract() {
    let mut scenario = trapped();
    scenario.gains.mu = 1e-300;
    let controller = DynController::new(&scenario).unwrap();
    let verdict =
        analysis::verdict(&controller, &[0.2, 0.5, 0.6, 0.55], &Tolerances::default()).unwrap();
    assert_eq!(verdict.class, Class::LocalMinimum);
    let largest = verdict.rates.amax();
    assert!(
        verdict.rates[0].abs() < 4.0 * f64::EPSILON * largest,
        "{:?}",
        verdict.rates
    );
    assert_eq!(verdict.time_constant, None);
    assert!(!verdict.passes_basin_test);
}

#[test]
fn the_trapped_run_ends_at_a_verified_local_minimum() {
    let scenario = trapped();
    let run = simulate(&scenario, &Settings::default()).unwrap();
    assert!(
        matches!(run.outcome, Outcome::LocalMinimum { .. }),
        "{}",
        run.outcome
    );
    let end = &run.summary.final_state;
    let state: Vec<f64> = std::iter::once(end.theta).chain(end.r.clone()).collect();
    let controller = DynController::new(&scenario).unwrap();
    let verdict = analysis::verdict(&controller, &state, &Tolerances::default()).unwrap();
    assert_eq!(verdict.class, Class::LocalMinimum, "{verdict:?}");
    assert!(verdict.passes_basin_test, "{verdict:?}");
    assert!(verdict.critical.value > 0.0);
    assert!(verdict.critical.eigenvalues.iter().all(|l| *l > 0.0));
    assert!(verdict.rates.iter().all(|l| *l > 0.0));
    let time_constant = verdict.time_constant.unwrap();
    assert_abs_diff_eq!(time_constant, 1.0 / verdict.rates[0]);
    let exact = independent_newton(&scenario, &verdict.critical.point);
    for (got, want) in verdict.critical.point.iter().zip(&exact) {
        assert_abs_diff_eq!(*got, *want, epsilon = 1e-9);
    }
}

/// paper-rp3's arm pointing away from the target, links short.
fn away(scenario: &Scenario) -> Vec<f64> {
    let bearing = scenario.target.b.atan2(scenario.target.a);
    vec![bearing + std::f64::consts::PI, 0.3, 0.3, 0.3]
}

#[test]
fn pointing_away_from_the_target_is_a_saddle() {
    let scenario = builtin("paper-rp3").unwrap();
    let controller = DynController::new(&scenario).unwrap();
    let point = analysis::refine(&controller, &away(&scenario), &Tolerances::default()).unwrap();
    assert!(point.converged, "{point:?}");
    assert_eq!(
        analysis::classify(&point, &Tolerances::default()),
        Class::Saddle {
            unstable_directions: 1
        },
        "{point:?}"
    );
    assert!(point.eigenvalues[0] < 0.0 && point.eigenvalues[1] > 0.0);
    // The unstable direction is the base rotation.
    assert!(point.eigenvectors[(0, 0)].abs() > 0.99, "{point:?}");
    let verdict = analysis::verdict(&controller, &away(&scenario), &Tolerances::default()).unwrap();
    assert!(!verdict.passes_basin_test && verdict.time_constant.is_none());
}

#[test]
fn the_arrival_state_refines_to_the_target_set() {
    let scenario = builtin("paper-rp3").unwrap();
    let run = simulate(&scenario, &Settings::default()).unwrap();
    let end = &run.summary.final_state;
    let state: Vec<f64> = std::iter::once(end.theta).chain(end.r.clone()).collect();
    let controller = DynController::new(&scenario).unwrap();
    let point = analysis::refine(&controller, &state, &Tolerances::default()).unwrap();
    assert_eq!(
        analysis::classify(&point, &Tolerances::default()),
        Class::Target,
        "{point:?}"
    );
    assert!(point.value < 1e-20, "{point:?}");
}

#[test]
fn a_state_outside_the_domain_is_an_error() {
    let scenario = builtin("paper-rp3").unwrap();
    let controller = DynController::new(&scenario).unwrap();
    let error = analysis::refine(&controller, &[0.0, 0.7, 0.6, 2.6], &Tolerances::default());
    assert!(matches!(
        error,
        Err(analysis::AnalysisError::Domain(
            lbcs::DomainError::Extension { link: 2, .. }
        ))
    ));
    assert!(analysis::refine(&controller, &[0.0, 0.7], &Tolerances::default()).is_err());
}

/// Above `DYN_HESSIAN_N_MAX` links the Hessian is an error, not an allocation of `(n + 1)²`
/// numbers, and the analysis says so. (A simulation's verification of a minimum then finds none.)
#[test]
fn an_arm_too_long_for_the_dense_hessian_is_refused() {
    let n = lbcs::DYN_HESSIAN_N_MAX + 1;
    let mut scenario = builtin("paper-rp3").unwrap();
    scenario.arm.r_max = vec![2.5; n];
    scenario.initial.r = vec![0.7; n];
    scenario.gains.gamma = vec![4e-4; n];
    scenario.gains.upsilon = vec![4e-4; n];
    scenario.gains.phi = vec![2e-4; n];
    let controller = DynController::new(&scenario).unwrap();
    let mut state = vec![scenario.initial.theta];
    state.extend(&scenario.initial.r);
    let expected = lbcs::DomainError::HessianTooLarge {
        links: n,
        max: lbcs::DYN_HESSIAN_N_MAX,
    };
    assert_eq!(controller.hessian(state[0], &state[1..]), Err(expected));
    assert_eq!(
        analysis::refine(&controller, &state, &Tolerances::default()).map(|_| ()),
        Err(expected.into())
    );
    assert!(expected.to_string().contains("at most 1024"), "{expected}");
}

#[test]
fn newton_that_cannot_converge_is_not_critical() {
    let scenario = builtin("paper-rp3").unwrap();
    let controller = DynController::new(&scenario).unwrap();
    let tolerances = Tolerances {
        max_iterations: 1,
        ..Tolerances::default()
    };
    let point = analysis::refine(&controller, &[0.0, 0.7, 0.6, 0.5], &tolerances).unwrap();
    assert!(!point.converged);
    assert_eq!(analysis::classify(&point, &tolerances), Class::NotCritical);
}

/// The verdict needs no stall: a third of the way to the stall detector's decision (t ≈ 54 000),
/// the state is already in the verified minimum's basin, and Newton lands on the same point.
#[test]
fn the_trapped_run_is_in_the_basin_long_before_the_stall() {
    let scenario = trapped();
    let controller = DynController::new(&scenario).unwrap();
    let end_of = |t_final: f64| {
        let settings = Settings {
            t_final,
            ..Settings::default()
        };
        let run = simulate(&scenario, &settings).unwrap();
        let end = run.summary.final_state;
        (
            run.outcome,
            std::iter::once(end.theta).chain(end.r).collect::<Vec<_>>(),
        )
    };
    let (outcome, stalled) = end_of(1e5);
    let stall_time = outcome.time();
    let (early_outcome, early) = end_of(stall_time / 3.0);
    assert!(
        matches!(early_outcome, Outcome::TimeLimit { .. }),
        "{early_outcome}"
    );
    let tolerances = Tolerances::default();
    let late = analysis::verdict(&controller, &stalled, &tolerances).unwrap();
    let soon = analysis::verdict(&controller, &early, &tolerances).unwrap();
    assert!(
        soon.passes_basin_test && soon.class == Class::LocalMinimum,
        "{soon:?}"
    );
    for (a, b) in soon.critical.point.iter().zip(&late.critical.point) {
        assert_abs_diff_eq!(*a, *b, epsilon = 1e-10);
    }
}

/// A critical point with the given Hessian eigenvalues, converged, away from the target.
fn point_with(eigenvalues: &[f64]) -> analysis::CriticalPoint {
    let m = eigenvalues.len();
    analysis::CriticalPoint {
        point: vec![0.0; m],
        value: 1.0,
        gradient_norm: 0.0,
        eigenvalues: DVector::from_column_slice(eigenvalues),
        eigenvectors: DMatrix::identity(m, m),
        length: 1.0,
        iterations: 3,
        converged: true,
        relative_target_distance: 0.5,
    }
}

#[test]
fn classification_follows_the_scaled_eigenvalue_tolerance() {
    let t = Tolerances::default();
    assert_eq!(
        analysis::classify(&point_with(&[1e-6, 2.0, 5.0]), &t),
        Class::LocalMinimum
    );
    // Within `eigenvalue · max|λ|` of zero: second order cannot tell.
    assert_eq!(
        analysis::classify(&point_with(&[1e-12, 2.0, 5.0]), &t),
        Class::Degenerate
    );
    assert_eq!(
        analysis::classify(&point_with(&[-1e-12, 2.0, 5.0]), &t),
        Class::Degenerate
    );
    // A negative eigenvalue makes a saddle, even next to a zero one.
    assert_eq!(
        analysis::classify(&point_with(&[-3.0, -1e-3, 0.0, 5.0]), &t),
        Class::Saddle {
            unstable_directions: 2
        }
    );
    let on_target = analysis::CriticalPoint {
        relative_target_distance: 1e-9,
        ..point_with(&[0.0, 0.0, 5.0])
    };
    assert_eq!(analysis::classify(&on_target, &t), Class::Target);
    let unconverged = analysis::CriticalPoint {
        converged: false,
        ..point_with(&[1.0, 2.0])
    };
    assert_eq!(analysis::classify(&unconverged, &t), Class::NotCritical);
    let unconverged_on_target = analysis::CriticalPoint {
        converged: false,
        ..on_target
    };
    assert_eq!(
        analysis::classify(&unconverged_on_target, &t),
        Class::Target
    );
}

/// A state a few ulp from a barrier: the gradient is huge, the Hessian huger, and the Newton
/// step below `1e-12·‖z‖`, yet a step of half the distance to the barrier. It is no critical
/// point (before Newton's steps were measured against that distance, it read as converged and
/// degenerate).
#[test]
fn a_state_beside_a_barrier_is_not_a_converged_point() {
    let scenario = builtin("paper-rp3").unwrap();
    let controller = DynController::new(&scenario).unwrap();
    let t = Tolerances::default();
    let r_max = scenario.arm.r_max[0];
    let beside_the_link_limit = [0.9, r_max * (1.0 - f64::EPSILON), 1.0, 1.0];
    // The end effector 1e-14 from the obstacle's disk, past it along the arm.
    let o = &scenario.obstacles[0];
    let theta = o.oy.atan2(o.ox) + ((o.ro + 1e-14) / o.ox.hypot(o.oy)).asin();
    let beside_the_obstacle = [theta, 0.7, 0.7, 0.6];
    for start in [beside_the_link_limit, beside_the_obstacle] {
        let point = analysis::refine(&controller, &start, &t).unwrap();
        let class = analysis::classify(&point, &t);
        let critical = point.gradient_norm <= 1e-6;
        assert!(
            critical || class == Class::NotCritical,
            "{class:?} with |∇L| = {:e} from {start:?}",
            point.gradient_norm
        );
    }
}

/// `L` is 2π-periodic in θ, so the trapped arm's minimum found from `θ + 2πk` is the one found
/// from θ, for any `k`. From θ ≈ 10³ one ulp of θ is above `10⁻¹²·δ`, the step tolerance beside
/// the obstacle, and from θ ≈ 6·10⁸ (k = 10⁸) above the step that Newton's model allows: the
/// angle is reduced by its whole turns first, and the minimum turned back. (Beyond `2²³` the
/// angle itself is coarse, `CoarseAngle`: the state is the float's, to its ulp.)
#[test]
fn the_verdict_does_not_depend_on_whole_turns_of_the_base() {
    let scenario = trapped();
    let controller = DynController::new(&scenario).unwrap();
    let t = Tolerances::default();
    let start = [0.2523909682808095, 0.56, 0.56, 0.56];
    let base = analysis::verdict(&controller, &start, &t).unwrap();
    assert!(
        base.class == Class::LocalMinimum && base.passes_basin_test,
        "{base:?}"
    );
    // The turns the testers reported, then every 97th up to `θ ≈ 2²³`.
    let reported = [200.0, 300.0, 500.0, 1000.0, 10_000.0, 1e7, 1e8, 1e10, 1e12];
    let every_97th = (0..1_335_000).step_by(97).map(f64::from);
    for k in reported.into_iter().chain(every_97th) {
        let turned = 2.0 * std::f64::consts::PI * k;
        let mut from = start;
        from[0] += turned;
        let verdict = analysis::verdict(&controller, &from, &t).unwrap();
        assert_eq!(
            (
                verdict.class,
                verdict.passes_basin_test,
                verdict.critical.converged
            ),
            (base.class, base.passes_basin_test, true),
            "k = {k}: {verdict:?}"
        );
        let (theta, r) = verdict.critical.point.split_first().unwrap();
        // θ in the start's turn, resolved to its ulp; or, where that ulp exceeds a converged
        // step, within half a turn of 0, where it is the point found.
        let ulp = theta.next_up() - theta;
        let back = if theta.abs() <= std::f64::consts::PI {
            *theta
        } else {
            theta - turned
        };
        // The point reported is the critical point found: ∂L/∂θ vanishes there (it read 1.73 at
        // θ ≈ 6·10¹⁵, where the turned-back θ was another state).
        let d_theta = controller.control(*theta, r).unwrap().scalars.d_theta;
        assert!(
            d_theta.abs() < 1e-6,
            "k = {k}: θ = {theta}, ∂L/∂θ = {d_theta}"
        );
        let epsilon = 1e-9 + 4.0 * ulp;
        assert_abs_diff_eq!(back, base.critical.point[0], epsilon = epsilon);
        for (got, want) in r.iter().zip(&base.critical.point[1..]) {
            assert_abs_diff_eq!(*got, *want, epsilon = 1e-9);
        }
    }
}

/// The simulation verifies a minimum through [`analysis::verdict`]: started whole turns away,
/// the trapped run still ends at the verified minimum, not at the stall detector's decision.
#[test]
fn the_trapped_run_started_turns_away_ends_at_the_same_minimum() {
    let mut scenario = trapped();
    let near = simulate(&scenario, &Settings::default()).unwrap();
    scenario.initial.theta += 2.0 * std::f64::consts::PI * 1000.0;
    let far = simulate(&scenario, &Settings::default()).unwrap();
    assert!(
        matches!(far.outcome, Outcome::LocalMinimum { .. }),
        "{}",
        far.outcome
    );
    assert_abs_diff_eq!(
        far.outcome.time(),
        near.outcome.time(),
        epsilon = 0.01 * near.outcome.time()
    );
}

/// `linear_rates` takes any matrix: one of the wrong size, or with a NaN or infinite entry, is an
/// error naming the argument and the reason (it used to panic in nalgebra, or return NaN rates).
#[test]
fn linear_rates_refuse_a_hessian_of_the_wrong_size_or_not_finite() {
    let controller = DynController::new(&builtin("paper-rp3").unwrap()).unwrap();
    let hessian = controller.hessian(0.0, &[0.7, 0.6, 0.5]).unwrap().hessian;
    assert!(analysis::linear_rates(&controller, &hessian).is_ok());
    for (rows, cols) in [(3, 3), (5, 5), (4, 3), (0, 0)] {
        let error = analysis::linear_rates(&controller, &DMatrix::identity(rows, cols));
        assert_eq!(
            error,
            Err(RatesError::Shape {
                rows,
                cols,
                links: 3
            })
        );
        let message = error.unwrap_err().to_string();
        assert!(
            message.contains("hessian") && message.contains("needs 4×4"),
            "{message}"
        );
    }
    for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut bad = hessian.clone();
        bad[(2, 1)] = value;
        let error = analysis::linear_rates(&controller, &bad).unwrap_err();
        assert!(
            matches!(error, RatesError::NotFinite { row: 2, col: 1, value: v } if v.to_bits() == value.to_bits()),
            "{error:?}"
        );
        assert!(error.to_string().contains("hessian[(2, 1)]"), "{error}");
    }
}

#[test]
fn a_tolerance_outside_its_range_is_an_error_naming_it() {
    use lbcs::analysis::{AnalysisError, ToleranceField};
    let controller = lbcs::DynController::new(&lbcs::builtin("paper-rp3").unwrap()).unwrap();
    let start = [0.0, 0.7, 0.6, 0.5];
    let cases = [
        (
            ToleranceField::Step,
            Tolerances {
                step: f64::INFINITY,
                ..Tolerances::default()
            },
        ),
        (
            ToleranceField::Gradient,
            Tolerances {
                gradient: f64::NAN,
                ..Tolerances::default()
            },
        ),
        (
            ToleranceField::Eigenvalue,
            Tolerances {
                eigenvalue: -1e-9,
                ..Tolerances::default()
            },
        ),
        (
            ToleranceField::Target,
            Tolerances {
                target: 1.0,
                ..Tolerances::default()
            },
        ),
        // It stopped Newton 4 iterations in, at a point that is not critical, which `verdict`
        // then read as a local minimum.
        (
            ToleranceField::Step,
            Tolerances {
                step: 0.9,
                ..Tolerances::default()
            },
        ),
        (
            ToleranceField::Eigenvalue,
            Tolerances {
                eigenvalue: 2.0 * lbcs::analysis::MAX_TOLERANCE,
                ..Tolerances::default()
            },
        ),
    ];
    for (field, tolerances) in cases {
        for result in [
            lbcs::analysis::refine(&controller, &start, &tolerances).map(|_| ()),
            lbcs::analysis::verdict(&controller, &start, &tolerances).map(|_| ()),
        ] {
            match result {
                Err(AnalysisError::Tolerance { field: got, .. }) => assert_eq!(got, field),
                other => panic!("{field}: expected a tolerance error, got {other:?}"),
            }
        }
    }
}
