//! The controllers `ω = −μ ∂L/∂θ`, `v_k = −φ_k ∂L/∂r_k`, on the generated kernels.
//!
//! [`Controller<N>`] fixes `n` at compile time, for real-time loops: it returns its output by value,
//! never allocates and dispatches statically to the kernel for `N`. [`DynController`] takes `n`
//! from a scenario file and writes into a [`DynControl`] that the caller allocates once; up to
//! `N_MAX` links it runs the `Controller<N>` for its `n`, chosen once when it is built
//! ([`kernels::with_links`]). Both run the same code on the same kernels, so they give the same
//! numbers bit for bit.

#[cfg(feature = "std")]
use crate::ScenarioError;
use crate::domain::{Model, check_links, check_links_on, r_max_of};
use crate::isa::{Detected, Isa, Target, Work};
use crate::kernels::{self, obstacle_sum, obstacle_value_sum};
use crate::parameters::{self, DefaultObstacles, ObstacleStorage, ParameterError, Precision};
use crate::{Coverage, DomainError, Globals, Link, Obstacle, Pose};
use lbcs_model::Scalar;
#[cfg(feature = "std")]
use std::sync::Arc;

/// The scalar outputs of one controller evaluation, in the controller's precision `S`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlScalars<S = f64> {
    /// `L`.
    pub value: S,
    /// `∂L/∂θ`.
    pub d_theta: S,
    /// `ω = −μ ∂L/∂θ`.
    pub omega: S,
    /// `L̇ = −(μ (∂L/∂θ)² + Σ φ_k (∂L/∂r_k)²)`, the rate of `L` along the closed loop.
    pub l_dot: S,
}

/// One controller evaluation for an arm of `N` links, in the controller's precision `S`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Control<const N: usize, S = f64> {
    /// `L`, `∂L/∂θ`, `ω` and `L̇`.
    pub scalars: ControlScalars<S>,
    /// `∂L/∂r_k`.
    pub d_r: [S; N],
    /// `v_k = −φ_k ∂L/∂r_k`.
    pub v: [S; N],
}

/// `L` and its gradient, writing `∂L/∂r_k` into `d_r`, after the link checks: the generated
/// kernel for `n = r.len()`, or the generated kernels for any `n` above `N_MAX` (a loop over the
/// links around one pose kernel; O(n + q), no allocation).
///
/// `links` is where the kernel reads the links' parameters: `model.links`, or the same numbers by
/// column in a wide instance (`LinkColumns`); the kernel reads them where it uses them, after the
/// obstacle sum. The link checks read the `r_k,max` from `r_max` (see
/// [`CHECKS_ON_KERNEL_COLUMN`]), and their out-of-line diagnosis reads `model.links`.
///
/// The outputs may overflow a hair's breadth from a barrier; [`control_law`] checks them.
/// (`T` only keeps each instruction set's instance apart, closures included: [`crate::isa`].)
#[inline(always)]
fn value_gradient<S: Precision, T: Target>(
    _: T,
    model: &Model<'_, S>,
    links: impl kernels::LinkSlice<S>,
    r_max: impl IntoIterator<Item = S>,
    theta: S,
    r: &[S],
    d_r: &mut [S],
) -> Result<(S, S), DomainError> {
    check_links_on(theta, r, r_max, model.links)?;
    let (globals, obstacles) = (model.globals, obstacle_input(model));
    match kernels::dispatch_value_gradient_from(theta, r, links, globals, obstacles, d_r) {
        Some(result) => result,
        None => value_gradient_any_n(model, theta, r, d_r),
    }
}

/// [`value_gradient`]'s kernels for any `n`, without the link checks.
#[inline(always)]
fn value_gradient_any_n<S: Precision>(
    model: &Model<'_, S>,
    theta: S,
    r: &[S],
    d_r: &mut [S],
) -> Result<(S, S), DomainError> {
    let obstacles = obstacle_input(model);
    kernels::value_gradient_any_n(theta, r, model.links, model.globals, obstacles, d_r)
}

