//! The closed-loop simulation: the paper's scenarios, the guards, the outcomes and the recording.

use lbcs::geometry::ArmPart;
use lbcs::simulation::{
    EscapeEnd, Integrator, Outcome, OutcomeClass, Recording, Run, Sample, Settings, StallReason,
    escape, simulate, simulate_with,
};
use lbcs::{Coverage, DynController, Obstacle, Scenario, ScenarioError, Target, builtin};

mod common;

fn paper(name: &str) -> Scenario {
    builtin(name).expect("a built-in scenario")
}

fn run(scenario: &Scenario, integrator: Integrator, recording: Recording) -> Run {
    let settings = Settings {
        integrator,
        recording,
        ..Settings::default()
    };
    simulate(scenario, &settings).expect("a valid scenario")
}

fn arrival(run: &Run) -> f64 {
    match run.outcome {
        Outcome::Arrived { time } => time,
        ref other => panic!("expected arrival, got {other}"),
    }
}

const RK4_HALF: Integrator = Integrator::Rk4 { step: 0.5 };

/// `L` at a sample inside the domain.
fn value(sample: &Sample) -> f64 {
    sample.value.expect("a sample inside the domain has L")
}

/// Every recorded sample is in the controller's domain and finite; with whole-arm coverage the
/// physical arm is clear of every obstacle too.
fn assert_in_domain(scenario: &Scenario, samples: &[Sample]) {
    let controller = DynController::new(scenario).unwrap();
    assert!(!samples.is_empty());
    for s in samples {
        assert!(
            s.t.is_finite()
                && s.value.is_some_and(f64::is_finite)
                && s.l_dot.is_some_and(f64::is_finite),
            "{s:?}"
        );
        assert!(
            s.x.is_finite() && s.y.is_finite() && s.theta.is_finite(),
            "{s:?}"
        );
        for (&r, &r_max) in s.r.iter().zip(&scenario.arm.r_max) {
            assert!(r > 0.0 && r < r_max, "link outside its travel: {s:?}");
        }
        assert_eq!(s.clearance.len(), scenario.obstacles.len());
        assert!(controller.value(s.theta, &s.r).is_ok(), "{s:?}");
        assert!(
            scenario.coverage == Coverage::Prismatic || s.clearance.iter().all(|&c| c > 0.0),
            "touches an obstacle: {s:?}"
        );
    }
}

#[test]
fn paper_scenarios_arrive_with_both_integrators_at_the_same_time() {
    for name in ["paper-rp3", "paper-rp4"] {
        let scenario = paper(name);
        let adaptive = run(&scenario, Integrator::default(), Recording::Nothing);
        let fixed = run(&scenario, RK4_HALF, Recording::Nothing);
        let (t_dp, t_rk) = (arrival(&adaptive), arrival(&fixed));
        println!(
            "{name}: DP arrives at {t_dp:.6} ({}), RK4 h = 0.5 at {t_rk:.6} ({})",
            adaptive.stats, fixed.stats
        );
        assert!((t_dp - t_rk).abs() <= 1e-3 * t_rk, "{t_dp} vs {t_rk}");
        // The slow final approach puts arrival in the thousands of time units.
        assert!(t_rk > 1000.0 && t_rk < 20000.0, "{t_rk}");
        for r in [&adaptive, &fixed] {
            assert_eq!(r.summary.arrival_time, Some(arrival(r)));
            assert!(r.summary.final_distance <= scenario.target.radius);
            assert!(r.trajectory.is_empty());
            assert!(r.stats.gradient_evaluations > r.stats.accepted_steps);
        }
        // RK4 evaluates four stages per step, and nothing else.
        assert_eq!(
            fixed.stats.gradient_evaluations,
            4 * fixed.stats.accepted_steps + 1
        );
        assert_eq!(fixed.stats.rejected_steps, 0);
        // Adaptive steps are far fewer than RK4's at h = 0.5.
        assert!(adaptive.stats.gradient_evaluations * 5 < fixed.stats.gradient_evaluations);
    }
}

#[test]
fn clearance_stays_positive_and_adaptive_steps_never_raise_l() {
    for name in ["paper-rp3", "paper-rp4"] {
        let scenario = paper(name);
        for (integrator, recording) in [
            (Integrator::default(), Recording::EveryStep),
            (Integrator::default(), Recording::Every(25.0)),
            (RK4_HALF, Recording::Every(25.0)),
        ] {
            let r = run(&scenario, integrator, recording);
            assert_in_domain(&scenario, &r.trajectory);
            let summary = &r.summary;
            assert!(
                summary.min_clearance.iter().all(|c| c.clearance > 0.0),
                "{summary:?}"
            );
            assert!(summary.min_retraction > 0.0 && summary.min_extension > 0.0);
            // The summary is over every accepted step, so it bounds every sample.
            for s in &r.trajectory {
                for (&c, min) in s.clearance.iter().zip(&summary.min_clearance) {
                    assert!(c >= min.clearance || recording != Recording::EveryStep);
                }
            }
            assert_eq!(r.stats.value_rises, 0, "{name} {integrator:?}");
        }
        // Independently of the counter: L never rises from one accepted DP state to the next.
        let r = run(&scenario, Integrator::default(), Recording::EveryStep);
        assert!(
            r.stats.rejected_steps > 0,
            "the guards were never exercised"
        );
        for pair in r.trajectory.windows(2) {
            assert!(
                value(&pair[1]) <= value(&pair[0]) * (1.0 + 1e-10),
                "{pair:?}"
            );
            assert!(pair[1].l_dot.unwrap() <= 0.0);
        }
    }
}

#[test]
fn arrival_is_located_inside_the_step() {
    let scenario = paper("paper-rp3");
    let r = run(
        &scenario,
        Integrator::Rk4 { step: 4.0 },
        Recording::EveryStep,
    );
    let time = arrival(&r);
    let (a, b, radius) = (scenario.target.a, scenario.target.b, scenario.target.radius);
    let inside = |s: &Sample| (s.x - a).hypot(s.y - b) <= radius;
    let first = r
        .trajectory
        .iter()
        .position(inside)
        .expect("an arrived sample");
    // The run ends at the located arrival: the last sample is on the edge of the disk.
    let (before, after) = (&r.trajectory[first - 1], &r.trajectory[first]);
    assert_eq!(first, r.trajectory.len() - 1);
    assert_eq!(after.t, time);
    assert!(
        before.t < time && time - before.t <= 4.0,
        "{} < {time}",
        before.t
    );
    assert!(((after.x - a).hypot(after.y - b) - radius).abs() < 1e-9);
    assert_eq!(r.summary.final_time, time);
    // Not rounded to a step: it agrees with the h = 0.5 run far better than h = 4.
    let reference = arrival(&run(&scenario, RK4_HALF, Recording::Nothing));
    assert!((time - reference).abs() < 0.05, "{time} vs {reference}");
}

#[test]
fn recording_every_dt_samples_the_multiples_and_does_not_change_the_run() {
    let scenario = paper("paper-rp3");
    let plain = run(&scenario, Integrator::default(), Recording::Nothing);
    let recorded = run(&scenario, Integrator::default(), Recording::Every(10.0));
    assert_eq!(plain.outcome, recorded.outcome);
    assert_eq!(plain.summary, recorded.summary);
    assert_eq!(
        plain.stats.gradient_evaluations,
        recorded.stats.gradient_evaluations
    );
    let (last, regular) = recorded.trajectory.split_last().expect("samples");
    for (i, s) in regular.iter().enumerate() {
        assert!((s.t - 10.0 * i as f64).abs() < 1e-9, "{} at {i}", s.t);
        assert!(s.step > 0.0 || i == 0);
    }
    assert_eq!(last.t, recorded.summary.final_time);
    assert_eq!(last.r, recorded.summary.final_state.r);
    // One evaluation per regular sample, and one at the located arrival (the final state).
    assert_eq!(
        recorded.stats.sample_evaluations as usize,
        regular.len() + 1
    );
}

/// The RP³ arm, pointing along +x, with a target at 60° and one obstacle at `angle` (degrees) and
/// `distance` from the base.
fn sweep(angle: f64, distance: f64, ro: f64, target_angle: f64, coverage: Coverage) -> Scenario {
    let mut scenario = paper("paper-rp3");
    let (t, o) = (target_angle.to_radians(), angle.to_radians());
    scenario.target = Target {
        a: 5.8 * t.cos(),
        b: 5.8 * t.sin(),
        radius: 0.1,
    };
    scenario.obstacles = vec![Obstacle {
        ox: distance * o.cos(),
        oy: distance * o.sin(),
        ro,
        beta: 0.01,
    }];
    scenario.coverage = coverage;
    scenario
}

#[test]
fn an_obstacle_against_the_side_of_the_arm_traps_it_in_a_local_minimum() {
    // Mid-arm (the arm is 5.8 long), 25° round, in the way of the sweep to the target at 60°.
    let scenario = sweep(25.0, 3.0, 0.5, 60.0, Coverage::WholeArm);
    assert!(scenario.validate().expect("valid").is_empty());
    let settings = Settings::default();
    let mut calls = 0;
    let r = simulate_with(&scenario, &settings, |_| calls += 1).unwrap();
    let Outcome::LocalMinimum {
        time,
        ref point,
        value,
        ref eigenvalues,
        time_constant,
    } = r.outcome
    else {
        panic!("expected a verified local minimum, got {}", r.outcome);
    };
    assert_eq!(r.class(), OutcomeClass::LocalMinimum);
    println!("{} ({})", r.outcome, r.stats);
    // Stuck before the obstacle, far from the target, with L well above zero, at a point whose
    // Hessian is positive definite.
    let obstacle_angle = 25f64.to_radians();
    assert!(
        point.theta > 0.0 && point.theta < obstacle_angle,
        "{point:?}"
    );
    assert!(
        value > 1.0 && eigenvalues.iter().all(|&l| l > 0.0),
        "{eigenvalues:?}"
    );
    assert!(time_constant > 0.0 && time_constant.is_finite());
    assert!(r.stats.verifications >= 2);
    // The stall detector alone (verification off) comes later.
    let unverified = Settings {
        verify_below: 0.0,
        ..settings
    };
    let stall = simulate(&scenario, &unverified).unwrap();
    let Outcome::Stalled {
        time: stall_time,
        gradient_norm,
        ..
    } = stall.outcome
    else {
        panic!("expected a stall, got {}", stall.outcome);
    };
    assert!(
        time < stall_time,
        "verified at {time}, stalled at {stall_time}"
    );
    assert!(gradient_norm < 1e-3);
    let links = &point.r;
    assert!(
        (links.iter().zip(&r.summary.final_state.r)).all(|(a, b)| (a - b).abs() < 1e-2),
        "the minimum is near the final state"
    );
    assert!(r.summary.final_distance > 1.0);
    assert!(r.summary.arrival_time.is_none());
    assert!(r.summary.min_clearance[0].clearance > 0.0);
    assert_eq!(calls as u64, r.stats.accepted_steps / 1000);
    // RK4 gets stuck too.
    let fixed = simulate(
        &scenario,
        &Settings {
            integrator: Integrator::Rk4 { step: 2.0 },
            ..settings
        },
    )
    .unwrap();
    assert!(
        matches!(
            fixed.outcome,
            Outcome::LocalMinimum { .. } | Outcome::Stalled { .. }
        ),
        "{}",
        fixed.outcome
    );
}

