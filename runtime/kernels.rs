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
//!   partials, unrolled over the links, which it reads from any [`LinkArray`] (`&[Link; n]`, or a
//!   controller's columns). The obstacle sum is supplied by the caller (a loop over the
//!   obstacle kernel) because `q` is runtime data; the caller also checks the domain there.
//! * `value_{n}`: `L` alone, from the same generator.
//! * `dispatch_value_gradient` / `dispatch_value`: one `match` on `n`, `None` above `N_MAX`;
//!   [`with_links`] runs any [`ForLinks`] work with `n` as a compile-time constant.
//! * For any `n` (the path above `N_MAX`): `link_barrier_term(r, link) -> LinkBarrierTerm` and
//!   `pose_value_gradient(θ, R, Σ ℓ, globals, obstacles) -> PoseGradient`, since `L` reads the
//!   extensions only through `R = Σ r_k` and `Σ ℓ_k`; [`value_gradient_any_n`] loops over the links
//!   around them (and `link_barrier_value`, `pose_value`, [`value_any_n`] for `L` alone).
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

use lbcs_model::{Coverage, Globals, Link, Obstacle, Pose, QuarterTurn, Scalar};

use crate::domain::check_clearance;
use crate::{DomainError, Precision};

/// The parameters of `N` links where a generated kernel reads them: [`links`](Self::links) gives
/// them by value at the kernel's first use, after the obstacle sum, so that a source in memory
/// (an array of links, or a controller's columns) is read there rather than copied before.
pub trait LinkArray<S, const N: usize>: Copy {
    /// The links, in order.
    fn links(self) -> [Link<S>; N];
}

impl<S: Copy, const N: usize> LinkArray<S, N> for &[Link<S>; N] {
    #[inline(always)]
    fn links(self) -> [Link<S>; N] {
        *self
    }
}

/// Links of a length known at run time, which a dispatcher hands to the kernel of that length
/// as a [`LinkArray`].
pub(crate) trait LinkSlice<S>: Copy {
    /// The links as an array of `K`.
    type Array<const K: usize>: LinkArray<S, K>;
    /// The links as an array of `K`, or `None` if there are not `K` of them.
    fn array<const K: usize>(self) -> Option<Self::Array<K>>;
}

impl<'a, S: Copy> LinkSlice<S> for &'a [Link<S>] {
    type Array<const K: usize> = &'a [Link<S>; K];
    #[inline(always)]
    fn array<const K: usize>(self) -> Option<Self::Array<K>> {
        self.try_into().ok()
    }
}

/// Work generic over a number of links fixed at compile time, which [`with_links`] runs for a
/// run-time `n` up to [`N_MAX`]: one `match` on `n`, then code specialised for it, such as a
/// [`Controller<N>`](crate::Controller) for an arm read from a file.
///
/// ```
/// use lbcs::kernels::{ForLinks, with_links};
/// use lbcs::{builtin, Controller, Scenario};
///
/// /// `L` at the scenario's start, by the controller for its `n`.
/// struct StartValue<'a>(&'a Scenario);
///
/// impl ForLinks for StartValue<'_> {
///     type Output = Option<f64>;
///     fn run<const N: usize>(self) -> Option<f64> {
///         let controller = Controller::<N>::new(self.0).ok()?;
///         let r: &[f64; N] = self.0.initial.r.as_slice().try_into().ok()?;
///         controller.value(self.0.initial.theta, r).ok()
///     }
/// }
///
/// let scenario = builtin("paper-rp3").unwrap();
/// let value = with_links(scenario.links(), StartValue(&scenario)).flatten();
/// assert!(value.is_some_and(|value| value > 0.0));
/// ```
pub trait ForLinks {
    /// What the work gives.
    type Output;
    /// The work for `N` links.
    fn run<const N: usize>(self) -> Self::Output;
}

