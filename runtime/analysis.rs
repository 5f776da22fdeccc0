//! Critical points of `L`: where the closed loop can stop, found by Newton's method and told
//! apart by the Hessian's eigenvalues.
//!
//! The controllers stop wherever `∇L = 0`. [`refine`] solves `∇L = 0` from a state by damped
//! Newton, staying inside the domain; [`classify`] names what it found; [`verdict`] decides, for
//! a state along a trajectory, whether the trajectory is settling into a verified local minimum
//! and how fast.
//!
//! States are `z = (θ, r_1, …, r_n)`, as slices. Newton and the Hessian's eigenvalues work in
//! the analysis coordinates `ζ = (θ, r_1/ℓ, …, r_n/ℓ)`, `ℓ` the power of two nearest the arm's
//! length `l + Σ r_k,max` ([`CriticalPoint::length`]): there every partial of `L` is in the
//! units of `L`, so that the same arm drawn in millimetres or in kilometres has the same
//! critical points, of the same class, reached in the same iterations. (In `z`, `∂²L/∂θ²`
//! scales as a length squared and `∂²L/∂r_j∂r_k` does not, and an eigenvalue "zero against the
//! largest" depended on the unit.) A power of two makes the change of coordinates exact.
//!
//! ```
//! use lbcs::analysis::{self, Class, Tolerances};
//! use lbcs::{builtin, DynController};
//!
//! let scenario = builtin("paper-rp3").unwrap();
//! let controller = DynController::new(&scenario)?;
//! // The arm pointing straight away from the target: Newton finds a saddle there, which the
//! // flow leaves by turning the base.
//! let away = scenario.target.b.atan2(scenario.target.a) + std::f64::consts::PI;
//! let tolerances = Tolerances::default();
//! let point = analysis::refine(&controller, &[away, 0.3, 0.3, 0.3], &tolerances)?;
//! assert!(point.converged);
//! assert_eq!(analysis::classify(&point, &tolerances), Class::Saddle { unstable_directions: 1 });
//! let verdict = analysis::verdict(&controller, &[away, 0.3, 0.3, 0.3], &tolerances)?;
//! assert!(!verdict.passes_basin_test && verdict.time_constant.is_none());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Tolerances ([`Tolerances`]), scaled so that they do not depend on the scenario's units:
//! * Newton has converged when a full (undamped) step is at most `step` times the state's scale
//!   `s = min(max(1, ‖r/ℓ‖∞), δ)`, with `δ` the distance to the nearest barrier in `ζ` (a link's
//!   `S_k/ℓ` or `Q_k/ℓ`, an obstacle's `W_i` over its rate of change): Newton converges quadratically, so the
//!   error left is about the square of that step, as long as `L` is near its quadratic model
//!   over the step, and near a barrier that holds only on a scale of `δ`. θ does not enter `s`:
//!   it is an angle, `L` is 2π-periodic in it, and `θ + 2πk` is the same state. A coordinate's
//!   step also passes when it is within a few ulp of that coordinate, the finest step it can
//!   take (one ulp of θ = 2π·1000 is 9·10⁻¹³), as long as the whole step is at most `√step · δ`,
//!   so that the error left, about `‖step‖²/δ`, is within `step · δ`. A gradient that is
//!   exactly zero has converged too, and so has one that no damped step can decrease any more
//!   while it is at most `gradient · ‖∇²L‖max · s` (the rounding floor of the arithmetic, whose
//!   terms are of the size of the Hessian times that scale) plus `‖ |∇²L| u ‖₂`, `u` the
//!   coordinates' resolution (a few ulp each, again within `√step · δ`).
//! * An eigenvalue `λ` counts as zero when `|λ| ≤ eigenvalue · ‖∇²L‖₂` (the largest `|λ|`):
//!   rounding in the Hessian is relative to its norm.
//! * The critical point is on the target set when the end effector is within `target · ρ` of the
//!   target centre (`ρ = l + Σ r_k`, the arm's reach): there the attraction `H`, and so `L`,
//!   vanishes.

use core::f64::consts::TAU;

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use num_dual::Dual64;

use crate::{DomainError, DynController, DynSecondOrder, Obstacle, Pose};

/// A relative tolerance of [`Tolerances`], as [`AnalysisError::Tolerance`] names it.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ToleranceField {
    /// `step`.
    Step,
    /// `gradient`.
    Gradient,
    /// `eigenvalue`.
    Eigenvalue,
    /// `target`.
    Target,
}