/// Distance from the obstacle's centre to the revolute base link, the segment `[0, l]` of the arm.
fn base_link_distance(scenario: &Scenario, s: &Sample) -> f64 {
    let o = &scenario.obstacles[0];
    let (c, si) = (s.theta.cos(), s.theta.sin());
    let along = (o.ox * c + o.oy * si).clamp(0.0, scenario.arm.base);
    (along * c - o.ox).hypot(along * si - o.oy)
}

#[test]
fn the_papers_coverage_lets_the_base_link_cut_an_obstacle_and_whole_arm_coverage_avoids_it() {
    // Inside radius l = 4, on the way from θ = 0 to the target at 90°.
    let prismatic = sweep(45.0, 2.0, 0.5, 90.0, Coverage::Prismatic);
    let warnings = prismatic.validate().expect("warned, not rejected");
    assert!(
        warnings
            .iter()
            .any(|w| matches!(w, lbcs::ScenarioWarning::UnprotectedBaseLink { .. })),
        "{warnings:?}"
    );
    let r = run(&prismatic, Integrator::default(), Recording::Every(5.0));
    arrival(&r);
    // The controller arrived, but the physical arm went through the obstacle: that is the verdict.
    assert_eq!(r.class(), OutcomeClass::Collided);
    let collision = r.summary.collisions[0];
    assert_eq!((collision.obstacle, collision.part), (0, ArmPart::Base));
    assert!(collision.start < collision.end && collision.depth > 0.0);
    assert!(r.headline().starts_with("COLLIDED"), "{}", r.headline());
    assert_eq!(r.summary.min_clearance[0].clearance, -collision.depth);
    let ro = prismatic.obstacles[0].ro;
    let deepest = r
        .trajectory
        .iter()
        .map(|s| base_link_distance(&prismatic, s))
        .fold(f64::INFINITY, f64::min);
    assert!(deepest < ro, "the base link never entered: {deepest}");
    // The audit (which also searches between samples) saw at least as deep as the samples.
    assert!(collision.depth >= ro - deepest - 1e-12);
    // ... while the protected (prismatic) segment stays clear.
    assert_in_domain(&prismatic, &r.trajectory);

    let mut whole = prismatic.clone();
    whole.coverage = Coverage::WholeArm;
    assert!(whole.validate().expect("valid").is_empty());
    let r = run(&whole, Integrator::default(), Recording::Every(5.0));
    assert!(r.summary.arrival_time.is_none(), "{}", r.outcome);
    assert_in_domain(&whole, &r.trajectory);
    assert!(r.summary.min_clearance[0].clearance > 0.0);
    for s in &r.trajectory {
        assert!(base_link_distance(&whole, s) > ro, "{s:?}");
    }
}

#[test]
fn a_too_large_rk4_step_is_detected_and_never_reports_a_nan() {
    let scenario = paper("paper-rp4");
    let controller = DynController::new(&scenario).unwrap();
    let r = run(
        &scenario,
        Integrator::Rk4 { step: 8.0 },
        Recording::EveryStep,
    );
    println!("RK4 h = 8: {} ({})", r.outcome, r.stats);
    assert!(
        r.stats.value_rises > 0 || matches!(r.outcome, Outcome::LeftDomain { .. }),
        "{} {}",
        r.outcome,
        r.stats
    );
    assert_in_domain(&scenario, &r.trajectory);
    let last = &r.summary.final_state;
    assert!(controller.value(last.theta, &last.r).is_ok());
    assert!(r.summary.final_value.is_finite());
    // Within the accurate range, no step raises L.
    let r = run(&scenario, Integrator::Rk4 { step: 4.0 }, Recording::Nothing);
    assert_eq!(r.stats.value_rises, 0);
}

#[test]
fn after_arrival_the_run_continues_on_request() {
    let scenario = paper("paper-rp3");
    let stop = run(&scenario, Integrator::default(), Recording::Nothing);
    let settings = Settings {
        continue_after_arrival: true,
        t_final: 4000.0,
        ..Settings::default()
    };
    let on = simulate(&scenario, &settings).unwrap();
    assert_eq!(on.outcome, stop.outcome);
    assert_eq!(on.summary.final_time, 4000.0);
    assert!(on.summary.final_distance < 0.5 * stop.summary.final_distance);
    // Long enough, L falls below its tolerance.
    let settings = Settings {
        t_final: 1e5,
        ..settings
    };
    let on = simulate(&scenario, &settings).unwrap();
    assert!(
        matches!(on.outcome, Outcome::Converged { .. }),
        "{}",
        on.outcome
    );
    let length = scenario.arm.length();
    assert!(on.summary.final_value <= settings.converged_value * length * length);
    assert_eq!(on.summary.arrival_time, stop.summary.arrival_time);
}

/// A run that goes on after arriving and then collides says so in the order it happened: the
/// collision leads the headline, and the arrival came "before that", not "then".
#[test]
fn a_collision_after_arrival_is_told_after_the_arrival() {
    let mut scenario = paper("paper-rp3");
    scenario.target = Target {
        a: 0.0,
        b: 6.0,
        radius: 3.0,
    };
    scenario.obstacles[0] = Obstacle {
        ox: 0.535,
        oy: 1.93,
        ro: 0.1,
        beta: scenario.obstacles[0].beta,
    };
    let settings = Settings {
        continue_after_arrival: true,
        t_final: 20000.0,
        ..Settings::default()
    };
    let run = simulate(&scenario, &settings).unwrap();
    let collision = run
        .summary
        .collisions
        .first()
        .expect("the base link sweeps through");
    let arrival = run.summary.arrival_time.expect("the controller arrives");
    assert!(arrival < collision.start, "{arrival} {}", collision.start);
    assert_eq!(run.class(), OutcomeClass::Collided);
    let headline = run.headline();
    assert!(
        headline.starts_with("COLLIDED: the base link"),
        "{headline}"
    );
    assert!(
        headline.contains("; before that, the controller arrived"),
        "{headline}"
    );
}

#[test]
fn limits_end_the_run() {
    let scenario = paper("paper-rp4");
    let time = Settings {
        t_final: 100.0,
        ..Settings::default()
    };
    let r = simulate(&scenario, &time).unwrap();
    assert_eq!(r.outcome, Outcome::TimeLimit { time: 100.0 });
    assert_eq!(r.summary.final_time, 100.0);
    let steps = Settings {
        max_steps: 7,
        ..Settings::default()
    };
    let r = simulate(&scenario, &steps).unwrap();
    assert!(
        matches!(r.outcome, Outcome::StepLimit { steps: 7, .. }),
        "{}",
        r.outcome
    );
    assert_eq!(r.stats.accepted_steps, 7);
}

/// `max_steps` steps of `t_final/max_steps` reach `t_final`, though their running sum rounds
/// short of it (1000 steps of 0.1 sum to 99.9999999999986): the last step takes the remainder,
/// and the settings give no step-limit warning, as the run needs none.
#[test]
fn max_steps_of_t_final_over_max_steps_reach_t_final() {
    for (step, t_final, max_steps) in [(0.1, 100.0, 1000), (0.3, 1.8, 6), (0.5, 20.0, 40)] {
        let settings = Settings {
            integrator: Integrator::Rk4 { step },
            t_final,
            max_steps,
            ..Settings::default()
        };
        assert!(settings.warnings().is_empty(), "{step} {t_final}");
        let r = simulate(&paper("paper-rp3"), &settings).unwrap();
        assert_eq!(r.outcome, Outcome::TimeLimit { time: t_final }, "{step}");
        assert_eq!(r.stats.accepted_steps, max_steps);
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    }
    // One step fewer is short of t_final by a whole step: warned, and the run stops there.
    let short = Settings {
        integrator: Integrator::Rk4 { step: 0.1 },
        t_final: 100.0,
        max_steps: 999,
        ..Settings::default()
    };
    assert_eq!(short.warnings().len(), 1);
    let r = simulate(&paper("paper-rp3"), &short).unwrap();
    assert!(
        matches!(r.outcome, Outcome::StepLimit { steps: 999, .. }),
        "{}",
        r.outcome
    );
}

#[test]
fn invalid_settings_and_scenarios_are_errors_naming_the_field() {
    let scenario = paper("paper-rp3");
    let bad = Settings {
        t_final: -1.0,
        ..Settings::default()
    };
    assert_eq!(
        simulate(&scenario, &bad).unwrap_err(),
        ScenarioError::NotPositive {
            field: "simulation.t_final".into(),
            value: -1.0
        }
    );
    let bad = Settings {
        integrator: Integrator::Rk4 { step: f64::NAN },
        ..Settings::default()
    };
    assert!(matches!(
        bad.validate(),
        Err(ScenarioError::NotFinite { ref field, .. }) if field == "simulation.step"
    ));
    let mut broken = scenario.clone();
    broken.arm.base = 0.0;
    assert!(simulate(&broken, &Settings::default()).is_err());
    assert!(Settings::default().validate().is_ok());
}

/// Settings outside the range where they mean what they say are errors naming them: before,
/// each was accepted and meant something else (a stall in every window, the verification off,
/// any step accepted, a gradient ten times `L` per arm length "vanished").
#[test]
fn settings_that_mean_nothing_are_errors_naming_the_field() {
    let dp = |rtol: f64| Integrator::DormandPrince {
        rtol,
        atol: 1e-10,
        initial_step: 0.1,
        max_step: 100.0,
    };
    let cases = [
        (
            Settings {
                stall_tolerance: 10.0,
                ..Settings::default()
            },
            "simulation.stall_tolerance",
        ),
        (
            Settings {
                verify_below: -1.0,
                ..Settings::default()
            },
            "simulation.verify_below",
        ),
        (
            Settings {
                integrator: dp(1.0),
                ..Settings::default()
            },
            "simulation.rtol",
        ),
        (
            Settings {
                converged_value: 1e300,
                converged_gradient: 1e300,
                ..Settings::default()
            },
            "simulation.converged_gradient",
        ),
    ];
    for (settings, field) in cases {
        let error = settings.validate().unwrap_err();
        assert!(error.to_string().starts_with(field), "{field}: {error}");
    }
    assert!(
        Settings {
            verify_below: 0.0,
            ..Settings::default()
        }
        .validate()
        .is_ok()
    );
    // Just below 1, a gradient is still "vanished" only where it is small against L: paper-rp3
    // starts with |∇L|/L ≈ 10 per arm length and runs.
    let loose = Settings {
        converged_gradient: 0.999,
        t_final: 10.0,
        ..Settings::default()
    };
    let run = simulate(&paper("paper-rp3"), &loose).unwrap();
    assert!(
        matches!(run.outcome, Outcome::TimeLimit { .. }),
        "{:?}",
        run.outcome
    );
}

