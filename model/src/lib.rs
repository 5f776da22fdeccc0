//! The one definition of the lbcs Lyapunov function.
//!
//! Every formula of the model is written here once, as generic Rust over the small [`Scalar`]
//! trait, and used in three roles:
//!
//! * with `f64` (or `f32`), it is the reference value of `L`;
//! * with num-dual's `Dual64` and `HyperDual64` (feature `num-dual`), it is differentiated by
//!   forward-mode autodiff, to first and second order;
//! * with `lbcs-codegen`'s symbolic scalar, it is traced into an expression graph, differentiated
//!   symbolically, and emitted as closed-form Rust kernels at build time.
//!
//! Because all three run this code, they cannot drift apart.
//!
//! The model is split where the generated code is split: the obstacle terms `β_i/W_i` depend on the
//! joint state only through the [`Pose`] (cos θ, sin θ, the prismatic length `R`), so the generator
//! emits one kernel per obstacle and a per-`n` kernel that takes their sum as an input.
//!
//! # The model
//!
//! A planar arm with a revolute base joint (angle θ, base link of length `l`) and `n` prismatic
//! links (extensions `r_k`). The joint state is `q = (θ, r_1, …, r_n)`; write `R = Σ r_k` and
//! `ρ = l + R`. The end effector is at `x = ρ cos θ`, `y = ρ sin θ`.
//!
//! ```text
//! H   = ½((x − a)² + (y − b)²)                      attraction to the target centre (a, b)
//! S_k = r_k,   Q_k = r_k,max − r_k                  link barriers
//! Ω_i = (cos θ (x − ox_i) + sin θ (y − oy_i)) / R
//! λ_i = min(max(0, Ω_i), 1)
//! X_i = x − λ_i R cos θ,   Y_i = y − λ_i R sin θ    closest point of the prismatic segment
//! W_i = ½((X_i − ox_i)² + (Y_i − oy_i)² − ro_i²)    obstacle i: centre (ox_i, oy_i), radius ro_i
//! L   = H · (α + Σ_k γ_k/Q_k + Σ_k Υ_k/S_k + Σ_i β_i/W_i)
//! ```
//!
//! Every gain (`r_k,max`, `γ_k`, `Υ_k`, `φ_k`, `β_i`) is its own number per link or obstacle. The
//! domain is `S_k > 0, Q_k > 0, W_i > 0`; outside it `L` has no meaning, and the runtime reports
//! such a state as an error, never as a number.
//!
//! **Coverage.** The paper's obstacle terms protect only the prismatic segment, from distance `l`
//! to `ρ` ([`Coverage::Prismatic`]); an obstacle near the base can cut the revolute link. The
//! whole-arm form ([`Coverage::WholeArm`], the default) protects the segment from the base: it
//! divides by `ρ > 0` instead of `R`, with `X_i = x − λ_i ρ cos θ`, `Y_i = y − λ_i ρ sin θ`.
//!
//! **Controllers.** `ω = −μ ∂L/∂θ`, `v_k = −φ_k ∂L/∂r_k`, `θ' = ω`, `r_k' = v_k`, so that along
//! the closed loop `L' = −(μ (∂L/∂θ)² + Σ φ_k (∂L/∂r_k)²) ≤ 0`: a gradient flow of `L` in joint
//! space with the gain matrix `diag(μ, φ_1, …, φ_n)`. `L = 0` on the whole (n−1)-dimensional set
//! of states that put the end effector at `(a, b)`, and obstacles can create genuine local minima
//! with `H > 0`: the controller is a local method.
//!
//! **Differentiating through the clamp.** `λ_i` is a clamp, but `W_i` is continuously
//! differentiable: in the interior `λ_i = Ω_i` minimises the distance, so `∂W_i/∂λ_i = 0` there
//! (the envelope theorem), and at either clamp `λ_i` is constant. Holding `λ_i` fixed and running
//! the chain rule through the clamp give the same gradient; the second derivative jumps at the two
//! kinks, so a derivative check covers the three regimes (λ interior, clamped at 0, clamped at 1).
//! In the interior, `W_i = ½(|o_i|² − (u·o_i)² − ro_i²)` with `u = (cos θ, sin θ)`, independent
//! of `R`.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]

#[cfg(not(any(feature = "std", feature = "libm")))]
compile_error!("lbcs-model needs `sin_cos`: enable the `std` feature (the default) or `libm`");

