//! `lbcs::sweep`: grid order and size, ranges (finite and exact at their ends for any finite
//! bounds), random samples, invalid points, path errors, the point cap, the thread cap,
//! cancellation, and parallel results equal to sequential ones.

use std::num::NonZeroUsize;
use std::sync::atomic::Ordering;

use lbcs::builtin;
use lbcs::simulation::Settings;
use lbcs::sweep::{
    Axis, DEFAULT_SEED, MAX_JOBS, MAX_POINTS, PathError, PointClass, PointError, RunOptions,
    Sampling, Sweep, SweepError, Values,
};
use lbcs::{Scenario, ScenarioError};
use proptest::prelude::*;

fn rp3() -> Scenario {
    builtin("paper-rp3").expect("a built-in scenario")
}

fn list(path: &str, values: &[f64]) -> Axis {
    Axis::new(path, Values::List(values.to_vec())).unwrap()
}

fn range(path: &str, start: f64, stop: f64, steps: usize, log: bool) -> Axis {
    Axis::new(
        path,
        Values::Range {
            start,
            stop,
            steps,
            log,
        },
    )
    .unwrap()
}

fn grid(axes: Vec<Axis>) -> Result<Sweep, SweepError> {
    Sweep::new(rp3(), Settings::default(), axes, Sampling::Grid, MAX_POINTS)
}

fn one_job() -> RunOptions {
    RunOptions {
        jobs: NonZeroUsize::new(1),
        ..RunOptions::default()
    }
}

#[test]
fn a_grid_has_every_combination_with_the_last_axis_fastest() {
    let sweep = grid(vec![
        list("target.a", &[3.0, 3.5, 4.0]),
        range("target.b", 3.5, 4.5, 2, false),
    ])
    .unwrap();
    assert_eq!(sweep.len(), 6);
    let points: Vec<_> = (0..6).map(|i| sweep.point(i).unwrap()).collect();
    assert_eq!(
        points,
        [
            [3.0, 3.5],
            [3.0, 4.5],
            [3.5, 3.5],
            [3.5, 4.5],
            [4.0, 3.5],
            [4.0, 4.5]
        ]
    );
    assert_eq!(sweep.point(6), None);
    assert!(sweep.evaluate(6).is_none());
    let scenario = sweep.scenario(&points[3]).unwrap();
    assert_eq!((scenario.target.a, scenario.target.b), (3.5, 4.5));
}

#[test]
fn ranges_include_both_ends_and_round_values_exactly() {
    let linear = range("target.a", 2.0, 8.0, 61, false);
    assert_eq!(linear.len(), 61);
    assert_eq!(linear.value(0), 2.0);
    assert_eq!(linear.value(1), 2.1);
    assert_eq!(linear.value(13), 3.3);
    assert_eq!(linear.value(60), 8.0);
    // A log range through whole decades passes through them exactly.
    let log = range("gains.mu", 1e-4, 1e-2, 9, true);
    let decades: Vec<f64> = [0, 4, 8].iter().map(|&i| log.value(i)).collect();
    assert_eq!(decades, [1e-4, 1e-3, 1e-2]);
    assert!((log.value(2) / 10f64.powf(-3.5) - 1.0).abs() < 1e-15);
    let log = range("gains.mu", 1.0, 1e6, 7, true);
    let all: Vec<f64> = (0..7).map(|i| log.value(i)).collect();
    assert_eq!(all, [1.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6]);
}

#[test]
fn malformed_axes_name_the_path_and_the_reason() {
    let cases: [(&str, Values, &str); 6] = [
        ("gains.mu", Values::List(vec![]), "no values"),
        ("gains.mu", Values::List(vec![1.0, f64::NAN]), "finite"),
        (
            "target.a",
            Values::Range {
                start: 1.0,
                stop: 2.0,
                steps: 1,
                log: false,
            },
            "at least 2 steps",
        ),
        (
            "target.a",
            Values::Range {
                start: -1.0,
                stop: 2.0,
                steps: 3,
                log: true,
            },
            "above 0",
        ),
        (
            "target.a",
            Values::Range {
                start: 2.0,
                stop: 2.0,
                steps: 5,
                log: false,
            },
            "start = stop = 2: all 5 steps would be the same point",
        ),
        (
            "gains.mu",
            Values::Range {
                start: 0.0,
                stop: -0.0,
                steps: 2,
                log: false,
            },
            "would be the same point",
        ),
    ];
    for (path, values, reason) in cases {
        let error = Axis::new(path, values).unwrap_err().to_string();
        assert!(error.contains(path) && error.contains(reason), "{error}");
    }
}