/// The kernels' `obstacles` input: `Σ β_i/W_i` at the pose, as a closure that is always inlined.
///
/// It consumes a token, so it is `FnOnce` only and the kernel's call reaches its body directly:
/// an `Fn` closure is called through the `FnOnce` shim, which LLVM inlines by cost alone (the
/// obstacle loop of both coverage modes is near its threshold), and with `-C target-cpu=native`
/// it stayed a call, with `vzeroupper` and the kernel's live values spilled around it.
#[inline(always)]
fn obstacle_input<'a, S: Precision>(
    model: &'a Model<'_, S>,
) -> impl FnOnce(&Pose<S>) -> Result<kernels::ObstacleSum<S>, DomainError> + 'a {
    struct Token;
    let token = Token;
    #[inline(always)]
    move |pose: &Pose<S>| {
        let Token = token;
        obstacle_sum(pose, model.obstacles, model.coverage)
    }
}

/// `L` alone: the generated value kernel, or the kernels for any `n` above `N_MAX`.
#[inline(always)]
fn value_only<S: Precision>(model: &Model<'_, S>, theta: S, r: &[S]) -> Result<S, DomainError> {
    check_links(theta, r, model.links)?;
    let obstacles = |pose: &Pose<S>| obstacle_value_sum(pose, model.obstacles, model.coverage);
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
/// the second being `−L̇`, with the gains lifted into `S` by `lift`. Generic so that one state
/// (`f64`, `f32`) and a batch's lanes run the same operations in the same order.
///
/// From [`PARTIAL_SUMS_FROM`] links on, the terms go into [`PARTIAL_SUMS`] sums side by side,
/// link `k` into sum `k mod 4` (`μ f²` into the first): one running sum was a chain of `n`
/// additions after the last partial, at the end of every evaluation. The other sums start at
/// `−0`, which the first addition drops (and with fewer links, so does their total).
#[inline(always)]
pub(crate) fn velocities<G: Copy, S: Scalar>(
    mu: G,
    phi: &[G],
    lift: impl Fn(G) -> S,
    d_theta: S,
    d_r: &[S],
    v: &mut [S],
) -> (S, S) {
    let mu = lift(mu);
    // Link `k`'s sum is `k & spread`: a mask, as a modulo by a run-time count is a division.
    let spread = if d_r.len() >= PARTIAL_SUMS_FROM {
        PARTIAL_SUMS - 1
    } else {
        0
    };
    let mut partial = [-S::constant(0.0); PARTIAL_SUMS];
    partial[0] = mu * d_theta * d_theta;
    for (k, ((v, &phi), &g)) in v.iter_mut().zip(phi).zip(d_r).enumerate() {
        let phi_g = lift(phi) * g;
        *v = -phi_g;
        let sum = &mut partial[(k & spread) % PARTIAL_SUMS];
        *sum = *sum + phi_g * g;
    }
    let [a, b, c, d] = partial;
    (-mu * d_theta, (a + b) + (c + d))
}

/// The sums side by side in [`velocities`].
const PARTIAL_SUMS: usize = 4;

/// The fewest links for which [`velocities`] sums side by side. (Measured side by side, against
/// one running sum: n = 16 `control`/SymPy-C 0.56 → 0.50, batch 0.45 → 0.43; n = 4 batch
/// 0.36 → 0.40.)
const PARTIAL_SUMS_FROM: usize = 8;

/// Applies the control law to `L` and its gradient: writes `v_k = −φ_k g_k` and returns the
/// scalars, or [`DomainError::NotFinite`] if any output overflowed.
#[inline(always)]
fn control_law<S: Precision>(
    mu: S,
    phi: &[S],
    (value, d_theta): (S, S),
    d_r: &[S],
    v: &mut [S],
) -> Result<ControlScalars<S>, DomainError> {
    let (omega, rate) = velocities(mu, phi, |gain| gain, d_theta, d_r, v);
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

/// The links' parameters by column, each field contiguous. An instance with vectors of 256 bits
/// or more ([`Target::WIDE_VECTORS`]) hands the kernel its links from them, so that the loads of
/// one field over the links are consecutive: from the links themselves (a field every three
/// words) LLVM's SLP vectoriser gathered them with permutes and spilled the result. Measured side
/// by side (`control`/SymPy-C, AVX2 instance): 16:1 1.05 → 0.72, 16:4 0.89 → 0.73, 4:1
/// 1.03 → 0.94, 3:1 1.01 → 0.96, 8:1 0.88 → 0.85 (6:2 0.92 → 0.96); with AVX-512 enabled at
/// compile time, a single 512-bit permute per state had slowed the whole evaluation by up to 1.5×.
///
/// The kernel reads the columns in place ([`ColumnLinks`]). A copy of them into an array of
/// links, made before the kernel, was held across the obstacle sum, so written to the stack and
/// read back: at n = 16, 12 stores and 12 loads of 256 bits per state. Without it, side by side
/// on a Zen 1 EPYC (functions aligned, two runs): `control` 8:1 0.71 → 0.65, 8:4 0.61 → 0.57,
/// 16:1 0.62 → 0.55, 16:4 0.55 → 0.50, 6:x −0.02, 3:x −0.01, 4:1 +0.03.
#[derive(Clone, Debug, PartialEq)]
struct LinkColumns<const N: usize, S> {
    r_max: [S; N],
    gamma: [S; N],
    upsilon: [S; N],
    /// `r_max` again, for the link checks outside [`CHECKS_ON_KERNEL_COLUMN`] and a batch's:
    /// read from a copy, a check's `Q_k·S_k` is its own, neither held for the kernel nor gathered
    /// from the links.
    r_max_for_checks: [S; N],
}

impl<const N: usize, S: Copy> LinkColumns<N, S> {
    fn new(links: &[Link<S>; N]) -> Self {
        LinkColumns {
            r_max: links.map(|link| link.r_max),
            gamma: links.map(|link| link.gamma),
            upsilon: links.map(|link| link.upsilon),
            r_max_for_checks: links.map(|link| link.r_max),
        }
    }

    /// The `r_k,max` that the link checks read: the kernel's column within
    /// [`CHECKS_ON_KERNEL_COLUMN`], else its copy.
    #[inline(always)]
    fn r_max_to_check(&self) -> impl Iterator<Item = S> + '_ {
        let column = if CHECKS_ON_KERNEL_COLUMN.contains(&N) {
            &self.r_max
        } else {
            &self.r_max_for_checks
        };
        column.iter().copied()
    }
}

/// The numbers of links for which a wide instance checks the links on the kernel's own `r_k,max`
/// column: LLVM then computes each `Q_k·S_k` once, for the check and for the kernel's reciprocals
/// (as in the baseline instance, where both read the links), and holds it across the obstacle
/// sum. At one link and from 11 on, what it holds spills and costs more than it saves, and the
/// check reads a copy of the column instead ([`LinkColumns::r_max_for_checks`]); from the links
/// themselves (a field every three words) a 256-bit instance would gather the `r_k,max` with
/// permutes. Measured on a Zen 1 EPYC, `control` at q = 1, one binary, interleaved: the copy
/// against the kernel's column n = 2 +6 %, 3 +6 %, 4 +3 %, 6 +8 %, 8 +5 %, 10 +5 %, 11 −6 %,
/// 3:4 +8 %; the copy against the links n = 1 ±0, 12 −12 %, 13 −9 %, 14 −9 %, 16 −12 %,
/// 16:4 −10 %.
const CHECKS_ON_KERNEL_COLUMN: core::ops::RangeInclusive<usize> = 2..=10;

/// The most links for which a build targeting AVX2 and FMA itself (`-C target-cpu=native`) calls
/// [`Controller::control`]'s instance out of line ([`Work::OUT_OF_LINE`]), as the default build
/// calls its AVX2 instance. Inlined into the caller's loop, a small controller was slower; from
/// 11 links on, the call costs more. Measured on a Zen 1 EPYC, `-C target-cpu=native`, `control`
/// at q = 1 out of line against inlined, one binary, interleaved: n = 1 −2 %, 2 −0.4 %,
/// 3 −5 %, 4 −3 %, 6 −5 %, 8 −3 %, 10 −4 %, 11 +6 %, 12 +19 %, 16 +18 %; 1:4 ±0, 3:4 −7 %.
const OUT_OF_LINE_N_MAX: usize = 10;

/// `K` links of a controller's [`LinkColumns`], read where the kernel uses them.
#[derive(Clone, Copy)]
struct ColumnLinks<'a, S, const K: usize> {
    r_max: &'a [S; K],
    gamma: &'a [S; K],
    upsilon: &'a [S; K],
}