#[test]
fn loose_tolerances_are_caught_by_the_guards() {
    // Error control alone would let these steps cross a barrier or raise L; the guards do not.
    for name in ["paper-rp3", "paper-rp4"] {
        let scenario = paper(name);
        let loose = Integrator::DormandPrince {
            rtol: 0.1,
            atol: 0.1,
            initial_step: 1.0,
            max_step: 1e4,
        };
        let r = run(&scenario, loose, Recording::EveryStep);
        println!("{name}, rtol = atol = 0.1: {} ({})", r.outcome, r.stats);
        assert!(
            r.stats.domain_rejections + r.stats.rise_rejections > 0,
            "{}",
            r.stats
        );
        assert_eq!(r.stats.value_rises, 0);
        assert_in_domain(&scenario, &r.trajectory);
        for pair in r.trajectory.windows(2) {
            assert!(
                value(&pair[1]) <= value(&pair[0]) * (1.0 + 1e-10),
                "{pair:?}"
            );
        }
        // The loose path differs from the accurate one: paper-rp4's ends in the basin of a
        // local minimum (verified; from its end state the accurate integrator stays trapped
        // too), or jumps an obstacle between two clear states, which the audit reports.
        assert!(
            matches!(
                r.class(),
                OutcomeClass::Arrived | OutcomeClass::LocalMinimum | OutcomeClass::Collided
            ),
            "{}",
            r.outcome
        );
    }
}

/// paper-rp3 with its obstacle moved inside radius l, onto the arm's way to the target.
fn base_link_in_the_way(coverage: Coverage) -> Scenario {
    let mut scenario = paper("paper-rp3");
    scenario.obstacles[0].ox = 2.6;
    scenario.obstacles[0].oy = 1.5;
    scenario.coverage = coverage;
    scenario
}

#[test]
fn a_base_link_collision_is_the_verdict_under_the_papers_coverage_and_none_under_the_default() {
    let prismatic = base_link_in_the_way(Coverage::Prismatic);
    let r = simulate(&prismatic, &Settings::default()).unwrap();
    // The controller arrives; the physical arm went through the obstacle on the way.
    assert!(
        matches!(r.outcome, Outcome::Arrived { .. }),
        "{}",
        r.outcome
    );
    assert_eq!(r.class(), OutcomeClass::Collided);
    assert!(r.class().is_unsafe() && !r.class().is_success());
    let [collision] = r.summary.collisions[..] else {
        panic!("one collision expected: {:?}", r.summary.collisions);
    };
    assert_eq!((collision.obstacle, collision.part), (0, ArmPart::Base));
    // The base link sweeps through the obstacle's centre: penetration ro = 0.5.
    assert!((collision.depth - 0.5).abs() < 1e-9, "{collision:?}");
    assert!(!collision.ongoing && collision.start < collision.deepest_at);
    assert!(collision.deepest_at < collision.end);
    let closest = r.summary.min_clearance[0];
    assert_eq!(closest.part, ArmPart::Base);
    assert_eq!(closest.clearance, -collision.depth);
    assert!(
        r.headline()
            .starts_with("COLLIDED: the base link crossed obstacle 0")
    );
    assert!(
        r.warnings.iter().any(|w| matches!(
            w,
            lbcs::ScenarioWarning::UnprotectedBaseLink { obstacle: 0, .. }
        )),
        "{:?}",
        r.warnings
    );

    // The default coverage protects the whole arm: no collision, whatever the outcome.
    let mut default = base_link_in_the_way(Coverage::Prismatic);
    default.coverage = Coverage::default();
    assert_eq!(default.coverage, Coverage::WholeArm);
    let r = simulate(&default, &Settings::default()).unwrap();
    assert!(
        r.summary.collisions.is_empty(),
        "{:?}",
        r.summary.collisions
    );
    assert!(r.summary.min_clearance[0].clearance > 0.0);
    assert_ne!(r.class(), OutcomeClass::Collided);
}

#[test]
fn a_large_step_cannot_jump_over_an_obstacle_unseen() {
    // RK4 with h = 40 takes the base link across the obstacle within a few steps; the accepted
    // states may all be clear of it, the interpolant between them is not.
    let prismatic = base_link_in_the_way(Coverage::Prismatic);
    let settings = Settings {
        integrator: Integrator::Rk4 { step: 40.0 },
        recording: Recording::EveryStep,
        t_final: 400.0,
        ..Settings::default()
    };
    let r = simulate(&prismatic, &settings).unwrap();
    assert_eq!(r.class(), OutcomeClass::Collided, "{:?}", r.summary);
    assert!(r.stats.audit_samples > 0);
    assert!(
        r.summary.collisions[0].depth > 0.4,
        "{:?}",
        r.summary.collisions
    );
}

/// paper-rp3's arm under the paper's coverage (the base link unprotected), with `obstacle` alone.
fn prismatic_with(obstacle: Obstacle<f64>) -> Scenario {
    let mut scenario = paper("paper-rp3");
    scenario.coverage = Coverage::Prismatic;
    scenario.obstacles = vec![obstacle];
    scenario
}

/// An RK4 step of 200 in which θ overshoots and comes back: the base link goes into a small
/// obstacle, out (clear by up to 6e-6 from t ≈ 250.65 to 251.38) and in again. Two crossings,
/// two proven collisions: a piece inside at both ends was never split, and read as one.
#[test]
fn two_crossings_inside_one_step_are_two_collisions() {
    let scenario = prismatic_with(Obstacle {
        ox: 1.6461688124615832,
        oy: 1.1358381226560503,
        ro: 0.01,
        beta: 1e-300,
    });
    let settings = Settings {
        integrator: Integrator::Rk4 { step: 200.0 },
        t_final: 400.0,
        ..Settings::default()
    };
    let r = simulate(&scenario, &settings).unwrap();
    let proven: Vec<_> = r.summary.collisions.iter().filter(|c| c.proven).collect();
    assert_eq!(proven.len(), 2, "{:?}", r.summary.collisions);
    // Each brackets its crossing (inside over [231.6, 250.65] and [251.38, 273.2]).
    let (first, second) = (proven[0], proven[1]);
    assert!(
        first.start <= 231.6 && (250.65..=251.38).contains(&first.end),
        "{first:?}"
    );
    assert!(
        (first.end..=251.38).contains(&second.start) && second.end >= 273.2,
        "{second:?}"
    );
}

/// paper-rp3 under the paper's coverage with its obstacle moved to `(ox, oy)`.
fn rp3_obstacle_at(ox: f64, oy: f64) -> Scenario {
    let obstacle = paper("paper-rp3").obstacles[0];
    prismatic_with(Obstacle { ox, oy, ..obstacle })
}

/// The same run recorded three ways; the recording changes what is kept, not the trajectory.
fn recorded_three_ways(scenario: &Scenario) -> [Run; 3] {
    [
        Recording::Nothing,
        Recording::EveryStep,
        Recording::Every(0.01),
    ]
    .map(|recording| run(scenario, Integrator::default(), recording))
}

/// The closest approach is the minimum along the interpolant, not the best state the audit
/// happened to examine: it was 0.1020361331 unrecorded and 0.1020361176 recorded every 0.01.
#[test]
fn the_closest_approach_does_not_depend_on_the_recording() {
    let runs = recorded_three_ways(&rp3_obstacle_at(3.25, 1.95));
    let closest = runs.each_ref().map(|r| r.summary.min_clearance[0]);
    let reference = closest[0].clearance;
    assert!(reference > 0.1 && reference < 0.11, "{closest:?}");
    for c in &closest {
        assert!(
            (c.clearance - reference).abs() <= 1e-9 * reference,
            "{closest:?}"
        );
    }
    // No sample of the finest recording, on the same interpolant, lies closer.
    let samples = &runs[2].trajectory;
    let nearest = samples
        .iter()
        .map(|s| s.clearance[0])
        .fold(f64::INFINITY, f64::min);
    assert!(nearest >= reference - 1e-12, "{nearest} below {reference}");
}

/// The base link sweeps through the obstacle's centre: the collision is ro = 0.5 deep exactly,
/// recorded or not (the audit's best state was 0.4997432, a sample every 0.01 reached 0.4999032).
#[test]
fn a_collisions_depth_is_the_geometrys_and_does_not_depend_on_the_recording() {
    let runs = recorded_three_ways(&rp3_obstacle_at(3.25, 0.3));
    for r in &runs {
        let [collision] = r.summary.collisions[..] else {
            panic!("one collision: {:?}", r.summary.collisions);
        };
        assert!(collision.proven && collision.part == ArmPart::Base);
        assert!((collision.depth - 0.5).abs() <= 1e-9 * 0.5, "{collision:?}");
        assert!(
            (collision.deepest_at - 9.9928).abs() < 1e-3,
            "{collision:?}"
        );
        assert_eq!(r.summary.min_clearance[0].clearance, -collision.depth);
    }
}

#[test]
fn a_tiny_obstacle_swept_inside_one_large_step_is_a_collision() {
    // An obstacle 0.002 across, 2 from the base, which the base link sweeps inside one RK4 step
    // of 200: the interpolant's speed bound is loose there, and the scan needs more states than
    // a step that stays clear.
    let scenario = prismatic_with(Obstacle {
        ox: 1.84,
        oy: 0.78,
        ro: 0.001,
        beta: 0.01,
    });
    let r = run(
        &scenario,
        Integrator::Rk4 { step: 200.0 },
        Recording::Nothing,
    );
    assert_eq!(r.class(), OutcomeClass::Collided, "{}", r.headline());
    let collision = r.summary.collisions[0];
    assert!(
        collision.proven && collision.part == ArmPart::Base,
        "{collision:?}"
    );
}

#[test]
fn the_papers_arrival_times_are_unchanged() {
    for (name, expected) in [("paper-rp3", 1509.23), ("paper-rp4", 9026.10)] {
        let r = simulate(&paper(name), &Settings::default()).unwrap();
        let time = arrival(&r);
        assert!((time - expected).abs() < 0.005, "{name}: {time}");
        assert_eq!(r.class(), OutcomeClass::Arrived);
        assert_eq!(
            r.summary.final_time, time,
            "the run ends at the located arrival"
        );
        assert!((r.summary.final_distance - 0.1).abs() < 1e-9);
    }
}

