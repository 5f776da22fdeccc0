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
}

impl<S: Scalar> Pose<S> {
    /// The pose of joint state `(θ, r)` on an arm with base link `base`.
    #[inline(always)]
    pub fn new(theta: S, base: S, r: &[S]) -> Self {
        let (sin, cos) = theta.sin_cos();
        Pose {
            cos: cos.named("cos", None),
            sin: sin.named("sin", None),
            base,
            prismatic: sum(r).named("prismatic", None),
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