#[test]
fn a_path_error_names_the_path() {
    let error = Axis::new("gains.nope", Values::List(vec![1.0])).unwrap_err();
    assert!(
        matches!(&error, SweepError::Path(PathError::Unknown { path, .. }) if path == "gains.nope")
    );
    assert!(error.to_string().contains("`gains.nope`"), "{error}");
    // The index is checked against the base scenario, which has one obstacle.
    let error = grid(vec![list("obstacles[1].ox", &[1.0])]).unwrap_err();
    assert_eq!(
        error.to_string(),
        "`obstacles[1].ox`: index 1 is out of range (obstacles has 1 entries)"
    );
    let error = grid(vec![list("target.a", &[1.0]), list("target.a", &[2.0])]).unwrap_err();
    assert_eq!(
        error,
        SweepError::DuplicateAxis {
            path: "target.a".into(),
            earlier: "target.a".into(),
        }
    );
    // A list and one of its entries overlap (the later axis silently won for link 0), however
    // spaced; two entries of one list do not.
    for (earlier, later) in [
        ("gains.gamma", "gains.gamma[0]"),
        ("gains.gamma[2]", "gains.gamma"),
        ("gains.gamma[1]", "gains. gamma[1]"),
    ] {
        let error = grid(vec![list(earlier, &[1e-3]), list(later, &[2e-3])]).unwrap_err();
        let expected = SweepError::DuplicateAxis {
            path: later.into(),
            earlier: earlier.into(),
        };
        assert_eq!(error, expected, "{error}");
    }
    assert!(
        grid(vec![
            list("gains.gamma[0]", &[1e-3]),
            list("gains.gamma[1]", &[2e-3])
        ])
        .is_ok()
    );
    assert_eq!(grid(vec![]).unwrap_err(), SweepError::NoAxes);
}

#[test]
fn invalid_points_are_results_with_their_error() {
    // A zero target radius is not a valid scenario; a target inside the obstacle at (5.2, 2.1) is
    // only a warning: that point runs.
    let sweep = grid(vec![
        list("target.radius", &[0.0, 0.1]),
        list("target.b", &[2.1, 3.5]),
    ])
    .unwrap();
    let mut results: Vec<_> = sweep.run(RunOptions::default()).unwrap().collect();
    results.sort_by_key(|r| r.index);
    assert_eq!(results.len(), 4);
    assert_eq!(results[0].class(), PointClass::Invalid);
    assert_eq!(
        results[0].result,
        Err(PointError::Scenario(ScenarioError::NotPositive {
            field: "target.radius".into(),
            value: 0.0
        }))
    );
    assert_eq!(results[3].class(), PointClass::Arrived);
    let measured = results[3].result.as_ref().unwrap();
    assert!(measured.arrival_time.unwrap() > 0.0);
    assert!(measured.final_distance <= 0.1);
    assert!(measured.min_clearance.unwrap() > 0.0);
    assert!(measured.gradient_evaluations > 0);
}

/// The first valid point is found without running any; a sweep whose every point is invalid
/// (the base invalid in a field no axis sets) gives point 0's error.
#[test]
fn the_first_valid_point_is_found_and_a_sweep_of_none_is_an_error() {
    let sweep = grid(vec![list("target.radius", &[0.0, -1.0, 0.1])]).unwrap();
    assert_eq!(sweep.first_valid_point(), Ok(Some(2)));
    let mut base = rp3();
    base.gains.mu = f64::NAN;
    let of = |base: Scenario, axis: Axis| {
        Sweep::new(
            base,
            Settings::default(),
            vec![axis],
            Sampling::Grid,
            MAX_POINTS,
        )
        .unwrap()
    };
    let error = of(base.clone(), list("target.a", &[3.0, 4.0]))
        .first_valid_point()
        .unwrap_err();
    assert!(error.to_string().contains("gains.mu"), "{error}");
    // An axis that mends the field makes its points valid.
    assert_eq!(
        of(base, list("gains.mu", &[1e-3])).first_valid_point(),
        Ok(Some(0))
    );
}