impl core::fmt::Display for ToleranceField {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ToleranceField::Step => "step",
            ToleranceField::Gradient => "gradient",
            ToleranceField::Eigenvalue => "eigenvalue",
            ToleranceField::Target => "target",
        })
    }
}

/// Why [`refine`] or [`verdict`] cannot analyse a state.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// The state, or a Newton iterate, is outside the domain, or `L` overflowed there.
    #[error(transparent)]
    Domain(#[from] DomainError),
    /// A tolerance outside `[0, MAX_TOLERANCE]` (a loose one accepts a Newton step that is no
    /// rounding as converged).
    #[error(
        "the analysis tolerance {field} = {value} is not a number in [0, {MAX_TOLERANCE:e}]: a looser one accepts points that are not critical"
    )]
    Tolerance {
        /// The field of [`Tolerances`].
        field: ToleranceField,
        /// Its value.
        value: f64,
    },
    /// `L`'s second partials at the start are so small (gains near f64's subnormal range) that
    /// they, and the gradient beside them, lose their digits to underflow: a gradient rounded to
    /// exactly 0 would read as a critical point, and the eigenvalues' signs as noise.
    #[error(
        "the second partials of L at the state are at most {largest:e} (by θ and r/ℓ), within 2^20 of f64's subnormal range, where they and the gradient lose their digits to underflow: scale the gains α, γ, Υ and β up by the same factor (the critical points do not move)"
    )]
    Underflow {
        /// The largest second partial, by `ζ = (θ, r/ℓ)`.
        largest: f64,
    },
}

/// The largest second partial (by `ζ`) below which [`AnalysisError::Underflow`] refuses a start:
/// `2^20` times the smallest normal number, so that the partials and the gradient's terms keep
/// their digits.
const SMALLEST_RESOLVED: f64 = f64::MIN_POSITIVE * 1_048_576.0;

/// The tolerances of [`refine`] and [`classify`] (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// A full Newton step below `step · min(max(1, ‖r‖∞), δ)`, or within a few ulp of each
    /// coordinate, ends the iteration (see the module documentation).
    pub step: f64,
    /// When no step decreases `‖∇L‖` any more, a gradient below
    /// `gradient · ‖∇²L‖max · min(max(1, ‖r‖∞), δ)` (largest entry), plus what the coordinates'
    /// resolution leaves, has converged (to rounding).
    pub gradient: f64,
    /// Eigenvalues within `eigenvalue · ‖∇²L‖₂` of zero count as zero.
    pub eigenvalue: f64,
    /// An end effector within `target · ρ` of the target centre is on the target set.
    pub target: f64,
    /// Newton gives up after this many iterations.
    pub max_iterations: usize,
}

/// The loosest relative tolerance [`refine`] and [`verdict`] take. The tolerances stand for
/// rounding (the defaults are 1e-12 to 1e-6): with `step = 0.9` Newton stopped 4 iterations
/// in, a thousandth of the arm's reach from the target centre, and that point, not critical,
/// was verified a local minimum.
pub const MAX_TOLERANCE: f64 = 1e-3;

impl Tolerances {
    /// Each relative tolerance is a number in `[0, MAX_TOLERANCE]`; any other is an error naming
    /// it.
    fn check(&self) -> Result<(), AnalysisError> {
        let fields = [
            (ToleranceField::Step, self.step),
            (ToleranceField::Gradient, self.gradient),
            (ToleranceField::Eigenvalue, self.eigenvalue),
            (ToleranceField::Target, self.target),
        ];
        match (fields.into_iter()).find(|(_, v)| !(0.0..=MAX_TOLERANCE).contains(v)) {
            Some((field, value)) => Err(AnalysisError::Tolerance { field, value }),
            None => Ok(()),
        }
    }
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            step: 1e-12,
            gradient: 1e-12,
            eigenvalue: 1e-9,
            target: 1e-6,
            max_iterations: 100,
        }
    }
}

