//! Every kind of bad scenario is rejected with its own error, naming the field.

use lbcs::{Coverage, Obstacle, Scenario, ScenarioError, ScenarioWarning, Target, builtin};

fn rp3() -> Scenario {
    builtin("paper-rp3").unwrap()
}

fn error_of(scenario: &Scenario) -> ScenarioError {
    scenario
        .validate()
        .expect_err("the scenario should be rejected")
}

#[test]
fn builtins_are_valid() {
    for (name, _) in lbcs::BUILTINS {
        let scenario = builtin(name).unwrap();
        assert_eq!(scenario.check().errors, vec![], "{name}");
    }
    assert!(builtin("no-such-scenario").is_none());
}

#[test]
fn nan_and_infinity_are_rejected_by_field() {
    let mut s = rp3();
    s.target.a = f64::NAN;
    assert!(
        matches!(error_of(&s), ScenarioError::NotFinite { ref field, .. } if field == "target.a")
    );

    let mut s = rp3();
    s.gains.phi[2] = f64::INFINITY;
    assert!(
        matches!(error_of(&s), ScenarioError::NotFinite { ref field, value } if field == "gains.phi[2]" && value.is_infinite())
    );

    let mut s = rp3();
    s.initial.r[1] = f64::NAN;
    assert!(
        matches!(error_of(&s), ScenarioError::NotFinite { ref field, .. } if field == "initial.r[1]")
    );

    let mut s = rp3();
    s.obstacles[0].oy = f64::NEG_INFINITY;
    assert!(
        matches!(error_of(&s), ScenarioError::NotFinite { ref field, .. } if field == "obstacles[0].oy")
    );
}

#[test]
fn non_positive_lengths_radii_and_gains_are_rejected() {
    type Spoil = fn(&mut Scenario);
    let cases: [(&str, Spoil); 10] = [
        ("arm.base", |s| s.arm.base = 0.0),
        ("arm.r_max[1]", |s| s.arm.r_max[1] = -2.5),
        ("gains.alpha", |s| s.gains.alpha = 0.0),
        ("gains.mu", |s| s.gains.mu = -1e-3),
        ("gains.gamma[0]", |s| s.gains.gamma[0] = 0.0),
        ("gains.upsilon[2]", |s| s.gains.upsilon[2] = -1.0),
        ("gains.phi[1]", |s| s.gains.phi[1] = 0.0),
        ("target.radius", |s| s.target.radius = 0.0),
        ("obstacles[0].ro", |s| s.obstacles[0].ro = -0.5),
        ("obstacles[0].beta", |s| s.obstacles[0].beta = 0.0),
    ];
    for (field, spoil) in cases {
        let mut s = rp3();
        spoil(&mut s);
        match error_of(&s) {
            ScenarioError::NotPositive { field: got, .. } => assert_eq!(got, field),
            other => panic!("{field}: expected NotPositive, got {other:?}"),
        }
    }
}

#[test]
fn initial_extension_outside_the_travel_is_rejected() {
    for r in [0.0, -0.1, 2.5, 3.0] {
        let mut s = rp3();
        s.initial.r[2] = r;
        assert_eq!(
            error_of(&s),
            ScenarioError::LinkOutOfRange {
                field: "initial.r[2]".into(),
                value: r,
                r_max: 2.5
            }
        );
    }
}

/// A wrong `r_max` is one error, its own: not also an initial extension "outside the travel
/// (0, −1)", a consequence with a meaningless interval.
#[test]
fn a_wrong_travel_limit_is_one_error_not_a_cascade() {
    for r_max in [-1.0, 0.0, f64::INFINITY, f64::NAN] {
        let mut s = rp3();
        s.arm.r_max[2] = r_max;
        let errors = s.check().errors;
        assert_eq!(errors.len(), 1, "{r_max}: {errors:?}");
        let message = errors[0].to_string();
        assert!(message.starts_with("arm.r_max[2] "), "{message}");
        // An extension below 0 is wrong whatever the limit: that error stays.
        s.initial.r[2] = -1.0;
        let errors = s.check().errors;
        assert_eq!(errors.len(), 2, "{r_max}: {errors:?}");
        assert_eq!(errors[1].to_string(), "initial.r[2] = -1 must be positive");
    }
}