#[test]
fn a_run_has_no_more_threads_than_points_and_refuses_more_than_max_jobs() {
    // Two invalid points (a target radius of 0 or below): each is a result at once.
    let sweep = grid(vec![list("target.radius", &[0.0, -1.0])]).unwrap();
    let jobs = |jobs| RunOptions {
        jobs: NonZeroUsize::new(jobs),
        ..RunOptions::default()
    };
    let results = sweep.run(jobs(64)).unwrap();
    assert_eq!(results.threads(), 2);
    assert_eq!(results.count(), 2);
    assert_eq!(sweep.run_points(vec![], jobs(64)).unwrap().threads(), 1);
    assert_eq!(jobs(MAX_JOBS).threads(usize::MAX), Ok(MAX_JOBS));
    assert!(RunOptions::default().threads(usize::MAX).unwrap() <= MAX_JOBS);
    for asked in [MAX_JOBS + 1, usize::MAX] {
        let error = sweep.run(jobs(asked)).unwrap_err();
        assert_eq!(
            error,
            SweepError::TooManyJobs {
                field: "RunOptions::jobs",
                jobs: asked,
                max: MAX_JOBS
            }
        );
        let message = error.to_string();
        assert!(
            message.starts_with(&format!("RunOptions::jobs = {asked}: more than the 1024")),
            "{message}"
        );
    }
}

#[test]
fn parallel_results_equal_sequential_ones() {
    let sweep = grid(vec![
        list("target.a", &[3.0, 3.5, 4.0]),
        list("target.b", &[3.5, 4.5]),
    ])
    .unwrap();
    let options = RunOptions {
        jobs: NonZeroUsize::new(2),
        ..RunOptions::default()
    };
    let mut parallel: Vec<_> = sweep.run(options).unwrap().collect();
    parallel.sort_by_key(|r| r.index);
    assert_eq!(parallel.len(), sweep.len());
    for result in &parallel {
        let sequential = sweep.evaluate(result.index).unwrap();
        assert_eq!(result.values, sequential.values);
        assert_eq!(result.result, sequential.result);
    }
    let some: Vec<_> = sweep.run_points(vec![4, 1], one_job()).unwrap().collect();
    let mut indices: Vec<_> = some.iter().map(|r| r.index).collect();
    indices.sort();
    assert_eq!(indices, [1, 4]);
    assert_eq!(
        sweep.run_points(vec![6], one_job()).unwrap_err(),
        SweepError::PointOutOfRange { index: 6, len: 6 }
    );
}

#[test]
fn seeded_samples_are_reproducible_and_inside_their_ranges() {
    let axes = || {
        vec![
            range("target.a", 3.0, 5.0, 2, false),
            range("gains.mu", 1e-4, 1e-2, 2, true),
            list("initial.theta", &[0.0, 0.1, 0.2]),
        ]
    };
    let sampled = |seed| {
        let sampling = Sampling::Random { count: 50, seed };
        Sweep::new(rp3(), Settings::default(), axes(), sampling, MAX_POINTS).unwrap()
    };
    let (a, b, c) = (sampled(DEFAULT_SEED), sampled(DEFAULT_SEED), sampled(7));
    assert_eq!(a.len(), 50);
    let points = |s: &Sweep| {
        (0..s.len())
            .map(|i| s.point(i).unwrap())
            .collect::<Vec<_>>()
    };
    assert_eq!(points(&a), points(&b));
    assert_ne!(points(&a), points(&c));
    for p in points(&a) {
        assert!(
            (3.0..=5.0).contains(&p[0]) && (1e-4..=1e-2).contains(&p[1]),
            "{p:?}"
        );
        assert!([0.0, 0.1, 0.2].contains(&p[2]), "{p:?}");
    }
    // Spread over the range, not stuck at one value.
    let below = points(&a).iter().filter(|p| p[0] < 4.0).count();
    assert!((10..=40).contains(&below), "{below}");
    let error = Sweep::new(
        rp3(),
        Settings::default(),
        axes(),
        Sampling::Random { count: 0, seed: 1 },
        MAX_POINTS,
    )
    .unwrap_err();
    assert_eq!(error, SweepError::NoSamples);
}