impl<S: Copy, const K: usize> kernels::LinkArray<S, K> for ColumnLinks<'_, S, K> {
    #[inline(always)]
    fn links(self) -> [Link<S>; K] {
        core::array::from_fn(|k| Link {
            r_max: self.r_max[k],
            gamma: self.gamma[k],
            upsilon: self.upsilon[k],
        })
    }
}

impl<'a, S: Copy, const N: usize> kernels::LinkSlice<S> for &'a LinkColumns<N, S> {
    type Array<const K: usize> = ColumnLinks<'a, S, K>;
    #[inline(always)]
    fn array<const K: usize>(self) -> Option<ColumnLinks<'a, S, K>> {
        Some(ColumnLinks {
            r_max: self.r_max.as_slice().try_into().ok()?,
            gamma: self.gamma.as_slice().try_into().ok()?,
            upsilon: self.upsilon.as_slice().try_into().ok()?,
        })
    }
}

/// The parameters of a controller, stored once: the same fields for fixed and runtime `n`.
#[derive(Clone, Debug, PartialEq)]
struct Parameters<Links, Phi, S = f64, O = DefaultObstacles<f64>> {
    links: Links,
    phi: Phi,
    mu: S,
    globals: Globals<S>,
    obstacles: O,
    coverage: Coverage,
}