/// What [`refine`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct CriticalPoint {
    /// The state `(θ, r_1, …, r_n)` where Newton stopped, θ in the start's turn below `|θ| = 2²²`;
    /// beyond, within half a turn of 0 (the same state), where θ still resolves the point found
    /// (an ulp of θ is 10⁻⁹ at 2²², 1 at 6·10¹⁵).
    pub point: Vec<f64>,
    /// `L` there.
    pub value: f64,
    /// `‖∇L‖₂` there, by the analysis coordinates `ζ` (see the module documentation).
    pub gradient_norm: f64,
    /// The eigenvalues of the Hessian by `ζ` there, ascending: in the units of `L`.
    pub eigenvalues: DVector<f64>,
    /// The matching unit eigenvectors, as columns, in `ζ`.
    pub eigenvectors: DMatrix<f64>,
    /// `ℓ`, the power of two nearest the arm's length that divides the `r_k` in `ζ`: the Hessian
    /// by `z` is `D⁻¹ V Λ Vᵀ D⁻¹`, `D = diag(1, ℓ, …, ℓ)`.
    pub length: f64,
    /// The Newton iterations taken.
    pub iterations: usize,
    /// Whether Newton converged (see [`Tolerances::step`]).
    pub converged: bool,
    /// The end effector's distance to the target centre, relative to the arm's reach.
    pub relative_target_distance: f64,
}

/// The kind of a critical point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// On the target set: `H = 0`, so `L = 0`, the global minimum. Every point of the set is
    /// critical, so Newton's last point counts when it lies there, even if its steps along the
    /// set (where the Hessian is singular) had not settled.
    Target,
    /// Away from the target, the Hessian is positive definite: a strict local minimum, where the
    /// controllers can be trapped.
    LocalMinimum,
    /// Some eigenvalues are negative: the flow leaves along those directions.
    Saddle {
        /// How many eigenvalues are negative.
        unstable_directions: usize,
    },
    /// Away from the target, no eigenvalue is negative but one is zero within tolerance: second
    /// order cannot tell.
    Degenerate,
    /// Newton did not converge away from the target set: no critical point was found.
    NotCritical,
}

/// `L`, `∇L` and `∇²L` at `z`.
fn evaluate(controller: &DynController, z: &[f64]) -> Result<DynSecondOrder, DomainError> {
    match z.split_first() {
        Some((&theta, r)) => controller.hessian(theta, r),
        None => Err(DomainError::LinkCount {
            got: 0,
            expected: controller.links(),
        }),
    }
}

/// The analysis coordinates `ζ = (θ, r_1/ℓ, …, r_n/ℓ)` (see the module documentation), `ℓ` the
/// power of two nearest the arm's length, so that the change of coordinates is exact.
#[derive(Clone, Copy, Debug)]
struct Coordinates {
    length: f64,
}

impl Coordinates {
    fn of(controller: &DynController) -> Self {
        Coordinates {
            length: controller.model().unit_length(),
        }
    }

    /// `ζ` of the state `z`.
    fn of_state(&self, z: &[f64]) -> Vec<f64> {
        self.map(z, 1.0 / self.length)
    }

    /// The state `z` at `ζ`.
    fn state(&self, zeta: &[f64]) -> Vec<f64> {
        self.map(zeta, self.length)
    }

    /// θ as it is, every `r_k` times `factor`.
    fn map(&self, z: &[f64], factor: f64) -> Vec<f64> {
        let scale = |(i, x): (usize, &f64)| if i == 0 { *x } else { x * factor };
        z.iter().enumerate().map(scale).collect()
    }

    /// `L`, its gradient and its Hessian by `ζ`, at `ζ`.
    fn evaluate(
        &self,
        controller: &DynController,
        zeta: &[f64],
    ) -> Result<DynSecondOrder, DomainError> {
        self.scaled(evaluate(controller, &self.state(zeta))?)
    }

    /// The derivatives by `z` as derivatives by `ζ`: `D ∇L` and `D ∇²L D`,
    /// `D = diag(1, ℓ, …, ℓ)`.
    fn scaled(&self, mut second: DynSecondOrder) -> Result<DynSecondOrder, DomainError> {
        second.gradient.rows_range_mut(1..).scale_mut(self.length);
        second.hessian.rows_range_mut(1..).scale_mut(self.length);
        second.hessian.columns_range_mut(1..).scale_mut(self.length);
        let finite = second
            .hessian
            .iter()
            .chain(&second.gradient)
            .all(|x| x.is_finite());
        finite.then_some(second).ok_or(DomainError::NotFinite)
    }
}