use core::ops::{Add, Div, Mul, Neg, Sub};

/// The arithmetic the model needs, and nothing more.
///
/// `Copy` keeps the model's code as plain as the formulas it transcribes.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A literal constant of the model (such as ½), as opposed to a parameter.
    fn constant(value: f64) -> Self;
    /// `(sin x, cos x)`, computed together because the model always needs both.
    fn sin_cos(self) -> (Self, Self);
    /// `min(max(x, lower), upper)`, for `lower ≤ upper`: the projection of a point onto the arm's
    /// covered segment. Its derivative needs care (the crate docs, "Differentiating through the clamp"),
    /// so it is its own operation rather than two comparisons.
    fn clamp_between(self, lower: Self, upper: Self) -> Self;
}

impl Scalar for f64 {
    #[inline(always)]
    fn constant(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        #[cfg(feature = "std")]
        return f64::sin_cos(self);
        #[cfg(not(feature = "std"))]
        return libm::sincos(self);
    }
    #[inline(always)]
    fn clamp_between(self, lower: Self, upper: Self) -> Self {
        // Compare-and-select rather than `f64::clamp`, which panics on NaN bounds, or
        // `max`/`min`, whose NaN rules cost five more instructions each (x86 `maxsd` alone does
        // this). A NaN `self` gives `lower`, as `max`/`min` would; a NaN state is rejected anyway.
        let at_least_lower = if self > lower { self } else { lower };
        if at_least_lower < upper {
            at_least_lower
        } else {
            upper
        }
    }
}

/// Single precision, for embedded controllers; constants are rounded to the nearest `f32`.
impl Scalar for f32 {
    #[inline(always)]
    fn constant(value: f64) -> Self {
        value as f32
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        #[cfg(feature = "std")]
        return f32::sin_cos(self);
        #[cfg(not(feature = "std"))]
        return libm::sincosf(self);
    }
    #[inline(always)]
    fn clamp_between(self, lower: Self, upper: Self) -> Self {
        // As for f64: compare-and-select, a NaN `self` gives `lower`.
        let at_least_lower = if self > lower { self } else { lower };
        if at_least_lower < upper {
            at_least_lower
        } else {
            upper
        }
    }
}

#[cfg(feature = "num-dual")]
impl Scalar for num_dual::Dual64 {
    #[inline(always)]
    fn constant(value: f64) -> Self {
        num_dual::Dual64::from(value)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        num_dual::DualNum::sin_cos(&self)
    }
    /// The chain rule through the clamp: the derivative is that of the branch taken.
    #[inline(always)]
    fn clamp_between(self, lower: Self, upper: Self) -> Self {
        if self.re < lower.re {
            lower
        } else if self.re > upper.re {
            upper
        } else {
            self
        }
    }
}

#[cfg(feature = "num-dual")]
impl Scalar for num_dual::HyperDual64 {
    #[inline(always)]
    fn constant(value: f64) -> Self {
        num_dual::HyperDual64::from_re(value)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        num_dual::DualNum::sin_cos(&self)
    }
    /// The chain rule through the clamp, to second order: the branch taken, with its first and
    /// second derivatives (the clamp is piecewise linear, so a branch has no curvature of its
    /// own).
    #[inline(always)]
    fn clamp_between(self, lower: Self, upper: Self) -> Self {
        if self.re < lower.re {
            lower
        } else if self.re > upper.re {
            upper
        } else {
            self
        }
    }
}

/// The parameters of link `k`: its travel limit and its two barrier gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link<S> {
    /// `r_k,max`: the link's extension stays in `(0, r_max)`.
    pub r_max: S,
    /// `γ_k`: gain of the barrier at full extension, `γ_k/Q_k`.
    pub gamma: S,
    /// `Υ_k`: gain of the barrier at full retraction, `Υ_k/S_k`.
    pub upsilon: S,
}

/// The parameters shared by every term: base link, target centre and the attraction gain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Globals<S> {
    /// `l`: length of the revolute base link.
    pub base: S,
    /// `α`: the constant in the bracket, which keeps `L` attractive far from every barrier.
    pub alpha: S,
    /// `a`: x of the target centre.
    pub a: S,
    /// `b`: y of the target centre.
    pub b: S,
}

