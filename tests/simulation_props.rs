//! Property test: over random valid scenarios, every accepted state is inside the domain and every
//! run ends with an outcome. `PROPTEST_CASES` sets the number of cases (default 32).

use lbcs::simulation::{Integrator, Outcome, OutcomeClass, Recording, Settings, simulate};
use lbcs::{Arm, Coverage, Gains, JointState, Obstacle, Scenario, Target};
use proptest::prelude::*;

fn scenario() -> impl Strategy<Value = Scenario> {
    (1usize..=4, 1.0..5.0f64, any::<bool>()).prop_flat_map(|(n, base, whole_arm)| {
        let links = prop::collection::vec((0.5..3.0f64, 0.05..0.95f64), n);
        let obstacle = (
            -1.0..1.0f64,
            0.0..std::f64::consts::TAU,
            0.2..1.0f64,
            1e-3..0.1f64,
        );
        (
            links,
            prop::collection::vec(obstacle, 0..=3),
            (0.1..0.9f64, -3.2..3.2f64, 0.05..0.3f64),
            (
                -3.2..3.2f64,
                0.1..1.0f64,
                1e-3..1e-1f64,
                1e-4..1e-2f64,
                1e-5..1e-3f64,
            ),
        )
            .prop_map(move |(links, obstacles, target, gains)| {
                let r_max: Vec<f64> = links.iter().map(|l| l.0).collect();
                let reach: f64 = r_max.iter().sum();
                let (fraction, angle, radius) = target;
                let distance = base + fraction * reach;
                let (theta, alpha, mu, phi, barrier) = gains;
                Scenario {
                    waypoints: Vec::new(),
                    arm: Arm {
                        base,
                        r_max: r_max.clone(),
                    },
                    gains: Gains {
                        alpha,
                        mu,
                        gamma: vec![barrier; n],
                        upsilon: vec![barrier; n],
                        phi: vec![phi; n],
                    },
                    target: Target {
                        a: distance * angle.cos(),
                        b: distance * angle.sin(),
                        radius,
                    },
                    // Obstacles around the arm's workspace: `u` is the radial position from the
                    // base link (−1) to full reach (+1).
                    obstacles: obstacles
                        .into_iter()
                        .map(|(u, phase, ro, beta)| {
                            let d = base + 0.5 * (u + 1.0) * reach;
                            Obstacle {
                                ox: d * phase.cos(),
                                oy: d * phase.sin(),
                                ro,
                                beta,
                            }
                        })
                        .collect(),
                    coverage: if whole_arm {
                        Coverage::WholeArm
                    } else {
                        Coverage::Prismatic
                    },
                    initial: JointState {
                        theta,
                        r: links.iter().map(|&(r_max, f)| r_max * f).collect(),
                    },
                }
            })
    })
}

fn integrator() -> impl Strategy<Value = Integrator> {
    prop_oneof![
        Just(Integrator::default()),
        (1e-3..1e-1f64).prop_map(|tol| Integrator::DormandPrince {
            rtol: tol,
            atol: tol,
            initial_step: 1.0,
            max_step: 1e3,
        }),
        (0.5..40.0f64).prop_map(|step| Integrator::Rk4 { step }),
    ]
}

fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(32);
    ProptestConfig::with_cases(cases)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn accepted_states_stay_in_the_domain_and_runs_end(
        scenario in scenario(),
        integrator in integrator(),
        every_step in any::<bool>(),
    ) {
        prop_assume!(scenario.validate().is_ok());
        let settings = Settings {
            integrator,
            t_final: 3000.0,
            max_steps: 20_000,
            recording: if every_step { Recording::EveryStep } else { Recording::Every(7.0) },
            ..Settings::default()
        };
        let run = simulate(&scenario, &settings).expect("a valid scenario");
        prop_assert!(run.outcome.time() <= settings.t_final, "{}", run.outcome);
        prop_assert!(run.stats.accepted_steps <= settings.max_steps);
        if let Integrator::DormandPrince { .. } = integrator {
            prop_assert_eq!(run.stats.value_rises, 0);
            let left = matches!(run.outcome, Outcome::LeftDomain { .. });
            prop_assert!(!left || run.stats.domain_rejections > 0, "{}", run.outcome);
        }
        prop_assert!(!run.trajectory.is_empty());
        let times: Vec<f64> = run.trajectory.iter().map(|s| s.t).collect();
        prop_assert!(times.windows(2).all(|t| t[1] > t[0]), "time runs backwards: {:?}", times);
        let whole = scenario.coverage == Coverage::WholeArm;
        for s in &run.trajectory {
            let in_travel = (s.r.iter().zip(&scenario.arm.r_max)).all(|(&r, &r_max)| r > 0.0 && r < r_max);
            for (&r, &r_max) in s.r.iter().zip(&scenario.arm.r_max) {
                // The summary's minima hold for every sample (they were taken over the
                // accepted states alone, and interpolated samples went 3 % lower).
                prop_assert!(run.summary.min_retraction <= r, "{:?}", s);
                prop_assert!(run.summary.min_extension <= r_max - r, "{:?}", s);
            }
            // The barrier keeps the whole physical arm clear when it covers the whole arm; a
            // sample between accepted states that a loose tolerance carries into an obstacle
            // is one the audit reports.
            let clear = s.clearance.iter().all(|&c| c > 0.0);
            prop_assert!(!whole || clear || run.class() == OutcomeClass::Collided, "touches an obstacle unreported: {:?}", s);
            // The closest approach bounds every sample's clearance exactly.
            for (&c, closest) in s.clearance.iter().zip(&run.summary.min_clearance) {
                prop_assert!(closest.clearance <= c, "{:?} above the sample's {}", closest, c);
            }
            match (s.value, s.l_dot) {
                (Some(l), Some(l_dot)) => prop_assert!(l.is_finite() && l >= 0.0 && l_dot <= 0.0, "{:?}", s),
                // No `L` only outside the model's domain: a link beyond its travel, or the
                // covered part of the arm inside an obstacle (the model's W ≤ 0).
                (None, None) => {
                    let pose = lbcs::Pose::new(s.theta, scenario.arm.base, &s.r);
                    let touches = (scenario.obstacles.iter())
                        .map(|o| lbcs_model::obstacle_clearance(&pose, o, scenario.coverage))
                        .any(|w| w.is_nan() || w <= 0.0);
                    prop_assert!(!in_travel || touches, "no L inside the domain: {:?}", s);
                }
                _ => prop_assert!(false, "L without L̇ or the reverse: {:?}", s),
            }
        }
        let summary = &run.summary;
        // A proven collision is recorded exactly when the closest approach is a penetration; any
        // collision, proven or not ruled out, is the verdict.
        let touched = summary.min_clearance.iter().any(|c| c.clearance <= 0.0);
        let proven = summary.collisions.iter().any(|c| c.proven);
        prop_assert_eq!(touched, proven, "{:?}", summary);
        let collided = !summary.collisions.is_empty();
        prop_assert_eq!(collided, run.class() == OutcomeClass::Collided);
        // With whole-arm coverage and the default tolerances the arm never touches. A fixed RK4
        // step, or DP with loose tolerances, may jump across a thin obstacle between two clear
        // states, stage by stage inside the domain: the audit sees that on the interpolant.
        if scenario.coverage == Coverage::WholeArm && integrator == Integrator::default() {
            prop_assert!(!touched, "{:?}", summary);
        }
        // The accepted states stay inside the travel; the path between them may not (the
        // minima are the path's), except with the default tolerances. A sample outside it, or
        // inside an obstacle, has no `L` (above).
        let inside = summary.min_retraction > 0.0 && summary.min_extension > 0.0;
        prop_assert!(inside || integrator != Integrator::default(), "{:?}", summary);
        // A path beyond the travel is recorded, and makes the run one that left the domain.
        prop_assert_eq!(summary.beyond_travel.is_none(), inside, "{:?}", summary);
        if !inside && !collided {
            prop_assert_eq!(run.class(), OutcomeClass::LeftDomain);
        }
        prop_assert!(summary.final_value.is_finite());
        let last = run.trajectory.last().expect("the final sample");
        prop_assert_eq!(last.t, summary.final_time);
    }
}