/// `‖v‖₂`, free of overflow and underflow in the squares: with gains of 1e-165 every partial's
/// square underflowed to 0 (a start read as critical, a run as stalled), with gains of 1e160
/// overflowed to inf (no Newton step could lower it).
pub(crate) fn stable_norm(v: &[f64]) -> f64 {
    let largest = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if largest == 0.0 || !largest.is_finite() {
        return largest;
    }
    largest * v.iter().map(|x| (x / largest).powi(2)).sum::<f64>().sqrt()
}

/// The eigen-decomposition of a symmetric matrix, eigenvalues ascending.
fn sorted_eigen(matrix: DMatrix<f64>) -> (DVector<f64>, DMatrix<f64>) {
    let eigen = SymmetricEigen::new(matrix);
    let mut order: Vec<usize> = (0..eigen.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
    let values = DVector::from_iterator(order.len(), order.iter().map(|&i| eigen.eigenvalues[i]));
    let vectors = DMatrix::from_columns(
        &order
            .iter()
            .map(|&i| eigen.eigenvectors.column(i).into_owned())
            .collect::<Vec<_>>(),
    );
    (values, vectors)
}

/// The Newton step `−∇²L⁻¹ ∇L`, with every eigenvalue kept at least `floor` from zero (its sign
/// kept), so that the step exists near singular Hessians and always decreases `‖∇L‖²`.
fn newton_step(second: &DynSecondOrder, floor: f64) -> DVector<f64> {
    let (values, vectors) = sorted_eigen(second.hessian.clone());
    let along = vectors.transpose() * &second.gradient;
    let scaled = DVector::from_iterator(
        along.len(),
        along.iter().zip(values.iter()).map(|(g, &l)| {
            let l = if l < 0.0 { l.min(-floor) } else { l.max(floor) };
            -g / l
        }),
    );
    vectors * scaled
}

/// Solves `∇L = 0` from `state` by damped Newton (step halved until `‖∇L‖` decreases and the
/// state stays in the domain), then takes the Hessian's eigen-decomposition there. Errors only
/// when `state` itself is outside the domain, or a tolerance is not in `[0, MAX_TOLERANCE]`.
///
/// ```
/// use lbcs::analysis::{refine, AnalysisError, Tolerances};
/// use lbcs::{builtin, DomainError, DynController};
///
/// let controller = DynController::new(&builtin("paper-rp3").unwrap())?;
/// // Link 2 past its limit: no critical point to look for.
/// let error = refine(&controller, &[0.0, 0.7, 0.6, 2.6], &Tolerances::default()).unwrap_err();
/// assert!(matches!(error, AnalysisError::Domain(DomainError::Extension { link: 2, .. })));
/// // One Newton iteration is not enough to converge from the start.
/// let few = Tolerances { max_iterations: 1, ..Tolerances::default() };
/// assert!(!refine(&controller, &[0.0, 0.7, 0.6, 0.5], &few)?.converged);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn refine(
    controller: &DynController,
    state: &[f64],
    tolerances: &Tolerances,
) -> Result<CriticalPoint, AnalysisError> {
    tolerances.check()?;
    // The start as given, so that a state outside the domain is named as it is (a subnormal
    // `r_k` would underflow in `ζ`).
    let coordinates = Coordinates::of(controller);
    let mut z = coordinates.of_state(state);
    let mut second = coordinates.scaled(evaluate(controller, state)?)?;
    let largest = second.hessian.abs().max();
    if largest < SMALLEST_RESOLVED {
        return Err(AnalysisError::Underflow { largest });
    }
    // θ is an angle and `L` is 2π-periodic in it: Newton runs within half a turn of 0, where θ
    // resolves steps finest (at θ = 6·10⁸ one ulp is 10⁻⁷, too coarse for a converged step), and
    // the critical point is turned back by the same whole turns.
    let turns = (z[0] / TAU).round();
    z[0] = turned(z[0], -turns);
    let mut converged = stable_norm(second.gradient.as_slice()) == 0.0;
    let mut iterations = 0;
    while !converged && iterations < tolerances.max_iterations {
        iterations += 1;
        let norm = second.hessian.abs().max();
        if norm == 0.0 {
            break;
        }
        let step = newton_step(&second, norm * f64::EPSILON);
        let mut accepted = None;
        let mut damping = 1.0;
        for _ in 0..40 {
            let trial: Vec<f64> = z
                .iter()
                .zip(step.iter())
                .map(|(z, d)| z + damping * d)
                .collect();
            if let Ok(next) = coordinates.evaluate(controller, &trial)
                && stable_norm(next.gradient.as_slice()) < stable_norm(second.gradient.as_slice())
            {
                accepted = Some((trial, next));
                break;
            }
            damping *= 0.5;
        }
        let scale = Scale::at(controller, coordinates, &z);
        let Some((trial, next)) = accepted else {
            converged = scale.stalled_is_converged(&z, &step, &second, tolerances);
            break;
        };
        converged = (damping == 1.0 && scale.step_is_converged(&z, &step, tolerances.step))
            || stable_norm(next.gradient.as_slice()) == 0.0;
        (z, second) = (trial, next);
    }
    let (eigenvalues, eigenvectors) = sorted_eigen(second.hessian.clone());
    // Turned back only where θ resolves the point (an ulp below 10⁻⁹ rad): beyond, the
    // turned-back θ would be a state the analysis did not find (at θ ≈ 6·10¹⁵ one ulp is 1).
    // Decided by the size alone, so that nearby starts report their points in one turn.
    let back = turned(z[0], turns);
    if back.abs() < TURNED_BACK_MAX {
        z[0] = back;
    }
    let point = coordinates.state(&z);
    Ok(CriticalPoint {
        relative_target_distance: relative_target_distance(controller, &point),
        value: second.value,
        gradient_norm: stable_norm(second.gradient.as_slice()),
        point,
        eigenvalues,
        eigenvectors,
        length: coordinates.length,
        iterations,
        converged,
    })
}

