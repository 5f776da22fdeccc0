//! Second derivatives of `L`: the generated Hessian kernels for `n ≤`
//! [`HESSIAN_N_MAX`](crate::kernels::HESSIAN_N_MAX), num-dual's hyper-dual numbers above.
//!
//! The state is `z = (θ, r_1, …, r_n)`. For a compile-time `n`, [`Controller::hessian`] returns
//! the Hessian in blocks by the revolute and the prismatic coordinates (`∂²L/∂θ²`, `∂²L/∂θ∂r`,
//! `∂²L/∂r∂r`), because the `(n + 1) × (n + 1)` matrix type `SMatrix<f64, N + 1, N + 1>` cannot
//! be named for a generic `N` on stable Rust; [`SecondOrder::hessian`] assembles it.
//! [`DynController::hessian`] returns the whole matrix.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use num_dual::HyperDual64;

use crate::domain::{Model, check_links};
use crate::kernels::{self, obstacle_hessian_sum};
use crate::reference;
use crate::{Controller, DomainError, DynController, Link, Pose};

/// `L`, its gradient and its Hessian at one state of an arm of `N` links.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SecondOrder<const N: usize> {
    /// `L`.
    pub value: f64,
    /// `∂L/∂θ`.
    pub d_theta: f64,
    /// `∂L/∂r_k`.
    pub d_r: SVector<f64, N>,
    /// `∂²L/∂θ²`.
    pub theta_theta: f64,
    /// `∂²L/∂θ∂r_k`.
    pub theta_r: SVector<f64, N>,
    /// `∂²L/∂r_j∂r_k`, symmetric.
    pub r_r: SMatrix<f64, N, N>,
}

impl<const N: usize> SecondOrder<N> {
    /// The gradient `(∂L/∂θ, ∂L/∂r_1, …)` as one vector (allocates).
    #[must_use]
    pub fn gradient(&self) -> DVector<f64> {
        DVector::from_iterator(
            N + 1,
            std::iter::once(self.d_theta).chain(self.d_r.iter().copied()),
        )
    }

    /// The symmetric `(n + 1) × (n + 1)` Hessian in the coordinates `(θ, r_1, …)` (allocates).
    #[must_use]
    pub fn hessian(&self) -> DMatrix<f64> {
        DMatrix::from_fn(N + 1, N + 1, |i, j| match (i, j) {
            (0, 0) => self.theta_theta,
            (0, k) | (k, 0) => self.theta_r[k - 1],
            (j, k) => self.r_r[(j - 1, k - 1)],
        })
    }

    /// The same, with `n` known at run time.
    #[must_use]
    pub fn to_dyn(&self) -> DynSecondOrder {
        DynSecondOrder {
            value: self.value,
            gradient: self.gradient(),
            hessian: self.hessian(),
        }
    }
}

/// `L`, its gradient and its Hessian at one state, for `n` known at run time.
#[derive(Clone, Debug, PartialEq)]
pub struct DynSecondOrder {
    /// `L`.
    pub value: f64,
    /// `(∂L/∂θ, ∂L/∂r_1, …)`.
    pub gradient: DVector<f64>,
    /// The symmetric `(n + 1) × (n + 1)` Hessian in the coordinates `(θ, r_1, …)`.
    pub hessian: DMatrix<f64>,
}

/// `(L, ∂L/∂θ, ∂²L/∂θ²)`, writing the rest into the slices (`d_r_r` is `n × n`): the generated
/// kernel for `n = r.len()`, or `fallback` (num-dual, for a state in the domain) above
/// `HESSIAN_N_MAX`. Every output is checked to be finite.
///
/// Always inlined, like the gradient's dispatch: for a compile-time `n` the `match` on `n` then
/// folds to the one kernel, so that `Controller<N>` compiles one kernel, not all of them.
#[inline(always)]
fn value_gradient_hessian(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
    (d_r, d_theta_r, d_r_r): (&mut [f64], &mut [f64], &mut [f64]),
    fallback: impl FnOnce(&mut [f64], &mut [f64], &mut [f64]) -> (f64, f64, f64),
) -> Result<(f64, f64, f64), DomainError> {
    check_links(theta, r, model.links)?;
    let obstacles = |pose: &Pose<f64>| obstacle_hessian_sum(pose, model.obstacles, model.coverage);
    let (links, globals) = (model.links, model.globals);
    let scalars = match kernels::dispatch_value_gradient_hessian(
        theta, r, links, globals, obstacles, d_r, d_theta_r, d_r_r,
    ) {
        Some(result) => result?,
        None => {
            model.check_domain(theta, r)?;
            fallback(d_r, d_theta_r, d_r_r)
        }
    };
    let all_finite = [scalars.0, scalars.1, scalars.2]
        .iter()
        .chain(d_r.iter())
        .chain(d_theta_r.iter())
        .chain(d_r_r.iter())
        .all(|x| x.is_finite());
    if all_finite {
        Ok(scalars)
    } else {
        Err(DomainError::NotFinite)
    }
}