#[test]
fn a_recording_that_could_exhaust_memory_is_refused_before_the_run() {
    for (record_every, t_final) in [(1e-9, 100.0), (5e-324, 100.0), (1.0, 1e20)] {
        let settings = Settings {
            recording: Recording::Every(record_every),
            t_final,
            ..Settings::default()
        };
        match simulate(&paper("paper-rp3"), &settings) {
            Err(ScenarioError::MemoryLimit {
                estimate, limit, ..
            }) => {
                assert!(estimate > limit as f64);
                assert_eq!(limit, Settings::DEFAULT_MEMORY_LIMIT);
            }
            other => panic!("{record_every}, {t_final}: {other:?}"),
        }
    }
    // Every step, bounded by max_steps.
    let settings = Settings {
        recording: Recording::EveryStep,
        max_steps: u64::MAX,
        ..Settings::default()
    };
    let error = simulate(&paper("paper-rp3"), &settings).unwrap_err();
    assert!(
        error.to_string().contains("simulation.memory_limit"),
        "{error}"
    );
    // The bound is the time the run can reach: `max_steps` steps of at most `max_step` end at
    // t = 10⁴ here, however far `t_final` lies (the advice to lower max_steps holds).
    let bounded = Settings {
        recording: Recording::Every(1.0),
        t_final: 1e300,
        max_steps: 100,
        ..Settings::default()
    };
    assert_eq!(bounded.max_samples(), 1e4 + 2.0);
    assert!(bounded.check_memory(3, 1).is_ok());
    let unbounded = Settings {
        max_steps: u64::MAX,
        ..bounded
    };
    assert_eq!(
        unbounded.max_samples(),
        (u64::MAX as f64 * 100.0).floor() + 2.0
    );
    let error = unbounded.check_memory(3, 1).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("record 1.84e21 samples and hold about 3.66e17 MiB"),
        "{error}"
    );
    // The working memory counts too: an arm of 1000 links beside 1000 obstacles holds about
    // 48 MB while it runs, however little it records.
    let mut wide = paper("paper-rp3");
    wide.arm.r_max = vec![0.01; 1000];
    wide.initial.r = vec![0.005; 1000];
    for name in [
        &mut wide.gains.gamma,
        &mut wide.gains.upsilon,
        &mut wide.gains.phi,
    ] {
        *name = vec![name[0]; 1000];
    }
    wide.obstacles = (0..1000)
        .map(|i| Obstacle {
            ox: 1e3 + f64::from(i),
            oy: 1e3,
            ro: 0.1,
            beta: 0.01,
        })
        .collect();
    let lean = Settings {
        recording: Recording::Every(1e3),
        memory_limit: 10 << 20,
        ..Settings::default()
    };
    assert!(
        lean.recording_bytes(1000, 1000) < 5e6,
        "{}",
        lean.recording_bytes(1000, 1000)
    );
    match simulate(&wide, &lean) {
        Err(ScenarioError::MemoryLimit { estimate, .. }) => assert!(estimate > 4.8e7),
        other => panic!("{:?}", other.map(|run| run.outcome)),
    }
    // Raising the limit is the documented fix.
    let settings = Settings {
        recording: Recording::Every(1e-3),
        t_final: 10.0,
        memory_limit: 1 << 20,
        ..Settings::default()
    };
    assert!(matches!(
        simulate(&paper("paper-rp3"), &settings),
        Err(ScenarioError::MemoryLimit { .. })
    ));
}

#[test]
fn unattainable_tolerances_are_errors_and_a_stiff_start_is_integrated_at_the_edge_of_f64() {
    let tight = Settings {
        integrator: Integrator::DormandPrince {
            rtol: 1e-300,
            atol: 1e-300,
            initial_step: 0.1,
            max_step: 100.0,
        },
        ..Settings::default()
    };
    let error = simulate(&paper("paper-rp3"), &tight).unwrap_err();
    assert!(
        matches!(error, ScenarioError::Unattainable { ref field, .. } if field == "simulation.rtol"),
        "{error}"
    );
    // A link a hair's breadth from its barrier, with tolerances at the edge of f64.
    let mut stiff = paper("paper-rp3");
    stiff.initial.r[2] = 2.5 - 1e-6;
    let settings = Settings {
        integrator: Integrator::DormandPrince {
            rtol: 1e-13,
            atol: 1e-300,
            initial_step: 0.1,
            max_step: 100.0,
        },
        ..Settings::default()
    };
    // Its first steps are far below 1e-15: the time at 0 resolves them (an absolute floor of
    // 3.5e-15 once made this a step-size underflow at t = 0). It arrives as the default
    // tolerances do.
    let at_the_edge = simulate(&stiff, &settings).unwrap();
    let default = run(&stiff, Integrator::default(), Recording::EveryStep);
    let (time, expected) = (arrival(&at_the_edge), arrival(&default));
    assert!(
        (time - expected).abs() <= 1e-6 * expected,
        "{time} against {expected}"
    );
}

/// paper-rp3 with its target at bearing 45°, distance 6.6: the obstacle traps the arm.
fn trapped() -> Scenario {
    let mut scenario = paper("paper-rp3");
    scenario.target.a = 4.667;
    scenario.target.b = 4.667;
    scenario
}

/// The same closed loop in other units of length (lengths and gains scaled to match) has the
/// same outcome at the same time: the paper's arrival, and the trapped arm's verified minimum.
/// (With an absolute `converged_gradient`, an arm 10⁻¹³ as long "stalled" at t = 0 while it
/// turned at 0.01 rad per unit time; with the Hessian's eigenvalues by `(θ, r)`, the trapped arm
/// in micrometres or in kilometres "stalled" at t = 54105 instead of its minimum at t = 6010.)
#[test]
fn the_same_run_in_other_units_has_the_same_outcome() {
    for scenario in [paper("paper-rp3"), trapped()] {
        let reference = simulate(&scenario, &Settings::default()).unwrap();
        for s in [1e-13, 1e-6, 1e3, 1e9, 1e90, 1e110] {
            let run = simulate(&common::in_units(&scenario, s), &Settings::default()).unwrap();
            assert_same_outcome(&run, &reference, &format!("at scale {s:e}"));
        }
    }
}

/// With the barrier gains and `α` so small that `L`'s second partials underflow f64 (10⁻³⁰⁶
/// times the paper's, the rates `μ`, `φ_k` as much larger, so that the flow is the paper's), the
/// trapped run cannot verify its minimum: it stalls, and a warning says why the verdict is not
/// a local minimum.
#[test]
fn a_minimum_the_hessian_cannot_verify_is_not_claimed_and_says_why() {
    let mut scaled = trapped();
    let (c, gains) = (1e-306, &mut scaled.gains);
    gains.alpha *= c;
    gains.mu /= c;
    for gain in [&mut gains.gamma, &mut gains.upsilon] {
        gain.iter_mut().for_each(|g| *g *= c);
    }
    gains.phi.iter_mut().for_each(|phi| *phi /= c);
    scaled.obstacles.iter_mut().for_each(|o| o.beta *= c);
    let controller = DynController::new(&scaled).unwrap();
    let state: Vec<f64> = std::iter::once(scaled.initial.theta)
        .chain(scaled.initial.r.iter().copied())
        .collect();
    assert!(controller.value(state[0], &state[1..]).is_ok());
    assert!(matches!(
        lbcs::analysis::verdict(&controller, &state, &Default::default()),
        Err(lbcs::analysis::AnalysisError::Underflow { .. })
    ));
    let run = simulate(&scaled, &Settings::default()).unwrap();
    assert_eq!(run.class(), OutcomeClass::Stalled, "{:?}", run.outcome);
    let warning = (run.warnings.iter())
        .find(|w| matches!(w, lbcs::ScenarioWarning::MinimumNotVerifiable { .. }))
        .expect("a warning that the minimum could not be verified");
    assert_eq!(warning.field(), "simulation.verify_below");
    assert!(warning.found_by_run());
    assert!(
        warning.to_string().contains("could not be verified"),
        "{warning}"
    );
    let plain = simulate(&trapped(), &Settings::default()).unwrap();
    assert!(plain.warnings.is_empty(), "{:?}", plain.warnings);
}

/// An escape in other units places the same waypoints (its margins are fractions of the arm)
/// and ends the same way, at the same time on its one clock.
#[test]
fn the_same_escape_in_other_units_has_the_same_attempts() {
    use lbcs::simulation::escape;
    let reference = escape(&trapped(), &Settings::default(), 3).unwrap();
    assert!(reference.attempts.len() >= 2, "{:?}", reference.end);
    let end = |a: &lbcs::simulation::Attempt| a.start_time + a.run.summary.final_time;
    for s in [1e-3, 1e3] {
        let scaled = escape(&common::in_units(&trapped(), s), &Settings::default(), 3).unwrap();
        let case = format!("at scale {s:e}");
        assert_eq!(scaled.end, reference.end, "{case}");
        assert_eq!(scaled.attempts.len(), reference.attempts.len(), "{case}");
        for (got, want) in scaled.attempts.iter().zip(&reference.attempts) {
            assert_same_outcome(&got.run, &want.run, &case);
            assert!((end(got) - end(want)).abs() <= 1e-6 * end(want), "{case}");
        }
    }
}

/// `run` ended as `reference` did, at the same time to 1e-6.
#[track_caller]
fn assert_same_outcome(run: &Run, reference: &Run, case: &str) {
    assert_eq!(run.class(), reference.class(), "{case}: {}", run.outcome);
    let (time, want) = (run.outcome.time(), reference.outcome.time());
    assert!(
        (time - want).abs() <= 1e-6 * want,
        "{case}: {time} against {want}"
    );
}

/// `L` times `c` with the gains `μ`, `φ_k` over `c` is the same closed loop: the same outcome
/// at the same time, down to gains whose partials' squares underflow (`c = 1e-165`: read as a
/// vanished gradient, a verified minimum at t = 0) or overflow (`c = 1e160`: `|∇L| = inf`).
#[test]
fn the_same_run_with_l_scaled_has_the_same_outcome() {
    let scenario = trapped();
    let reference = simulate(&scenario, &Settings::default()).unwrap();
    for c in [1e-165, 1e-100, 1e100, 1e160] {
        let mut scaled = scenario.clone();
        let gains = &mut scaled.gains;
        gains.alpha *= c;
        gains.mu /= c;
        for g in gains.gamma.iter_mut().chain(&mut gains.upsilon) {
            *g *= c;
        }
        gains.phi.iter_mut().for_each(|phi| *phi /= c);
        scaled.obstacles.iter_mut().for_each(|o| o.beta *= c);
        let run = simulate(&scaled, &Settings::default()).unwrap();
        assert_same_outcome(&run, &reference, &format!("c = {c:e}"));
    }
}

