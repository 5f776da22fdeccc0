//! The parameters of the model: links, globals, obstacles and the coverage mode.

use crate::{Pose, QuarterTurn};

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
    QuarterTurn { cos_k, sin_k, cos_r, sin_r }
}

impl<S: Copy> Pose<S> {
    /// The same pose in another scalar type (for autodiff or tracing).
    #[inline(always)]
    pub fn map<T>(&self, mut f: impl FnMut(S) -> T) -> Pose<T> {
        Pose {
            cos: f(self.cos),
            sin: f(self.sin),
            base: f(self.base),
            prismatic: f(self.prismatic),
            quarter: self.quarter.map(f),
        }
    }
}