impl<Links: AsRef<[Link<S>]>, Phi, S, O: AsRef<[Obstacle<S>]>> Parameters<Links, Phi, S, O> {
    fn model(&self) -> Model<'_, S> {
        Model {
            links: self.links.as_ref(),
            globals: &self.globals,
            obstacles: self.obstacles.as_ref(),
            coverage: self.coverage,
        }
    }
}

/// Checks every number of the model and the gains (the one validator, with the file's field paths).
#[cfg(feature = "std")]
fn check_model(model: &Model<'_>, mu: f64, phi: &[f64]) -> Result<(), ScenarioError> {
    let mut errors = Vec::new();
    crate::validation::model_errors(model, mu, phi, &mut errors);
    errors.into_iter().next().map_or(Ok(()), Err)
}

/// Parameters with `n` known at run time.
#[cfg(feature = "std")]
type DynParameters = Parameters<Vec<Link<f64>>, Vec<f64>>;

/// The controller for an arm of `N` links, fixed at compile time, computing in `S` (`f64` by
/// default, or `f32`) and keeping its obstacles in `O` (a `Vec` by default with `std`, or an
/// array `[Obstacle<S>; Q]` without a heap; see [`ObstacleStorage`]).
///
/// ```
/// use lbcs::{builtin, Controller};
///
/// let scenario = builtin("paper-rp3").unwrap();
/// let controller = Controller::<3>::new(&scenario)?;
/// let control = controller.control(0.0, &[0.7, 0.6, 0.5])?;
/// assert!(control.scalars.l_dot < 0.0); // L decreases along the closed loop
///
/// // The same controller in single precision, for a microcontroller's f32 unit.
/// let narrow = Controller::<3, f32>::new(&scenario)?;
/// let control32 = narrow.control(0.0, &[0.7, 0.6, 0.5])?;
/// assert!((f64::from(control32.scalars.value) - control.scalars.value).abs() < 1e-5 * control.scalars.value);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// Any `N` works, in either precision and without `std`: above [`N_MAX`](crate::N_MAX) the
/// controller runs the generated kernels for any `n` (one per link, one per pose).
#[derive(Clone, Debug, PartialEq)]
pub struct Controller<const N: usize, S: Precision = f64, O = DefaultObstacles<S>> {
    parameters: Parameters<[Link<S>; N], [S; N], S, O>,
    columns: LinkColumns<N, S>,
    /// The instruction set that `control` and `control_batch` run with.
    isa: Detected,
}

