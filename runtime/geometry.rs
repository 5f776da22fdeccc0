//! The physical arm: its parts as segments of one ray, and their signed distances to obstacles.
//!
//! The Lyapunov function protects only the part of the arm that its [`Coverage`](crate::Coverage)
//! names, through `W_i`, a *barrier* quantity (half the squared clearance of the covered segment).
//! What happened to the real arm is a separate question, answered here for every part: the
//! revolute base link from the base to radius `l`, and each prismatic link. Every part lies on the
//! ray from the base in direction `u = (cos θ, sin θ)`, so a part is an interval `[start, end]` of
//! distances along it, and its distance to an obstacle's centre `o` is
//! `|(clamp(u·o, start, end) − u·o, u⊥·o)|`.
//!
//! Throughout the crate, **clearance** means this signed distance from the arm (or one part) to an
//! obstacle's edge: positive while they are apart, minus the penetration depth while they overlap.

use std::fmt;

use crate::{Obstacle, Pose, Scenario, Target};

/// A rigid part of the arm.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ArmPart {
    /// The revolute base link, from the base to the joint at radius `l`.
    Base,
    /// Prismatic link `k` (from 0).
    Link(usize),
}

impl ArmPart {
    /// The parts of an arm with `n` prismatic links, from the base outwards.
    pub fn all(n: usize) -> impl Iterator<Item = ArmPart> {
        (0..=n).map(ArmPart::from_index)
    }

    /// The part at position `index` from the base: 0 is the base link, `k + 1` is link `k`.
    pub fn from_index(index: usize) -> ArmPart {
        match index {
            0 => ArmPart::Base,
            k => ArmPart::Link(k - 1),
        }
    }

    /// The inverse of [`from_index`](Self::from_index); `None` for `Link(usize::MAX)`, whose
    /// position does not fit a `usize` (and which no arm has).
    pub fn index(self) -> Option<usize> {
        match self {
            ArmPart::Base => Some(0),
            ArmPart::Link(k) => k.checked_add(1),
        }
    }
}

impl fmt::Display for ArmPart {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ArmPart::Base => f.write_str("the base link"),
            ArmPart::Link(k) => write!(f, "link {k}"),
        }
    }
}

/// The distances `[start, end]` from the base, along the arm, that `part` spans at extensions `r`;
/// `None` for a link that an arm of `r.len()` links does not have.
pub fn part_span(base: f64, r: &[f64], part: ArmPart) -> Option<(f64, f64)> {
    match part {
        ArmPart::Base => Some((0.0, base)),
        ArmPart::Link(k) => {
            let (inner, link) = (r.get(..k)?, r.get(k)?);
            let start = base + inner.iter().sum::<f64>();
            Some((start, start + link))
        }
    }
}

/// The signed distance from the segment `[start, end]` of the ray of `pose` to the obstacle's edge.
/// (A span may be reversed, `end < start`, in an interpolated state outside the domain.)
pub fn span_clearance(pose: &Pose<f64>, (start, end): (f64, f64), obstacle: &Obstacle<f64>) -> f64 {
    let (along, across) = lbcs_model::obstacle_in_arm_frame(pose, obstacle);
    let nearest = along.max(start.min(end)).min(start.max(end));
    (nearest - along).hypot(across) - obstacle.ro
}

/// The rate of change of [`span_clearance`] while the arm turns at `theta_rate` and the span's ends
/// move at `span_rate`: which way the clearance goes, without a second state. `None` where the
/// obstacle's centre is on the span, the kink at which the clearance is lowest.
pub(crate) fn span_clearance_rate(
    pose: &Pose<f64>,
    (start, end): (f64, f64),
    (start_rate, end_rate): (f64, f64),
    theta_rate: f64,
    obstacle: &Obstacle<f64>,
) -> Option<f64> {
    let (along, across) = lbcs_model::obstacle_in_arm_frame(pose, obstacle);
    let (along_rate, across_rate) = (-across * theta_rate, along * theta_rate);
    let ((low, low_rate), (high, high_rate)) = if start <= end {
        ((start, start_rate), (end, end_rate))
    } else {
        ((end, end_rate), (start, start_rate))
    };
    let (nearest, nearest_rate) = if along < low {
        (low, low_rate)
    } else if along > high {
        (high, high_rate)
    } else {
        (along, along_rate)
    };
    let (gap, distance) = (nearest - along, (nearest - along).hypot(across));
    (distance > 0.0).then(|| (gap * (nearest_rate - along_rate) + across * across_rate) / distance)
}