/// What the generated kernels compute with: `f64` for one state, or [`Lanes`](crate::batch::Lanes)
/// for several states at once ([`crate::batch`]). The kernels are generic over it, so both run the
/// same generated code.
pub trait Real: Scalar {
    /// `1` where `self ≤ other`, else `0`: which side of a clamp is active, for its derivative.
    fn le_indicator(self, other: Self) -> Self;
    /// `x` as a quarter turn and a residual by [`crate::trig::quarter_turn`], whose `sin_cos` is
    /// [`crate::trig::sin_cos`]: the generator's `Trig::Polynomial` option.
    fn polynomial_quarter_turn(self) -> QuarterTurn<Self>;
}

impl Real for f64 {
    #[inline(always)]
    fn le_indicator(self, other: Self) -> Self {
        if self <= other { 1.0 } else { 0.0 }
    }
    #[inline(always)]
    fn polynomial_quarter_turn(self) -> QuarterTurn<Self> {
        crate::trig::quarter_turn(self)
    }
}

/// Single precision: the same generated kernels, for controllers on hardware with an `f32` unit.
///
/// Accuracy: every operation rounds to `u = 2⁻²⁴` relative, so an output is as good as its worst
/// cancellation allows. `Q_k = r_k,max − r_k`, `x − a`, `y − b` and `W_i` (half a difference of
/// squares, `d² − ρ²`) are computed by subtraction; near a barrier or the target their relative
/// error grows as `(r_k,max + r_k)/Q_k`, `(|x| + |a|)/|x − a|`, `(d² + ρ²)/(d² − ρ²)`. A link within
/// `10⁻⁴·r_max` of its limit, or an arm within `10⁻³·ρ` of an obstacle's edge, keeps only two or
/// three correct digits in `L` and its gradient. The link checks (`Q, S > 0`) stay exact in sign
/// (a rounded difference of two numbers has the exact one's sign); `W > 0` is tested on rounded
/// squares, so within a few ulp of `d²` of an obstacle's edge its sign is the rounding's. An f32
/// controller should keep a margin of a few `10⁻³` from every barrier.
/// A property test checks the f32 kernel against the f64 one within a bound derived from these
/// conditions.
impl Real for f32 {
    #[inline(always)]
    fn le_indicator(self, other: Self) -> Self {
        if self <= other { 1.0 } else { 0.0 }
    }
    #[inline(always)]
    fn polynomial_quarter_turn(self) -> QuarterTurn<Self> {
        crate::trig::quarter_turn_f32(self)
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

/// One link's barrier `ℓ_k = γ_k/Q_k + Υ_k/S_k` and its derivative: the link kernel for any `n`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinkBarrierTerm<S = f64> {
    /// `ℓ_k`.
    pub value: S,
    /// `dℓ_k/dr_k`.
    pub d_r: S,
}

/// `L` and its partials at a pose, from the pose kernel for any `n`: by θ, by `R = Σ r_k` and by
/// the link sum `Σ ℓ_k`, each with the others held fixed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseGradient<S = f64> {
    /// `L`.
    pub value: S,
    /// `∂L/∂θ`.
    pub d_theta: S,
    /// `∂L/∂R`, the part of `∂L/∂r_k` common to every link.
    pub d_prismatic: S,
    /// `∂L/∂(Σ ℓ_k) = H`, the factor of `ℓ_k'` in `∂L/∂r_k`.
    pub d_link_sum: S,
}

