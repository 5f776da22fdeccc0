//! The pose: what the obstacle terms see of the joint state.

use crate::{Scalar, sum};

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
    /// θ as a quarter turn and the rest, `cos θ` and `sin θ` before the quarter turn is applied.
    pub quarter: QuarterTurn<S>,
}

impl<S: Scalar> Pose<S> {
    /// The pose of joint state `(θ, r)` on an arm with base link `base`.
    #[inline(always)]
    pub fn new(theta: S, base: S, r: &[S]) -> Self {
        let (sin, cos) = theta.sin_cos();
        let (cos, sin) = (cos.named("cos", None), sin.named("sin", None));
        Pose {
            cos,
            sin,
            base,
            prismatic: sum(r).named("prismatic", None),
            quarter: QuarterTurn::none(cos, sin),
        }
    }

    /// The same arm seen from the frame turned by [`Pose::quarter`], where it points at the
    /// residual angle: the obstacle terms of a point turned back into that frame
    /// ([`QuarterTurn::turn_back`]) are the obstacle terms of the point itself, to the bit.
    #[inline(always)]
    pub fn in_quarter_frame(&self) -> Self {
        let QuarterTurn { cos_r, sin_r, .. } = self.quarter;
        Pose {
            cos: cos_r,
            sin: sin_r,
            base: self.base,
            prismatic: self.prismatic,
            quarter: QuarterTurn::none(cos_r, sin_r),
        }
    }

    /// `ρ = l + R`, the distance of the end effector from the base.
    #[inline(always)]
    pub fn reach(&self) -> S {
        (self.base + self.prismatic).named("rho", None)
    }

    /// The end effector `(x, y) = ρ (cos θ, sin θ)`.
    #[inline(always)]
    pub fn end_effector(&self) -> (S, S) {
        let reach = self.reach();
        (
            (reach * self.cos).named("x", None),
            (reach * self.sin).named("y", None),
        )
    }
}

/// An angle as `θ = kπ/2 + r`, a whole number `k` of quarter turns and a residual `r`
/// (`|r| ≤ π/4` where the runtime's `sin_cos` reduces it): the quarter turn's cosine and sine,
/// each `0` or `±1`, and the residual's.
///
/// Why: `cos θ` and `sin θ` are the residual's turned by the quarter turn, one more product and
/// sum each. An obstacle term depends only on where the obstacle is relative to the arm, so it can
/// be evaluated in the frame turned by `kπ/2`, where the arm points at `r` and the obstacle centre
/// is turned back by `kπ/2`. That turn swaps and negates coordinates, which is exact, and it waits
/// only on `k`: the obstacle terms then start from `cos r` and `sin r`, the end of the longest
/// chain of operations in a kernel, with the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuarterTurn<S> {
    /// `cos kπ/2`.
    pub cos_k: S,
    /// `sin kπ/2`.
    pub sin_k: S,
    /// `cos r`.
    pub cos_r: S,
    /// `sin r`.
    pub sin_r: S,
}

impl<S: Scalar> QuarterTurn<S> {
    /// No quarter turn (`k = 0`): the residual is the whole angle, with cosine `cos` and sine `sin`.
    #[inline(always)]
    pub fn none(cos: S, sin: S) -> Self {
        QuarterTurn {
            cos_k: S::constant(1.0),
            sin_k: S::constant(0.0),
            cos_r: cos,
            sin_r: sin,
        }
    }

    /// `(sin θ, cos θ)`: the residual turned by the quarter turn. With `cos_k` and `sin_k` in
    /// `{0, ±1}`, one of each pair of products is zero and the other is exact, so the result is
    /// `±sin r` or `±cos r` to the bit.
    #[inline(always)]
    pub fn sin_cos(&self) -> (S, S) {
        let QuarterTurn {
            cos_k,
            sin_k,
            cos_r,
            sin_r,
        } = *self;
        (cos_k * sin_r + sin_k * cos_r, cos_k * cos_r - sin_k * sin_r)
    }

    /// The point `(x, y)` turned back by the quarter turn, by `−kπ/2` (exact: its coordinates
    /// swapped and negated).
    #[inline(always)]
    pub fn turn_back(&self, (x, y): (S, S)) -> (S, S) {
        let QuarterTurn { cos_k, sin_k, .. } = *self;
        (cos_k * x + sin_k * y, cos_k * y - sin_k * x)
    }
}
