//! Second derivatives of `L`: the generated Hessian kernels for `n ≤`
//! [`HESSIAN_N_MAX`](crate::kernels::HESSIAN_N_MAX); above, the generated gradient for any `n`
//! and the Hessian from `L`'s pose form (`O(n² + q)`, [`value_gradient_hessian_any_n`]).
//!
//! The state is `z = (θ, r_1, …, r_n)`. For a compile-time `n`, [`Controller::hessian`] returns
//! the Hessian in blocks by the revolute and the prismatic coordinates (`∂²L/∂θ²`, `∂²L/∂θ∂r`,
//! `∂²L/∂r∂r`), because the `(n + 1) × (n + 1)` matrix type `SMatrix<f64, N + 1, N + 1>` cannot
//! be named for a generic `N` on stable Rust; [`SecondOrder::hessian`] assembles it.
//! [`DynController::hessian`] returns the whole matrix.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use num_dual::HyperDual64;

use crate::domain::{Model, check_links};
use crate::kernels::{self, obstacle_hessian_sum, obstacle_sum};
use crate::{Controller, DomainError, DynController, Globals, Link, Obstacle, Pose};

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

/// Outputs of [`value_gradient_hessian`]: `∂L/∂r`, `∂²L/∂θ∂r` and `∂²L/∂r∂r` (`n × n`).
type Slices<'s> = (&'s mut [f64], &'s mut [f64], &'s mut [f64]);

/// The arm's lengths `l + Σ r_k,max` at which the Hessian is computed in the scenario's own
/// units. The kernels form products of three lengths or their inverses (`γ_k·H/Q_k³`), which
/// leave f64's normal range for lengths beyond about 10^±100 (wrong digits from 1e-105 times
/// paper-rp3's); beyond `2^±64` the Hessian is computed with every length scaled by a power of
/// two to near 1, which is exact, and the result scaled back.
const OWN_UNITS: core::ops::RangeInclusive<f64> =
    5.421_010_862_427_522e-20..=1.844_674_407_370_955_2e19;

/// `(L, ∂L/∂θ, ∂²L/∂θ²)`, writing the rest into the slices: [`in_own_units`], or beyond
/// [`OWN_UNITS`] [`rescaled`]. Every output is checked to be finite.
#[inline(always)]
fn value_gradient_hessian(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
    slices: Slices<'_>,
) -> Result<(f64, f64, f64), DomainError> {
    let length = model.length();
    if OWN_UNITS.contains(&length) || !length.is_normal() || length >= 2f64.powi(1000) {
        return in_own_units(model, theta, r, slices);
    }
    // A state outside the domain is named in its own units.
    model.check_domain(theta, r)?;
    rescaled(model, theta, r, slices)
}

/// [`in_own_units`] for the model with every length divided by its
/// [`unit_length`](Model::unit_length) `u` (`γ_k`, `Υ_k` as lengths, `β_i` as an area): `L`
/// scales as an area, so the outputs are scaled back by `u²` (`L`, `∂L/∂θ`, `∂²L/∂θ²`), `u`
/// (`∂L/∂r`, `∂²L/∂θ∂r`) or not at all (`∂²L/∂r∂r`). Powers of two scale exactly. Copies the
/// parameters (it allocates).
#[cold]
fn rescaled(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
    (d_r, d_theta_r, d_r_r): Slices<'_>,
) -> Result<(f64, f64, f64), DomainError> {
    let up = model.unit_length();
    let down = 1.0 / up;
    let links: Vec<Link<f64>> = (model.links.iter())
        .map(|l| Link {
            r_max: l.r_max * down,
            gamma: l.gamma * down,
            upsilon: l.upsilon * down,
        })
        .collect();
    let g = model.globals;
    let globals = Globals {
        base: g.base * down,
        alpha: g.alpha,
        a: g.a * down,
        b: g.b * down,
    };
    let obstacles: Vec<Obstacle<f64>> = (model.obstacles.iter())
        .map(|o| Obstacle {
            ox: o.ox * down,
            oy: o.oy * down,
            ro: o.ro * down,
            beta: o.beta * down * down,
        })
        .collect();
    let scaled = Model {
        links: &links,
        globals: &globals,
        obstacles: &obstacles,
        ..*model
    };
    let r: Vec<f64> = r.iter().map(|r| r * down).collect();
    let (value, d_theta, theta_theta) = in_own_units(&scaled, theta, &r, (d_r, d_theta_r, d_r_r))?;
    d_r.iter_mut()
        .chain(d_theta_r.iter_mut())
        .for_each(|x| *x *= up);
    let area = |x: f64| x * up * up;
    checked(
        (area(value), area(d_theta), area(theta_theta)),
        d_r,
        d_theta_r,
        d_r_r,
    )
}

