//! The obstacle terms: the covered segment, its point closest to an obstacle, the clearance `W_i`
//! and the barrier `β_i/W_i`.

use crate::{Coverage, Obstacle, Pose, Scalar};

/// The length of the segment that `coverage` protects: `R`, or `ρ` for the whole arm.
#[inline(always)]
pub fn covered_length<S: Scalar>(pose: &Pose<S>, coverage: Coverage) -> S {
    match coverage {
        Coverage::Prismatic => pose.prismatic,
        Coverage::WholeArm => pose.reach(),
    }
}

/// The covered segment as distances from the base along the arm: `[l, ρ]` for the paper's
/// coverage, `[0, ρ]` for the whole arm.
#[inline(always)]
pub fn covered_segment<S: Scalar>(pose: &Pose<S>, coverage: Coverage) -> (S, S) {
    let start = match coverage {
        Coverage::Prismatic => pose.base,
        Coverage::WholeArm => S::constant(0.0),
    };
    (start, pose.reach())
}

/// The obstacle's centre in the arm's frame: `(u·o, u⊥·o)`, its distance along the arm and across
/// it, with `u = (cos θ, sin θ)` and `u⊥ = (sin θ, −cos θ)`.
#[inline(always)]
pub fn obstacle_in_arm_frame<S: Scalar>(pose: &Pose<S>, obstacle: &Obstacle<S>) -> (S, S) {
    (
        (pose.cos * obstacle.ox + pose.sin * obstacle.oy).named("along", None),
        (pose.sin * obstacle.ox - pose.cos * obstacle.oy).named("across", None),
    )
}

/// `Ω_i`: the unclamped parameter of the point of the covered segment closest to the obstacle,
/// measured from the end effector (`0`) towards the start of the segment (`1`).
///
/// The crate docs write it `(cos θ (x − ox) + sin θ (y − oy))/R`; with `cos² θ + sin² θ = 1` that is
/// `(ρ − u·o)/R`. The model itself works with the distance along the arm instead (see
/// [`closest_point_distance`]); this parameter names the λ regime for reports.
#[inline(always)]
pub fn closest_point_parameter<S: Scalar>(
    pose: &Pose<S>,
    obstacle: &Obstacle<S>,
    coverage: Coverage,
) -> S {
    let (along, _) = obstacle_in_arm_frame(pose, obstacle);
    (pose.reach() - along) / covered_length(pose, coverage)
}

/// The distance from the base, along the arm, of the covered point closest to the obstacle: the
/// projection `u·o` of its centre, clamped to the covered segment.
///
/// It is the crate docs' closest point written without a division: the point `ρ − λ_i·R` with
/// `λ_i = clamp(Ω_i, 0, 1)` is `clamp(u·o, l, ρ)` (and `clamp(u·o, 0, ρ)` for the whole arm).
#[inline(always)]
pub fn closest_point_distance<S: Scalar>(
    pose: &Pose<S>,
    obstacle: &Obstacle<S>,
    coverage: Coverage,
) -> S {
    let (along, _) = obstacle_in_arm_frame(pose, obstacle);
    let (start, end) = covered_segment(pose, coverage);
    along.clamp_between(start, end)
}

/// `(X_i, Y_i)`: the point of the covered segment closest to the obstacle's centre.
#[inline(always)]
pub fn closest_point<S: Scalar>(
    pose: &Pose<S>,
    obstacle: &Obstacle<S>,
    coverage: Coverage,
) -> (S, S) {
    let distance = closest_point_distance(pose, obstacle, coverage);
    (distance * pose.cos, distance * pose.sin)
}

/// `W_i = ½((X_i − ox_i)² + (Y_i − oy_i)² − ro_i²)`: half the squared clearance between the covered
/// segment and the obstacle's disk, positive while they do not touch: half of
/// `2W_i`, which [`obstacle_barrier`] divides by (`twice_clearance`).
#[inline(always)]
pub fn obstacle_clearance<S: Scalar>(
    pose: &Pose<S>,
    obstacle: &Obstacle<S>,
    coverage: Coverage,
) -> S {
    (S::constant(0.5) * twice_clearance(pose, obstacle, coverage)).named("w", None)
}

/// `2W_i = (t − u·o)² + ((u⊥·o)² − ro_i²)`, [`obstacle_clearance`] before its halving.
///
/// In the arm's frame the closest point is `t·u` with `t = clamp(u·o, start, end)`, and
/// `|t·u − o|² = (t − u·o)² + (u⊥·o)²`: one subtraction and two squares, no division. The disk's
/// `ro²` goes with the across term, which is ready first (the gap waits for the clamp), so that
/// `2W` is one addition after the gap's square.
#[inline(always)]
fn twice_clearance<S: Scalar>(pose: &Pose<S>, obstacle: &Obstacle<S>, coverage: Coverage) -> S {
    let (along, across) = obstacle_in_arm_frame(pose, obstacle);
    let (start, end) = covered_segment(pose, coverage);
    let t = along.clamp_between(start, end).named("t", None);
    let gap = (t - along).named("gap", None);
    (gap * gap + (across * across - obstacle.ro * obstacle.ro)).named("twice_w", None)
}

/// `β_i/W_i`: the obstacle's barrier term, as `2β_i/(2W_i)` (the same number in floating point:
/// doubling is exact, short of overflow or a subnormal `W_i`). `β_i + β_i` is ready long before
/// the division, so that the generated term is one multiplication after it rather than two
/// (`β_i·(2·(1/(2W_i)))`).
#[inline(always)]
pub fn obstacle_barrier<S: Scalar>(
    pose: &Pose<S>,
    obstacle: &Obstacle<S>,
    coverage: Coverage,
) -> S {
    let twice_beta = (obstacle.beta + obstacle.beta).named("twice_beta", None);
    (twice_beta / twice_clearance(pose, obstacle, coverage)).named("barrier", None)
}

/// `Σ_i β_i/W_i`, every obstacle's barrier term, added in order from zero.
///
/// The obstacles come as an iterator so that a caller can convert them to its scalar on the way
/// (num-dual's, without a scratch copy). The order is the one in which the runtime adds the
/// generated obstacle kernels' terms (`ObstacleSum::plus`): `q` is runtime data, so the sum is
/// a loop, not the balanced tree of [`sum`](crate::sum).
#[inline(always)]
pub fn obstacle_barriers<S: Scalar>(
    pose: &Pose<S>,
    obstacles: impl IntoIterator<Item = Obstacle<S>>,
    coverage: Coverage,
) -> S {
    obstacles
        .into_iter()
        .fold(S::constant(0.0), |sum, obstacle| {
            sum + obstacle_barrier(pose, &obstacle, coverage)
        })
}
