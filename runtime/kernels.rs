//! The generated closed-form kernels, and the types they exchange with the runtime.
//!
//! `build.rs` runs `lbcs-codegen` for every `n` in `1..=N_MAX` and writes the kernels into
//! `OUT_DIR`; they are included here. `lbcs codegen --n N` prints the same source.
//!
//! * `obstacle_{prismatic,whole_arm}(pose, obstacle) -> ObstacleTerm`: one obstacle's `β/W` with
//!   its partials with respect to θ and `R`; `obstacle_value_{..}` gives the value alone;
//!   `obstacle_term` and `obstacle_value` pick the kernel by [`Coverage`]. [`obstacle_sum`],
//!   [`obstacle_value_sum`] and [`obstacle_hessian_sum`] add their terms in order and check each
//!   `W_i > 0`: the one obstacle loop of one state ([`crate::batch`] has its lane form).
//! * `value_gradient_{n}(θ, r, links, globals, obstacles) -> ValueGradient<n>`: `L` and its `n + 1`
//!   partials, unrolled over the links. The obstacle sum is supplied by the caller (a loop over the
//!   obstacle kernel) because `q` is runtime data; the caller also checks the domain there.
//! * `value_{n}`: `L` alone, from the same generator.
//! * `dispatch_value_gradient` / `dispatch_value`: one `match` on `n`, `None` above `N_MAX`.
//! * `value_gradient_hessian_{n}(…) -> ValueGradientHessian<n>` for `n ≤ HESSIAN_N_MAX`: also the
//!   Hessian, in blocks (`∂²/∂θ²`, `∂²/∂θ∂r_k`, `∂²/∂r_j∂r_k`), each entry computed once; its
//!   obstacle input comes from `obstacle_hessian_{mode}` (`obstacle_hessian_sum`), and
//!   `dispatch_value_gradient_hessian` matches on `n` like the others.
//!
//! Every kernel is generic over its scalar `S:` [`Real`]: `f64` for one state, or
//! [`Lanes`](crate::batch::Lanes) for several at once ([`crate::batch`]). Literals print as
//! `S::constant(…)`, the clamp as `clamp_between`, its active side as `le_indicator`.

#![allow(
    clippy::too_many_lines,
    reason = "the generated kernels and dispatchers are unrolled, straight-line code"
)]

use lbcs_model::{Coverage, Globals, Link, Obstacle, Pose, Scalar};

use crate::domain::check_clearance;
use crate::{DomainError, Precision};

/// What the generated kernels compute with: `f64` for one state, or [`Lanes`](crate::batch::Lanes)
/// for several states at once ([`crate::batch`]). The kernels are generic over it, so both run the
/// same generated code.
pub trait Real: Scalar {
    /// `1` where `self ≤ other`, else `0`: which side of a clamp is active, for its derivative.
    fn le_indicator(self, other: Self) -> Self;
    /// `(sin x, cos x)` by [`crate::trig::sin_cos`], the generator's `Trig::Polynomial` option.
    fn polynomial_sin_cos(self) -> (Self, Self);
}

impl Real for f64 {
    #[inline(always)]
    fn le_indicator(self, other: Self) -> Self {
        if self <= other { 1.0 } else { 0.0 }
    }
    #[inline(always)]
    fn polynomial_sin_cos(self) -> (Self, Self) {
        crate::trig::sin_cos(self)
    }
}

/// Single precision: the same generated kernels, for controllers on hardware with an `f32` unit.
///
/// Accuracy: every operation rounds to `u = 2⁻²⁴` relative, so an output is as good as its worst
/// cancellation allows. `Q_k = r_k,max − r_k`, `x − a`, `y − b` and `W_i` (half a difference of
/// squares, `d² − ρ²`) are computed by subtraction; near a barrier or the target their relative
/// error grows as `(r_k,max + r_k)/Q_k`, `(|x| + |a|)/|x − a|`, `(d² + ρ²)/(d² − ρ²)`. A link within
/// `10⁻⁴·r_max` of its limit, or an arm within `10⁻³·ρ` of an obstacle's edge, keeps only two or
/// three correct digits in `L` and its gradient: the domain checks (`Q, S, W > 0`) stay exact in
/// sign, but an f32 controller should keep a margin of a few `10⁻³` from every barrier.
/// A property test checks the f32 kernel against the f64 one within a bound derived from these
/// conditions.
impl Real for f32 {
    #[inline(always)]
    fn le_indicator(self, other: Self) -> Self {
        if self <= other { 1.0 } else { 0.0 }
    }
    #[inline(always)]
    fn polynomial_sin_cos(self) -> (Self, Self) {
        crate::trig::sin_cos_f32(self)
    }
}