/// `L` and its gradient for any number of links, writing `∂L/∂r_k` into `d_r`; returns
/// `(L, ∂L/∂θ)`. The path above [`N_MAX`]: one loop over the links (`Σ ℓ_k`, `ℓ_k'`), `R`, the
/// pose kernel, then `∂L/∂r_k = ∂L/∂R + H·ℓ_k'`: `O(n + q)`, no allocation.
///
/// `r`, `links` and `d_r` have the same length (the shortest bounds the loop). The caller checks
/// the links' domain; `obstacles` checks the obstacles', as for the per-`n` kernels.
#[inline]
pub fn value_gradient_any_n<S: Real, E>(
    theta: S,
    r: &[S],
    links: &[Link<S>],
    globals: &Globals<S>,
    obstacles: impl FnOnce(&Pose<S>) -> Result<ObstacleSum<S>, E>,
    d_r: &mut [S],
) -> Result<(S, S), E> {
    let mut link_sum = S::constant(0.0);
    for ((d_r, &r), link) in d_r.iter_mut().zip(r).zip(links) {
        let term = link_barrier_term(r, link);
        link_sum = link_sum + term.value;
        *d_r = term.d_r;
    }
    let pose = pose_value_gradient(theta, prismatic_length(r), link_sum, globals, obstacles)?;
    for d_r in d_r.iter_mut() {
        *d_r = pose.d_prismatic + pose.d_link_sum * *d_r;
    }
    Ok((pose.value, pose.d_theta))
}

/// `R = Σ r_k` as the model adds it ([`lbcs_model::sum`], a balanced tree), so that the pose is
/// the reference's to the bit: near the target `H` is a difference of nearly equal numbers, and
/// another order of the sum would change it far more than its rounding.
#[inline(always)]
fn prismatic_length<S: Scalar>(r: &[S]) -> S {
    lbcs_model::sum(r)
}

/// `L` alone for any number of links: [`value_gradient_any_n`] without the derivatives.
#[inline]
pub fn value_any_n<S: Real, E>(
    theta: S,
    r: &[S],
    links: &[Link<S>],
    globals: &Globals<S>,
    obstacles: impl FnOnce(&Pose<S>) -> Result<S, E>,
) -> Result<S, E> {
    let mut link_sum = S::constant(0.0);
    for (&r, link) in r.iter().zip(links) {
        link_sum = link_sum + link_barrier_value(r, link);
    }
    pose_value(theta, prismatic_length(r), link_sum, globals, obstacles)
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
        pose,
        obstacles,
        |frame, o| obstacle_hessian(coverage, frame, o),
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
            pose,
            obstacles,
            |frame, o| obstacle_term(coverage, frame, o),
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
            pose,
            obstacles,
            |frame, o| obstacle_value(coverage, frame, o),
            |term| term.clearance,
            |term| sum = sum + term.value,
        )?;
        Ok(sum)
    })
}

/// `obstacle` as seen from the frame of `pose`'s quarter turn ([`Pose::in_quarter_frame`]): its
/// centre turned back by the quarter turn, exactly. An obstacle sum evaluates each term there, so
/// that the terms wait on the residual's `cos r` and `sin r` alone, with the same bits.
#[inline(always)]
pub fn in_quarter_frame<S: Scalar>(pose: &Pose<S>, obstacle: &Obstacle<S>) -> Obstacle<S> {
    let (ox, oy) = pose.quarter.turn_back((obstacle.ox, obstacle.oy));
    Obstacle {
        ox,
        oy,
        ..*obstacle
    }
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
/// [`obstacle_hessian_sum`]. Each term is evaluated in the frame of `pose`'s quarter turn
/// ([`in_quarter_frame`]), with the same bits.
#[inline(always)]
fn sum_while_clear<S: Precision, T>(
    pose: &Pose<S>,
    obstacles: &[Obstacle<S>],
    mut term: impl FnMut(&Pose<S>, &Obstacle<S>) -> T,
    clearance: impl Fn(&T) -> S,
    mut add: impl FnMut(T),
) -> Result<(), DomainError> {
    let frame = pose.in_quarter_frame();
    for (obstacle, o) in obstacles.iter().enumerate() {
        let term = term(&frame, &in_quarter_frame(pose, o));
        check_clearance(obstacle, clearance(&term))?;
        add(term);
    }
    Ok(())
}

include!(concat!(env!("OUT_DIR"), "/kernels.rs"));