/// An RK4 step past the stability limit of the minimum's fastest rate (0.478 here: h·λ = 2.87
/// and 3.49 against 2.785) cycles around the minimum, `L` 1–10 % above it, and never settles:
/// not a verified minimum. Within the limit it is one.
#[test]
fn an_rk4_step_that_cannot_settle_into_a_minimum_does_not_verify_it() {
    let trapped = trapped();
    let with_step = |step| Settings {
        integrator: Integrator::Rk4 { step },
        ..Settings::default()
    };
    let settled = simulate(&trapped, &with_step(5.5)).unwrap();
    let Outcome::LocalMinimum { value, .. } = settled.outcome else {
        panic!("{}", settled.outcome);
    };
    for step in [6.0, 7.3] {
        let cycling = simulate(&trapped, &with_step(step)).unwrap();
        assert_ne!(
            cycling.class(),
            OutcomeClass::LocalMinimum,
            "step {step}: {}",
            cycling.outcome
        );
        let above = cycling.summary.final_value / value - 1.0;
        assert!(above > 1e-3, "step {step}: L {above:e} above the minimum's");
    }
}

/// A stall beside a saddle says so: the flow leaves it, with a time constant (18300) longer than
/// the stall window (2000); this run, continued, arrives at t = 176122.
#[test]
fn a_stall_beside_a_slow_saddle_names_the_saddle() {
    let scenario = Scenario {
        arm: lbcs::Arm {
            base: 3.8998,
            r_max: vec![2.772, 1.961, 0.915],
        },
        gains: lbcs::Gains {
            alpha: 1.516,
            mu: 8.820667773715078e-07,
            gamma: vec![0.000214599430152156; 3],
            upsilon: vec![0.0031328829242934443; 3],
            phi: vec![0.024023076236316578; 3],
        },
        target: Target {
            a: -8.8096,
            b: 2.4106,
            radius: 0.30298,
        },
        waypoints: Vec::new(),
        obstacles: vec![Obstacle {
            ox: 2.1634,
            oy: 10.6568,
            ro: 0.2133,
            beta: 0.0031802281328522516,
        }],
        coverage: Coverage::WholeArm,
        initial: lbcs::JointState {
            theta: -0.2686,
            r: vec![0.3006, 0.7159, 0.1881],
        },
    };
    let run = simulate(&scenario, &Settings::default()).unwrap();
    let Outcome::Stalled { reason, .. } = run.outcome else {
        panic!("{}", run.outcome);
    };
    let StallReason::BesideSaddle {
        unstable_directions,
        escape_time,
    } = reason
    else {
        panic!("{reason:?}");
    };
    assert_eq!(unstable_directions, 1);
    assert!((1.5e4..2.2e4).contains(&escape_time), "{escape_time}");
    assert!(
        run.outcome.to_string().contains("beside a saddle"),
        "{}",
        run.outcome
    );
}

#[test]
fn a_waypoint_below_the_obstacle_leads_the_trapped_arm_to_the_target() {
    let trapped = trapped();
    let stuck = simulate(&trapped, &Settings::default()).unwrap();
    assert_eq!(
        stuck.class(),
        OutcomeClass::LocalMinimum,
        "{}",
        stuck.outcome
    );
    // Retracted below the obstacle's near edge, past its bearing.
    let mut routed = trapped.clone();
    routed.waypoints = vec![Target {
        a: 4.6 * 0.7f64.cos(),
        b: 4.6 * 0.7f64.sin(),
        radius: 0.2,
    }];
    assert!(routed.validate().unwrap().is_empty());
    let settings = Settings {
        recording: Recording::Every(20.0),
        ..Settings::default()
    };
    let r = simulate(&routed, &settings).unwrap();
    assert_eq!(r.class(), OutcomeClass::Arrived, "{}", r.outcome);
    let [switch] = r.summary.waypoint_times[..] else {
        panic!("{:?}", r.summary.waypoint_times);
    };
    assert!(switch > 0.0 && switch < arrival(&r));
    // The samples' legs: 0 up to the switch, 1 after it.
    for s in &r.trajectory {
        assert_eq!(s.leg, usize::from(s.t > switch), "{s:?}");
    }
    let at_switch = r.trajectory.iter().find(|s| s.t > switch).unwrap();
    assert!(value(at_switch) > 0.0);
    assert_in_domain(&routed, &r.trajectory);
}

#[test]
fn waypoints_are_visited_in_order_and_a_start_inside_one_switches_at_once() {
    let mut scenario = paper("paper-rp3");
    let start = (5.8, 0.0);
    let second = Target {
        a: 5.0 * 0.3f64.cos(),
        b: 5.0 * 0.3f64.sin(),
        radius: 0.15,
    };
    scenario.waypoints = vec![
        Target {
            a: start.0,
            b: start.1,
            radius: 0.1,
        },
        second,
    ];
    let r = simulate(&scenario, &Settings::default()).unwrap();
    assert_eq!(r.class(), OutcomeClass::Arrived, "{}", r.outcome);
    let times = &r.summary.waypoint_times;
    assert_eq!(times.len(), 2);
    assert_eq!(times[0], 0.0);
    assert!(times[0] < times[1] && times[1] < arrival(&r));
}

/// A start outside a waypoint's disk but within the target's radius of the waypoint is no
/// arrival: the arm is in neither disk (it read `Arrived` at t = 0 with 0 steps).
#[test]
fn a_start_near_a_waypoint_is_not_an_arrival() {
    let mut scenario = paper("paper-rp3");
    let (theta, reach) = (0.9f64, 4.0 + 1.8);
    scenario.initial.theta = theta;
    scenario.initial.r = vec![0.6; 3];
    scenario.target = Target {
        a: 0.0,
        b: 5.5,
        radius: 0.4,
    };
    scenario.waypoints = vec![Target {
        a: reach * theta.cos() + 0.3,
        b: reach * theta.sin(),
        radius: 0.2,
    }];
    let r = simulate(&scenario, &Settings::default()).unwrap();
    assert!(r.stats.accepted_steps > 0, "{}", r.outcome);
    assert_eq!(r.summary.waypoint_times.len(), 1, "{}", r.outcome);
    if let Some(time) = r.summary.arrival_time {
        assert!(time > r.summary.waypoint_times[0], "{}", r.outcome);
    }
}

/// Random waypoint lists: the switched controller never leaves the domain, visits the waypoints
/// in order (never more than it has), and its samples' legs never decrease.
mod waypoint_properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(256).min(64)
        ))]

        #[test]
        fn switching_keeps_the_state_in_the_domain(
            waypoints in prop::collection::vec((-1.5..1.5f64, 4.2..7.5f64, 0.05..0.5f64), 0..4),
        ) {
            let mut scenario = paper("paper-rp3");
            scenario.waypoints = waypoints
                .iter()
                .map(|&(angle, distance, radius)| Target {
                    a: distance * angle.cos(),
                    b: distance * angle.sin(),
                    radius,
                })
                .collect();
            let settings = Settings {
                t_final: 20_000.0,
                recording: Recording::Every(50.0),
                ..Settings::default()
            };
            let r = simulate(&scenario, &settings).unwrap();
            prop_assert!(!matches!(r.outcome, Outcome::LeftDomain { .. }), "{}", r.outcome);
            let times = &r.summary.waypoint_times;
            prop_assert!(times.len() <= scenario.waypoints.len());
            prop_assert!(times.windows(2).all(|w| w[0] <= w[1]));
            if r.summary.arrival_time.is_some() {
                prop_assert_eq!(times.len(), scenario.waypoints.len());
            }
            prop_assert!(r.trajectory.windows(2).all(|w| w[0].leg <= w[1].leg));
            let controller = DynController::new(&scenario).unwrap();
            for s in &r.trajectory {
                prop_assert!(controller.value(s.theta, &s.r).is_ok(), "{:?}", s);
            }
        }
    }
}

/// A too-large RK4 step can stand still where the flow does not: a cycle of the step's map, L 18
/// times above the minimum whose basin it is in, |∇L| = 3.25, every other step raising L. That is
/// the integration's failure to follow the flow: not a verified local minimum (it read "trapped
/// in a verified local minimum, L = 4.875e-3"), nor a stall of the arm (it read "stalled"), and
/// so whatever the stall window, that is where its ends fall in the cycle.
#[test]
fn a_cycle_of_a_large_step_is_the_integrations_failure_not_a_minimum() {
    let mut scenario = paper("paper-rp3");
    scenario.obstacles.clear();
    scenario.initial.theta = 1.4;
    scenario.target = Target {
        a: 0.0,
        b: 11.6,
        radius: 0.1,
    };
    scenario.gains.phi = vec![0.002; 3];
    let settings = Settings {
        integrator: Integrator::Rk4 { step: 40.0 },
        t_final: 20000.0,
        ..Settings::default()
    };
    for stall_window in [1960.0, 2000.0, 2020.0, 2080.0, 2400.0] {
        let windowed = Settings {
            stall_window,
            ..settings
        };
        let r = simulate(&scenario, &windowed).unwrap();
        match r.outcome {
            Outcome::ValueRose { rises, .. } => assert!(rises > 0),
            other => panic!("stall_window {stall_window}: {other}"),
        }
        assert_eq!(r.class(), OutcomeClass::IntegrationFailed);
    }
    // With a step that resolves the flow, the same arm is trapped in that minimum.
    let fine = Settings {
        integrator: Integrator::Rk4 { step: 2.0 },
        ..settings
    };
    let r = simulate(&scenario, &fine).unwrap();
    assert!(
        matches!(r.outcome, Outcome::LocalMinimum { .. }),
        "{}",
        r.outcome
    );
}

/// A quick approach settles within one stall window: the minimum is verified at the checkpoint
/// where `L` stood still, rather than reported as a stall (the trapped arm with its gains 1000×:
/// a time constant of 196 against a window of 2000; it read "stalled" at t = 4000).
#[test]
fn a_minimum_reached_within_one_window_is_verified_not_stalled() {
    let mut scenario = trapped();
    scenario.gains.mu *= 1000.0;
    scenario.gains.phi.iter_mut().for_each(|phi| *phi *= 1000.0);
    let run = simulate(&scenario, &Settings::default()).unwrap();
    let Outcome::LocalMinimum {
        time_constant,
        value,
        ..
    } = run.outcome
    else {
        panic!("{}", run.outcome);
    };
    assert!(time_constant < Settings::default().stall_window / 5.0);
    assert!(value > 1.0);
}

