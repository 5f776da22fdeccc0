//! The reference path: `L` straight from `lbcs-model` in f64, and its gradient by num-dual.
//!
//! The gradient is forward-mode autodiff with `Dual64`, one pass per coordinate: `O(n·(n + q))`
//! work and no allocation (`Dual64` is `Copy`, so the model stays generic over a `Copy` scalar).
//! It is the oracle of the property tests, for every `n` (the generated kernels for `n ≤`
//! [`N_MAX`](crate::N_MAX) and the kernels for any `n` above it).

use num_dual::{Dual64, HyperDual64};

use crate::{Coverage, DomainError, Link, Model, Obstacle, Pose};

/// Checks `0 < r_k < r_k,max` for every link and that θ is finite.
///
/// The happy path is one branch; the diagnosis runs only on failure.
#[inline(always)]
pub(crate) fn check_links(theta: f64, r: &[f64], links: &[Link<f64>]) -> Result<(), DomainError> {
    let inside = r
        .iter()
        .zip(links)
        .fold(theta.is_finite(), |inside, (&r, link)| {
            let (retraction, extension) = lbcs_model::link_slack(r, link);
            inside & (retraction > 0.0) & (extension > 0.0)
        });
    if inside {
        Ok(())
    } else {
        Err(diagnose_links(theta, r, links))
    }
}

#[cold]
#[inline(never)]
fn diagnose_links(theta: f64, r: &[f64], links: &[Link<f64>]) -> DomainError {
    if !theta.is_finite() {
        return DomainError::Angle { theta };
    }
    for (link, (&r, l)) in r.iter().zip(links).enumerate() {
        let (retraction, extension) = lbcs_model::link_slack(r, l);
        if !(retraction > 0.0) {
            return DomainError::Retraction { link, r };
        }
        if !(extension > 0.0) {
            return DomainError::Extension {
                link,
                r,
                r_max: l.r_max,
            };
        }
    }
    DomainError::NotFinite
}

/// Checks `W_i > 0` for every obstacle, straight from the model.
pub(crate) fn check_obstacles(
    pose: &Pose<f64>,
    obstacles: &[Obstacle<f64>],
    coverage: Coverage,
) -> Result<(), DomainError> {
    for (obstacle, o) in obstacles.iter().enumerate() {
        let clearance = lbcs_model::obstacle_clearance(pose, o, coverage);
        if !(clearance > 0.0) {
            return Err(DomainError::Obstacle {
                obstacle,
                w: clearance,
            });
        }
    }
    Ok(())
}

/// Checks that `(θ, r)` is in the domain of `L`.
pub fn check_domain(model: &Model<'_>, theta: f64, r: &[f64]) -> Result<(), DomainError> {
    if r.len() != model.links.len() {
        return Err(DomainError::LinkCount {
            got: r.len(),
            expected: model.links.len(),
        });
    }
    check_links(theta, r, model.links)?;
    let pose = Pose::new(theta, model.globals.base, r);
    check_obstacles(&pose, model.obstacles, model.coverage)
}

/// `L(θ, r)` in f64, straight from the model, or the barrier that the state crosses.
pub fn value(model: &Model<'_>, theta: f64, r: &[f64]) -> Result<f64, DomainError> {
    check_domain(model, theta, r)?;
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
        let obstacle_sum = obstacles
            .iter()
            .map(|o| lbcs_model::obstacle_barrier(&pose, &o.map(Dual64::from), coverage))
            .fold(Dual64::from(0.0), |acc, term| acc + term);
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

/// `L` and its gradient `(∂L/∂θ, ∂L/∂r_1, …)` by num-dual, or the barrier that the state crosses.
///
/// Allocates its scratch; the controllers use the allocation-free path.
pub fn value_gradient(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
) -> Result<(f64, f64, Vec<f64>), DomainError> {
    check_domain(model, theta, r)?;
    let dual_links: Vec<_> = model.links.iter().map(|l| l.map(Dual64::from)).collect();
    let mut seeds = vec![Dual64::from(0.0); r.len()];
    let mut d_r = vec![0.0; r.len()];
    let (value, d_theta) =
        value_gradient_in_domain(model, theta, r, &dual_links, &mut seeds, &mut d_r);
    if value.is_finite() && d_theta.is_finite() && d_r.iter().all(|d| d.is_finite()) {
        Ok((value, d_theta, d_r))
    } else {
        Err(DomainError::NotFinite)
    }
}

/// `L`, `∂L/∂θ` and `∂²L/∂θ²` by num-dual's hyper-dual numbers, writing `∂L/∂r_k` into `d_r`,
/// `∂²L/∂θ∂r_k` into `d_theta_r` and `∂²L/∂r_j∂r_k` into `d_r_r` (`n × n`, symmetric), for a
/// state already known to be in the domain.
///
/// One pass per entry of the upper triangle, `(n + 1)(n + 2)/2` passes of `O(n + q)`: the first
/// direction seeds coordinate `i`, the second `j`, and `ε₁ε₂` is `∂²L/∂z_i∂z_j`. `dual_links`
/// and `seeds` (length `n`) come from the caller, so that this function does not allocate.
#[allow(clippy::too_many_arguments)]
pub(crate) fn value_gradient_hessian_in_domain(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
    dual_links: &[Link<HyperDual64>],
    seeds: &mut [HyperDual64],
    d_r: &mut [f64],
    d_theta_r: &mut [f64],
    d_r_r: &mut [f64],
) -> (f64, f64, f64) {
    let globals = model.globals.map(HyperDual64::from_re);
    let (obstacles, coverage) = (model.obstacles, model.coverage);
    let n = r.len();
    let mut theta_part = (0.0, 0.0, 0.0);
    for i in 0..=n {
        for j in i..=n {
            let mut angle = HyperDual64::from_re(theta);
            for (seed, &r) in seeds.iter_mut().zip(r) {
                *seed = HyperDual64::from_re(r);
            }
            for (z, first) in [(i, true), (j, false)] {
                let slot = if z == 0 {
                    &mut angle
                } else {
                    &mut seeds[z - 1]
                };
                if first {
                    slot.eps1 = 1.0;
                } else {
                    slot.eps2 = 1.0;
                }
            }
            let pose = Pose::new(angle, globals.base, seeds);
            let obstacle_sum = obstacles
                .iter()
                .map(|o| {
                    lbcs_model::obstacle_barrier(&pose, &o.map(HyperDual64::from_re), coverage)
                })
                .fold(HyperDual64::from_re(0.0), |acc, term| acc + term);
            let l = lbcs_model::lyapunov_with_obstacles(
                &pose,
                seeds,
                dual_links,
                &globals,
                obstacle_sum,
            );
            match (i, j) {
                (0, 0) => theta_part = (l.re, l.eps1, l.eps1eps2),
                (0, j) => d_theta_r[j - 1] = l.eps1eps2,
                (i, j) => {
                    d_r_r[(i - 1) * n + j - 1] = l.eps1eps2;
                    d_r_r[(j - 1) * n + i - 1] = l.eps1eps2;
                    if i == j {
                        d_r[i - 1] = l.eps1;
                    }
                }
            }
        }
    }
    theta_part
}