/// The outputs if every one is finite: [`DomainError::NotFinite`] for `L` or its gradient,
/// [`DomainError::HessianNotFinite`] for a second partial.
fn checked(
    scalars: (f64, f64, f64),
    d_r: &[f64],
    d_theta_r: &[f64],
    d_r_r: &[f64],
) -> Result<(f64, f64, f64), DomainError> {
    let finite = |values: &[f64]| values.iter().all(|x| x.is_finite());
    if !(finite(&[scalars.0, scalars.1]) && finite(d_r)) {
        Err(DomainError::NotFinite)
    } else if !(scalars.2.is_finite() && finite(d_theta_r) && finite(d_r_r)) {
        Err(DomainError::HessianNotFinite)
    } else {
        Ok(scalars)
    }
}

/// [`value_gradient_hessian`] in the model's own units: the generated kernel for `n = r.len()`,
/// or [`value_gradient_hessian_any_n`] above `HESSIAN_N_MAX`.
///
/// Always inlined, like the gradient's dispatch: for a compile-time `n` the `match` on `n` then
/// folds to the one kernel, so that `Controller<N>` compiles one kernel, not all of them.
#[inline(always)]
fn in_own_units(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
    (d_r, d_theta_r, d_r_r): Slices<'_>,
) -> Result<(f64, f64, f64), DomainError> {
    check_links(theta, r, model.links)?;
    let obstacles = |pose: &Pose<f64>| obstacle_hessian_sum(pose, model.obstacles, model.coverage);
    let (links, globals) = (model.links, model.globals);
    let scalars = match kernels::dispatch_value_gradient_hessian(
        theta, r, links, globals, obstacles, d_r, d_theta_r, d_r_r,
    ) {
        Some(result) => result?,
        None => value_gradient_hessian_any_n(model, theta, r, d_r, d_theta_r, d_r_r)?,
    };
    checked(scalars, d_r, d_theta_r, d_r_r)
}

/// [`value_gradient_hessian`] for any `n`, after the link checks, in `O(n² + q)`.
///
/// `L` reads the extensions only through `R = Σ r_k` and the link sum `Λ = Σ ℓ_k`: it is
/// `P(θ, R, Λ)`, the pose form. So, with `ℓ_k'` and `ℓ_k''` the derivatives of link `k`'s barrier,
///
/// ```text
/// ∂²L/∂θ∂r_k   = P_θR + P_θΛ ℓ_k'
/// ∂²L/∂r_j∂r_k = P_RR + P_RΛ (ℓ_j' + ℓ_k') + [j = k] P_Λ ℓ_k''
/// ```
///
/// (exactly symmetric as written; `P_ΛΛ = 0`, as `P` is linear in `Λ`). `P`'s second partials
/// take one pass of the generated obstacle Hessian kernels and three hyper-dual passes of `H`
/// ([`pose_second_partials`], `O(q)`), and each link one pass of its barrier; num-dual on `L`
/// itself would take `(n + 1)(n + 2)/2` passes of `O(n + q)`. The value and the gradient are the
/// generated kernels' for any `n`, as the controllers compute them.
fn value_gradient_hessian_any_n(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
    d_r: &mut [f64],
    d_theta_r: &mut [f64],
    d_r_r: &mut [f64],
) -> Result<(f64, f64, f64), DomainError> {
    let obstacles = |pose: &Pose<f64>| obstacle_sum(pose, model.obstacles, model.coverage);
    let (value, d_theta) =
        kernels::value_gradient_any_n(theta, r, model.links, model.globals, obstacles, d_r)?;
    let n = r.len();
    // `ℓ_k'` waits in `d_theta_r[k]` and `ℓ_k''` on the diagonal of `d_r_r` until the entries
    // that read them are written, so that no scratch is needed.
    let mut link_sum = 0.0;
    for (k, (&r, link)) in r.iter().zip(model.links).enumerate() {
        let barrier = link_barrier_second_order(r, link);
        link_sum += barrier.re;
        (d_theta_r[k], d_r_r[k * n + k]) = (barrier.eps1, barrier.eps1eps2);
    }
    let p = pose_second_partials(model, theta, lbcs_model::sum(r), link_sum)?;
    for (j, row) in d_r_r.chunks_exact_mut(n).enumerate() {
        let slope_j = d_theta_r[j];
        for (k, entry) in row.iter_mut().enumerate() {
            let slope_k = d_theta_r[k];
            let curvature = if j == k { p.link * *entry } else { 0.0 };
            *entry = p.rr + p.r_link * (slope_j + slope_k) + curvature;
        }
    }
    for slope in d_theta_r.iter_mut() {
        *slope = p.theta_r + p.theta_link * *slope;
    }
    Ok((value, d_theta, p.theta_theta))
}

/// Link `k`'s barrier `ℓ_k` at `r_k` with `ℓ_k'` (`eps1`) and `ℓ_k''` (`eps1eps2`): one
/// hyper-dual pass of the model's [`lbcs_model::link_barrier`].
fn link_barrier_second_order(r: f64, link: &Link<f64>) -> HyperDual64 {
    let r = HyperDual64::new(r, 1.0, 1.0, 0.0);
    lbcs_model::link_barrier(r, &link.map(HyperDual64::from_re))
}