#[test]
fn the_point_cap_rejects_large_sweeps_without_allocating() {
    let axes = |steps| {
        vec![
            range("target.a", 3.0, 5.0, steps, false),
            range("target.b", 3.0, 5.0, steps, false),
        ]
    };
    let error = grid(axes(1001)).unwrap_err();
    assert_eq!(
        error,
        SweepError::TooManyPoints {
            points: 1001 * 1001,
            cap: MAX_POINTS
        }
    );
    let message = error.to_string();
    assert!(
        message.contains("1002001 points, more than max_points = 1000000")
            && message.contains("raise max_points"),
        "{message}"
    );
    let raised = Sweep::new(
        rp3(),
        Settings::default(),
        axes(1001),
        Sampling::Grid,
        2_000_000,
    );
    assert_eq!(raised.unwrap().len(), 1001 * 1001);
    // A product beyond usize is an error, not an overflow.
    let error = grid(axes(usize::MAX)).unwrap_err();
    assert!(matches!(error, SweepError::TooManyPoints { .. }), "{error}");
    // Beyond u128, it says "more than", not the largest u128.
    let mut three = axes(usize::MAX);
    three.push(range("gains.mu", 1.0, 2.0, usize::MAX, false));
    let message = grid(three).unwrap_err().to_string();
    assert!(message.contains("has more than 3.4e38 points"), "{message}");
}

/// The points that run at once fit within `simulation.memory_limit`: jobs asked for that do not
/// fit are an error that names the limit and the most that fit, the default of one per core is
/// lowered to what fits, and a point that does not fit alone is an error.
#[test]
fn the_points_run_at_once_fit_within_the_memory_limit() {
    let axes = || vec![list("target.a", &[3.0, 3.5, 4.0, 4.5])];
    let point_bytes = grid(axes()).unwrap().point_bytes();
    assert!(point_bytes > 8.0 * 32.0 * 4.0, "{point_bytes}");
    let limited = |points: f64| {
        let settings = Settings {
            memory_limit: (points * point_bytes) as u64,
            ..Settings::default()
        };
        Sweep::new(rp3(), settings, axes(), Sampling::Grid, MAX_POINTS).unwrap()
    };
    let jobs = |jobs| RunOptions {
        jobs: NonZeroUsize::new(jobs),
        ..RunOptions::default()
    };
    let two = limited(2.5);
    let error = two.run(jobs(4)).unwrap_err();
    assert!(
        matches!(
            error,
            SweepError::MemoryLimit {
                threads: 4,
                fit: 2,
                ..
            }
        ),
        "{error:?}"
    );
    let message = error.to_string();
    assert!(message.contains("simulation.memory_limit"), "{message}");
    assert!(message.contains("at most 2 at a time"), "{message}");
    assert_eq!(two.run(jobs(2)).unwrap().threads(), 2);
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        assert!(two.run(RunOptions::default()).unwrap().threads() <= 2);
    }
    let error = limited(0.5).run(jobs(1)).unwrap_err();
    assert!(
        matches!(
            error,
            SweepError::MemoryLimit {
                threads: 1,
                fit: 0,
                ..
            }
        ),
        "{error:?}"
    );
    assert!(
        error.to_string().contains("one point alone does not fit"),
        "{error}"
    );
    // No points to run need no memory: a resume with nothing left starts.
    assert_eq!(
        limited(0.5).run_points(vec![], jobs(1)).unwrap().threads(),
        1
    );
}

#[test]
fn invalid_settings_fail_the_whole_sweep() {
    let settings = Settings {
        t_final: -1.0,
        ..Settings::default()
    };
    let error = Sweep::new(
        rp3(),
        settings,
        vec![list("target.a", &[3.5])],
        Sampling::Grid,
        MAX_POINTS,
    )
    .unwrap_err();
    assert!(error.to_string().contains("simulation.t_final"), "{error}");
}

