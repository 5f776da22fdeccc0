//! The scalar trait the model is written over, and its implementations for numbers and duals.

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
    /// `self`, which the docs call `symbol` (with `index`: `Q_k` is `("q", Some(k))`). Numbers
    /// ignore the name; the generator's symbolic scalar names its temporaries by it, so that a
    /// kernel reads like the derivation it computes.
    #[inline(always)]
    fn named(self, symbol: &'static str, index: Option<usize>) -> Self {
        let _ = (symbol, index);
        self
    }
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
        compare_and_select(self, lower, upper)
    }
}

/// `min(max(x, lower), upper)` by compare-and-select rather than `clamp`, which panics on NaN
/// bounds, or `max`/`min`, whose NaN rules cost five more instructions each (x86 `maxsd` alone
/// does this). A NaN `x` gives `lower`, as `max`/`min` would; a NaN state is rejected anyway.
#[inline(always)]
fn compare_and_select<T: PartialOrd + Copy>(x: T, lower: T, upper: T) -> T {
    let at_least_lower = if x > lower { x } else { lower };
    if at_least_lower < upper {
        at_least_lower
    } else {
        upper
    }
}

/// The clamp of a dual number: the branch taken, with its derivatives (the clamp is piecewise
/// linear, so a branch has no curvature of its own). The branch is [`compare_and_select`]'s, so
/// that at a tie (`x` equal to a bound) the second derivatives are those of the clamped side, as
/// in the generated kernels (`le_indicator`).
#[cfg(feature = "num-dual")]
#[inline(always)]
fn branch_taken<D: num_dual::DualStruct<Real = f64>>(x: D, lower: D, upper: D) -> D {
    let at_least_lower = if x.re() > lower.re() { x } else { lower };
    if at_least_lower.re() < upper.re() {
        at_least_lower
    } else {
        upper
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
        compare_and_select(self, lower, upper)
    }
}

/// `Scalar` for num-dual's numbers: the chain rule through the clamp, to every order (the branch
/// taken, with its derivatives; the clamp is piecewise linear, so a branch has no curvature of its
/// own).
#[cfg(feature = "num-dual")]
macro_rules! dual_scalar {
    ($($dual:ty),*) => {$(
        impl Scalar for $dual {
            #[inline(always)]
            fn constant(value: f64) -> Self {
                <$dual>::from(value)
            }
            #[inline(always)]
            fn sin_cos(self) -> (Self, Self) {
                num_dual::DualNum::sin_cos(&self)
            }
            #[inline(always)]
            fn clamp_between(self, lower: Self, upper: Self) -> Self {
                branch_taken(self, lower, upper)
            }
        }
    )*};
}

#[cfg(feature = "num-dual")]
dual_scalar!(num_dual::Dual64, num_dual::HyperDual64);