/// The second partials of the pose form `P(θ, R, Λ)` of `L` (and `P_Λ = H`; `P_ΛΛ = 0`), which
/// [`value_gradient_hessian_any_n`] spreads over the links.
struct PoseSecondPartials {
    /// `P_θθ`.
    theta_theta: f64,
    /// `P_θR`.
    theta_r: f64,
    /// `P_θΛ`.
    theta_link: f64,
    /// `P_RR`.
    rr: f64,
    /// `P_RΛ`.
    r_link: f64,
    /// `P_Λ = H`.
    link: f64,
}

/// [`PoseSecondPartials`] at `(θ, R, Λ)`. `P = H·B` with the bracket `B = α + Λ + O(θ, R)`,
/// `O = Σ β_i/W_i`; so, by the product rule (`B_Λ = 1`, and `B` is linear in `Λ`),
///
/// ```text
/// P_ij = H_ij B + H_i O_j + H_j O_i + H O_ij   (i, j ∈ {θ, R})
/// P_iΛ = H_i,   P_ΛΛ = 0,   P_Λ = H
/// ```
///
/// `O` and its partials come from the generated obstacle Hessian kernels (`O(q)`, the per-`n`
/// Hessian kernels' own input), which stay exact in scale: a hyper-dual pass through `β/W`
/// squares `1/W`, which underflows once `W` passes 1e154. `H`'s partials take one hyper-dual
/// pass each of the model's [`lbcs_model::attraction`], which divides by nothing.
fn pose_second_partials(
    model: &Model<'_>,
    theta: f64,
    prismatic: f64,
    link_sum: f64,
) -> Result<PoseSecondPartials, DomainError> {
    let pose = Pose::new(theta, model.globals.base, &[prismatic]);
    let o = obstacle_hessian_sum(&pose, model.obstacles, model.coverage)?;
    let globals = model.globals.map(HyperDual64::from_re);
    let attraction = |i: usize, j: usize| {
        let mut z = [theta, prismatic].map(HyperDual64::from_re);
        z[i].eps1 = 1.0;
        z[j].eps2 = 1.0;
        lbcs_model::attraction(&Pose::new(z[0], globals.base, &z[1..]), &globals)
    };
    let (h_theta_theta, h_theta_r, h_r_r) = (attraction(0, 0), attraction(0, 1), attraction(1, 1));
    let (h, h_theta, h_r) = (h_theta_r.re, h_theta_r.eps1, h_theta_r.eps2);
    let bracket = model.globals.alpha + link_sum + o.value;
    Ok(PoseSecondPartials {
        theta_theta: h_theta_theta.eps1eps2 * bracket
            + 2.0 * h_theta * o.d_theta
            + h * o.d_theta_theta,
        theta_r: h_theta_r.eps1eps2 * bracket
            + h_theta * o.d_prismatic
            + h_r * o.d_theta
            + h * o.d_theta_prismatic,
        theta_link: h_theta,
        rr: h_r_r.eps1eps2 * bracket + 2.0 * h_r * o.d_prismatic + h * o.d_prismatic_prismatic,
        r_link: h_r,
        link: h,
    })
}

/// The most links [`Controller::hessian`] takes, checked when it is compiled: its result holds
/// `N × N` numbers on the stack (128 KB at 128 links; a thread's stack is 2 MB by default, and
/// 8 MB would be `N = 1000`). [`DynController::hessian`] takes up to [`DYN_HESSIAN_N_MAX`].
pub const FIXED_HESSIAN_N_MAX: usize = 128;

impl<const N: usize> Controller<N> {
    /// `L`, its gradient and its Hessian at `(θ, r)`, or the barrier that the state crosses.
    /// Does not allocate, but for an arm longer than `2^64` or shorter than `2^-64` (its
    /// parameters are copied to be rescaled). `N` above [`FIXED_HESSIAN_N_MAX`] does not compile:
    ///
    /// ```compile_fail
    /// # let scenario = lbcs::builtin("paper-rp3").unwrap();
    /// # let dynamic = lbcs::DynController::new(&scenario).unwrap();
    /// # let model = dynamic.model();
    /// # let links = [model.links[0]; 129];
    /// # let model = lbcs::Model { links: &links, ..model };
    /// let controller = lbcs::Controller::<129>::from_model(&model, 1e-3, &[2e-4; 129]).unwrap();
    /// let second = controller.hessian(0.1, &[0.5; 129]);
    /// ```
    pub fn hessian(&self, theta: f64, r: &[f64; N]) -> Result<SecondOrder<N>, DomainError> {
        const {
            assert!(
                N <= FIXED_HESSIAN_N_MAX,
                "Controller::hessian takes at most FIXED_HESSIAN_N_MAX links: use DynController::hessian"
            )
        };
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
        let (value, d_theta, theta_theta) = value_gradient_hessian(&model, theta, r, slices)?;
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
/// verification of a local minimum) takes. The Hessian costs `O(n²)`, but each Newton step of the
/// analysis decomposes it in `O(n³)`: `lbcs analyze` takes 0.6 s at 500 links, 4.3 s at 1000 and
/// 37 s at 2000 (8 Newton steps), and at 2·10⁵ links the matrix alone would be 320 GB.
pub const DYN_HESSIAN_N_MAX: usize = 1024;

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
        let (value, d_theta, theta_theta) = value_gradient_hessian(&model, theta, r, slices)?;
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