#[test]
fn list_lengths_must_match_n_and_n_must_be_positive() {
    let mut s = rp3();
    s.gains.upsilon.pop();
    assert_eq!(
        error_of(&s),
        ScenarioError::LengthMismatch {
            field: "gains.upsilon".into(),
            len: 2,
            expected: 3
        }
    );

    let mut s = rp3();
    s.initial.r.push(0.5);
    assert_eq!(
        error_of(&s),
        ScenarioError::LengthMismatch {
            field: "initial.r".into(),
            len: 4,
            expected: 3
        }
    );

    let mut s = rp3();
    s.arm.r_max.clear();
    s.gains.gamma.clear();
    s.gains.upsilon.clear();
    s.gains.phi.clear();
    s.initial.r.clear();
    assert!(s.check().errors.contains(&ScenarioError::NoLinks));
}

#[test]
fn a_start_pose_inside_or_touching_an_obstacle_is_rejected() {
    // The arm starts along +x with reach 5.8; an obstacle centred on it.
    let mut s = rp3();
    s.obstacles[0] = Obstacle {
        ox: 5.0,
        oy: 0.2,
        ro: 0.5,
        beta: 0.01,
    };
    assert!(matches!(
        error_of(&s),
        ScenarioError::StartInsideObstacle { obstacle: 0, w } if w <= 0.0
    ));

    // Touching: the closest point of the arm is exactly on the obstacle's edge.
    let mut s = rp3();
    s.obstacles[0] = Obstacle {
        ox: 5.0,
        oy: 0.5,
        ro: 0.5,
        beta: 0.01,
    };
    assert!(matches!(
        error_of(&s),
        ScenarioError::StartInsideObstacle { obstacle: 0, w } if w == 0.0
    ));
}

fn warnings_of(scenario: &Scenario) -> Vec<ScenarioWarning> {
    scenario
        .validate()
        .expect("a feasibility problem is a warning, not an error")
}

#[test]
fn an_obstacle_over_the_base_is_a_warning_and_an_error_only_once_it_covers_the_start() {
    let mut s = rp3();
    s.obstacles.push(Obstacle {
        ox: 0.3,
        oy: -0.2,
        ro: 0.5,
        beta: 0.01,
    });
    // The paper's coverage ignores the base link: L is defined, the physical arm is not safe.
    assert!(warnings_of(&s).contains(&ScenarioWarning::ObstacleOverBase { obstacle: 1 }));
    // Covering the whole arm, the start itself is inside the obstacle: outside the domain.
    s.coverage = Coverage::WholeArm;
    assert!(matches!(
        error_of(&s),
        ScenarioError::StartInsideObstacle { obstacle: 1, .. }
    ));
}