/// `|θ|` below which a critical point is reported in its start's turn: `2²²`, where an ulp of
/// θ is `9.3·10⁻¹⁰`.
const TURNED_BACK_MAX: f64 = 4_194_304.0;

/// `θ + turns·2π` for a whole number of `turns`, with 2π as `TAU` and its tail: each product is
/// exact inside its fused multiply-add, so the result is within about an ulp.
fn turned(theta: f64, turns: f64) -> f64 {
    const TAU_TAIL: f64 = 2.449_293_598_294_706_4e-16; // 2π − TAU
    turns.mul_add(TAU_TAIL, turns.mul_add(TAU, theta))
}

/// How many ulp of a coordinate a converged Newton step may still move it: below that, rounding
/// in `∇L` (of the size of `∇²L` times an ulp of `z`) decides the step, not the distance left.
const STEP_ULPS: f64 = 4.0;

/// The scales against which [`refine`] measures a Newton step at `ζ`.
#[derive(Clone, Copy, Debug)]
struct Scale {
    /// `δ`, the distance to the nearest barrier ([`barrier_distance`]).
    barrier: f64,
    /// `min(max(1, ‖r/ℓ‖∞), δ)`. θ is an angle and `L` is 2π-periodic in it, so its scale is 1
    /// whatever its value: `θ + 2πk` is the same state.
    size: f64,
}

impl Scale {
    fn at(controller: &DynController, coordinates: Coordinates, zeta: &[f64]) -> Self {
        let barrier = barrier_distance(controller, coordinates, zeta);
        let extent = zeta[1..].iter().fold(1.0_f64, |m, r| m.max(r.abs()));
        Scale {
            barrier,
            size: extent.min(barrier),
        }
    }

    /// Whether the full Newton `step` from `z` ends the iteration: each coordinate's step is at
    /// most `tolerance · size`, or within the coordinate's resolution ([`resolution`]), the
    /// finest step it can take (one ulp of θ is 9·10⁻¹³ at θ = 2π·1000, already above
    /// `10⁻¹²·δ` beside an obstacle). The second holds only while the step is within the
    /// quadratic model ([`Scale::within_model`]).
    fn step_is_converged(&self, z: &[f64], step: &DVector<f64>, tolerance: f64) -> bool {
        let within_model = self.within_model(step, tolerance);
        z.iter().zip(step.iter()).all(|(&z, d)| {
            d.abs() <= tolerance * self.size || (within_model && d.abs() <= resolution(z))
        })
    }

