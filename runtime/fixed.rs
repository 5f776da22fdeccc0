//! How a fixed-size [`Controller`](crate::Controller) evaluates `L` and its gradient in each
//! precision: the generated kernel, and above `N_MAX` the num-dual reference in f64 (with `std`
//! only). [`Evaluate`] is the sealed supertrait of [`Precision`](crate::Precision): only `f64` and
//! `f32` are precisions.

#[cfg(feature = "std")]
use num_dual::Dual64;

#[cfg(feature = "std")]
use crate::Link;
#[cfg(feature = "std")]
use crate::controller::reference_value_gradient;
use crate::controller::{generated_value_gradient, value_only};
#[cfg(feature = "std")]
use crate::reference;
use crate::{DomainError, Model, kernels};

/// The evaluation of a fixed-size controller in `Self`.
pub trait Evaluate: Sized {
    /// A compile-time check that `Controller<N, Self>` can be evaluated.
    fn assert_kernel_for<const N: usize>();
    /// `L` and its gradient at a state of `N` links.
    fn fixed_value_gradient<const N: usize>(
        model: &Model<'_, Self>,
        theta: Self,
        r: &[Self; N],
        d_r: &mut [Self; N],
    ) -> Result<(Self, Self), DomainError>;
    /// `L` alone.
    fn fixed_value<const N: usize>(
        model: &Model<'_, Self>,
        theta: Self,
        r: &[Self; N],
    ) -> Result<Self, DomainError>;
}

/// The kernel's answer; `None` (above `N_MAX`) cannot reach here, since the constructors
/// assert `N ≤ N_MAX` for a precision without a fallback.
fn kernel_only<T>(result: Option<Result<T, DomainError>>) -> Result<T, DomainError> {
    result.unwrap_or(Err(DomainError::NotFinite))
}

/// Asserts a generated kernel for `N` links.
const fn assert_generated<const N: usize>() {
    assert!(
        N <= kernels::N_MAX,
        "an f32 or no_std controller needs a generated kernel: N must be at most lbcs::N_MAX"
    );
}

impl Evaluate for f32 {
    fn assert_kernel_for<const N: usize>() {
        const { assert_generated::<N>() }
    }
    #[inline(always)]
    fn fixed_value_gradient<const N: usize>(
        model: &Model<'_, f32>,
        theta: f32,
        r: &[f32; N],
        d_r: &mut [f32; N],
    ) -> Result<(f32, f32), DomainError> {
        generated_value_gradient(model, theta, r, d_r)?.ok_or(DomainError::NotFinite)
    }
    #[inline(always)]
    fn fixed_value<const N: usize>(
        model: &Model<'_, f32>,
        theta: f32,
        r: &[f32; N],
    ) -> Result<f32, DomainError> {
        value_only(model, theta, r, || kernel_only(None))
    }
}

impl Evaluate for f64 {
    fn assert_kernel_for<const N: usize>() {
        #[cfg(not(feature = "std"))]
        const {
            assert_generated::<N>()
        }
    }
    #[inline(always)]
    fn fixed_value_gradient<const N: usize>(
        model: &Model<'_, f64>,
        theta: f64,
        r: &[f64; N],
        d_r: &mut [f64; N],
    ) -> Result<(f64, f64), DomainError> {
        match generated_value_gradient(model, theta, r, d_r)? {
            Some(gradient) => Ok(gradient),
            #[cfg(feature = "std")]
            None => fixed_reference_value_gradient(model, theta, r, d_r),
            #[cfg(not(feature = "std"))]
            None => kernel_only(None),
        }
    }
    #[inline(always)]
    fn fixed_value<const N: usize>(
        model: &Model<'_, f64>,
        theta: f64,
        r: &[f64; N],
    ) -> Result<f64, DomainError> {
        #[cfg(feature = "std")]
        return value_only(model, theta, r, || reference::value(model, theta, r));
        #[cfg(not(feature = "std"))]
        value_only(model, theta, r, || kernel_only(None))
    }
}

/// [`reference_value_gradient`] for a fixed `N`, with the links as num-dual constants and
/// the seeds on the stack: built only above `N_MAX`, out of line.
#[cfg(feature = "std")]
#[inline(never)]
fn fixed_reference_value_gradient<const N: usize>(
    model: &Model<'_, f64>,
    theta: f64,
    r: &[f64; N],
    d_r: &mut [f64; N],
) -> Result<(f64, f64), DomainError> {
    let zero = Dual64::from(0.0);
    let dual_links: [Link<Dual64>; N] = core::array::from_fn(|k| {
        model.links.get(k).map_or(
            Link {
                r_max: zero,
                gamma: zero,
                upsilon: zero,
            },
            |l| l.map(Dual64::from),
        )
    });
    let mut seeds = [zero; N];
    reference_value_gradient(model, &dual_links, theta, r, d_r, &mut seeds)
}