#[test]
fn the_trapped_arms_minimum_is_verified_long_before_the_stall_detector_fires() {
    let scenario = trapped();
    let verified = simulate(&scenario, &Settings::default()).unwrap();
    let Outcome::LocalMinimum {
        time,
        ref point,
        value,
        ref eigenvalues,
        ..
    } = verified.outcome
    else {
        panic!("{}", verified.outcome);
    };
    assert!(value > 0.0 && eigenvalues.iter().all(|&l| l > 0.0));
    let unverified = Settings {
        verify_below: 0.0,
        ..Settings::default()
    };
    let stall = simulate(&scenario, &unverified).unwrap();
    assert!(
        matches!(stall.outcome, Outcome::Stalled { .. }),
        "{}",
        stall.outcome
    );
    let stall_time = stall.outcome.time();
    assert!(
        3.0 * time <= stall_time,
        "verified at {time}, stalled at {stall_time}"
    );
    // The stall ends creeping towards the same point.
    let end = &stall.summary.final_state;
    assert!(
        (end.theta - point.theta).abs() < 1e-2,
        "{end:?} vs {point:?}"
    );
}

#[test]
fn escape_places_a_waypoint_past_the_blocking_obstacle_and_arrives() {
    use lbcs::simulation::{EscapeEnd, escape, escape_waypoint};
    let trapped = trapped();
    let recording = Settings {
        recording: Recording::Every(10.0),
        ..Settings::default()
    };
    let attempts = escape(&trapped, &recording, 3).unwrap().attempts;
    assert!(attempts.len() >= 2, "{}", attempts.len());
    // One trajectory in memory: the last attempt's.
    let (last, earlier) = attempts.split_last().unwrap();
    assert!(earlier.iter().all(|a| a.run.trajectory.is_empty()));
    assert!(last.run.trajectory.len() > 2);
    let (first, last) = (&attempts[0], attempts.last().unwrap());
    assert_eq!(first.run.class(), OutcomeClass::LocalMinimum);
    assert!(first.waypoint.is_none());
    assert_eq!(
        last.run.class(),
        OutcomeClass::Arrived,
        "{}",
        last.run.outcome
    );
    assert_eq!(last.run.summary.waypoint_times.len(), 1);
    // Every attempt starts where the previous one stopped, in one clock.
    for pair in attempts.windows(2) {
        let end = pair[0].start_time + pair[0].run.summary.final_time;
        assert_eq!(pair[1].start_time, end);
    }
    // The rule: past the obstacle's bearing on the target's side, under its near edge.
    let mut at_minimum = trapped.clone();
    at_minimum.initial = first.run.summary.final_state.clone();
    let margin = trapped.arm.length() / lbcs::simulation::LENGTHS_PER_MARGIN;
    assert_eq!(margin, 0.1, "paper-rp3's first margin");
    let w = escape_waypoint(&at_minimum, margin).unwrap();
    let o = &trapped.obstacles[0];
    assert!(w.b.atan2(w.a) > o.oy.atan2(o.ox));
    assert!(w.a.hypot(w.b) < o.ox.hypot(o.oy) - o.ro);
    assert_eq!(last.waypoint, Some(w));
    // No waypoint (rather than a NaN one) past an obstacle that covers the base, or by a margin
    // that is not a length.
    let mut covers_base = at_minimum.clone();
    covers_base.obstacles = vec![Obstacle {
        ox: 0.0,
        oy: 0.0,
        ro: 0.3,
        beta: 0.01,
    }];
    assert_eq!(escape_waypoint(&covers_base, margin), None);
    covers_base.obstacles[0].ox = 0.2;
    assert_eq!(escape_waypoint(&covers_base, margin), None);
    for margin in [f64::INFINITY, f64::NAN, -0.1] {
        assert_eq!(escape_waypoint(&at_minimum, margin), None, "{margin}");
    }
    // A finite margin whose angle past a near obstacle overflows.
    let mut near = at_minimum.clone();
    near.obstacles = vec![Obstacle {
        ox: 0.3,
        oy: 0.0,
        ro: 0.1,
        beta: 0.01,
    }];
    assert_eq!(escape_waypoint(&near, f64::MAX), None);
    assert!(escape_waypoint(&near, 0.01).is_some());
    // A run that collided is not continued, though it ended trapped: a later arrival would hide
    // the collision.
    let mut collides = trapped.clone();
    collides.coverage = Coverage::Prismatic;
    collides.obstacles.push(Obstacle {
        ox: 1.96,
        oy: 0.4,
        ro: 0.05,
        beta: 0.01,
    });
    let escaped = escape(&collides, &Settings::default(), 3).unwrap();
    assert_eq!(escaped.end, EscapeEnd::Collided);
    let attempts = escaped.attempts;
    assert_eq!(attempts.len(), 1);
    assert_eq!(attempts[0].run.class(), OutcomeClass::Collided);
    assert!(matches!(
        attempts[0].run.outcome,
        Outcome::LocalMinimum { .. } | Outcome::Stalled { .. }
    ));
    // An arriving run needs no attempt.
    let arrives = escape(&paper("paper-rp3"), &Settings::default(), 3).unwrap();
    assert_eq!(
        (arrives.attempts.len(), arrives.end),
        (1, EscapeEnd::NotTrapped)
    );
}

#[test]
fn escape_keeps_the_scenarios_waypoints_ahead_in_order() {
    use lbcs::simulation::escape;
    let mut scenario = paper("paper-rp3");
    // Trapped on the way to this waypoint, behind the obstacle.
    scenario.waypoints = vec![Target {
        a: 4.667,
        b: 4.667,
        radius: 0.1,
    }];
    let attempts = escape(&scenario, &Settings::default(), 3).unwrap().attempts;
    assert_eq!(attempts[0].run.class(), OutcomeClass::LocalMinimum);
    let last = attempts.last().unwrap();
    assert_eq!(
        last.run.class(),
        OutcomeClass::Arrived,
        "{}",
        last.run.outcome
    );
    // The escape waypoint, then the scenario's, each reached in turn.
    assert_eq!(last.waypoints.len(), 2);
    assert_eq!(Some(last.waypoints[0]), last.waypoint);
    assert_eq!(last.waypoints[1], scenario.waypoints[0]);
    assert_eq!(last.run.summary.waypoint_times.len(), 2);
}

#[test]
fn escape_makes_one_attempt_per_margin_at_most() {
    use lbcs::simulation::{EscapeEnd, MAX_ESCAPE_ATTEMPTS, escape};
    // A target inside radius l, which no waypoint makes reachable.
    let mut scenario = paper("paper-rp3");
    (scenario.target.a, scenario.target.b) = (1.0, 1.0);
    let escaped = escape(&scenario, &Settings::default(), usize::MAX).unwrap();
    let attempts = &escaped.attempts;
    assert!(
        attempts.len() <= 1 + MAX_ESCAPE_ATTEMPTS,
        "{}",
        attempts.len()
    );
    assert!(
        matches!(escaped.end, EscapeEnd::Margins { .. }),
        "{}",
        escaped.end
    );
    assert_ne!(attempts.last().unwrap().run.class(), OutcomeClass::Arrived);
}

/// The probe's trap: paper-rp3 aimed at (7, 3), behind its obstacle, falls back into one verified
/// minimum whatever the waypoint. The margin, and so the waypoint's radius, doubles each attempt;
/// from 25.6 on the disk holds the end effector at the start (the reach is 11.5): such an attempt
/// passed its waypoint at t = 0 and fell back. Before, `usize::MAX` made 466331 attempts, and
/// `lbcs simulate --escape 10000` took 6.4 s for a summary of 4.2 MB.
#[test]
fn escape_ends_once_the_waypoints_disk_holds_the_start() {
    use lbcs::simulation::{EscapeEnd, escape};
    let mut scenario = paper("paper-rp3");
    (scenario.target.a, scenario.target.b) = (7.0, 3.0);
    let escaped = escape(&scenario, &Settings::default(), usize::MAX).unwrap();
    let attempts = &escaped.attempts;
    // Margins 0.1 to 12.8 tried, the 9 from 25.6 to 6553.6 not.
    assert_eq!(attempts.len(), 9, "{}", attempts.len());
    assert_eq!(escaped.end, EscapeEnd::Margins { passed: 9 });
    for attempt in &attempts[1..] {
        assert_ne!(attempt.run.summary.waypoint_times.first(), Some(&0.0));
    }
    // The verdict is the last attempt's: still the verified minimum.
    let last = attempts.last().unwrap();
    assert_eq!(
        last.run.class(),
        OutcomeClass::LocalMinimum,
        "{}",
        last.run.outcome
    );
    // Asked for fewer, it makes those.
    let three = escape(&scenario, &Settings::default(), 3).unwrap();
    assert_eq!((three.attempts.len(), three.end), (4, EscapeEnd::Attempts));
    for (a, b) in three.attempts.iter().zip(attempts) {
        assert_eq!((a.waypoint, &a.run.outcome), (b.waypoint, &b.run.outcome));
    }
}

#[test]
fn a_loose_step_whose_path_swings_out_and_back_is_audited_clear() {
    // Dormand–Prince at rtol = 0.03: one step of 9.4 time units takes θ from 2.60 up to 3.47 and
    // down to −0.13, clear of the obstacle. A speed bound 34 times the largest speed left the
    // audit's budget spent and the step not cleared.
    let scenario = Scenario {
        arm: lbcs::Arm {
            base: 1.0,
            r_max: vec![0.8960596797403484],
        },
        gains: lbcs::Gains {
            alpha: 0.7455415760821931,
            mu: 0.08597900283999911,
            gamma: vec![0.000648666507755285],
            upsilon: vec![0.000648666507755285],
            phi: vec![0.006038883346790096],
        },
        target: Target {
            a: 0.48000353234080995,
            b: -1.3594194850563595,
            radius: 0.05,
        },
        waypoints: Vec::new(),
        obstacles: vec![Obstacle {
            ox: -0.7735733333671795,
            oy: -0.7749415858905917,
            ro: 0.3813720110630188,
            beta: 0.02128521417895025,
        }],
        coverage: Coverage::WholeArm,
        initial: lbcs::JointState {
            theta: 2.497923882987984,
            r: vec![0.7995581644296844],
        },
    };
    let integrator = Integrator::DormandPrince {
        rtol: 0.029611044232533964,
        atol: 0.029611044232533964,
        initial_step: 1.0,
        max_step: 1e3,
    };
    let r = run(&scenario, integrator, Recording::Nothing);
    assert_eq!(r.class(), OutcomeClass::Arrived, "{}", r.headline());
    assert!(r.stats.audit_samples < 1000, "{}", r.stats.audit_samples);
}