impl<const N: usize, S: Precision, O: ObstacleStorage<S>> Controller<N, S, O> {
    /// A controller for the model's parameters and the gains `μ`, `φ_k`, rounded once to `S`,
    /// without allocating and without `std`. Every number is checked, in f64 and again after
    /// rounding (a gain that overflows or vanishes in `f32` is an error); the model must have
    /// `N` links and `O` must hold its obstacles. (With `std`, [`from_model`](Self::from_model)
    /// does the same with the scenario validator's errors.) No state is checked: where `L`
    /// overflows `S` (in f32, at a distance of about `10^19` from the target), `control` returns
    /// [`DomainError::NotFinite`], so evaluate the start state once before driving the arm.
    ///
    /// ```
    /// use lbcs::{Controller, Coverage, Globals, Link, Model, Obstacle};
    ///
    /// let links = [Link { r_max: 1.0, gamma: 0.01, upsilon: 0.01 }; 3];
    /// let globals = Globals { base: 0.5, alpha: 0.5, a: 1.2, b: 1.2 };
    /// let obstacles = [Obstacle { ox: 1.9, oy: 0.7, ro: 0.2, beta: 0.01 }];
    /// let model = Model { links: &links, globals: &globals, obstacles: &obstacles, coverage: Coverage::WholeArm };
    /// // One obstacle, stored inline: no heap.
    /// let controller = Controller::<3, f32, [Obstacle<f32>; 1]>::from_parameters(&model, 1.0, &[1.0; 3])?;
    /// let control = controller.control(0.1, &[0.4, 0.5, 0.6])?;
    /// assert!(control.scalars.l_dot < 0.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn from_parameters(
        model: &Model<'_>,
        mu: f64,
        phi: &[f64],
    ) -> Result<Self, ParameterError> {
        let (links, globals, obstacles, mu, phi) = parameters::convert(model, mu, phi)?;
        Ok(Controller {
            columns: LinkColumns::new(&links),
            parameters: Parameters {
                links,
                phi,
                mu,
                globals,
                obstacles,
                coverage: model.coverage,
            },
            isa: Detected::best(),
        })
    }

    /// The same controller, running with `isa` if this CPU has it, else with [`Isa::Baseline`].
    /// A new controller runs with the best one ([`Isa::detect`] with `std`; without it, the
    /// build's target features decide). Every instruction set gives the same results, bit for
    /// bit: only the speed differs.
    #[must_use]
    pub fn with_isa(self, isa: Isa) -> Self {
        Controller {
            isa: Detected::new(isa),
            ..self
        }
    }

    /// The instruction set that [`control`](Self::control) and `control_batch` run with.
    #[must_use]
    pub fn isa(&self) -> Isa {
        self.isa.isa()
    }

    /// The instruction set, to run work with.
    #[cfg(feature = "std")]
    pub(crate) fn detected(&self) -> Detected {
        self.isa
    }

    /// Every `r_k,max`, side by side: what a batch checks each state's links against.
    #[cfg(feature = "std")]
    pub(crate) fn r_max_column(&self) -> &[S; N] {
        &self.columns.r_max_for_checks
    }

    /// The parameters of `L`, in `S`.
    #[must_use]
    pub fn model(&self) -> Model<'_, S> {
        self.parameters.model()
    }

    /// `μ`.
    #[must_use]
    pub fn mu(&self) -> S {
        self.parameters.mu
    }

    /// `φ_k`.
    #[must_use]
    pub fn phi(&self) -> &[S; N] {
        &self.parameters.phi
    }

    /// `L`, its gradient, the velocities `ω, v_k` and `L̇` at the state `(θ, r)`, or the barrier
    /// that the state crosses. Does not allocate.
    ///
    /// Always inlined: in the caller's loop the baseline's result is built where the caller keeps
    /// it, without a call frame or a copy (measured: 307 → 274 instructions per call at n = 1,
    /// 819 → 685 at n = 16, and the batch, which falls back on it, 756 → 627 at n = 16). The
    /// AVX2 instance ([`Isa::Avx2Fma`]) is one call, which cannot be inlined into baseline code,
    /// and so is the instance of a build targeting AVX2 itself, up to `OUT_OF_LINE_N_MAX` links.
    #[inline(always)]
    pub fn control(&self, theta: S, r: &[S; N]) -> Result<Control<N, S>, DomainError> {
        self.isa.run(
            ControlAt {
                controller: self,
                r,
            },
            theta,
        )
    }

    /// [`control`](Self::control) as `target`'s instance.
    #[inline(always)]
    fn control_on<T: Target>(
        &self,
        target: T,
        theta: S,
        r: &[S; N],
    ) -> Result<Control<N, S>, DomainError> {
        let p = &self.parameters;
        let mut d_r = [S::ZERO; N];
        let gradient = self.value_gradient_on(target, theta, r, &mut d_r)?;
        let mut v = [S::ZERO; N];
        let scalars = control_law(p.mu, &p.phi, gradient, &d_r, &mut v)?;
        Ok(Control { scalars, d_r, v })
    }

    /// [`control_on`](Self::control_on), writing `∂L/∂r_k` and `v_k` where the caller keeps them.
    #[cfg(feature = "std")]
    #[inline(always)]
    fn control_into_on<T: Target>(
        &self,
        target: T,
        theta: S,
        r: &[S; N],
        d_r: &mut [S; N],
        v: &mut [S; N],
    ) -> Result<ControlScalars<S>, DomainError> {
        let p = &self.parameters;
        let gradient = self.value_gradient_on(target, theta, r, d_r)?;
        control_law(p.mu, &p.phi, gradient, d_r, v)
    }

    /// `L` and its gradient as `target`'s instance, writing `∂L/∂r_k` into `d_r`.
    #[inline(always)]
    fn value_gradient_on<T: Target>(
        &self,
        target: T,
        theta: S,
        r: &[S; N],
        d_r: &mut [S; N],
    ) -> Result<(S, S), DomainError> {
        let (p, columns) = (&self.parameters, &self.columns);
        let model = p.model();
        let (on_links, on_columns) = (r_max_of(&p.links), columns.r_max_to_check());
        // Columns only with wide vectors (above N_MAX the kernels for any n read `p.links`).
        if T::WIDE_VECTORS {
            value_gradient(target, &model, columns, on_columns, theta, r, d_r)
        } else {
            value_gradient(target, &model, model.links, on_links, theta, r, d_r)
        }
    }

    /// `L` alone at `(θ, r)`, from the generated value kernel: about half of
    /// [`control`](Self::control)'s work. Its operations are not the gradient kernel's, so it may
    /// differ from `control`'s `scalars.value` by rounding: a few ulp, more next to an obstacle,
    /// where `W_i` is a small difference of large squares.
    #[inline]
    pub fn value(&self, theta: S, r: &[S; N]) -> Result<S, DomainError> {
        value_only(&self.model(), theta, r)
    }
}