impl<const N: usize> Controller<N> {
    /// `L`, its gradient and its Hessian at `(θ, r)`, or the barrier that the state crosses.
    /// Does not allocate: the generated kernel for `N ≤ HESSIAN_N_MAX`, hyper-dual numbers on the
    /// stack above.
    pub fn hessian(&self, theta: f64, r: &[f64; N]) -> Result<SecondOrder<N>, DomainError> {
        let model = self.model();
        let mut d_r = SVector::<f64, N>::zeros();
        let mut theta_r = SVector::<f64, N>::zeros();
        let mut r_r = SMatrix::<f64, N, N>::zeros();
        let slices = (
            d_r.as_mut_slice(),
            theta_r.as_mut_slice(),
            r_r.as_mut_slice(),
        );
        // `r_r` is symmetric, so its column-major storage reads the same as the row-major
        // output.
        let (value, d_theta, theta_theta) =
            value_gradient_hessian(&model, theta, r, slices, |d_r, d_theta_r, d_r_r| {
                let links: [Link<HyperDual64>; N] =
                    core::array::from_fn(|k| model.links[k].map(HyperDual64::from_re));
                let mut seeds = [HyperDual64::from_re(0.0); N];
                reference::value_gradient_hessian_in_domain(
                    &model, theta, r, &links, &mut seeds, d_r, d_theta_r, d_r_r,
                )
            })?;
        Ok(SecondOrder {
            value,
            d_theta,
            d_r,
            theta_theta,
            theta_r,
            r_r,
        })
    }
}

/// The most links [`DynController::hessian`] (and so [`crate::analysis`], and a simulation's
/// verification of a local minimum) takes. Above [`HESSIAN_N_MAX`](crate::kernels::HESSIAN_N_MAX)
/// the Hessian takes `n(n + 1)/2` hyper-dual evaluations of `n` links each: `lbcs analyze` took
/// 0.3 s at 100 links, 9 s at 300, 21 s at 600 and more than 90 s at 1000, and at 2·10⁵ links
/// the matrix alone would be 320 GB.
pub const DYN_HESSIAN_N_MAX: usize = 512;

impl DynController {
    /// `L`, its gradient and its Hessian at `(θ, r)`, or the barrier that the state crosses
    /// (allocates the result). An arm of more than [`DYN_HESSIAN_N_MAX`] links is
    /// [`DomainError::HessianTooLarge`].
    pub fn hessian(&self, theta: f64, r: &[f64]) -> Result<DynSecondOrder, DomainError> {
        let n = self.links();
        if n > DYN_HESSIAN_N_MAX {
            return Err(DomainError::HessianTooLarge {
                links: n,
                max: DYN_HESSIAN_N_MAX,
            });
        }
        if r.len() != n {
            return Err(DomainError::LinkCount {
                got: r.len(),
                expected: n,
            });
        }
        let model = self.model();
        let (mut d_r, mut theta_r, mut r_r) = (vec![0.0; n], vec![0.0; n], vec![0.0; n * n]);
        let slices = (
            d_r.as_mut_slice(),
            theta_r.as_mut_slice(),
            r_r.as_mut_slice(),
        );
        let (value, d_theta, theta_theta) =
            value_gradient_hessian(&model, theta, r, slices, |d_r, d_theta_r, d_r_r| {
                let links: Vec<Link<HyperDual64>> = model
                    .links
                    .iter()
                    .map(|l| l.map(HyperDual64::from_re))
                    .collect();
                let mut seeds = vec![HyperDual64::from_re(0.0); n];
                reference::value_gradient_hessian_in_domain(
                    &model, theta, r, &links, &mut seeds, d_r, d_theta_r, d_r_r,
                )
            })?;
        let hessian = DMatrix::from_fn(n + 1, n + 1, |i, j| match (i, j) {
            (0, 0) => theta_theta,
            (0, k) | (k, 0) => theta_r[k - 1],
            (j, k) => r_r[(j - 1) * n + k - 1],
        });
        let gradient = DVector::from_iterator(n + 1, std::iter::once(d_theta).chain(d_r));
        Ok(DynSecondOrder {
            value,
            gradient,
            hessian,
        })
    }
}
