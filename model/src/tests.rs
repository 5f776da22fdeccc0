//! Unit tests of the model in f64.

use crate::*;

fn globals() -> Globals<f64> {
    Globals {
        base: 4.0,
        alpha: 0.5,
        a: 3.5,
        b: 3.5,
    }
}

#[test]
fn end_effector_is_reach_along_the_arm() {
    let pose = Pose::new(0.3, 4.0, &[0.5, 0.25]);
    let (x, y) = pose.end_effector();
    assert!((x - 4.75 * 0.3f64.cos()).abs() < 1e-15);
    assert!((y - 4.75 * 0.3f64.sin()).abs() < 1e-15);
}

#[test]
fn interior_clearance_is_the_perpendicular_distance() {
    // math.md: in the interior regime W = ½(|o|² − (u·o)² − ro²), independent of R.
    let pose = Pose::new(0.0, 1.0, &[3.0]);
    let obstacle = Obstacle {
        ox: 2.5,
        oy: 1.0,
        ro: 0.5,
        beta: 1.0,
    };
    let w: f64 = obstacle_clearance(&pose, &obstacle, Coverage::Prismatic);
    assert!((w - 0.5 * (1.0 - 0.25)).abs() < 1e-15);
}

#[test]
fn clamped_clearance_uses_the_segment_ends() {
    // Obstacle beyond the end effector: λ clamps to 0, the closest point is the end effector.
    let pose = Pose::new(0.0, 1.0, &[1.0]);
    let obstacle = Obstacle {
        ox: 4.0,
        oy: 0.0,
        ro: 1.0,
        beta: 1.0,
    };
    assert_eq!(
        closest_point(&pose, &obstacle, Coverage::Prismatic),
        (2.0, 0.0)
    );
    // Obstacle behind the base of the prismatic segment: λ clamps to 1, the joint at `l`.
    let behind = Obstacle {
        ox: -3.0,
        ..obstacle
    };
    assert_eq!(
        closest_point(&pose, &behind, Coverage::Prismatic),
        (1.0, 0.0)
    );
    assert_eq!(
        closest_point(&pose, &behind, Coverage::WholeArm),
        (0.0, 0.0)
    );
}

/// The crate docs' literal `Ω_i, λ_i, X_i, Y_i, W_i`, against which the division-free form is checked.
fn literal_clearance(pose: &Pose<f64>, o: &Obstacle<f64>, coverage: Coverage) -> f64 {
    let (x, y) = pose.end_effector();
    let length = covered_length(pose, coverage);
    let omega = (pose.cos * (x - o.ox) + pose.sin * (y - o.oy)) / length;
    let lambda = omega.clamp(0.0, 1.0);
    let (cx, cy) = (
        x - lambda * length * pose.cos,
        y - lambda * length * pose.sin,
    );
    0.5 * ((cx - o.ox).powi(2) + (cy - o.oy).powi(2) - o.ro * o.ro)
}

#[test]
fn clearance_equals_the_literal_formula_in_every_regime() {
    let mut worst: f64 = 0.0;
    for i in 0..200 {
        let theta = 0.37 * f64::from(i);
        let pose = Pose::new(theta, 1.5, &[0.4 + 0.01 * f64::from(i % 7), 0.8]);
        for (ox, oy) in [(2.0, 1.0), (-1.0, 0.5), (0.3, 0.2), (4.0, -3.0), (0.0, 2.6)] {
            let o = Obstacle {
                ox,
                oy,
                ro: 0.1,
                beta: 1.0,
            };
            for coverage in Coverage::ALL {
                let w = obstacle_clearance(&pose, &o, coverage);
                let literal = literal_clearance(&pose, &o, coverage);
                worst = worst.max((w - literal).abs() / literal.abs().max(1.0));
            }
        }
    }
    assert!(worst < 1e-14, "worst relative difference {worst:e}");
}

#[test]
fn lyapunov_vanishes_at_the_target_and_is_positive_elsewhere() {
    let links = [Link {
        r_max: 2.0,
        gamma: 1e-3,
        upsilon: 1e-3,
    }; 2];
    let g = Globals {
        a: 5.0,
        b: 0.0,
        ..globals()
    };
    assert_eq!(
        lyapunov(0.0, &[0.5, 0.5], &links, &g, &[], Coverage::Prismatic),
        0.0
    );
    assert!(lyapunov(0.1, &[0.5, 0.5], &links, &g, &[], Coverage::Prismatic) > 0.0);
}

#[test]
fn a_name_leaves_a_number_unchanged() {
    assert_eq!(2.5_f64.named("q", Some(0)), 2.5);
    assert_eq!(2.5_f32.named("rho", None), 2.5);
    assert!(f64::NAN.named("w", None).is_nan());
}

/// `sum` adds as the plain halving recursion does, bit for bit, at every length (its written-out
/// short cases included): terms of mixed magnitudes, where another order rounds differently.
#[test]
fn sum_is_the_balanced_halving_tree() {
    fn halving(xs: &[f64]) -> f64 {
        match xs {
            [] => 0.0,
            [x] => *x,
            _ => {
                let (left, right) = xs.split_at(xs.len() / 2);
                halving(left) + halving(right)
            }
        }
    }
    let terms: Vec<f64> = (0..70)
        .map(|k| (1.0 + k as f64).powi(3).sin() * 10f64.powi(k % 17 - 8))
        .collect();
    for n in 0..=terms.len() {
        let xs = &terms[..n];
        assert_eq!(sum(xs).to_bits(), halving(xs).to_bits(), "n = {n}");
    }
    // The order matters for these terms: a left-to-right sum differs somewhere.
    assert!((1..=terms.len()).any(|n| {
        let xs = &terms[..n];
        xs.iter().fold(0.0, |acc, x| acc + x).to_bits() != halving(xs).to_bits()
    }));
}