#[test]
fn an_unreachable_target_is_a_warning() {
    // Too close: inside the revolute link's length l = 4.
    let mut s = rp3();
    s.target.a = 1.0;
    s.target.b = 1.0;
    assert!(matches!(
        warnings_of(&s)[0],
        ScenarioWarning::TargetUnreachable { min, max, .. } if min == 4.0 && max == 11.5
    ));
    // Too far: beyond l + Σ r_max = 11.5.
    let mut s = rp3();
    s.target.a = 12.0;
    s.target.b = 0.0;
    let warning = warnings_of(&s)[0].clone();
    assert!(
        matches!(warning, ScenarioWarning::TargetUnreachable { distance, .. } if distance == 12.0)
    );
    assert_eq!(warning.field(), "target");
    assert!(warning.to_string().contains("outside the arm's reach"));
    // A disk whose centre is out of reach but which overlaps the reach (the arm arrives there)
    // is only partly unreachable, at either edge; a waypoint's likewise, and a waypoint whose
    // centre is just inside is no warning.
    for centre in [11.5, 11.5 + 0.5 * rp3().target.radius, 4.0] {
        let mut s = rp3();
        (s.target.a, s.target.b) = (centre, 0.0);
        s.obstacles.clear();
        let warnings = warnings_of(&s);
        assert!(
            matches!(
                warnings[..],
                [ScenarioWarning::TargetDiskPartlyUnreachable { .. }]
            ),
            "centre at {centre}: {warnings:?}"
        );
        s.waypoints = vec![s.target];
        s.target = rp3().target;
        let warnings = warnings_of(&s);
        let partly = matches!(
            warnings[..],
            [ScenarioWarning::WaypointPartlyUnreachable { waypoint: 0, .. }]
        );
        assert!(partly, "waypoint at {centre}: {warnings:?}");
        s.waypoints[0].a = if centre > 5.0 {
            11.5 - 1e-9
        } else {
            4.0 + 1e-9
        };
        assert!(warnings_of(&s).is_empty(), "waypoint just inside the reach");
    }
}

/// A disk smaller than the resolution of the end effector's coordinates there can be entered
/// only by rounding (a target of radius 1e-300 ran to t_final without a word): a warning for the
/// target and for each waypoint, naming its field; a radius a few ulp above it is none.
#[test]
fn a_disk_below_the_resolution_of_the_position_is_a_warning() {
    let below = |s: &lbcs::Scenario| -> Vec<String> {
        (warnings_of(s).iter())
            .filter(|w| matches!(w, ScenarioWarning::DiskBelowResolution { .. }))
            .map(ScenarioWarning::field)
            .collect()
    };
    let mut s = rp3();
    assert!(below(&s).is_empty());
    s.target.radius = 1e-300;
    s.waypoints = vec![s.target, rp3().target];
    assert_eq!(below(&s), ["waypoints[0]", "target"]);
    // l + Σ r_max = 11.5: four ulp are 7.1e-15.
    s.target.radius = 1e-14;
    s.waypoints.clear();
    assert!(below(&s).is_empty(), "{:?}", warnings_of(&s));
    s.target.radius = 7e-15;
    assert_eq!(below(&s), ["target"]);
}

/// An initial angle whose ulp is above 1e-9 rad is a warning (a run from θ = 1e300 stalls: its
/// turns are below one ulp), and the same angle reduced modulo 2π passes.
#[test]
fn an_angle_too_large_to_turn_is_a_warning() {
    let mut s = rp3();
    for (theta, coarse) in [
        (8388607.0, false),
        (8388609.0, true),
        (-1e10, true),
        (1e300, true),
        (f64::MAX, true),
    ] {
        s.initial.theta = theta;
        let warnings = warnings_of(&s);
        let found = warnings.iter().find(|w| w.field() == "initial.theta");
        assert_eq!(found.is_some(), coarse, "θ = {theta}: {warnings:?}");
        if let Some(ScenarioWarning::CoarseAngle { resolution, .. }) = found {
            let spacing = theta.abs().next_up() - theta.abs();
            let spacing = if theta == f64::MAX {
                2f64.powi(971)
            } else {
                spacing
            };
            assert_eq!(*resolution, spacing, "θ = {theta}");
        }
        s.initial.theta = theta.rem_euclid(std::f64::consts::TAU);
        assert!(warnings_of(&s).is_empty(), "θ mod 2π = {}", s.initial.theta);
    }
}

#[test]
fn a_target_inside_an_obstacle_is_a_warning() {
    let mut s = rp3();
    s.obstacles[0].ox = 3.6;
    s.obstacles[0].oy = 3.4;
    assert!(warnings_of(&s).contains(&ScenarioWarning::TargetInsideObstacle { obstacle: 0 }));
}

