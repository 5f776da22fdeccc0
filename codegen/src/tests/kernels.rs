//! The traced kernels against finite differences of the model, in all three regimes of the
//! clamp, and the mutations that these comparisons must catch.

use lbcs_model::{Coverage, Pose};

use super::fixtures::*;
use crate::{ClampRule, Mutation, Options, trace_links, trace_obstacle};

/// The largest relative error of the obstacle kernel's partials against finite differences of the
/// model, over random poses in all three regimes.
fn obstacle_kernel_error(options: &Options) -> f64 {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut worst: f64 = 0.0;
    for coverage in Coverage::ALL {
        let traced = trace_obstacle(coverage, true, options);
        for regime in REGIMES {
            for _ in 0..20 {
                let theta = rng.uniform(-3.0, 3.0);
                let base = rng.uniform(1.0, 4.0);
                let prismatic = rng.uniform(0.5, 3.0);
                let obstacle = obstacle_in(&mut rng, theta, base, prismatic, coverage, regime);
                let pose = Pose::new(theta, base, &[prismatic]);
                let outputs = obstacle_outputs(&traced, &pose, &obstacle);
                let barrier = |theta: f64, prismatic: f64| {
                    lbcs_model::obstacle_barrier(
                        &Pose::new(theta, base, &[prismatic]),
                        &obstacle,
                        coverage,
                    )
                };
                let lambda =
                    lbcs_model::closest_point_parameter(&pose, &obstacle, coverage).clamp(0.0, 1.0);
                match regime {
                    Regime::Interior => assert!(lambda > 0.0 && lambda < 1.0),
                    Regime::ClampedAtZero => assert_eq!(lambda, 0.0),
                    Regime::ClampedAtOne => assert_eq!(lambda, 1.0),
                }
                let w = lbcs_model::obstacle_clearance(&pose, &obstacle, coverage);
                assert!(w > 0.0);
                assert!(relative_error(outputs[0], w) < 1e-12);
                assert!(relative_error(outputs[1], barrier(theta, prismatic)) < 1e-12);
                let h = 1e-6;
                let fd_theta =
                    (barrier(theta + h, prismatic) - barrier(theta - h, prismatic)) / (2.0 * h);
                let fd_r =
                    (barrier(theta, prismatic + h) - barrier(theta, prismatic - h)) / (2.0 * h);
                worst = worst
                    .max(relative_error(outputs[2], fd_theta))
                    .max(relative_error(outputs[3], fd_r));
            }
        }
    }
    worst
}

#[test]
fn obstacle_kernels_match_finite_differences_in_every_regime() {
    for clamp in [ClampRule::Envelope, ClampRule::ChainRule] {
        let error = obstacle_kernel_error(&Options {
            clamp,
            ..Options::default()
        });
        assert!(error < 1e-6, "{clamp:?}: {error}");
    }
}

#[test]
fn obstacle_mutation_is_caught() {
    let options = Options {
        mutation: Some(Mutation::ObstacleThetaFirstTerm),
        ..Options::default()
    };
    assert!(obstacle_kernel_error(&options) > 1e-3);
}

#[test]
fn envelope_and_chain_rule_agree() {
    let mut rng = Rng(42);
    for coverage in Coverage::ALL {
        let envelope = trace_obstacle(coverage, true, &Options::default());
        let chain = trace_obstacle(
            coverage,
            true,
            &Options {
                clamp: ClampRule::ChainRule,
                ..Options::default()
            },
        );
        assert!(
            envelope.graph.len() < chain.graph.len(),
            "the envelope rule prunes Ω"
        );
        for regime in REGIMES {
            for _ in 0..20 {
                let theta = rng.uniform(-3.0, 3.0);
                let (base, prismatic) = (rng.uniform(1.0, 4.0), rng.uniform(0.5, 3.0));
                let obstacle = obstacle_in(&mut rng, theta, base, prismatic, coverage, regime);
                let pose = Pose::new(theta, base, &[prismatic]);
                let a = obstacle_outputs(&envelope, &pose, &obstacle);
                let b = obstacle_outputs(&chain, &pose, &obstacle);
                for (a, b) in a.iter().zip(&b) {
                    assert!(relative_error(*a, *b) < 1e-12, "{regime:?}: {a} vs {b}");
                }
            }
        }
    }
}

/// The largest relative error of the per-`n` kernel (fed by the obstacle kernel) against finite
/// differences of `lbcs_model::lyapunov`.
fn link_kernel_error(n: usize, options: &Options) -> f64 {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d ^ n as u64);
    let traced = trace_links(n, true, options);
    let mut worst: f64 = 0.0;
    for coverage in Coverage::ALL {
        let obstacle_kernel = trace_obstacle(coverage, true, &Options::default());
        for regimes in [
            &[][..],
            &[Regime::Interior],
            &[Regime::ClampedAtZero, Regime::ClampedAtOne],
        ] {
            for _ in 0..10 {
                let scene = scene(&mut rng, n, coverage, regimes);
                let values = traced
                    .graph
                    .eval_all(&scene.inputs(&traced.graph), &mut |_, pose| {
                        scene.obstacle_sum(&obstacle_kernel, pose)
                    });
                let outputs: Vec<f64> = traced.outputs.iter().map(|o| values[o.index()]).collect();
                let value = scene.lyapunov(scene.theta, &scene.r);
                assert!(
                    relative_error(outputs[0], value) < 1e-12,
                    "{} vs {value}",
                    outputs[0]
                );
                let h = 1e-6;
                let fd_theta = (scene.lyapunov(scene.theta + h, &scene.r)
                    - scene.lyapunov(scene.theta - h, &scene.r))
                    / (2.0 * h);
                worst = worst.max(relative_error(outputs[1], fd_theta));
                for k in 0..n {
                    let shifted = |delta: f64| {
                        let mut r = scene.r.clone();
                        r[k] += delta;
                        scene.lyapunov(scene.theta, &r)
                    };
                    let fd = (shifted(h) - shifted(-h)) / (2.0 * h);
                    worst = worst.max(relative_error(outputs[2 + k], fd));
                }
            }
        }
    }
    worst
}

#[test]
fn link_kernels_match_finite_differences() {
    for n in 1..=3 {
        let error = link_kernel_error(n, &Options::default());
        assert!(error < 1e-6, "n = {n}: {error}");
    }
}

#[test]
fn link_mutations_are_caught() {
    for mutation in [
        Mutation::ObstacleSumPrismatic,
        Mutation::ObstacleSumTheta,
        Mutation::FirstLinkBarrier,
    ] {
        let options = Options {
            mutation: Some(mutation),
            ..Options::default()
        };
        assert!(
            link_kernel_error(2, &options) > 1e-3,
            "{mutation:?} not caught"
        );
    }
}