/// [`Controller::control`] at one state, as work for an instruction set ([`crate::isa`]); θ is
/// the work's argument.
struct ControlAt<'a, const N: usize, S: Precision, O> {
    controller: &'a Controller<N, S, O>,
    r: &'a [S; N],
}

impl<const N: usize, S: Precision, O: ObstacleStorage<S>> Work for ControlAt<'_, N, S, O> {
    type Output = Result<Control<N, S>, DomainError>;
    type Argument = S;
    const OUT_OF_LINE: bool = N <= OUT_OF_LINE_N_MAX;
    #[inline(always)]
    fn run<T: Target, const W: usize>(self, theta: S, target: T) -> Self::Output {
        self.controller.control_on(target, theta, self.r)
    }
}

#[cfg(feature = "std")]
impl<const N: usize, S: Precision, O: ObstacleStorage<S>> Controller<N, S, O> {
    /// A controller for the model's parameters and the gains `μ`, `φ_k`, without the checks that
    /// need a whole scenario (reachability, the start pose). Every number is still checked (in
    /// f64 by the scenario validator, then in `S`), and the model must have `N` links.
    pub fn from_model(model: &Model<'_>, mu: f64, phi: &[f64]) -> Result<Self, ScenarioError> {
        check_model(model, mu, phi)?;
        Ok(Self::from_parameters(model, mu, phi)?)
    }
}

#[cfg(feature = "std")]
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

/// [`DynController::control_into`] at one state above `N_MAX` links (up to it, the controller
/// runs [`DynController::fixed`]), as work for an instruction set; θ is the work's argument.
#[cfg(feature = "std")]
struct ControlInto<'a> {
    parameters: &'a DynParameters,
    r: &'a [f64],
    out: &'a mut DynControl,
}

#[cfg(feature = "std")]
impl Work for ControlInto<'_> {
    type Output = Result<(), DomainError>;
    type Argument = f64;
    #[inline(always)]
    fn run<T: Target, const W: usize>(self, theta: f64, _: T) -> Self::Output {
        let (p, out) = (self.parameters, self.out);
        let model = p.model();
        let r_max = r_max_of(model.links);
        let (r, d_r) = (self.r, &mut out.d_r);
        check_links_on(theta, r, r_max, model.links)?;
        let gradient = value_gradient_any_n(&model, theta, r, d_r)?;
        out.scalars = control_law(p.mu, &p.phi, gradient, &out.d_r, &mut out.v)?;
        Ok(())
    }
}