/// One obstacle's barrier term `β_i/W_i` and its partials.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleTerm<S = f64> {
    /// `W_i`, half the squared clearance; the state is in the domain only while it is positive.
    pub clearance: S,
    /// `β_i/W_i`.
    pub value: S,
    /// `∂(β_i/W_i)/∂θ`.
    pub d_theta: S,
    /// `∂(β_i/W_i)/∂R`, with `R = Σ r_k`.
    pub d_prismatic: S,
}

/// One obstacle's `W_i` and `β_i/W_i`, without derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleValue<S = f64> {
    /// `W_i`.
    pub clearance: S,
    /// `β_i/W_i`.
    pub value: S,
}

/// `Σ_i β_i/W_i` and its partials with respect to θ and `R`: the input of the per-`n` kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleSum<S = f64> {
    /// `Σ β_i/W_i`.
    pub value: S,
    /// `∂/∂θ`.
    pub d_theta: S,
    /// `∂/∂R`.
    pub d_prismatic: S,
}

impl<S: Scalar> ObstacleSum<S> {
    /// The sum with one more obstacle's term: the one place the terms are added, so that one
    /// state and a batch's lanes add them alike.
    #[inline(always)]
    #[must_use]
    pub fn plus(self, term: &ObstacleTerm<S>) -> Self {
        ObstacleSum {
            value: self.value + term.value,
            d_theta: self.d_theta + term.d_theta,
            d_prismatic: self.d_prismatic + term.d_prismatic,
        }
    }
}

/// `L` and its gradient for an arm of `N` links.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueGradient<const N: usize, S = f64> {
    /// `L`.
    pub value: S,
    /// `∂L/∂θ`.
    pub d_theta: S,
    /// `∂L/∂r_k`.
    pub d_r: [S; N],
}

/// One obstacle's barrier term `β_i/W_i` with its first and second partials by θ and `R`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleHessianTerm<S = f64> {
    /// `W_i`.
    pub clearance: S,
    /// `β_i/W_i`.
    pub value: S,
    /// `∂/∂θ`.
    pub d_theta: S,
    /// `∂/∂R`.
    pub d_prismatic: S,
    /// `∂²/∂θ²`.
    pub d_theta_theta: S,
    /// `∂²/∂θ∂R`.
    pub d_theta_prismatic: S,
    /// `∂²/∂R²`.
    pub d_prismatic_prismatic: S,
}

/// `Σ_i β_i/W_i` with its first and second partials by θ and `R`: the input of the per-`n`
/// Hessian kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleHessianSum<S = f64> {
    /// `Σ β_i/W_i`.
    pub value: S,
    /// `∂/∂θ`.
    pub d_theta: S,
    /// `∂/∂R`.
    pub d_prismatic: S,
    /// `∂²/∂θ²`.
    pub d_theta_theta: S,
    /// `∂²/∂θ∂R`.
    pub d_theta_prismatic: S,
    /// `∂²/∂R²`.
    pub d_prismatic_prismatic: S,
}

impl<S: Scalar> ObstacleHessianSum<S> {
    /// The sum with one more obstacle's term.
    #[inline(always)]
    #[must_use]
    pub fn plus(self, term: &ObstacleHessianTerm<S>) -> Self {
        ObstacleHessianSum {
            value: self.value + term.value,
            d_theta: self.d_theta + term.d_theta,
            d_prismatic: self.d_prismatic + term.d_prismatic,
            d_theta_theta: self.d_theta_theta + term.d_theta_theta,
            d_theta_prismatic: self.d_theta_prismatic + term.d_theta_prismatic,
            d_prismatic_prismatic: self.d_prismatic_prismatic + term.d_prismatic_prismatic,
        }
    }
}