/// The clearance of the whole arm from an obstacle, and the part that comes closest.
pub fn arm_clearance(pose: &Pose<f64>, obstacle: &Obstacle<f64>, r: &[f64]) -> (f64, ArmPart) {
    // The arm is the segment [0, ρ]; the part that holds the closest point is the one whose span
    // contains the clamped projection.
    let (along, _) = lbcs_model::obstacle_in_arm_frame(pose, obstacle);
    let clearance = span_clearance(pose, (0.0, pose.reach()), obstacle);
    let t = along.max(0.0).min(pose.reach());
    let mut part = ArmPart::Base;
    let mut end = pose.base;
    for (k, &r) in r.iter().enumerate() {
        if t <= end {
            break;
        }
        part = ArmPart::Link(k);
        end += r;
    }
    (clearance, part)
}

/// The end effector's distance from the scenario's target centre at `(θ, r)`.
pub fn distance_to_target(scenario: &Scenario, theta: f64, r: &[f64]) -> f64 {
    distance_to(&scenario.target, scenario.arm.base, theta, r)
}

/// The end effector's distance from `target`'s centre at `(θ, r)`, for an arm with base link
/// `base` (a waypoint, or the target).
pub fn distance_to(target: &Target, base: f64, theta: f64, r: &[f64]) -> f64 {
    let (x, y) = Pose::new(theta, base, r).end_effector();
    (x - target.a).hypot(y - target.b)
}

/// Where the covered segment's closest point to an obstacle lies: the model's `λ_i = clamp(Ω_i, 0, 1)` ([`lbcs_model`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regime {
    /// `0 < Ω_i < 1`: inside the covered segment.
    Interior,
    /// `Ω_i ≤ 0`: the end effector.
    EndEffector,
    /// `Ω_i ≥ 1`: the start of the covered segment (the joint at `l`, or the base).
    SegmentStart,
}

impl Regime {
    /// The regime of `Ω_i`.
    pub fn of(omega: f64) -> Regime {
        if omega <= 0.0 {
            Regime::EndEffector
        } else if omega >= 1.0 {
            Regime::SegmentStart
        } else {
            Regime::Interior
        }
    }

    /// The report names: `interior`, `clamp0` (end effector), `clamp1` (start of the segment).
    pub fn name(self) -> &'static str {
        match self {
            Regime::Interior => "interior",
            Regime::EndEffector => "clamp0",
            Regime::SegmentStart => "clamp1",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rate against a central difference, with the nearest point inside the span, clamped to
    /// either end, and on a reversed span.
    #[test]
    fn the_clearance_rate_is_its_derivative() {
        let obstacle = Obstacle {
            ox: 3.0,
            oy: 1.2,
            ro: 0.4,
            beta: 0.01,
        };
        let clearance = |s: f64, (start, end): (f64, f64), rates: (f64, f64)| {
            let pose = Pose::new(0.2 + 0.3 * s, 1.0, &[0.5]);
            let span = (start + rates.0 * s, end + rates.1 * s);
            span_clearance(&pose, span, &obstacle)
        };
        for span in [(1.0, 5.0), (3.5, 5.0), (0.0, 2.0), (5.0, 1.0)] {
            let rates = (0.7, -0.4);
            let pose = Pose::new(0.2, 1.0, &[0.5]);
            let rate = span_clearance_rate(&pose, span, rates, 0.3, &obstacle).unwrap();
            let h = 1e-6;
            let difference = (clearance(h, span, rates) - clearance(-h, span, rates)) / (2.0 * h);
            assert!(
                (rate - difference).abs() < 1e-8,
                "{span:?}: {rate} {difference}"
            );
        }
    }
}