#[test]
fn cancellation_keeps_what_finished_and_starts_nothing_more() {
    let sweep = grid(vec![range("target.a", 3.0, 3.7, 8, false)]).unwrap();
    let options = one_job();
    options.cancel.store(true, Ordering::Relaxed);
    assert_eq!(sweep.run(options).unwrap().count(), 0);

    let options = one_job();
    let cancel = options.cancel.clone();
    let mut results = Vec::new();
    for result in sweep.run(options).unwrap() {
        cancel.store(true, Ordering::Relaxed);
        results.push(result);
    }
    // One job: after the first, at most the one queued and the one in progress arrive.
    assert!((1..=3).contains(&results.len()), "{}", results.len());
    for result in &results {
        assert_eq!(result.result, sweep.evaluate(result.index).unwrap().result);
    }
}

#[test]
fn point_classes_follow_the_runs_verdict() {
    use lbcs::geometry::ArmPart;
    use lbcs::simulation::{Collision, Outcome, Run, StallReason, Stats, Summary};
    use lbcs::{DomainError, JointState};
    let state = JointState {
        theta: 0.0,
        r: vec![1.0],
    };
    let run = |outcome, collisions: Vec<Collision>| Run {
        outcome,
        stats: Stats::default(),
        summary: Summary {
            arrival_time: None,
            waypoint_times: vec![],
            final_time: 1.0,
            final_state: state.clone(),
            final_value: 1.0,
            final_distance: 1.0,
            min_clearance: vec![],
            collisions,
            collisions_dropped: 0,
            min_retraction: 1.0,
            min_extension: 1.0,
            beyond_travel: None,
        },
        warnings: vec![],
        trajectory: vec![],
    };
    let stalled = Outcome::Stalled {
        time: 1.0,
        state: state.clone(),
        value: 1.0,
        gradient_norm: 1e-3,
        reason: StallReason::NoProgress,
    };
    let collision = Collision {
        obstacle: 0,
        part: ArmPart::Base,
        start: 0.5,
        end: 0.7,
        ongoing: false,
        depth: 0.1,
        deepest_at: 0.6,
        proven: true,
    };
    let arrived = Outcome::Arrived { time: 1.0 };
    let left = |error| Outcome::LeftDomain { time: 1.0, error };
    for (run, class) in [
        (run(arrived.clone(), vec![]), PointClass::Arrived),
        (
            run(Outcome::Converged { time: 1.0 }, vec![]),
            PointClass::Arrived,
        ),
        (run(stalled, vec![]), PointClass::Stalled),
        // A collision outranks the arrival.
        (run(arrived, vec![collision]), PointClass::Collided),
        (
            run(left(DomainError::NotFinite), vec![]),
            PointClass::LeftDomain,
        ),
        (
            run(Outcome::TimeLimit { time: 1.0 }, vec![]),
            PointClass::TimeLimit,
        ),
        (
            run(
                Outcome::StepSizeUnderflow {
                    time: 1.0,
                    step: 1e-15,
                },
                vec![],
            ),
            PointClass::IntegrationFailed,
        ),
    ] {
        assert_eq!(PointClass::of(&run), class, "{}", run.outcome);
    }
    for class in PointClass::ALL {
        assert_eq!(class.name().parse::<PointClass>(), Ok(class));
    }
    assert!("trapped".parse::<PointClass>().is_err());
}

/// Any finite f64, the extremes weighted up: ranges near `f64::MAX` once overflowed.
fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
        1 => prop::sample::select(vec![f64::MAX, -f64::MAX, f64::MAX / 2.0, -f64::MIN_POSITIVE]),
    ]
}

/// A positive finite f64, for log ranges.
fn positive() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::num::f64::POSITIVE | prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL,
        1 => prop::sample::select(vec![f64::MAX, f64::MIN_POSITIVE, 5e-324]),
    ]
}