/// A disk obstacle and the gain of its barrier.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct Obstacle<S> {
    /// x of the centre.
    pub ox: S,
    /// y of the centre.
    pub oy: S,
    /// Radius.
    pub ro: S,
    /// `β_i`: gain of the barrier `β_i/W_i`.
    pub beta: S,
}

/// Which part of the arm the obstacle terms keep clear (the crate docs, "Coverage").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Coverage {
    /// The paper's form: the prismatic segment from distance `l` to the end effector. The revolute
    /// base link is not protected: an obstacle inside radius `l` can be crossed by it.
    Prismatic,
    /// The whole arm, from the base to the end effector: the default, because it keeps the
    /// physical arm clear of every obstacle.
    #[default]
    WholeArm,
}

impl Coverage {
    /// Both modes, in a fixed order (for generators and tests).
    pub const ALL: [Coverage; 2] = [Coverage::Prismatic, Coverage::WholeArm];

    /// A short snake-case name, used in generated identifiers and file formats.
    pub fn name(self) -> &'static str {
        match self {
            Coverage::Prismatic => "prismatic",
            Coverage::WholeArm => "whole_arm",
        }
    }
}

/// What the obstacle terms see of the joint state: the arm's direction and its lengths.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<S> {
    /// cos θ.
    pub cos: S,
    /// sin θ.
    pub sin: S,
    /// `l`, the revolute base link.
    pub base: S,
    /// `R = Σ r_k`, the prismatic length.
    pub prismatic: S,
}

impl<S: Scalar> Pose<S> {
    /// The pose of joint state `(θ, r)` on an arm with base link `base`.
    #[inline(always)]
    pub fn new(theta: S, base: S, r: &[S]) -> Self {
        let (sin, cos) = theta.sin_cos();
        Pose {
            cos,
            sin,
            base,
            prismatic: sum(r),
        }
    }

    /// `ρ = l + R`, the distance of the end effector from the base.
    #[inline(always)]
    pub fn reach(&self) -> S {
        self.base + self.prismatic
    }

    /// The end effector `(x, y) = ρ (cos θ, sin θ)`.
    #[inline(always)]
    pub fn end_effector(&self) -> (S, S) {
        let reach = self.reach();
        (reach * self.cos, reach * self.sin)
    }
}

/// `Σ xs`, or zero for no terms.
///
/// The sum is a balanced tree of additions rather than a left-to-right chain: in the generated
/// kernels its depth, and so its latency, is `log₂ n` instead of `n` (and it rounds no worse).
#[inline(always)]
pub fn sum<S: Scalar>(xs: &[S]) -> S {
    match xs {
        [] => S::constant(0.0),
        [x] => *x,
        _ => {
            let (left, right) = xs.split_at(xs.len() / 2);
            sum(left) + sum(right)
        }
    }
}

/// `Σ_k (γ_k/Q_k + Υ_k/S_k)`, every link's barrier terms, as a balanced tree like [`sum`].
#[inline(always)]
pub fn link_barriers<S: Scalar>(r: &[S], links: &[Link<S>]) -> S {
    match (r, links) {
        ([], _) | (_, []) => S::constant(0.0),
        ([r], [link, ..]) | ([r, ..], [link]) => link_barrier(*r, link),
        _ => {
            let half = r.len().min(links.len()) / 2;
            let (r_left, r_right) = r.split_at(half);
            let (links_left, links_right) = links.split_at(half);
            link_barriers(r_left, links_left) + link_barriers(r_right, links_right)
        }
    }
}

/// `H = ½((x − a)² + (y − b)²)`: attraction to the target centre.
#[inline(always)]
pub fn attraction<S: Scalar>(pose: &Pose<S>, globals: &Globals<S>) -> S {
    let (x, y) = pose.end_effector();
    let dx = x - globals.a;
    let dy = y - globals.b;
    S::constant(0.5) * (dx * dx + dy * dy)
}

/// `(S_k, Q_k) = (r_k, r_k,max − r_k)`: the link's distance to full retraction and to full
/// extension. The domain is `S_k > 0` and `Q_k > 0`.
#[inline(always)]
pub fn link_slack<S: Scalar>(r: S, link: &Link<S>) -> (S, S) {
    (r, link.r_max - r)
}