    /// Whether a state from which no damped step decreases `‖∇L‖` has converged: its full step
    /// has ([`Scale::step_is_converged`]), or `‖∇L‖` is at its rounding floor. That floor is
    /// `gradient · ‖∇²L‖max · size` from the arithmetic, plus `‖ |∇²L| u ‖₂` with `u_j` the
    /// resolution of `z_j`: moving the coordinates by their resolution changes `∇L` that much,
    /// so no representable state has a smaller gradient (at θ = 2π·10⁴ its ulp alone leaves
    /// `|∇L|` about 10⁻⁹). The resolution term counts only within the quadratic model.
    fn stalled_is_converged(
        &self,
        z: &[f64],
        step: &DVector<f64>,
        second: &DynSecondOrder,
        tolerances: &Tolerances,
    ) -> bool {
        if self.step_is_converged(z, step, tolerances.step) {
            return true;
        }
        let arithmetic = tolerances.gradient * second.hessian.abs().max() * self.size;
        let representation = if self.within_model(step, tolerances.step) {
            let u = DVector::from_iterator(z.len(), z.iter().map(|&z| resolution(z)));
            stable_norm((second.hessian.abs() * u).as_slice())
        } else {
            0.0
        };
        stable_norm(second.gradient.as_slice()) <= arithmetic + representation
    }

    /// Whether `step` is at most `√tolerance · δ`: Newton's error after it, about `‖step‖²/δ`
    /// (the derivatives of `L` grow like powers of `1/δ` towards a barrier), is then within
    /// `tolerance · δ`, the bound of a converged step. A state a few ulp from a barrier, where
    /// `δ` is itself a few ulp, fails it: there a step of one ulp is not a converged one.
    fn within_model(&self, step: &DVector<f64>, tolerance: f64) -> bool {
        step.amax() <= tolerance.sqrt() * self.barrier
    }
}

/// [`STEP_ULPS`] ulp of the coordinate `z`.
fn resolution(z: f64) -> f64 {
    STEP_ULPS * (z.abs().next_up() - z.abs())
}

/// How far `ζ` lies from the nearest barrier, in the ∞-norm of `ζ` and to first order: each
/// link's `S_k/ℓ` and `Q_k/ℓ`, and each obstacle's `W_i / (|∂W_i/∂θ| + n·ℓ·|∂W_i/∂R|)`. `L` has
/// its poles on the barriers, so Newton's quadratic model holds only for steps small against this
/// distance; a step of a few ulp beside a barrier (there the gradient is huge and the Hessian
/// huger) is not a converged one.
fn barrier_distance(controller: &DynController, coordinates: Coordinates, zeta: &[f64]) -> f64 {
    let (model, length) = (controller.model(), coordinates.length);
    let z = coordinates.state(zeta);
    let (theta, r) = (z[0], &z[1..]);
    let links = r.iter().zip(model.links).map(|(&r, link)| {
        let (retraction, extension) = lbcs_model::link_slack(r, link.r_max);
        retraction.min(extension) / length
    });
    let (base, prismatic) = (Dual64::from(model.globals.base), lbcs_model::sum(r));
    let clearance = |theta: Dual64, prismatic: Dual64, obstacle: &Obstacle<f64>| {
        let pose = Pose::new(theta, base, &[prismatic]);
        lbcs_model::obstacle_clearance(&pose, &obstacle.map(Dual64::from), model.coverage)
    };
    let obstacles = model.obstacles.iter().map(|obstacle| {
        let by_theta = clearance(Dual64::new(theta, 1.0), prismatic.into(), obstacle);
        let by_prismatic = clearance(theta.into(), Dual64::new(prismatic, 1.0), obstacle);
        let rate = by_theta.eps.abs() + r.len() as f64 * length * by_prismatic.eps.abs();
        by_theta.re / rate
    });
    links.chain(obstacles).fold(f64::INFINITY, f64::min)
}

/// `|end effector − target centre| / ρ` at `z`.
fn relative_target_distance(controller: &DynController, z: &[f64]) -> f64 {
    let globals = controller.model().globals;
    let pose = Pose::new(z[0], globals.base, &z[1..]);
    let (x, y) = pose.end_effector();
    (x - globals.a).hypot(y - globals.b) / pose.reach()
}