#[cfg(feature = "std")]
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
#[derive(Clone, Debug)]
pub struct DynController {
    parameters: DynParameters,
    /// The instruction set that `control_into` runs with.
    isa: Detected,
    /// The same controller as a [`Controller<N>`], up to `N_MAX` links: `control_into` runs it.
    fixed: Option<Arc<dyn FixedLinks>>,
}

/// The controller is its parameters and instruction set; `fixed` is made from them.
#[cfg(feature = "std")]
impl PartialEq for DynController {
    fn eq(&self, other: &Self) -> bool {
        (&self.parameters, self.isa) == (&other.parameters, other.isa)
    }
}

/// A [`Controller<N>`] seen through a run-time `n`: one dynamic call to the code specialised for
/// `N`, instead of the run-time-length checks, kernel dispatch and control law of the slices
/// (measured in [`DynController::control_into`]'s doc).
#[cfg(feature = "std")]
trait FixedLinks: core::fmt::Debug + Send + Sync {
    /// [`DynController::control_into`], with `r` and `out` of `N` links.
    fn control_into(&self, theta: f64, r: &[f64], out: &mut DynControl) -> Result<(), DomainError>;
}

#[cfg(feature = "std")]
impl<const N: usize> FixedLinks for Controller<N> {
    fn control_into(&self, theta: f64, r: &[f64], out: &mut DynControl) -> Result<(), DomainError> {
        let link_count = || DomainError::LinkCount {
            got: r.len(),
            expected: N,
        };
        let work = ControlIntoArrays {
            controller: self,
            r: r.try_into().map_err(|_| link_count())?,
            d_r: out
                .d_r
                .as_mut_slice()
                .try_into()
                .map_err(|_| link_count())?,
            v: out.v.as_mut_slice().try_into().map_err(|_| link_count())?,
        };
        out.scalars = self.isa.run(work, theta)?;
        Ok(())
    }
}

/// [`Controller::control`] at one state into the caller's arrays, as work for an instruction
/// set: a [`Control`] returned by value and then copied into a [`DynControl`] was read back
/// before its stores had retired, a store-forwarding stall on every output.
#[cfg(feature = "std")]
struct ControlIntoArrays<'a, const N: usize> {
    controller: &'a Controller<N>,
    r: &'a [f64; N],
    d_r: &'a mut [f64; N],
    v: &'a mut [f64; N],
}

#[cfg(feature = "std")]
impl<const N: usize> Work for ControlIntoArrays<'_, N> {
    type Output = Result<ControlScalars, DomainError>;
    type Argument = f64;
    const OUT_OF_LINE: bool = N <= OUT_OF_LINE_N_MAX;
    #[inline(always)]
    fn run<T: Target, const W: usize>(self, theta: f64, target: T) -> Self::Output {
        (self.controller).control_into_on(target, theta, self.r, self.d_r, self.v)
    }
}

/// Builds the [`Controller<N>`] of [`DynController::fixed`] for the generated `with_links`.
#[cfg(feature = "std")]
struct FixLinks<'a> {
    parameters: &'a DynParameters,
    isa: Isa,
}

#[cfg(feature = "std")]
impl kernels::ForLinks for FixLinks<'_> {
    type Output = Option<Arc<dyn FixedLinks>>;
    fn run<const N: usize>(self) -> Self::Output {
        let p = self.parameters;
        // The parameters are valid (checked by `from_model`); were they not, the slices' path
        // would run, with the same results.
        let controller = Controller::<N>::from_parameters(&p.model(), p.mu, &p.phi).ok()?;
        Some(Arc::new(controller.with_isa(self.isa)))
    }
}

#[cfg(feature = "std")]
impl DynController {
    /// A controller for the model's parameters and the gains `μ`, `φ_k`, without the checks that
    /// need a whole scenario (reachability, the start pose). Every number is still checked.
    pub fn from_model(model: &Model<'_>, mu: f64, phi: &[f64]) -> Result<Self, ScenarioError> {
        check_model(model, mu, phi)?;
        let parameters = Parameters {
            links: model.links.to_vec(),
            phi: phi.to_vec(),
            mu,
            globals: *model.globals,
            obstacles: model.obstacles.to_vec(),
            coverage: model.coverage,
        };
        Ok(Self::with_parameters(parameters, Detected::best()))
    }