/// `L`, its gradient and its Hessian for an arm of `N` links. The Hessian is kept in blocks
/// by the revolute and the prismatic coordinates, since `[[S; N + 1]; N + 1]` cannot be written
/// for a generic `N` on stable Rust.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueGradientHessian<const N: usize, S = f64> {
    /// `L`.
    pub value: S,
    /// `∂L/∂θ`.
    pub d_theta: S,
    /// `∂L/∂r_k`.
    pub d_r: [S; N],
    /// `∂²L/∂θ²`.
    pub d_theta_theta: S,
    /// `∂²L/∂θ∂r_k`.
    pub d_theta_r: [S; N],
    /// `∂²L/∂r_j∂r_k`, symmetric.
    pub d_r_r: [[S; N]; N],
}

/// `Σ β_i/W_i` with its first and second partials from the generated obstacle Hessian kernel,
/// checking `W_i > 0`: the obstacle input of the per-`n` Hessian kernels.
#[inline(always)]
pub fn obstacle_hessian_sum(
    pose: &Pose<f64>,
    obstacles: &[Obstacle<f64>],
    coverage: Coverage,
) -> Result<ObstacleHessianSum, DomainError> {
    let mut sum = ObstacleHessianSum::default();
    sum_while_clear(
        obstacles,
        |o| obstacle_hessian(coverage, pose, o),
        |term| term.clearance,
        |term| sum = sum.plus(&term),
    )?;
    Ok(sum)
}

/// `Σ β_i/W_i` and its partials from the generated obstacle kernel, checking `W_i > 0`: the
/// obstacle input of the per-`n` kernels, in `f64` or `f32`.
#[inline(always)]
pub fn obstacle_sum<S: Precision>(
    pose: &Pose<S>,
    obstacles: &[Obstacle<S>],
    coverage: Coverage,
) -> Result<ObstacleSum<S>, DomainError> {
    with_coverage(coverage, |coverage| {
        let mut sum = ObstacleSum::default();
        sum_while_clear(
            obstacles,
            |o| obstacle_term(coverage, pose, o),
            |term| term.clearance,
            |term| sum = sum.plus(&term),
        )?;
        Ok(sum)
    })
}

/// `Σ β_i/W_i` alone from the generated value-only obstacle kernel, checking `W_i > 0`: the
/// obstacle input of the value-only kernels.
#[inline(always)]
pub fn obstacle_value_sum<S: Precision>(
    pose: &Pose<S>,
    obstacles: &[Obstacle<S>],
    coverage: Coverage,
) -> Result<S, DomainError> {
    with_coverage(coverage, |coverage| {
        let mut sum = S::ZERO;
        sum_while_clear(
            obstacles,
            |o| obstacle_value(coverage, pose, o),
            |term| term.clearance,
            |term| sum = sum + term.value,
        )?;
        Ok(sum)
    })
}

/// `f(coverage)`, with `coverage` a constant in each of two copies of `f`: the generated
/// dispatchers (`obstacle_term`, `obstacle_value`) inside `f` then fold to one kernel, and an
/// obstacle loop in `f` holds no branch on the mode (LLVM was measured not to hoist it itself).
#[inline(always)]
pub(crate) fn with_coverage<R>(coverage: Coverage, f: impl FnOnce(Coverage) -> R) -> R {
    match coverage {
        Coverage::Prismatic => f(Coverage::Prismatic),
        Coverage::WholeArm => f(Coverage::WholeArm),
    }
}

/// Adds up one term per obstacle, or stops at the first obstacle that the arm touches
/// (`W_i ≤ 0`, or NaN): the one loop behind [`obstacle_sum`], [`obstacle_value_sum`] and
/// [`obstacle_hessian_sum`].
#[inline(always)]
fn sum_while_clear<S: Precision, T>(
    obstacles: &[Obstacle<S>],
    mut term: impl FnMut(&Obstacle<S>) -> T,
    clearance: impl Fn(&T) -> S,
    mut add: impl FnMut(T),
) -> Result<(), DomainError> {
    for (obstacle, o) in obstacles.iter().enumerate() {
        let term = term(o);
        check_clearance(obstacle, clearance(&term))?;
        add(term);
    }
    Ok(())
}

include!(concat!(env!("OUT_DIR"), "/kernels.rs"));
