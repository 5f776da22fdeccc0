//! The controllers `ω = −μ ∂L/∂θ`, `v_k = −φ_k ∂L/∂r_k`, on the generated kernels.
//!
//! [`Controller<N>`] fixes `n` at compile time, for real-time loops: it returns its output by value,
//! never allocates and dispatches statically to the kernel for `N`. [`DynController`] takes `n`
//! from a scenario file and writes into a [`DynControl`] that the caller allocates once. Both run
//! the same code on the same kernels, so they give the same numbers bit for bit.

use crate::kernels::{self, obstacle_sum, obstacle_value_sum};
use crate::model::Scalar;
use crate::reference::check_links;
use crate::{Coverage, DomainError, Globals, Link, Obstacle, Pose, Scenario, ScenarioError};

/// The parameters of `L`, borrowed: what every evaluation of the model needs besides the state.
#[derive(Clone, Copy, Debug)]
pub struct Model<'a> {
    /// Per-link limits and barrier gains.
    pub links: &'a [Link<f64>],
    /// Base link, `α` and the target centre.
    pub globals: &'a Globals<f64>,
    /// The obstacles.
    pub obstacles: &'a [Obstacle<f64>],
    /// Which part of the arm the obstacle terms protect.
    pub coverage: Coverage,
}

/// The scalar outputs of one controller evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlScalars {
    /// `L`.
    pub value: f64,
    /// `∂L/∂θ`.
    pub d_theta: f64,
    /// `ω = −μ ∂L/∂θ`.
    pub omega: f64,
    /// `L̇ = −(μ (∂L/∂θ)² + Σ φ_k (∂L/∂r_k)²)`, the rate of `L` along the closed loop.
    pub l_dot: f64,
}

/// One controller evaluation for an arm of `N` links.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Control<const N: usize> {
    /// `L`, `∂L/∂θ`, `ω` and `L̇`.
    pub scalars: ControlScalars,
    /// `∂L/∂r_k`.
    pub d_r: [f64; N],
    /// `v_k = −φ_k ∂L/∂r_k`.
    pub v: [f64; N],
}

/// `L` and its gradient, writing `∂L/∂r_k` into `d_r`: the generated kernel for `n = r.len()`,
/// or the generated kernels for any `n` above `N_MAX`.
///
/// The outputs may overflow a hair's breadth from a barrier; [`control_law`] checks them.
#[inline(always)]
fn value_gradient(
    model: &Model<'_>,
    theta: f64,
    r: &[f64],
    d_r: &mut [f64],
) -> Result<(f64, f64), DomainError> {
    check_links(theta, r, model.links)?;
    let obstacles = |pose: &Pose<f64>| obstacle_sum(pose, model.obstacles, model.coverage);
    let (links, globals) = (model.links, model.globals);
    match kernels::dispatch_value_gradient(theta, r, links, globals, obstacles, d_r) {
        Some(result) => result,
        None => kernels::value_gradient_any_n(theta, r, links, globals, obstacles, d_r),
    }
}

/// `L` alone: the generated value kernel, or the kernels for any `n` above `N_MAX`.
#[inline(always)]
fn value_only(model: &Model<'_>, theta: f64, r: &[f64]) -> Result<f64, DomainError> {
    check_links(theta, r, model.links)?;
    let obstacles = |pose: &Pose<f64>| obstacle_value_sum(pose, model.obstacles, model.coverage);
    let (links, globals) = (model.links, model.globals);
    let value = match kernels::dispatch_value(theta, r, links, globals, obstacles) {
        Some(result) => result?,
        None => kernels::value_any_n(theta, r, links, globals, obstacles)?,
    };
    if value.is_finite() {
        Ok(value)
    } else {
        Err(DomainError::NotFinite)
    }
}

/// The control law on a gradient: writes `v_k = −φ_k g_k` and returns `(ω, μ f² + Σ φ_k g_k²)`,
/// the second being `−L̇`. Generic so that one state (`f64`) and a batch's lanes run the same
/// operations in the same order.
#[inline(always)]
pub(crate) fn velocities<S: Scalar>(
    mu: f64,
    phi: &[f64],
    d_theta: S,
    d_r: &[S],
    v: &mut [S],
) -> (S, S) {
    let mu = S::constant(mu);
    let mut rate = mu * d_theta * d_theta;
    for ((v, &phi), &g) in v.iter_mut().zip(phi).zip(d_r) {
        let phi = S::constant(phi);
        *v = -phi * g;
        rate = rate + phi * g * g;
    }
    (-mu * d_theta, rate)
}

