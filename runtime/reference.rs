//! The reference path: `L` straight from `lbcs-model` in f64, and its gradient by num-dual.
//!
//! The gradient is forward-mode autodiff with `Dual64`, one pass per coordinate: `O(n·(n + q))`
//! work and no allocation (`Dual64` is `Copy`, so the model stays generic over a `Copy` scalar).
//! It is the oracle of the property tests, for every `n` (the generated kernels for `n ≤`
//! [`N_MAX`](crate::N_MAX) and the kernels for any `n` above it).

use num_dual::Dual64;

use crate::kernels::ValueGradient;
use crate::{DomainError, Link, Model, Pose};

/// `L(θ, r)` in f64, straight from the model, or the barrier that the state crosses.
pub fn value(model: &Model<'_>, theta: f64, r: &[f64]) -> Result<f64, DomainError> {
    model.check_domain(theta, r)?;
    let value = lbcs_model::lyapunov(
        theta,
        r,
        model.links,
        model.globals,
        model.obstacles,
        model.coverage,
    );
    if value.is_finite() {
        Ok(value)
    } else {
        Err(DomainError::NotFinite)
    }
}

/// `L` and `∂L/∂θ` by num-dual, writing `∂L/∂r_k` into `d_r`, for a state already known to be in
/// the domain.
///
/// `dual_links` are the links as `Dual64` constants and `seeds` is scratch of length `n`; both come
/// from the caller so that this function does not allocate.
pub(crate) fn value_gradient_in_domain(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
    dual_links: &[Link<Dual64>],
    seeds: &mut [Dual64],
    d_r: &mut [f64],
) -> (f64, f64) {
    let Model {
        globals,
        obstacles,
        coverage,
        ..
    } = *model;
    let globals = globals.map(Dual64::from);
    let pass = |theta: Dual64, seeds: &[Dual64]| {
        let pose = Pose::new(theta, globals.base, seeds);
        let dual_obstacles = obstacles.iter().map(|o| o.map(Dual64::from));
        let obstacle_sum = lbcs_model::obstacle_barriers(&pose, dual_obstacles, coverage);
        lbcs_model::lyapunov_with_obstacles(&pose, seeds, dual_links, &globals, obstacle_sum)
    };
    for (seed, &r) in seeds.iter_mut().zip(r) {
        *seed = Dual64::from(r);
    }
    let by_theta = pass(Dual64::from(theta).derivative(), seeds);
    for (k, d) in d_r.iter_mut().enumerate() {
        if let Some(seed) = seeds.get_mut(k) {
            *seed = seed.derivative();
        }
        *d = pass(Dual64::from(theta), seeds).eps;
        if let Some(seed) = seeds.get_mut(k) {
            seed.eps = 0.0;
        }
    }
    (by_theta.re, by_theta.eps)
}

/// `L` and its gradient for an arm whose `n` is known at run time: the reference's counterpart of
/// [`ValueGradient`], whose `d_r` is an array of compile-time length.
#[derive(Clone, Debug, PartialEq)]
pub struct DynValueGradient {
    /// `L`.
    pub value: f64,
    /// `∂L/∂θ`.
    pub d_theta: f64,
    /// `∂L/∂r_k`.
    pub d_r: Vec<f64>,
}

impl DynValueGradient {
    /// The gradient in the coordinates `(θ, r_1, …, r_n)`.
    pub fn gradient(&self) -> impl Iterator<Item = f64> + '_ {
        core::iter::once(self.d_theta).chain(self.d_r.iter().copied())
    }
}

impl<const N: usize> From<ValueGradient<N>> for DynValueGradient {
    fn from(g: ValueGradient<N>) -> Self {
        DynValueGradient {
            value: g.value,
            d_theta: g.d_theta,
            d_r: g.d_r.to_vec(),
        }
    }
}

/// `L` and its gradient `(∂L/∂θ, ∂L/∂r_1, …)` by num-dual, or the barrier that the state crosses.
///
/// Allocates its scratch and its result; the controllers use the allocation-free path.
pub fn value_gradient(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
) -> Result<DynValueGradient, DomainError> {
    model.check_domain(theta, r)?;
    let dual_links: Vec<_> = model.links.iter().map(|l| l.map(Dual64::from)).collect();
    let mut seeds = vec![Dual64::from(0.0); r.len()];
    let mut d_r = vec![0.0; r.len()];
    let (value, d_theta) =
        value_gradient_in_domain(model, theta, r, &dual_links, &mut seeds, &mut d_r);
    if value.is_finite() && d_theta.is_finite() && d_r.iter().all(|d| d.is_finite()) {
        Ok(DynValueGradient {
            value,
            d_theta,
            d_r,
        })
    } else {
        Err(DomainError::NotFinite)
    }
}