#[test]
fn a_small_l_outside_the_target_disk_is_no_arrival() {
    // paper-rp3 shrunk 10⁸ times (lengths, and the gains with them): L ≈ 4e-16 at the start,
    // below converged_value, with the end effector 42 target radii away.
    let mut scenario = paper("paper-rp3");
    let scale = 1e-8;
    scenario.arm.base *= scale;
    scenario.arm.r_max.iter_mut().for_each(|r| *r *= scale);
    scenario.initial.r.iter_mut().for_each(|r| *r *= scale);
    let target = &mut scenario.target;
    (target.a, target.b, target.radius) = (target.a * scale, target.b * scale, 1e-9);
    for o in &mut scenario.obstacles {
        (o.ox, o.oy, o.ro, o.beta) = (o.ox * scale, o.oy * scale, o.ro * scale, 1e-18);
    }
    let gains = &mut scenario.gains;
    gains.gamma.iter_mut().for_each(|g| *g = 4e-12);
    gains.upsilon.iter_mut().for_each(|g| *g = 4e-12);
    gains.phi.iter_mut().for_each(|p| *p = 2e12);
    let settings = Settings {
        t_final: 100.0,
        ..Settings::default()
    };
    let r = simulate(&scenario, &settings).unwrap();
    if r.class() == OutcomeClass::Arrived {
        assert!(
            r.summary.final_distance <= 1e-9,
            "{}: {:?}",
            r.outcome,
            r.summary
        );
    }
    assert!(
        !matches!(r.outcome, Outcome::Converged { time } if time == 0.0),
        "{}",
        r.outcome
    );
}

/// A loose tolerance lets the interpolant carry the path through an obstacle between accepted
/// states that keep clear of it. The samples due there keep their own times and the states the
/// path passes through, so the trajectory shows the collision the audit reports, and `L`, which
/// has no value inside the obstacle, is `None` there. (They used to be written at the step's
/// nearer end, so that time ran backwards and the collision was hidden.)
#[test]
fn samples_inside_a_step_that_crosses_a_barrier_keep_their_time_and_state() {
    let loose = Integrator::DormandPrince {
        rtol: 0.1,
        atol: 0.1,
        initial_step: 100.0,
        max_step: 1000.0,
    };
    let r = run(&paper("paper-rp3"), loose, Recording::Every(1.0));
    assert_eq!(r.class(), OutcomeClass::Collided, "{}", r.outcome);
    let times: Vec<f64> = r.trajectory.iter().map(|s| s.t).collect();
    assert!(times.windows(2).all(|t| t[1] > t[0]), "time runs backwards");
    let inside: Vec<&Sample> = (r.trajectory.iter())
        .filter(|s| s.clearance.iter().any(|&c| c < 0.0))
        .collect();
    assert!(!inside.is_empty(), "no sample shows the collision");
    assert!(
        inside
            .iter()
            .all(|s| s.value.is_none() && s.l_dot.is_none())
    );
    let collision = &r.summary.collisions[0];
    assert!(
        inside
            .iter()
            .all(|s| (collision.start..=collision.end).contains(&s.t)),
        "{collision:?}"
    );
}

/// A start 1e-9 from a link's barrier is well posed: the link moves off it fast (at first about
/// 1e12 per unit of time), and the run arrives. The first steps are near 1e-22, shorter than an
/// absolute floor of the time's resolution at t = 0 (once 3.5e-15) allowed: the run reported a
/// step-size underflow at t = 0.
#[test]
fn a_start_next_to_a_barrier_steps_away_from_it_and_arrives() {
    let mut scenario = paper("paper-rp3");
    scenario.initial.r[0] = 1e-9;
    scenario.obstacles.clear();
    let r = run(&scenario, Integrator::default(), Recording::EveryStep);
    let time = arrival(&r);
    // An independent integration (scipy's DOP853, rtol 1e-11) arrives at 1892.10.
    assert!((time - 1892.10).abs() < 0.01, "{time}");
    assert!(r.summary.min_retraction >= 1e-9 * (1.0 - 1e-12));
}

/// The links' minima are the integrator's path's, not only the recorded states': with RK4 steps
/// of 5 on `paper-rp4`, the interpolant between accepted states retracts a link 0.4 % further
/// than any of them (near t = 1405), and a recording a hundred times denser approaches that
/// minimum from above.
#[test]
fn the_link_minima_are_taken_over_the_path_between_accepted_states() {
    let scenario = paper("paper-rp4");
    let step = 5.0;
    let settings = |recording, t_final| Settings {
        integrator: Integrator::Rk4 { step },
        recording,
        t_final,
        ..Settings::default()
    };
    let states = simulate(&scenario, &settings(Recording::EveryStep, 2000.0)).expect("valid");
    let dense = simulate(&scenario, &settings(Recording::Every(step / 100.0), 2000.0));
    let dense = dense.expect("valid");
    let least = |r: &Run, slack: &dyn Fn(usize, f64) -> f64| {
        let samples = r.trajectory.iter();
        let slacks = samples.flat_map(|s| s.r.iter().enumerate().map(|(k, &r)| slack(k, r)));
        slacks.fold(f64::INFINITY, f64::min)
    };
    let r_max = &scenario.arm.r_max;
    let retraction = |_: usize, r: f64| r;
    let extension = |k: usize, r: f64| r_max[k] - r;
    for (path, slack) in [
        (
            states.summary.min_retraction,
            &retraction as &dyn Fn(usize, f64) -> f64,
        ),
        (states.summary.min_extension, &extension),
    ] {
        let (recorded, denser) = (least(&states, slack), least(&dense, slack));
        assert!(
            path <= denser && denser <= recorded,
            "{path} {denser} {recorded}"
        );
        assert!(denser - path <= 1e-6 * denser, "{path} {denser}");
    }
    let (path, recorded) = (states.summary.min_retraction, least(&states, &retraction));
    assert!(path < recorded * (1.0 - 1e-3), "{path} {recorded}");
}

/// A path that takes a link beyond its travel between two accepted states is not the arm's: the
/// run left the model's domain, whatever the controller did next. `paper-rp3` with the target
/// beside the base and loose tolerances: the interpolant retracts link 2 below 0 near t = 817,
/// then the run arrives (it was `arrived`, exit 0, with the link minimum −3.7e-4).
#[test]
fn a_path_beyond_a_links_travel_is_a_run_that_left_the_domain() {
    let mut scenario = paper("paper-rp3");
    scenario.target = Target {
        a: 4.05,
        b: 0.0,
        radius: 0.01,
    };
    scenario.gains.phi = vec![0.005; 3];
    let loose = Integrator::DormandPrince {
        rtol: 0.3,
        atol: 0.3,
        initial_step: 0.1,
        max_step: 100.0,
    };
    let settings = Settings {
        integrator: loose,
        t_final: 5000.0,
        ..Settings::default()
    };
    let r = simulate(&scenario, &settings).expect("valid");
    assert!(r.summary.arrival_time.is_some(), "{}", r.outcome);
    let beyond = r.summary.beyond_travel.expect("the path passes a limit");
    assert_eq!(beyond.link, 2);
    assert!(
        beyond.r <= 0.0 && beyond.r == r.summary.min_retraction,
        "{beyond:?}"
    );
    assert!(beyond.time > 0.0 && beyond.time < r.summary.arrival_time.unwrap());
    assert_eq!(r.class(), OutcomeClass::LeftDomain);
    assert!(
        r.headline().starts_with("LEFT THE DOMAIN: "),
        "{}",
        r.headline()
    );
    // An escape stops at such a run, as at a collision, however many attempts it may make.
    let escaped = escape(&scenario, &settings, 3).expect("valid");
    assert_eq!(escaped.end, EscapeEnd::LeftDomain);
    assert_eq!(escaped.attempts.len(), 1);
    assert_eq!(escaped.attempts[0].run.summary.beyond_travel, Some(beyond));
    // With the default tolerances the same scenario stays inside and arrives.
    let tight = simulate(&scenario, &Settings::default()).expect("valid");
    assert_eq!(tight.class(), OutcomeClass::Arrived, "{}", tight.headline());
    assert_eq!(tight.summary.beyond_travel, None);
}

/// A recording spaced far beyond the run's own time scale holds almost nothing of its path: the
/// run says so, with the field. paper-rp3's dynamics 10⁶ times faster arrive by t ≈ 1.5e-3, and
/// one sample every 1.0 records only the start and the end.
#[test]
fn a_recording_sparser_than_the_run_is_a_warning() {
    use lbcs::ScenarioWarning;
    let mut fast = paper("paper-rp3");
    fast.gains.mu *= 1e6;
    fast.gains.phi.iter_mut().for_each(|phi| *phi *= 1e6);
    let sparse = run(&fast, Integrator::default(), Recording::Every(1.0));
    let warning = sparse.warnings.iter().find_map(|w| match w {
        ScenarioWarning::SparseRecording { samples, steps, .. } => Some((*samples, *steps, w)),
        _ => None,
    });
    let (samples, steps, warning) = warning.expect("a sparse-recording warning");
    assert_eq!(samples, sparse.trajectory.len());
    assert!(
        samples < lbcs::simulation::MIN_RECORDED_SAMPLES && steps > 100,
        "{warning}"
    );
    assert_eq!(warning.field(), "simulation.record_every");
    assert!(
        warning
            .to_string()
            .contains("a record_every of 0.00001 or less"),
        "{warning}"
    );
    // The same dynamics recorded at their own scale, and the paper's at 1.0: no warning.
    let dense = Settings {
        recording: Recording::Every(1e-5),
        t_final: 0.01,
        ..Settings::default()
    };
    let dense = simulate(&fast, &dense).expect("a valid scenario");
    let paper_rate = run(
        &paper("paper-rp3"),
        Integrator::default(),
        Recording::Every(1.0),
    );
    for run in [dense, paper_rate] {
        let sparse = |w: &ScenarioWarning| matches!(w, ScenarioWarning::SparseRecording { .. });
        assert!(!run.warnings.iter().any(sparse), "{:?}", run.warnings);
    }
}

/// A path that enters the target's disk and leaves it inside one accepted step has arrived, at
/// its first entry: a small disk (radius 0.01) and long loose steps (`atol` 1e-3, steps up to
/// 1000) on paper-rp3 pass through the disk from t ≈ 4614 to 4802 within one step of 261, and
/// before, the arrival was read only at steps' ends (at t = 4851.5, or not at all with
/// `t_final` 4840).
#[test]
fn an_entry_inside_one_step_is_the_arrival() {
    let mut scenario = paper("paper-rp3");
    scenario.target.radius = 0.01;
    let loose = |t_final, continue_after_arrival| Settings {
        integrator: Integrator::DormandPrince {
            rtol: 1e-8,
            atol: 1e-3,
            initial_step: 0.1,
            max_step: 1000.0,
        },
        t_final,
        continue_after_arrival,
        recording: Recording::Every(1.0),
        ..Settings::default()
    };
    let stopped = simulate(&scenario, &loose(4840.0, false)).unwrap();
    let time = arrival(&stopped);
    assert!(4600.0 < time && time < 4620.0, "{time}");
    let end = &stopped.summary;
    assert!(end.final_distance <= 0.01, "{}", end.final_distance);

    // The first entry: no sample before it is inside the disk, and one just after it is.
    let continued = simulate(&scenario, &loose(5000.0, true)).unwrap();
    let first = continued.summary.arrival_time.expect("an arrival");
    let inside = |s: &&Sample| scenario.target.holds(scenario.arm.base, s.theta, &s.r);
    let samples = &continued.trajectory;
    assert!(samples.iter().filter(|s| s.t < first).all(|s| !inside(&s)));
    let entered = samples
        .iter()
        .find(inside)
        .expect("samples inside the disk");
    assert!(entered.t - first <= 1.0, "{} against {first}", entered.t);
}