/// Applies the control law to `L` and its gradient: writes `v_k = −φ_k g_k` and returns the
/// scalars, or [`DomainError::NotFinite`] if any output overflowed.
#[inline(always)]
fn control_law(
    mu: f64,
    phi: &[f64],
    (value, d_theta): (f64, f64),
    d_r: &[f64],
    v: &mut [f64],
) -> Result<ControlScalars, DomainError> {
    let (omega, rate) = velocities(mu, phi, d_theta, d_r, v);
    // One test for NaN and ±∞ in every output: with μ, φ_k > 0 and L ≥ 0, any of them makes
    // `L − L̇ = L + μ f² + Σ φ_k g_k²` non-finite.
    if (value + rate).is_finite() {
        Ok(ControlScalars {
            value,
            d_theta,
            omega,
            l_dot: -rate,
        })
    } else {
        Err(DomainError::NotFinite)
    }
}

/// The parameters of a controller, stored once: the same fields for fixed and runtime `n`.
#[derive(Clone, Debug, PartialEq)]
struct Parameters<Links, Phi> {
    links: Links,
    phi: Phi,
    mu: f64,
    globals: Globals<f64>,
    obstacles: Vec<Obstacle<f64>>,
    coverage: Coverage,
}

impl<Links: AsRef<[Link<f64>]>, Phi> Parameters<Links, Phi> {
    fn model(&self) -> Model<'_> {
        Model {
            links: self.links.as_ref(),
            globals: &self.globals,
            obstacles: &self.obstacles,
            coverage: self.coverage,
        }
    }
}

/// Checks every number of the model and the gains (the one validator, with the file's field paths).
fn check_model(model: &Model<'_>, mu: f64, phi: &[f64]) -> Result<(), ScenarioError> {
    let mut errors = Vec::new();
    crate::validation::model_errors(model, mu, phi, &mut errors);
    errors.into_iter().next().map_or(Ok(()), Err)
}

/// Parameters with `n` known at run time.
type DynParameters = Parameters<Vec<Link<f64>>, Vec<f64>>;

/// Validates the whole scenario and splits it into the kernels' parameter layout.
fn parameters(scenario: &Scenario) -> Result<DynParameters, ScenarioError> {
    scenario.validate()?;
    Ok(scenario.controller()?.parameters)
}

/// The controller for an arm of `N` links, fixed at compile time.
///
/// ```
/// use lbcs::{builtin, Controller};
///
/// let scenario = builtin("paper-rp3").unwrap();
/// let controller = Controller::<3>::new(&scenario)?;
/// let control = controller.control(0.0, &[0.7, 0.6, 0.5])?;
/// assert!(control.scalars.l_dot < 0.0); // L decreases along the closed loop
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Controller<const N: usize> {
    parameters: Parameters<[Link<f64>; N], [f64; N]>,
}

impl<const N: usize> Controller<N> {
    /// Validates the scenario and builds its controller; the scenario must have `N` links.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        Self::from_dyn(parameters(scenario)?)
    }

    /// A controller for the model's parameters and the gains `μ`, `φ_k`, without the checks that
    /// need a whole scenario (reachability, the start pose). Every number is still checked, and
    /// the model must have `N` links.
    pub fn from_model(model: &Model<'_>, mu: f64, phi: &[f64]) -> Result<Self, ScenarioError> {
        Self::from_dyn(DynController::from_model(model, mu, phi)?.parameters)
    }

    /// Moves checked runtime-`n` parameters into fixed-size arrays.
    fn from_dyn(p: DynParameters) -> Result<Self, ScenarioError> {
        let wrong = || ScenarioError::WrongLinkCount {
            got: p.links.len(),
            expected: N,
        };
        Ok(Controller {
            parameters: Parameters {
                links: p.links.as_slice().try_into().map_err(|_| wrong())?,
                phi: p.phi.as_slice().try_into().map_err(|_| wrong())?,
                mu: p.mu,
                globals: p.globals,
                obstacles: p.obstacles,
                coverage: p.coverage,
            },
        })
    }

    /// The parameters of `L`.
    pub fn model(&self) -> Model<'_> {
        self.parameters.model()
    }

    /// `μ`.
    pub fn mu(&self) -> f64 {
        self.parameters.mu
    }

    /// `φ_k`.
    pub fn phi(&self) -> &[f64; N] {
        &self.parameters.phi
    }

    /// `L`, its gradient, the velocities `ω, v_k` and `L̇` at the state `(θ, r)`, or the barrier
    /// that the state crosses. Does not allocate.
    #[inline]
    pub fn control(&self, theta: f64, r: &[f64; N]) -> Result<Control<N>, DomainError> {
        let p = &self.parameters;
        let mut d_r = [0.0; N];
        let gradient = value_gradient(&p.model(), theta, r, &mut d_r)?;
        let mut v = [0.0; N];
        let scalars = control_law(p.mu, &p.phi, gradient, &d_r, &mut v)?;
        Ok(Control { scalars, d_r, v })
    }

    /// `L` alone at `(θ, r)`, from the generated value kernel.
    #[inline]
    pub fn value(&self, theta: f64, r: &[f64; N]) -> Result<f64, DomainError> {
        value_only(&self.model(), theta, r)
    }
}