/// Every value is finite and between the ends; the first and last are the ends exactly. Equal
/// ends are refused.
fn check_range(
    start: f64,
    stop: f64,
    steps: usize,
    log: bool,
    seed: u64,
) -> Result<(), TestCaseError> {
    if start == stop {
        // Refused: every value would be the same.
        let values = Values::Range {
            start,
            stop,
            steps,
            log,
        };
        prop_assert!(Axis::new("target.a", values).is_err());
        return Ok(());
    }
    let axis = range("target.a", start, stop, steps, log);
    prop_assert_eq!(axis.value(0).to_bits(), start.to_bits());
    prop_assert_eq!(axis.value(steps - 1).to_bits(), stop.to_bits());
    let (low, high) = (start.min(stop), start.max(stop));
    let inside = |x: f64| x.is_finite() && (low..=high).contains(&x);
    let some = [1, steps / 3, steps / 2, steps - 2, (seed as usize) % steps];
    for i in some {
        let x = axis.value(i);
        prop_assert!(
            inside(x),
            "value({}) = {} of {}..{} in {} steps",
            i,
            x,
            start,
            stop,
            steps
        );
    }
    let sampling = Sampling::Random { count: 20, seed };
    let sweep = Sweep::new(rp3(), Settings::default(), vec![axis], sampling, MAX_POINTS).unwrap();
    for i in 0..sweep.len() {
        let x = sweep.point(i).unwrap()[0];
        prop_assert!(inside(x), "sample {} = {} of {}..{}", i, x, start, stop);
    }
    Ok(())
}

proptest! {
    #[test]
    fn a_finite_range_has_finite_values_within_its_ends(
        start in finite(), stop in finite(), steps in prop_oneof![2usize..50, 2usize..1 << 40],
        seed in any::<u64>(),
    ) {
        check_range(start, stop, steps, false, seed)?;
    }

    #[test]
    fn a_finite_log_range_has_finite_values_within_its_ends(
        start in positive(), stop in positive(), steps in prop_oneof![2usize..50, 2usize..1 << 40],
        seed in any::<u64>(),
    ) {
        check_range(start, stop, steps, true, seed)?;
    }
}

#[test]
fn ranges_at_the_f64_limit_stay_finite() {
    let axis = range("target.a", 1e308, -1e308, 5, false);
    let values: Vec<f64> = (0..5).map(|i| axis.value(i)).collect();
    assert_eq!(values, [1e308, 5e307, 0.0, -5e307, -1e308]);
}

#[test]
fn a_sweep_of_more_points_than_memory_runs_without_listing_them() {
    // 2^40 points: a list of their indices would take 8 TiB.
    let axes = vec![
        range("target.a", 3.0, 5.0, 1 << 20, false),
        range("target.b", 3.0, 5.0, 1 << 20, false),
    ];
    let sweep = Sweep::new(rp3(), Settings::default(), axes, Sampling::Grid, usize::MAX).unwrap();
    assert_eq!(sweep.len(), 1 << 40);
    let mut results = sweep.run(one_job()).unwrap();
    assert!(results.next().is_some_and(|point| point.index < 1 << 40));
    // Dropping the results stops the workers.
}

#[test]
fn a_waypoint_is_an_axis_like_an_obstacle() {
    let mut base = rp3();
    base.waypoints = vec![lbcs::Target {
        a: 3.0,
        b: 3.0,
        radius: 0.2,
    }];
    let axes = vec![
        list("waypoints[0].a", &[2.5, 3.5]),
        list("waypoints[0].radius", &[0.3]),
    ];
    let sweep = Sweep::new(base, Settings::default(), axes, Sampling::Grid, MAX_POINTS).unwrap();
    let scenario = sweep.scenario(&sweep.point(1).unwrap()).unwrap();
    assert_eq!(
        scenario.waypoints[0],
        lbcs::Target {
            a: 3.5,
            b: 3.0,
            radius: 0.3
        }
    );
    // Out of range against a base without waypoints, and a field a waypoint lacks.
    let error = grid(vec![list("waypoints[0].a", &[1.0])]).unwrap_err();
    assert!(
        error.to_string().contains("waypoints has 0 entries"),
        "{error}"
    );
    let error = Axis::new("waypoints[0].ro", Values::List(vec![1.0])).unwrap_err();
    assert!(
        error.to_string().contains("a waypoint has a, b and radius"),
        "{error}"
    );
}