/// The kind of the critical point (see [`Class`] and the tolerances in the module
/// documentation). A saddle is a saddle even when some other eigenvalue is also near zero.
///
/// ```
/// use lbcs::analysis::{classify, refine, Class, Tolerances};
/// use lbcs::{builtin, DynController};
///
/// let controller = DynController::new(&builtin("paper-rp3").unwrap())?;
/// let few = Tolerances { max_iterations: 1, ..Tolerances::default() };
/// let point = refine(&controller, &[0.0, 0.7, 0.6, 0.5], &few)?;
/// assert_eq!(classify(&point, &few), Class::NotCritical);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn classify(point: &CriticalPoint, tolerances: &Tolerances) -> Class {
    if point.relative_target_distance <= tolerances.target {
        return Class::Target;
    }
    if !point.converged {
        return Class::NotCritical;
    }
    let zero = tolerances.eigenvalue * point.eigenvalues.amax();
    let unstable_directions = point.eigenvalues.iter().filter(|l| **l < -zero).count();
    if unstable_directions > 0 {
        Class::Saddle {
            unstable_directions,
        }
    } else if point.eigenvalues.iter().all(|l| *l > zero) {
        Class::LocalMinimum
    } else {
        Class::Degenerate
    }
}

/// Why [`linear_rates`] has no rates for its `hessian` argument.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RatesError {
    /// The matrix is not `(n + 1) × (n + 1)` for the controller's `n` links.
    #[error(
        "hessian: {rows}×{cols}, but the state (θ, r_1, …, r_n) of the arm's {links} links needs {}×{}",
        links + 1,
        links + 1
    )]
    Shape {
        /// Rows of the matrix given.
        rows: usize,
        /// Columns of the matrix given.
        cols: usize,
        /// Links of the controller's arm.
        links: usize,
    },
    /// An entry is NaN or infinite: the eigenvalues would be meaningless.
    #[error("hessian[({row}, {col})] = {value} is not finite")]
    NotFinite {
        /// Its row, from 0.
        row: usize,
        /// Its column, from 0.
        col: usize,
        /// The entry.
        value: f64,
    },
    /// The matrix is finite, but scaled by the gains, `K^½ ∇²L K^½` overflows f64.
    #[error("hessian: K^½·hessian·K^½ overflows f64 (the entries or the gains are too large)")]
    Overflow,
}

/// The rates of the closed loop linearised at a critical point, `ż = −K ∇²L (z − z*)` with
/// `K = diag(μ, φ_1, …, φ_n)`: the eigenvalues of `K·∇²L`, ascending. They are real, those of
/// the symmetric `K^½ ∇²L K^½`, and all positive exactly when the Hessian is positive definite.
/// The Hessian is taken as symmetric (its lower triangle is read). A matrix of the wrong size or
/// with a NaN or infinite entry is an error ([`RatesError`]), not a panic or NaN rates.
///
/// ```
/// use lbcs::analysis::{linear_rates, RatesError};
/// use lbcs::{builtin, DynController};
/// use nalgebra::DMatrix;
///
/// let controller = DynController::new(&builtin("paper-rp3").unwrap())?;
/// let hessian = controller.hessian(0.0, &[0.7, 0.6, 0.5])?.hessian;
/// let rates = linear_rates(&controller, &hessian)?;
/// assert_eq!(rates.len(), 4);
/// assert!(rates.as_slice().windows(2).all(|w| w[0] <= w[1])); // ascending
/// let error = linear_rates(&controller, &DMatrix::identity(3, 3)).unwrap_err();
/// assert_eq!(error, RatesError::Shape { rows: 3, cols: 3, links: 3 });
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn linear_rates(
    controller: &DynController,
    hessian: &DMatrix<f64>,
) -> Result<DVector<f64>, RatesError> {
    check_hessian(controller, hessian)?;
    let gains: Vec<f64> = std::iter::once(controller.mu())
        .chain(controller.phi().iter().copied())
        .map(f64::sqrt)
        .collect();
    let root = DMatrix::from_diagonal(&DVector::from_vec(gains));
    let scaled = &root * hessian * &root;
    if scaled.iter().any(|x| !x.is_finite()) {
        return Err(RatesError::Overflow);
    }
    Ok(sorted_eigen(scaled).0)
}

/// `hessian` is `(n + 1) × (n + 1)` for the controller's arm and finite.
fn check_hessian(controller: &DynController, hessian: &DMatrix<f64>) -> Result<(), RatesError> {
    let (rows, cols) = hessian.shape();
    let links = controller.links();
    if rows != links + 1 || cols != links + 1 {
        return Err(RatesError::Shape { rows, cols, links });
    }
    // Column-major order: the first non-finite entry by column, then row.
    match hessian.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(RatesError::NotFinite {
            row: index % rows,
            col: index / rows,
            value: hessian[index],
        }),
        None => Ok(()),
    }
}