/// A run that continues after its arrival has arrived, whatever ends it later short of a
/// failure; one whose end effector the flow carried out of the disk again says so in a warning.
/// Here the arm starts inside the disk and a strong retraction barrier pushes it out, where it
/// settles at a local minimum: before, that run ended `local_minimum` (exit 3) at the default
/// `t_final`, and `arrived` when `t_final` came first.
#[test]
fn a_run_that_continues_after_arriving_has_arrived() {
    let mut scenario = paper("paper-rp3");
    scenario.arm.r_max = vec![2.5];
    scenario.initial.theta = 0.0;
    scenario.initial.r = vec![0.02];
    scenario.obstacles.clear();
    scenario.target = Target {
        a: 3.95,
        b: 0.0,
        radius: 0.08,
    };
    scenario.gains.alpha = 0.5;
    scenario.gains.mu = 1e-3;
    scenario.gains.gamma = vec![4e-4];
    scenario.gains.upsilon = vec![1.0];
    scenario.gains.phi = vec![2e-4];
    for t_final in [Settings::default().t_final, 1000.0] {
        let settings = Settings {
            continue_after_arrival: true,
            t_final,
            ..Settings::default()
        };
        let run = simulate(&scenario, &settings).unwrap();
        assert_eq!(
            run.outcome,
            Outcome::Arrived { time: 0.0 },
            "t_final {t_final}"
        );
        assert_eq!(run.class(), OutcomeClass::Arrived);
        assert!(run.summary.final_distance > 0.08);
        let left = run
            .warnings
            .iter()
            .find(|w| w.field() == "target" && w.found_by_run());
        let text = left.expect("a warning that it left the disk").to_string();
        assert!(
            text.contains("entered its disk at t = 0.00 and left it again"),
            "{text}"
        );
    }
    // Stopping on arrival, it stays where it arrived: no such warning.
    let run = simulate(&scenario, &Settings::default()).unwrap();
    assert!(run.warnings.iter().all(|w| !w.found_by_run()));
}

/// A fixed step too long for the flow raises `L`, which the closed loop cannot do: the run says
/// so in a warning, and when such steps leave `L` no lower over a stall window it ends as the
/// integration's failure, not as a stall ("L stopped decreasing") or an arrival. A one-link arm with a fast
/// base joint (μ ≈ 0.037) and RK4 steps of 200: θ spins to −108 and `L` rises on 9 of 20 steps.
#[test]
fn a_fixed_step_that_raises_l_is_an_integration_failure() {
    let mut scenario = paper("paper-rp3");
    scenario.arm.base = 2.0;
    scenario.arm.r_max = vec![1.996];
    scenario.initial.theta = -2.0856981238453685;
    scenario.initial.r = vec![1.0121];
    scenario.obstacles.clear();
    scenario.target = Target {
        a: 2.3476232799709513,
        b: 2.6650853725270034,
        radius: 1.0,
    };
    scenario.gains.mu = 0.037275175681522194;
    scenario.gains.gamma = vec![4e-4];
    scenario.gains.upsilon = vec![4e-4];
    scenario.gains.phi = vec![1.1767431732530508e-05];
    let settings = Settings {
        integrator: Integrator::Rk4 { step: 200.0 },
        t_final: 20000.0,
        continue_after_arrival: true,
        ..Settings::default()
    };
    let run = simulate(&scenario, &settings).unwrap();
    let Outcome::ValueRose { rises, .. } = run.outcome else {
        panic!("{}", run.outcome);
    };
    assert!(0 < rises && rises <= run.stats.value_rises);
    assert_eq!(run.class(), OutcomeClass::IntegrationFailed);
    let rising = run.warnings.iter().find(|w| w.field() == "simulation.step");
    let text = rising.expect("a warning that L rose").to_string();
    assert!(
        text.contains(&format!("L rose on {} of", run.stats.value_rises)),
        "{text}"
    );

    // A step that follows the flow raises no warning.
    let short = Settings {
        integrator: Integrator::Rk4 { step: 0.5 },
        ..settings
    };
    let run = simulate(&scenario, &short).unwrap();
    assert_eq!(run.stats.value_rises, 0);
    assert!(run.warnings.iter().all(|w| w.field() != "simulation.step"));
}

/// A long RK4 step that overshoots the target's disk ends at its entry: whether `L` rose is read
/// on the step as cut, not on the overshoot the arm never travelled.
#[test]
fn a_step_cut_at_its_arrival_rose_only_if_its_cut_did() {
    let mut scenario = paper("paper-rp3");
    scenario.obstacles.clear();
    scenario.target.radius = 0.6;
    for step in [247.0, 303.0] {
        let settings = Settings {
            integrator: Integrator::Rk4 { step },
            ..Settings::default()
        };
        let run = simulate(&scenario, &settings).unwrap();
        let Outcome::Arrived { time } = run.outcome else {
            panic!("{step}: {}", run.outcome);
        };
        assert!(
            time < step * run.stats.accepted_steps as f64,
            "{step}: not cut"
        );
        assert_eq!(run.stats.value_rises, 0, "{step}");
        assert!(
            run.warnings.iter().all(|w| w.field() != "simulation.step"),
            "{step}"
        );
    }
}

/// The arrival is the first entry: over loose tolerances and long steps, where paths enter and
/// leave small disks inside one step, no recorded sample before the arrival time is inside the
/// target's disk (the samples are read from the same interpolant).
#[test]
fn no_sample_before_the_arrival_is_inside_the_target() {
    for name in ["paper-rp3", "paper-rp4"] {
        for (radius, atol, max_step) in [
            (0.01, 1e-3, 1000.0),
            (0.03, 1e-2, 500.0),
            (0.1, 1e-4, 2000.0),
        ] {
            let mut scenario = paper(name);
            scenario.target.radius = radius;
            let settings = Settings {
                integrator: Integrator::DormandPrince {
                    rtol: 1e-6,
                    atol,
                    initial_step: 0.1,
                    max_step,
                },
                t_final: 20000.0,
                continue_after_arrival: true,
                recording: Recording::Every(0.25),
                ..Settings::default()
            };
            let run = simulate(&scenario, &settings).unwrap();
            let Some(first) = run.summary.arrival_time else {
                continue;
            };
            let (target, base) = (&scenario.target, scenario.arm.base);
            let early = run.trajectory.iter().filter(|s| s.t < first);
            let inside: Vec<f64> = early
                .filter(|s| target.holds(base, s.theta, &s.r))
                .map(|s| s.t)
                .collect();
            assert!(
                inside.is_empty(),
                "{name} {radius}: inside at {inside:?} before {first}"
            );
        }
    }
}

/// A step that ends inside the disk may have entered, left and entered again within it: the
/// arrival (and a waypoint's switch) is the first entry. Here an RK4 step of 207.7 (below the
/// step's stability limit at the target, about 218; no step raises `L`) crosses the disk's edge
/// at t = 262.5, 334.0 and 378.6; both read 378.55 when the entry was looked for only from the
/// step's end inside.
#[test]
fn the_first_of_several_entries_in_one_step_is_the_arrival() {
    let mut scenario = paper("paper-rp3");
    scenario.coverage = Coverage::Prismatic;
    scenario.obstacles.clear();
    scenario.arm.base = 4.0;
    scenario.arm.r_max = vec![2.5; 3];
    scenario.initial.theta = 0.6133474996785824;
    scenario.initial.r = vec![0.2427497192650794, 0.1477376537222714, 0.1725314408917729];
    let disk = Target {
        a: 3.5,
        b: 3.5,
        radius: 0.4579974932615239,
    };
    scenario.target = disk;
    (scenario.gains.alpha, scenario.gains.mu) = (0.5, 1e-3);
    scenario.gains.gamma = vec![4e-4; 3];
    scenario.gains.upsilon = vec![4e-4; 3];
    scenario.gains.phi = vec![2e-4; 3];
    let settings = Settings {
        integrator: Integrator::Rk4 {
            step: 207.73617909056247,
        },
        t_final: 1246.4170745433748,
        ..Settings::default()
    };
    let run = simulate(&scenario, &settings).unwrap();
    let time = arrival(&run);
    assert!(262.0 < time && time < 263.0, "{time}");
    assert_eq!(run.stats.value_rises, 0);

    // The same disk as a waypoint: the switch is at the same first entry.
    scenario.waypoints = vec![disk];
    scenario.target = Target {
        a: 0.5,
        b: 5.5,
        radius: 0.1,
    };
    let run = simulate(&scenario, &settings).unwrap();
    let switched = run.summary.waypoint_times[0];
    assert!(262.0 < switched && switched < 263.0, "{switched}");
}

/// A switch from the last waypoint to the target at a state already inside the target's disk is
/// the arrival, with its time: a run that then converged at once read `converged` with no
/// arrival time (and a sweep refused to resume its own row of it).
#[test]
fn a_switch_inside_the_target_disk_is_the_arrival() {
    let mut scenario = paper("paper-rp3");
    scenario.target.radius = 0.3;
    scenario.waypoints = vec![Target {
        a: 3.45,
        b: 3.45,
        radius: 0.1,
    }];
    let settings = Settings {
        converged_value: 1.0,
        ..Settings::default()
    };
    let run = simulate(&scenario, &settings).unwrap();
    let switched = run.summary.waypoint_times[0];
    assert_eq!(run.outcome, Outcome::Arrived { time: switched });
    assert_eq!(run.summary.arrival_time, Some(switched));
}

/// Entering a waypoint's disk inside the next one's switches past both at once, as a start inside
/// them does: the next leg took one step under its controller first, and with every step
/// recorded, two samples had the same time.
#[test]
fn entering_overlapping_waypoints_switches_past_all_of_them_at_once() {
    let mut scenario = paper("paper-rp3");
    let inner = Target {
        a: 3.45,
        b: 3.45,
        radius: 0.1,
    };
    scenario.waypoints = vec![
        inner,
        Target {
            radius: 0.3,
            ..inner
        },
    ];
    let settings = Settings {
        recording: Recording::EveryStep,
        ..Settings::default()
    };
    let run = simulate(&scenario, &settings).unwrap();
    let times = &run.summary.waypoint_times;
    assert_eq!(times.len(), 2);
    assert_eq!(times[0], times[1]);
    arrival(&run);
    assert!(run.trajectory.windows(2).all(|w| w[0].t < w[1].t));
}