    /// The controller of valid `parameters`, running with `isa`.
    fn with_parameters(parameters: DynParameters, isa: Detected) -> Self {
        let work = FixLinks {
            parameters: &parameters,
            isa: isa.isa(),
        };
        let fixed = kernels::with_links(parameters.links.len(), work).flatten();
        DynController {
            parameters,
            isa,
            fixed,
        }
    }

    /// The same controller driving to `target` (the next leg of a route): the same barriers,
    /// gains and instruction set.
    pub(crate) fn with_target(&self, target: &crate::Target) -> Self {
        let mut parameters = self.parameters.clone();
        (parameters.globals.a, parameters.globals.b) = (target.a, target.b);
        Self::with_parameters(parameters, self.isa)
    }

    /// The same controller, running with `isa` if this CPU has it, else with [`Isa::Baseline`]
    /// (as [`Controller::with_isa`]).
    #[must_use]
    pub fn with_isa(self, isa: Isa) -> Self {
        Self::with_parameters(self.parameters, Detected::new(isa))
    }

    /// The instruction set that [`control_into`](Self::control_into) runs with.
    #[must_use]
    pub fn isa(&self) -> Isa {
        self.isa.isa()
    }

    /// The number of prismatic links, `n`.
    #[must_use]
    pub fn links(&self) -> usize {
        self.parameters.links.len()
    }

    /// The parameters of `L`.
    #[must_use]
    pub fn model(&self) -> Model<'_> {
        self.parameters.model()
    }

    /// `μ`.
    #[must_use]
    pub fn mu(&self) -> f64 {
        self.parameters.mu
    }

    /// `φ_k`.
    #[must_use]
    pub fn phi(&self) -> &[f64] {
        &self.parameters.phi
    }

    /// A reusable output buffer for [`control_into`](Self::control_into).
    #[must_use]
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
    ///
    /// Up to `N_MAX` links it runs the [`Controller<N>`] for its `n` (one dynamic call), writing
    /// into `out` in place. Measured in one binary, interleaved, against the run-time-length path
    /// it replaced (Ice Lake Xeon, default build): n = 1..4 −10 to −19 %, 6..12 −22 to −30 %,
    /// 16 −12 to −18 %; 1.1–1.2× `Controller::<N>::control`'s time, from 1.2–1.7×.
    #[inline]
    pub fn control_into(
        &self,
        theta: f64,
        r: &[f64],
        out: &mut DynControl,
    ) -> Result<(), DomainError> {
        let n = self.links();
        if out.d_r.len() != n || out.v.len() != n {
            // The buffer that is off.
            let got = if out.d_r.len() != n {
                out.d_r.len()
            } else {
                out.v.len()
            };
            return Err(DomainError::OutputLength { got, expected: n });
        }
        // The fixed controller checks the state's length itself, as it takes its arrays.
        if let Some(fixed) = &self.fixed {
            return fixed.control_into(theta, r, out);
        }
        if r.len() != n {
            return Err(DomainError::LinkCount {
                got: r.len(),
                expected: n,
            });
        }
        let work = ControlInto {
            parameters: &self.parameters,
            r,
            out,
        };
        self.isa.run(work, theta)
    }

    /// Evaluates the controller at `(θ, r)` into a new output (allocates; see
    /// [`control_into`](Self::control_into)).
    pub fn control(&self, theta: f64, r: &[f64]) -> Result<DynControl, DomainError> {
        let mut out = self.output();
        self.control_into(theta, r, &mut out)?;
        Ok(out)
    }

    /// `L` alone at `(θ, r)`, as [`Controller::value`] computes it (equal to `control`'s value
    /// up to rounding).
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

#[cfg(test)]
mod tests {
    use super::LinkColumns;
    use crate::Link;
    use crate::kernels::{LinkArray, LinkSlice};

    /// A controller's columns give its links back in order, as an array of their own length
    /// only (a dispatcher's arm for another `n` gets `None`).
    #[test]
    fn columns_give_back_the_links() {
        let links: [Link<f64>; 3] = core::array::from_fn(|k| Link {
            r_max: 1.0 + k as f64,
            gamma: 0.1 * (k + 1) as f64,
            upsilon: 2.0 + k as f64,
        });
        let columns = LinkColumns::new(&links);
        assert_eq!((&columns).array::<3>().map(LinkArray::links), Some(links));
        assert!((&columns).array::<2>().is_none());
        assert!((&columns).array::<4>().is_none());
    }
}