/// The same for a waypoint (a run through one inside paper-rp3's obstacle ends trapped).
#[test]
fn a_waypoint_inside_an_obstacle_is_a_warning() {
    let mut s = rp3();
    let o = s.obstacles[0];
    s.waypoints.push(lbcs::Target {
        a: o.ox + 0.4 * o.ro,
        b: o.oy,
        radius: 0.1,
    });
    let expected = ScenarioWarning::WaypointInsideObstacle {
        waypoint: 0,
        obstacle: 0,
    };
    let warnings = warnings_of(&s);
    assert!(warnings.contains(&expected), "{warnings:?}");
    assert_eq!(expected.field(), "waypoints[0]");
    s.waypoints[0].a = o.ox + 1.1 * o.ro;
    assert!(!warnings_of(&s).contains(&expected));
}

/// A waypoint behind an obstacle, seen from the base, is a warning, as such a target is; one
/// beside it (where `--escape` puts its waypoint for paper-rp3's trapped arm) is not.
#[test]
fn a_waypoint_behind_an_obstacle_is_a_warning() {
    let mut s = rp3();
    let o = s.obstacles[0];
    let behind = lbcs::Target {
        a: 1.6 * o.ox,
        b: 1.6 * o.oy,
        radius: 0.1,
    };
    let beside = lbcs::Target {
        a: 3.93,
        b: 2.19,
        radius: 0.1,
    };
    s.waypoints = vec![beside, behind];
    let blocked = |waypoint| ScenarioWarning::WaypointLineOfSight {
        waypoint,
        obstacle: 0,
    };
    let warnings = warnings_of(&s);
    assert!(warnings.contains(&blocked(1)), "{warnings:?}");
    assert!(!warnings.contains(&blocked(0)), "{warnings:?}");
    assert_eq!(blocked(1).field(), "waypoints[1]");
}

#[test]
fn gains_or_targets_that_overflow_l_or_the_control_law_are_errors_naming_them() {
    type Spoil = fn(&mut Scenario);
    fn waypoint(a: f64, b: f64) -> Target {
        Target { a, b, radius: 0.1 }
    }
    let cases: [(&str, Spoil); 13] = [
        ("gains.alpha", |s| s.gains.alpha = 1e308),
        ("gains.gamma[1]", |s| s.gains.gamma[1] = 1e308),
        ("obstacles[0].beta", |s| s.obstacles[0].beta = 1e308),
        ("gains.mu", |s| s.gains.mu = 1e308),
        ("gains.phi[2]", |s| s.gains.phi[2] = f64::MAX),
        // A far target: H is the large factor, not a gain.
        ("target.a", |s| s.target.a = 1e150),
        ("target.b", |s| s.target.b = 1e308),
        ("target.b", |s| s.target.b = -1e120),
        // The first leg runs at the start; a later leg's H must be finite there too.
        ("waypoints[0].a", |s| {
            s.waypoints = vec![waypoint(1e200, 0.0)]
        }),
        ("waypoints[1].b", |s| {
            s.waypoints = vec![waypoint(3.0, 3.0), waypoint(0.0, 1e200)];
        }),
        // H finite there, its gradient and the control law not.
        ("waypoints[1].a", |s| {
            s.waypoints = vec![waypoint(3.0, 3.0), waypoint(1e150, 1e150)];
        }),
        // The arm, not the obstacle at x = 5.2 nor the target, is too long.
        ("arm.base", |s| s.arm.base = 1e150),
        ("arm.base", |s| {
            s.arm.base = 1e300;
            s.obstacles.clear();
        }),
    ];
    for (field, spoil) in cases {
        let mut s = rp3();
        spoil(&mut s);
        match error_of(&s) {
            ScenarioError::Overflow { field: got, .. } => assert_eq!(got, field),
            other => panic!("{field}: expected Overflow, got {other:?}"),
        }
    }
    // A start at a link's limit, rather than its gain, is the cause (it named Υ = 4e-4).
    let mut s = rp3();
    s.initial.r[2] = 1e-300;
    match error_of(&s) {
        ScenarioError::OverflowAtLimit { field, limit, .. } => {
            assert_eq!((field.as_str(), limit), ("initial.r[2]", 0.0))
        }
        other => panic!("expected OverflowAtLimit, got {other:?}"),
    }
    // A start next to an obstacle, rather than its β = 0.01, is the cause.
    let mut s = rp3();
    s.initial.theta = 0.0;
    s.obstacles[0] = Obstacle {
        ox: s.arm.base + s.initial.r.iter().sum::<f64>(),
        oy: 1e-150,
        ro: 1e-300,
        beta: 0.01,
    };
    match error_of(&s) {
        ScenarioError::OverflowNearObstacle { obstacle, w, .. } => {
            assert!(obstacle == 0 && w > 0.0 && w < 1e-290, "W = {w:e}")
        }
        other => panic!("expected OverflowNearObstacle, got {other:?}"),
    }
    // Large but harmless.
    let mut s = rp3();
    s.gains.alpha = 1e100;
    assert!(s.validate().is_ok());
}

