//! The physical arm's clearance against an independent segment–disk distance, on random geometry.

use approx::assert_relative_eq;
use lbcs::geometry::{ArmPart, arm_clearance, part_span, span_clearance};
use lbcs::{Obstacle, Pose};
use proptest::prelude::*;

/// Distance from `p` to the segment `a–b` in Cartesian coordinates: the textbook projection onto
/// the segment's direction, written independently of the arm-frame form the library uses.
fn segment_point_distance(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let w = [p[0] - a[0], p[1] - a[1]];
    let length2 = d[0] * d[0] + d[1] * d[1];
    let t = if length2 == 0.0 {
        0.0
    } else {
        ((w[0] * d[0] + w[1] * d[1]) / length2).clamp(0.0, 1.0)
    };
    let q = [a[0] + t * d[0], a[1] + t * d[1]];
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
}

/// The joints of the arm in the plane: base, the revolute joint at `l`, then one per link.
fn joints(theta: f64, base: f64, r: &[f64]) -> Vec<[f64; 2]> {
    let u = [theta.cos(), theta.sin()];
    let mut distance = 0.0;
    let mut points = vec![[0.0, 0.0]];
    for length in std::iter::once(base).chain(r.iter().copied()) {
        distance += length;
        points.push([distance * u[0], distance * u[1]]);
    }
    points
}

fn geometry() -> impl Strategy<Value = (f64, f64, Vec<f64>, Obstacle<f64>)> {
    (
        -7.0..7.0f64,
        0.1..5.0f64,
        prop::collection::vec(0.01..3.0f64, 1..8),
        (-12.0..12.0f64, -12.0..12.0f64, 0.05..3.0f64),
    )
        .prop_map(|(theta, base, r, (ox, oy, ro))| {
            (
                theta,
                base,
                r,
                Obstacle {
                    ox,
                    oy,
                    ro,
                    beta: 0.01,
                },
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(256)
    ))]

    #[test]
    fn every_part_and_the_whole_arm_agree_with_the_independent_distance(
        (theta, base, r, obstacle) in geometry()
    ) {
        let pose = Pose::new(theta, base, &r);
        let points = joints(theta, base, &r);
        let centre = [obstacle.ox, obstacle.oy];
        let mut independent_min = f64::INFINITY;
        for part in ArmPart::all(r.len()) {
            let k = part.index().unwrap();
            let expected = segment_point_distance(points[k], points[k + 1], centre) - obstacle.ro;
            let got = span_clearance(&pose, part_span(base, &r, part).unwrap(), &obstacle);
            assert_relative_eq!(got, expected, epsilon = 1e-12, max_relative = 1e-12);
            independent_min = independent_min.min(expected);
        }
        let (whole, closest_part) = arm_clearance(&pose, &obstacle, &r);
        assert_relative_eq!(whole, independent_min, epsilon = 1e-12, max_relative = 1e-12);
        // The part named is one that comes closest.
        let k = closest_part.index().unwrap();
        let at_part = segment_point_distance(points[k], points[k + 1], centre) - obstacle.ro;
        assert_relative_eq!(at_part, independent_min, epsilon = 1e-9, max_relative = 1e-9);
    }
}

#[test]
fn parts_are_named_from_the_base_outwards() {
    let parts: Vec<ArmPart> = ArmPart::all(2).collect();
    assert_eq!(parts, [ArmPart::Base, ArmPart::Link(0), ArmPart::Link(1)]);
    for (position, part) in parts.iter().enumerate() {
        assert_eq!(part.index(), Some(position));
    }
    assert_eq!(
        ArmPart::Link(usize::MAX).index(),
        None,
        "past usize, not wrapped to the base"
    );
    assert_eq!(ArmPart::Link(1).to_string(), "link 1");
    assert_eq!(ArmPart::Base.to_string(), "the base link");
    assert_eq!(
        part_span(4.0, &[1.0, 2.0], ArmPart::Link(1)),
        Some((5.0, 7.0))
    );
    // A link the arm does not have has no span (it panicked).
    assert_eq!(part_span(4.0, &[1.0, 2.0], ArmPart::Link(2)), None);
    assert_eq!(part_span(4.0, &[1.0, 2.0], ArmPart::Link(usize::MAX)), None);
}