/// The verdict on a state along a closed-loop trajectory (see [`verdict`]).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Verdict {
    /// The critical point that Newton finds from the state.
    pub critical: CriticalPoint,
    /// Its kind.
    pub class: Class,
    /// The eigenvalues of `K·∇²L` at the critical point, ascending ([`linear_rates`]).
    pub rates: DVector<f64>,
    /// Whether the state passes [`verdict`]'s test for the basin of a verified local minimum.
    /// The test is local evidence, not a proof: a start that passes may still flow to another
    /// critical point, and one that fails may flow to this one (only a run from it shows where
    /// the flow goes). Near a stall the evidence is strong, and the simulation's verification of
    /// a minimum asks for it at two checkpoints in a row.
    pub passes_basin_test: bool,
    /// For a local minimum, `1/(smallest rate)`: the time constant of the final approach. None
    /// where the smallest rate is not resolved beside the largest (within the eigen-decomposition's
    /// rounding of zero), as its sign is then noise.
    pub time_constant: Option<f64>,
}

/// The absolute accuracy of a symmetric eigen-decomposition's eigenvalues, `(n + 1)·ε·max|λ|`
/// for `n + 1` of them: an eigenvalue smaller than this is not resolved beside the largest, and
/// its sign is noise.
///
/// ```
/// // Beside 1e14, a rate of 1e-3 is noise: the bound is 3·ε·1e14 ≈ 0.067; a rate of 2 is not.
/// let bound = lbcs::analysis::eigenvalue_resolution(&[1e-3, 2.0, 1e14]);
/// assert!(1e-3 < bound && bound < 2.0);
/// ```
pub fn eigenvalue_resolution(values: &[f64]) -> f64 {
    let largest = values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    values.len() as f64 * f64::EPSILON * largest
}

/// Refines and classifies from `state`, and tests whether the state looks to be in the basin of
/// a verified local minimum: Newton converges from the state to a [`Class::LocalMinimum`], the
/// linearised flow contracts there (every eigenvalue of `K·∇²L` positive), and the Hessian at the
/// state itself is positive definite, as it is in the convex neighbourhood of the minimum rather
/// than merely passing near it. A saddle never passes: the flow leaves it. Far from the
/// minimum the test proves nothing ([`Verdict::passes_basin_test`]).
///
/// Errors only when `state` is outside the domain (or has the wrong length), or when the Hessian
/// at the critical point overflows f64 once scaled by the gains ([`DomainError::NotFinite`]); the
/// module documentation has an example.
pub fn verdict(
    controller: &DynController,
    state: &[f64],
    tolerances: &Tolerances,
) -> Result<Verdict, AnalysisError> {
    let critical = refine(controller, state, tolerances)?;
    let class = classify(&critical, tolerances);
    let at_minimum = evaluate(controller, &critical.point)?;
    // The controller's Hessian has the state's size, so the only failure left is an overflow.
    let rates =
        linear_rates(controller, &at_minimum.hessian).map_err(|_| DomainError::HessianNotFinite)?;
    // Rates ascending: the flow contracts when the slowest is positive beyond the rounding of
    // the eigen-decomposition (`(n + 1)·ε·max|rate|`, its absolute accuracy: below it the sign
    // is noise), and not so slow that its time constant overflows (gains of 2e-308 give a rate
    // of 1e-310, which no run can see).
    let slowest = rates[0];
    let contracts =
        slowest > eigenvalue_resolution(rates.as_slice()) && (1.0 / slowest).is_finite();
    let coordinates = Coordinates::of(controller);
    let here = coordinates.scaled(evaluate(controller, state)?)?;
    let (local, _) = sorted_eigen(here.hessian);
    let zero = tolerances.eigenvalue * local.amax();
    let convex_here = local.iter().all(|l| *l > zero);
    let passes_basin_test = class == Class::LocalMinimum && contracts && convex_here;
    let time_constant = (class == Class::LocalMinimum && contracts).then(|| 1.0 / slowest);
    Ok(Verdict {
        critical,
        class,
        rates,
        passes_basin_test,
        time_constant,
    })
}