#[test]
fn check_reports_every_error_at_once() {
    let mut s = rp3();
    s.arm.base = -1.0;
    s.gains.mu = f64::NAN;
    s.obstacles[0].ro = 0.0;
    let errors = s.check().errors;
    assert_eq!(errors.len(), 3, "{errors:?}");
}

#[test]
fn geometric_problems_that_are_not_fatal_are_warnings() {
    // An obstacle on the line from the base to the target centre, away from the start pose.
    let mut s = rp3();
    s.obstacles[0] = Obstacle {
        ox: 2.0,
        oy: 2.0,
        ro: 0.3,
        beta: 0.01,
    };
    let warnings = s.validate().unwrap();
    assert!(warnings.contains(&ScenarioWarning::LineOfSight { obstacle: 0 }));
    // It reaches inside radius l, which the paper's coverage does not protect ...
    assert!(warnings.contains(&ScenarioWarning::UnprotectedBaseLink {
        obstacle: 0,
        base: 4.0
    }));
    // ... and whole-arm coverage does.
    s.coverage = Coverage::WholeArm;
    let warnings = s.validate().unwrap();
    assert!(
        !warnings
            .iter()
            .any(|w| matches!(w, ScenarioWarning::UnprotectedBaseLink { .. }))
    );

    // A target disk that pokes out of the reachable annulus.
    let mut s = rp3();
    s.target.a = 11.45;
    s.target.b = 0.0;
    s.obstacles.clear();
    assert!(
        s.validate()
            .unwrap()
            .iter()
            .any(|w| matches!(w, ScenarioWarning::TargetDiskPartlyUnreachable { .. }))
    );
}

/// A start whose base link lies in an obstacle is in the model's domain under the paper's
/// coverage (which leaves that link out), so the run starts, and collides at t = 0: `check`
/// says so, as `simulate`'s audit does.
#[test]
fn a_start_in_contact_through_an_unprotected_part_is_a_warning() {
    let mut s = rp3();
    s.obstacles[0] = Obstacle {
        ox: 2.0,
        oy: 0.1,
        ro: 0.3,
        beta: 0.01,
    };
    let warnings = s.validate().unwrap();
    let contact = warnings.iter().find_map(|w| match w {
        ScenarioWarning::StartInCollision {
            obstacle: 0,
            part,
            clearance,
        } => Some((*part, *clearance)),
        _ => None,
    });
    let (part, clearance) = contact.expect("the start's contact is a warning");
    assert_eq!(part, lbcs::geometry::ArmPart::Base);
    assert!((clearance - (0.1 - 0.3)).abs() < 1e-12, "{clearance}");
    let run = lbcs::simulation::simulate(&s, &lbcs::simulation::Settings::default()).unwrap();
    assert_eq!(run.summary.collisions.first().map(|c| c.start), Some(0.0));
    // Touching it (θ = 0, the edge on the base link): 0 inside, not −0.
    let mut touching = s.clone();
    touching.initial.theta = 0.0;
    touching.obstacles[0].oy = 0.3;
    let warnings = touching.validate().unwrap();
    let message = warnings
        .iter()
        .find(|w| matches!(w, ScenarioWarning::StartInCollision { .. }))
        .map(ToString::to_string)
        .expect("a touch is a contact");
    assert!(message.contains("(the base link 0 inside"), "{message}");
    // Clear of it, no warning.
    s.obstacles[0].oy = 0.4;
    let warnings = s.validate().unwrap();
    let starts_in_contact =
        |w: &ScenarioWarning| matches!(w, ScenarioWarning::StartInCollision { .. });
    assert!(!warnings.iter().any(starts_in_contact));
}