/// `γ_k/Q_k + Υ_k/S_k`: the link's two barrier terms.
#[inline(always)]
pub fn link_barrier<S: Scalar>(r: S, link: &Link<S>) -> S {
    let (retraction, extension) = link_slack(r, link);
    link.gamma / extension + link.upsilon / retraction
}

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
        pose.cos * obstacle.ox + pose.sin * obstacle.oy,
        pose.sin * obstacle.ox - pose.cos * obstacle.oy,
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
/// segment and the obstacle's disk, positive while they do not touch.
///
/// In the arm's frame the closest point is `t·u` with `t = clamp(u·o, start, end)`, and
/// `|t·u − o|² = (t − u·o)² + (u⊥·o)²`: one subtraction and two squares, no division.
#[inline(always)]
pub fn obstacle_clearance<S: Scalar>(
    pose: &Pose<S>,
    obstacle: &Obstacle<S>,
    coverage: Coverage,
) -> S {
    let (along, across) = obstacle_in_arm_frame(pose, obstacle);
    let (start, end) = covered_segment(pose, coverage);
    let gap = along.clamp_between(start, end) - along;
    S::constant(0.5) * (gap * gap + across * across - obstacle.ro * obstacle.ro)
}

/// `β_i/W_i`: the obstacle's barrier term.
#[inline(always)]
pub fn obstacle_barrier<S: Scalar>(
    pose: &Pose<S>,
    obstacle: &Obstacle<S>,
    coverage: Coverage,
) -> S {
    obstacle.beta / obstacle_clearance(pose, obstacle, coverage)
}

/// `L = H·(α + Σ_k ℓ_k + Σ_i β_i/W_i)`, given the link sum `Σ_k ℓ_k` (every
/// [`link_barrier`]) and the obstacle sum `Σ_i β_i/W_i`.
///
/// `L` depends on the extensions `r_k` only through `R = Σ r_k` (in the pose) and the link sum,
/// so `∂L/∂r_k = ∂L/∂R + H·ℓ_k'(r_k)`: the generator's kernels for any `n` are built on this form.
#[inline(always)]
pub fn lyapunov_with_sums<S: Scalar>(
    pose: &Pose<S>,
    globals: &Globals<S>,
    link_sum: S,
    obstacle_sum: S,
) -> S {
    let bracket = globals.alpha + link_sum + obstacle_sum;
    attraction(pose, globals) * bracket
}

/// `L = H·(α + Σ γ_k/Q_k + Σ Υ_k/S_k + Σ β_i/W_i)`, given the obstacle sum `Σ β_i/W_i`.
///
/// The obstacle sum is an argument so that the generator can treat it as a call to the per-obstacle
/// kernel; [`lyapunov`] supplies it from [`obstacle_barrier`].
#[inline(always)]
pub fn lyapunov_with_obstacles<S: Scalar>(
    pose: &Pose<S>,
    r: &[S],
    links: &[Link<S>],
    globals: &Globals<S>,
    obstacle_sum: S,
) -> S {
    lyapunov_with_sums(pose, globals, link_barriers(r, links), obstacle_sum)
}

/// The Lyapunov function `L(θ, r)`, with every term.
///
/// It assumes the state is in the domain (`S_k, Q_k, W_i > 0`); outside it the value has no meaning,
/// and callers check the domain first.
#[inline(always)]
pub fn lyapunov<S: Scalar>(
    theta: S,
    r: &[S],
    links: &[Link<S>],
    globals: &Globals<S>,
    obstacles: &[Obstacle<S>],
    coverage: Coverage,
) -> S {
    let pose = Pose::new(theta, globals.base, r);
    let obstacle_sum = obstacles
        .iter()
        .map(|obstacle| obstacle_barrier(&pose, obstacle, coverage))
        .fold(S::constant(0.0), |acc, term| acc + term);
    lyapunov_with_obstacles(&pose, r, links, globals, obstacle_sum)
}

macro_rules! impl_map {
    ($($ty:ident { $($field:ident),* })*) => {$(
        impl<S: Copy> $ty<S> {
            /// The same parameters in another scalar type (for autodiff or tracing).
            #[inline(always)]
            pub fn map<T>(&self, mut f: impl FnMut(S) -> T) -> $ty<T> {
                $ty { $($field: f(self.$field)),* }
            }
        }
    )*};
}

impl_map! {
    Link { r_max, gamma, upsilon }
    Globals { base, alpha, a, b }
    Obstacle { ox, oy, ro, beta }
    Pose { cos, sin, base, prismatic }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