/// One controller evaluation for an arm whose `n` is known at run time. Allocate it once with
/// [`DynController::output`] and reuse it.
#[derive(Clone, Debug, PartialEq)]
pub struct DynControl {
    /// `L`, `∂L/∂θ`, `ω` and `L̇`.
    pub scalars: ControlScalars,
    /// `∂L/∂r_k`.
    pub d_r: Vec<f64>,
    /// `v_k = −φ_k ∂L/∂r_k`.
    pub v: Vec<f64>,
}

/// The controller for an arm whose number of links is known at run time (a scenario file).
///
/// ```
/// use lbcs::{builtin, Controller, DynController};
///
/// let scenario = builtin("paper-rp3").unwrap();
/// let controller = DynController::new(&scenario)?;
/// let mut out = controller.output(); // allocated once
/// controller.control_into(0.0, &[0.7, 0.6, 0.5], &mut out)?; // then no allocation per call
/// assert_eq!(out.v.len(), 3);
/// // The same numbers as the compile-time controller, bit for bit.
/// let fixed = Controller::<3>::new(&scenario)?.control(0.0, &[0.7, 0.6, 0.5])?;
/// assert_eq!(out.scalars, fixed.scalars);
/// assert_eq!(out.v, fixed.v);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct DynController {
    parameters: DynParameters,
}

impl DynController {
    /// Validates the scenario and builds its controller.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        Ok(DynController {
            parameters: parameters(scenario)?,
        })
    }

    /// A controller for the model's parameters and the gains `μ`, `φ_k`, without the checks that
    /// need a whole scenario (reachability, the start pose). Every number is still checked.
    pub fn from_model(model: &Model<'_>, mu: f64, phi: &[f64]) -> Result<Self, ScenarioError> {
        check_model(model, mu, phi)?;
        let links = model.links.to_vec();
        Ok(DynController {
            parameters: Parameters {
                links,
                phi: phi.to_vec(),
                mu,
                globals: *model.globals,
                obstacles: model.obstacles.to_vec(),
                coverage: model.coverage,
            },
        })
    }

    /// The number of prismatic links, `n`.
    pub fn links(&self) -> usize {
        self.parameters.links.len()
    }

    /// The parameters of `L`.
    pub fn model(&self) -> Model<'_> {
        self.parameters.model()
    }

    /// `μ`.
    pub fn mu(&self) -> f64 {
        self.parameters.mu
    }

    /// `φ_k`.
    pub fn phi(&self) -> &[f64] {
        &self.parameters.phi
    }

    /// A reusable output buffer for [`control_into`](Self::control_into).
    pub fn output(&self) -> DynControl {
        let n = self.links();
        DynControl {
            scalars: ControlScalars::default(),
            d_r: vec![0.0; n],
            v: vec![0.0; n],
        }
    }

    /// Evaluates the controller at `(θ, r)` into `out`, or returns the barrier that the state
    /// crosses. Does not allocate.
    #[inline]
    pub fn control_into(
        &self,
        theta: f64,
        r: &[f64],
        out: &mut DynControl,
    ) -> Result<(), DomainError> {
        let n = self.links();
        if r.len() != n || out.d_r.len() != n || out.v.len() != n {
            return Err(DomainError::LinkCount {
                got: r.len(),
                expected: n,
            });
        }
        let p = &self.parameters;
        let gradient = value_gradient(&p.model(), theta, r, &mut out.d_r)?;
        out.scalars = control_law(p.mu, &p.phi, gradient, &out.d_r, &mut out.v)?;
        Ok(())
    }

    /// Evaluates the controller at `(θ, r)` into a new output (allocates; see
    /// [`control_into`](Self::control_into)).
    pub fn control(&self, theta: f64, r: &[f64]) -> Result<DynControl, DomainError> {
        let mut out = self.output();
        self.control_into(theta, r, &mut out)?;
        Ok(out)
    }

    /// `L` alone at `(θ, r)`.
    #[inline]
    pub fn value(&self, theta: f64, r: &[f64]) -> Result<f64, DomainError> {
        if r.len() != self.links() {
            return Err(DomainError::LinkCount {
                got: r.len(),
                expected: self.links(),
            });
        }
        value_only(&self.model(), theta, r)
    }
}