#[test]
fn errors_name_the_field_and_the_reason() {
    let mut s = rp3();
    s.gains.gamma[1] = -3.0;
    assert_eq!(
        error_of(&s).to_string(),
        "gains.gamma[1] = -3 must be positive"
    );
    let mut s = rp3();
    s.arm.r_max[2] = f64::NAN;
    assert_eq!(
        error_of(&s).to_string(),
        "arm.r_max[2] = NaN is not a finite number"
    );
}

#[test]
fn the_controller_of_a_model_needs_only_its_numbers() {
    // A start outside the domain and an unreachable target: the model is still defined.
    let mut s = rp3();
    s.initial.r[0] = 9.0;
    s.target.a = 30.0;
    assert!(s.validate().is_err());
    let controller = s.controller().expect("the model is defined");
    assert!(controller.control(0.0, &[0.7, 0.6, 0.5]).is_ok());
    // A bad number is still an error, with the file's field path.
    s.gains.upsilon[1] = -1.0;
    assert_eq!(
        s.controller().unwrap_err().to_string(),
        "gains.upsilon[1] = -1 must be positive"
    );
}

/// An obstacle so far that `W = ½(d² − ro²)` overflows f64 somewhere within the arm's reach is an
/// error naming its largest number (or the arm's reach, where that is what is too long); just
/// inside the limit, the scenario is valid and the controller finite everywhere in reach.
#[test]
fn an_obstacle_whose_barrier_overflows_within_reach_is_rejected() {
    let far = 2f64.powi(510);
    for (ox, oy, ro, field) in [
        (f64::MAX, 0.0, 0.5, "obstacles[0].ox"),
        (3.0, -far, 0.5, "obstacles[0].oy"),
        (0.0, 1e153, far, "obstacles[0].ro"),
    ] {
        let mut scenario = rp3();
        scenario.obstacles[0] = Obstacle {
            ox,
            oy,
            ro,
            beta: 0.1,
        };
        match error_of(&scenario) {
            ScenarioError::OutOfRange { field: f, .. } => assert_eq!(f, field),
            other => panic!("{field}: {other}"),
        }
    }
    for (field, spoil) in [
        (
            "arm.r_max",
            (|s| s.arm.r_max = vec![2f64.powi(510); 3]) as fn(&mut Scenario),
        ),
        ("arm.base", |s| s.arm.base = 1e300),
    ] {
        let mut scenario = rp3();
        spoil(&mut scenario);
        match error_of(&scenario) {
            ScenarioError::OutOfRange { field: f, .. } => assert_eq!(f, field),
            other => panic!("{field}: {other}"),
        }
    }
    let mut scenario = rp3();
    scenario.obstacles[0] = Obstacle {
        ox: 0.0,
        oy: -far / 4.0,
        ro: 0.5,
        beta: 0.1,
    };
    scenario.validate().expect("inside the limit");
    let controller = scenario.controller().unwrap();
    for theta in [0.0, -1.5, -1.57, 3.0] {
        assert!(
            controller.control(theta, &[2.4, 2.4, 2.4]).is_ok(),
            "θ = {theta}"
        );
    }
}
