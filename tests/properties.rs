//! Property tests of every generated derivative: generated = num-dual = central differences.
//!
//! For every generated `n` (1..=16, `value_gradient_{n}` / `value_{n}`, called directly and through
//! [`Controller<N>`] and [`DynController`]; the kernels for any `n`, `value_gradient_any_n`, called
//! directly too) and above `N_MAX` (`n` = 17..=40, the kernels for any `n`, called directly and
//! through [`Controller<N>`] and [`DynController`]), on random valid scenes with 0..=6 obstacles:
//!
//! 1. the generated `L` equals the f64 reference `L`, to 1e-13 relative, and `L ≥ 0`;
//! 2. the generated gradient equals the num-dual gradient of the reference, to 1e-12 relative to
//!    the gradient's max-norm (for states drawn near an obstacle barrier, 1 and 2 add the rounding
//!    noise of the cancellation in `W_i`, see [`Noise`]); and `DynController::control` gives
//!    `Controller::<N>::control`'s every output (`L`, the gradient, `ω`, `v`, `L̇`) bit for bit;
//! 3. the generated gradient matches central differences of the reference `L`
//!    (`h = ∛ε·max(1, |q_i|)`, Richardson-extrapolated with `h/2`), to 1e-6 relative to the
//!    gradient's max-norm (plus a rounding floor);
//! 4. `L̇ = −(μ f² + Σ φ_k g_k²)` and `L̇` matches the central-difference rate of `L` along `(ω, v)`;
//! 5. rotating the scene and θ together leaves `L` and its gradient unchanged, and `L` grows past
//!    any bound as each barrier (`S_k`, `Q_k`, `W_i`) is approached;
//! 6. every oracle case (`tests/data/vectors.json`, n = 1..4) through the fixed-`N` path;
//! 7. kernels with one dropped derivative term are caught by properties 2 and 3;
//! 8. `Controller::control_batch` (lanes of states) gives `Controller::control`'s results bit for
//!    bit, errors included, for batches of 1..=11 states with some outside the domain, and on
//!    every instruction set this CPU has ([`Isa`]: the baseline and AVX2+FMA) `control` (f64 and
//!    f32), `control_batch` and `DynController::control` give the baseline's results bit for bit;
//! 9. above `N_MAX`, the controllers reject a state outside the domain with the reference's
//!    [`DomainError`] (the same barrier, link or obstacle, and the same `W_i` to rounding).
//!
//! Scenes are built valid by construction from unconstrained draws (so shrinking stays valid):
//! each obstacle is placed at a chosen clearance from a chosen point of the arm, in one of the
//! three λ regimes (interior, clamped at 0 beyond the end effector, clamped at 1 behind the start
//! of the covered segment), for both coverage modes. [`any_case`] also draws states near each
//! barrier (`S_k`, `Q_k` or the obstacle clearance at 1e-6..1e-3 relative); the finite-difference
//! properties (3, 4) and the invariances (5) use [`ordinary_case`], which keeps every barrier and
//! every clamp kink at a distance that a finite-difference step cannot cross.
//!
//! Case counts: each property runs `PROPTEST_CASES` cases (proptest's default config reads it;
//! 256 when unset, as in CI). The `n` above `N_MAX` (17..=40) use the same count. A deep run:
//! `PROPTEST_CASES=20000 cargo test --release --test properties`.

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use lbcs::kernels::{self, ObstacleSum, ObstacleTerm, obstacle_sum};
use lbcs::{
    Controller, Coverage, DomainError, DynController, Globals, Isa, Link, Model, Obstacle, Pose,
    reference,
};
use proptest::prelude::*;
use proptest::test_runner::{
    Config, FileFailurePersistence, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner,
};

const EPS: f64 = f64::EPSILON;

/// Property 1: generated `L` against the reference, relative.
const VALUE_TOL: f64 = 1e-13;
/// Property 2: generated gradient against num-dual, relative to `‖∇L‖∞`.
const DUAL_TOL: f64 = 1e-12;
/// Property 3 and 4: against central differences, relative to `‖∇L‖∞` (or to `|L̇|`).
const FD_TOL: f64 = 1e-6;

// ---------------------------------------------------------------------------------------------
// Scenes and states
// ---------------------------------------------------------------------------------------------

/// The closest-point regime of an obstacle (math.md, "Differentiating through the clamp").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Regime {
    /// `0 < Ω < 1`: the foot of the perpendicular lies on the covered segment.
    Interior,
    /// `Ω < 0`: beyond the end effector, the closest point is the end effector.
    Clamp0,
    /// `Ω > 1`: behind the start of the covered segment (the joint at `l`, or the base).
    Clamp1,
}

/// Where a link sits in its travel.
#[derive(Clone, Copy, Debug)]
enum LinkPlace {
    /// `r = frac·r_max`, `frac` in [0.05, 0.95].
    Ordinary(f64),
    /// `S = r = r_max·10^e`, `e` in [−6, −3]: near full retraction.
    NearRetraction(f64),
    /// `Q = r_max − r = r_max·10^e`: near full extension.
    NearExtension(f64),
}

#[derive(Clone, Copy, Debug)]
struct LinkDraw {
    r_max: f64,
    gamma: f64,
    upsilon: f64,
    phi: f64,
    place: LinkPlace,
}

/// How far an obstacle's disk is from its closest point of the arm.
#[derive(Clone, Copy, Debug)]
enum Gap {
    /// Clearance `ro·k`, `k` in [0.3, 2].
    Ordinary(f64),
    /// Clearance `ro·10^e`, `e` in [−6, −3]: `W ≈ ro²·10^e`, near the barrier.
    Near(f64),
}

#[derive(Clone, Copy, Debug)]
struct ObstacleDraw {
    regime: Regime,
    /// Interior: the foot of the perpendicular, as a fraction of the covered segment from its
    /// start, in [0.05, 0.95]. The clamped regimes ignore it.
    along: f64,
    /// Clamped regimes: direction of the centre from the segment end, in [−1.2, 1.2] rad from the
    /// arm's axis (so that Ω stays away from the kinks).
    angle: f64,
    /// Which side of the arm.
    left: bool,
    ro: f64,
    beta: f64,
    gap: Gap,
}

/// One random scene and state, valid by construction.
#[derive(Clone, Debug)]
struct Case {
    coverage: Coverage,
    theta: f64,
    r: Vec<f64>,
    links: Vec<Link<f64>>,
    phi: Vec<f64>,
    mu: f64,
    globals: Globals<f64>,
    obstacles: Vec<Obstacle<f64>>,
    /// The regime each obstacle was placed in.
    regimes: Vec<Regime>,
    /// Whether some barrier was drawn near (1e-6..1e-3 relative).
    near_barrier: bool,
}

/// `10^e` for `e` drawn in `range`: a log-uniform positive gain.
fn log_uniform(range: std::ops::Range<f64>) -> impl Strategy<Value = f64> {
    range.prop_map(|e| 10f64.powf(e))
}

fn link_draw(near: bool) -> impl Strategy<Value = LinkDraw> {
    let ordinary = (0.05f64..0.95).prop_map(LinkPlace::Ordinary).boxed();
    let place = if near {
        prop_oneof![
            6 => ordinary,
            1 => (-6.0f64..-3.0).prop_map(LinkPlace::NearRetraction),
            1 => (-6.0f64..-3.0).prop_map(LinkPlace::NearExtension),
        ]
        .boxed()
    } else {
        ordinary
    };
    (
        0.3f64..2.0,
        log_uniform(-4.0..-1.0),
        log_uniform(-4.0..-1.0),
        log_uniform(-5.0..-1.0),
        place,
    )
        .prop_map(|(r_max, gamma, upsilon, phi, place)| LinkDraw {
            r_max,
            gamma,
            upsilon,
            phi,
            place,
        })
}

fn obstacle_draw(near: bool) -> impl Strategy<Value = ObstacleDraw> {
    let ordinary = (0.3f64..2.0).prop_map(Gap::Ordinary).boxed();
    let gap = if near {
        prop_oneof![4 => ordinary, 1 => (-6.0f64..-3.0).prop_map(Gap::Near)].boxed()
    } else {
        ordinary
    };
    (
        prop_oneof![
            Just(Regime::Interior),
            Just(Regime::Clamp0),
            Just(Regime::Clamp1)
        ],
        0.05f64..0.95,
        -1.2f64..1.2,
        any::<bool>(),
        0.1f64..1.0,
        log_uniform(-4.0..-1.0),
        gap,
    )
        .prop_map(|(regime, along, angle, left, ro, beta, gap)| ObstacleDraw {
            regime,
            along,
            angle,
            left,
            ro,
            beta,
            gap,
        })
}

/// A case for `n` links; `near` allows states near the barriers; `coverage` fixes the mode.
fn case_strategy(n: usize, near: bool, coverage: Option<Coverage>) -> BoxedStrategy<Case> {
    let coverage = match coverage {
        Some(c) => Just(c).boxed(),
        None => prop_oneof![Just(Coverage::Prismatic), Just(Coverage::WholeArm)].boxed(),
    };
    (
        (
            coverage,
            -PI..PI,                 // θ
            0.5f64..3.0,             // l
            0.1f64..2.0,             // α
            log_uniform(-5.0..-1.0), // μ
            -PI..PI,                 // target direction
            0.05f64..0.95,           // target distance, as a fraction of the reachable annulus
        ),
        proptest::collection::vec(link_draw(near), n),
        proptest::collection::vec(obstacle_draw(near), 0..=6),
    )
        .prop_map(
            |((coverage, theta, base, alpha, mu, target_dir, target_frac), links, obstacles)| {
                build(
                    coverage,
                    theta,
                    base,
                    alpha,
                    mu,
                    (target_dir, target_frac),
                    &links,
                    &obstacles,
                )
            },
        )
        .boxed()
}

/// Random scenes, states near the barriers included.
fn any_case(n: usize) -> BoxedStrategy<Case> {
    case_strategy(n, true, None)
}

/// Random scenes with every barrier and clamp kink well away (for finite differences).
fn ordinary_case(n: usize) -> BoxedStrategy<Case> {
    case_strategy(n, false, None)
}

#[allow(clippy::too_many_arguments)]
fn build(
    coverage: Coverage,
    theta: f64,
    base: f64,
    alpha: f64,
    mu: f64,
    (target_dir, target_frac): (f64, f64),
    link_draws: &[LinkDraw],
    obstacle_draws: &[ObstacleDraw],
) -> Case {
    let mut near_barrier = false;
    let mut r = Vec::new();
    let mut links = Vec::new();
    let mut phi = Vec::new();
    for d in link_draws {
        r.push(match d.place {
            LinkPlace::Ordinary(frac) => frac * d.r_max,
            LinkPlace::NearRetraction(e) => {
                near_barrier = true;
                d.r_max * 10f64.powf(e)
            }
            LinkPlace::NearExtension(e) => {
                near_barrier = true;
                d.r_max * (1.0 - 10f64.powf(e))
            }
        });
        links.push(Link {
            r_max: d.r_max,
            gamma: d.gamma,
            upsilon: d.upsilon,
        });
        phi.push(d.phi);
    }
    let prismatic: f64 = r.iter().sum();
    let reach = base + prismatic;
    let max_reach = base + links.iter().map(|l| l.r_max).sum::<f64>();
    let target_distance = base + target_frac * (max_reach - base);
    let globals = Globals {
        base,
        alpha,
        a: target_distance * target_dir.cos(),
        b: target_distance * target_dir.sin(),
    };

    let (sin, cos) = theta.sin_cos();
    let (start, length) = match coverage {
        Coverage::Prismatic => (base, prismatic),
        Coverage::WholeArm => (0.0, reach),
    };
    let mut obstacles = Vec::new();
    let mut regimes = Vec::new();
    for d in obstacle_draws {
        let clearance = match d.gap {
            Gap::Ordinary(k) => d.ro * k,
            Gap::Near(e) => {
                near_barrier = true;
                d.ro * 10f64.powf(e)
            }
        };
        let distance = d.ro + clearance;
        let side = if d.left { 1.0 } else { -1.0 };
        // Position of the centre in the arm's frame: along the arm and across it.
        let (along, across) = match d.regime {
            Regime::Interior => (start + d.along * length, side * distance),
            Regime::Clamp0 => (
                reach + distance * d.angle.cos(),
                side * distance * d.angle.sin(),
            ),
            Regime::Clamp1 => (
                start - distance * d.angle.cos(),
                side * distance * d.angle.sin(),
            ),
        };
        obstacles.push(Obstacle {
            ox: along * cos - across * sin,
            oy: along * sin + across * cos,
            ro: d.ro,
            beta: d.beta,
        });
        regimes.push(d.regime);
    }
    Case {
        coverage,
        theta,
        r,
        links,
        phi,
        mu,
        globals,
        obstacles,
        regimes,
        near_barrier,
    }
}

impl Case {
    fn n(&self) -> usize {
        self.r.len()
    }

    fn model(&self) -> Model<'_> {
        Model {
            links: &self.links,
            globals: &self.globals,
            obstacles: &self.obstacles,
            coverage: self.coverage,
        }
    }

    fn pose(&self, theta: f64, r: &[f64]) -> Pose<f64> {
        Pose::new(theta, self.globals.base, r)
    }

    fn dyn_controller(&self) -> DynController {
        DynController::from_model(&self.model(), self.mu, &self.phi)
            .unwrap_or_else(|e| panic!("the strategy built invalid parameters ({e}): {self:#?}"))
    }

    /// The reference `L` at another state, or the barrier it crosses.
    fn value_at(&self, theta: f64, r: &[f64]) -> Result<f64, DomainError> {
        reference::value(&self.model(), theta, r)
    }

    /// The same case with the whole scene (target and obstacles) and θ rotated by `angle`.
    fn rotated(&self, angle: f64) -> Case {
        let (s, c) = angle.sin_cos();
        let rot = |x: f64, y: f64| (c * x - s * y, s * x + c * y);
        let (a, b) = rot(self.globals.a, self.globals.b);
        Case {
            theta: self.theta + angle,
            globals: Globals {
                a,
                b,
                ..self.globals
            },
            obstacles: self
                .obstacles
                .iter()
                .map(|o| {
                    let (ox, oy) = rot(o.ox, o.oy);
                    Obstacle { ox, oy, ..*o }
                })
                .collect(),
            ..self.clone()
        }
    }

    /// Guards the construction: the state is in the domain and each obstacle is in the regime
    /// it was placed in. A failure here is a bug of the strategy, not of the kernels.
    fn check(&self) -> Result<(), TestCaseError> {
        self.model()
            .check_domain(self.theta, &self.r)
            .map_err(|e| {
                TestCaseError::fail(format!("strategy built a state outside the domain: {e}"))
            })?;
        let pose = self.pose(self.theta, &self.r);
        for (i, (o, &regime)) in self.obstacles.iter().zip(&self.regimes).enumerate() {
            let omega = lbcs_model::closest_point_parameter(&pose, o, self.coverage);
            let got = if omega < 0.0 {
                Regime::Clamp0
            } else if omega > 1.0 {
                Regime::Clamp1
            } else {
                Regime::Interior
            };
            prop_assert_eq!(got, regime, "obstacle {} has Ω = {}", i, omega);
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Evaluations
// ---------------------------------------------------------------------------------------------

/// `L` and its gradient `(∂L/∂θ, ∂L/∂r_k)`, from whichever path.
type Eval = reference::DynValueGradient;

/// The gradient's max-norm.
fn norm(eval: &Eval) -> f64 {
    eval.gradient().fold(0.0, |m, g| m.max(g.abs()))
}

/// A way to evaluate `L` and its gradient on a case: a generated kernel, a controller, a mutant.
type Kernel<'a> = &'a dyn Fn(&Case) -> Result<Eval, DomainError>;

/// The num-dual gradient of the f64 reference.
fn num_dual(case: &Case) -> Result<Eval, DomainError> {
    reference::value_gradient(&case.model(), case.theta, &case.r)
}

/// The kernels for any `n`, called directly (the path above `N_MAX`, for every `n`).
fn any_n_kernel(case: &Case) -> Result<Eval, DomainError> {
    let mut d_r = vec![0.0; case.n()];
    let (value, d_theta) = kernels::value_gradient_any_n(
        case.theta,
        &case.r,
        &case.links,
        &case.globals,
        |pose: &Pose<f64>| obstacle_sum(pose, &case.obstacles, case.coverage),
        &mut d_r,
    )?;
    Ok(Eval {
        value,
        d_theta,
        d_r,
    })
}

/// The value-only kernels for any `n`, called directly.
fn any_n_value(case: &Case) -> Result<f64, DomainError> {
    kernels::value_any_n(
        case.theta,
        &case.r,
        &case.links,
        &case.globals,
        |pose: &Pose<f64>| kernels::obstacle_value_sum(pose, &case.obstacles, case.coverage),
    )
}

/// The runtime-`n` controller (generated kernels up to `N_MAX`, the kernels for any `n` above).
fn dyn_kernel(case: &Case) -> Result<Eval, DomainError> {
    let out = case.dyn_controller().control(case.theta, &case.r)?;
    Ok(Eval {
        value: out.scalars.value,
        d_theta: out.scalars.d_theta,
        d_r: out.d_r,
    })
}

/// `Controller<N>` and `DynController` run the same code: every output of `control` is equal bit
/// for bit (compared through `Debug`, which prints every float exactly), or both reject the case
/// with the same error.
fn check_controllers_agree<const N: usize>(case: &Case) -> Result<(), TestCaseError> {
    let Ok(fixed) = Controller::<N>::from_model(&case.model(), case.mu, &case.phi) else {
        return Ok(());
    };
    let r: [f64; N] = case.r.as_slice().try_into().expect("n = N");
    let want = (fixed.control(case.theta, &r)).map(|c| (c.scalars, c.d_r.to_vec(), c.v.to_vec()));
    let got = (case.dyn_controller().control(case.theta, &case.r)).map(|c| (c.scalars, c.d_r, c.v));
    prop_assert_eq!(format!("{got:?}"), format!("{want:?}"));
    Ok(())
}

/// Calls a per-`n` kernel (`value_gradient_{n}` or a mutant of it) on a case, with the obstacle
/// sum from `$obstacles` (a `Fn(&Pose, &[Obstacle], Coverage) -> Result<ObstacleSum, _>`).
macro_rules! call_kernel {
    ($kernel:path, $case:expr) => {
        call_kernel!($kernel, $case, obstacle_sum)
    };
    ($kernel:path, $case:expr, $obstacles:expr) => {{
        let case: &Case = $case;
        let r = case.r.as_slice().try_into().expect("n matches the kernel");
        let links: &[Link<f64>; _] = case
            .links
            .as_slice()
            .try_into()
            .expect("n matches the kernel");
        $kernel(case.theta, r, links, &case.globals, |pose: &Pose<f64>| {
            $obstacles(pose, &case.obstacles, case.coverage)
        })
        .map(Eval::from)
    }};
}

// ---------------------------------------------------------------------------------------------
// The properties, as plain functions (the mutant tests run them too)
// ---------------------------------------------------------------------------------------------

fn relative_diff(got: f64, want: f64) -> f64 {
    if got == want {
        0.0
    } else {
        (got - want).abs() / want.abs().max(f64::MIN_POSITIVE)
    }
}

/// The f64 rounding noise by which two correct evaluations of `L` (or of its gradient) in
/// different operation orders may differ, for a state near a barrier.
///
/// `W_i = ½(|closest point − o_i|² − ro_i²)` is a difference of squares of size
/// `M_i = ρ² + |o_i|² + ro_i²`, so its rounding error relative to `W_i` is about `ε·κ_i`,
/// `κ_i = M_i/W_i`, and each obstacle's share of `L` and of its gradient carries that condition
/// number. With `W_i ≈ 1e-6·ro_i²` it reaches 1e-9 relative, beyond the 1e-13 / 1e-12, so
/// for the states that [`any_case`] draws near a barrier the tolerance adds `4·noise` (measured:
/// the actual excess stays below `0.42·noise`). For every other state it is zero: the issue's
/// tolerances apply unchanged (measured: worst 3e-14 of `‖∇L‖∞`).
#[derive(Clone, Copy, Debug)]
struct Noise {
    value: f64,
    gradient: f64,
}

fn noise(case: &Case) -> Noise {
    let (mut value, mut gradient) = (0.0, 0.0);
    if case.near_barrier {
        let pose = case.pose(case.theta, &case.r);
        let (x, y) = pose.end_effector();
        let reach = pose.reach();
        let g = &case.globals;
        let h = lbcs_model::attraction(&pose, g);
        // |∇H| ≤ |e|·max(ρ, 1) (∂H/∂θ = ρ e·u⊥, ∂H/∂R = e·u, e = end effector − target).
        let grad_h = (x - g.a).hypot(y - g.b) * reach.max(1.0);
        for o in &case.obstacles {
            let term = kernels::obstacle_term(case.coverage, &pose, o);
            let kappa = (reach * reach + o.ox * o.ox + o.oy * o.oy + o.ro * o.ro) / term.clearance;
            value += h * term.value * kappa;
            gradient +=
                kappa * (h * term.d_theta.abs().max(term.d_prismatic.abs()) + term.value * grad_h);
        }
    }
    Noise {
        value: 4.0 * EPS * value,
        gradient: 4.0 * EPS * gradient,
    }
}

/// Property 1: `got` is the reference `L` to 1e-13 relative (plus the [`Noise`] near a barrier),
/// and
/// `L ≥ 0`.
fn check_value(case: &Case, what: &str, got: f64) -> Result<(), TestCaseError> {
    let want = case
        .value_at(case.theta, &case.r)
        .map_err(|e| TestCaseError::fail(format!("reference: {e}")))?;
    prop_assert!(want >= 0.0, "reference L = {want:e} < 0");
    let tol = VALUE_TOL * want.abs() + noise(case).value;
    prop_assert!(
        (got - want).abs() <= tol,
        "L ({what}) = {got:e}, reference {want:e}, relative diff {:e}, |diff| {:e} > tol {tol:e}",
        relative_diff(got, want),
        (got - want).abs()
    );
    Ok(())
}

/// Property 2: the kernel's value and gradient equal num-dual's, to 1e-12 of `‖∇L‖∞`.
fn check_against_num_dual(case: &Case, kernel: Kernel<'_>) -> Result<(), TestCaseError> {
    let want = num_dual(case).map_err(|e| TestCaseError::fail(format!("num-dual: {e}")))?;
    let got = kernel(case).map_err(|e| TestCaseError::fail(format!("kernel: {e}")))?;
    let noise = noise(case);
    let tol = VALUE_TOL * want.value.abs() + noise.value;
    prop_assert!(
        (got.value - want.value).abs() <= tol,
        "L = {:e}, num-dual {:e}, |diff| {:e} > tol {tol:e}",
        got.value,
        want.value,
        (got.value - want.value).abs()
    );
    let tol = DUAL_TOL * norm(&want) + noise.gradient + 1e3 * f64::MIN_POSITIVE;
    for (i, (g, w)) in got.gradient().zip(want.gradient()).enumerate() {
        prop_assert!(
            (g - w).abs() <= tol,
            "gradient vs num-dual: {} = {g:e}, num-dual {w:e}, |diff| = {:e} > {tol:e} \
             (1e-12·‖∇L‖∞ = {:e}, noise {:e})",
            coordinate(i),
            (g - w).abs(),
            DUAL_TOL * norm(&want),
            noise.gradient
        );
    }
    Ok(())
}

fn coordinate(i: usize) -> String {
    if i == 0 {
        "∂L/∂θ".into()
    } else {
        format!("∂L/∂r_{}", i - 1)
    }
}

/// `q_i + h` with `h = ∛ε·max(1, |q_i|)` rounded so that `(q_i + h) − q_i` is exact.
fn step(q: f64) -> f64 {
    let h = EPS.cbrt() * q.abs().max(1.0);
    (q + h) - q
}

/// The central difference of `f` at 0 with step `h`, Richardson-extrapolated from `h` and `h/2`:
/// `(4 D(h/2) − D(h)) / 3`, whose truncation error is `O(h⁴)` instead of `O(h²)`.
///
/// The plain `O(h²)` difference is not enough for 1e-6: a rotation by `h` moves the far end of the
/// arm by `ρh`, and against a clearance `c` its truncation error is about `(ρh/c)²/6`, up to 1e-4
/// for the long arms. The extrapolated difference keeps the step and tolerance.
fn richardson(
    h: f64,
    mut f: impl FnMut(f64) -> Result<f64, DomainError>,
) -> Result<f64, DomainError> {
    let d = |f: &mut dyn FnMut(f64) -> Result<f64, DomainError>, h: f64| {
        Ok::<_, DomainError>((f(h)? - f(-h)?) / (2.0 * h))
    };
    let coarse = d(&mut f, h)?;
    let fine = d(&mut f, h / 2.0)?;
    Ok((4.0 * fine - coarse) / 3.0)
}

/// The central difference of the reference `L` along coordinate `i` (0 = θ, k + 1 = r_k).
fn central_difference(case: &Case, i: usize) -> Result<(f64, f64), DomainError> {
    let mut r = case.r.clone();
    let q = if i == 0 { case.theta } else { r[i - 1] };
    let h = step(q);
    let fd = richardson(h, |s| {
        let theta = if i == 0 {
            q + s
        } else {
            r[i - 1] = q + s;
            case.theta
        };
        case.value_at(theta, &r)
    })?;
    Ok((fd, h))
}

/// The rounding floor of a central difference: a few ulps of each term of `L`, over `2h`.
fn rounding_floor(case: &Case, value: f64, h: f64) -> f64 {
    let terms = (2 * case.n() + case.obstacles.len() + 4) as f64;
    12.0 * terms * EPS * value.abs() / h
}

/// Property 3: the kernel's gradient matches central differences of the reference `L`, to 1e-6 of
/// `‖∇L‖∞` (plus the rounding floor). Only for [`ordinary_case`]s: near a barrier the step would
/// cross it or the truncation error would swamp the comparison.
fn check_against_differences(case: &Case, kernel: Kernel<'_>) -> Result<(), TestCaseError> {
    let got = kernel(case).map_err(|e| TestCaseError::fail(format!("kernel: {e}")))?;
    let norm = norm(&got);
    for (i, g) in got.gradient().enumerate() {
        let (fd, h) = central_difference(case, i)
            .map_err(|e| TestCaseError::fail(format!("central difference left the domain: {e}")))?;
        let tol = FD_TOL * norm + rounding_floor(case, got.value, h);
        prop_assert!(
            (g - fd).abs() <= tol,
            "gradient vs central differences: {} = {g:e}, difference {fd:e} (h = {h:e}), \
             |diff| = {:e} > {tol:e} (‖∇L‖∞ = {norm:e})",
            coordinate(i),
            (g - fd).abs()
        );
    }
    Ok(())
}

/// `ω`, `v_k` and `L̇` of one controller evaluation.
struct Rates {
    omega: f64,
    v: Vec<f64>,
    l_dot: f64,
}

/// Property 4: `L̇ = −(μ f² + Σ φ_k g_k²)` for the gradient `eval`, and `L̇` matches the central
/// difference of `L` along `(ω, v)`.
fn check_rates(case: &Case, eval: &Eval, rates: &Rates) -> Result<(), TestCaseError> {
    let f = eval.d_theta;
    prop_assert_eq!(rates.omega, -case.mu * f, "ω = −μ ∂L/∂θ");
    let mut sum = case.mu * f * f;
    for (k, ((&v, &g), &phi)) in rates.v.iter().zip(&eval.d_r).zip(&case.phi).enumerate() {
        prop_assert_eq!(v, -phi * g, "v_{} = −φ_{} ∂L/∂r_{}", k, k, k);
        sum += phi * g * g;
    }
    prop_assert!(rates.l_dot <= 0.0, "L̇ = {:e} > 0", rates.l_dot);
    prop_assert!(
        (rates.l_dot + sum).abs() <= 1e-14 * sum,
        "L̇ = {:e}, −(μ f² + Σ φ_k g_k²) = {:e}",
        rates.l_dot,
        -sum
    );

    // (L(q + τ q̇) − L(q − τ q̇)) / 2τ, with the step τ‖q̇‖∞ = ∛ε·max(1, ‖q‖∞).
    let speed = rates
        .v
        .iter()
        .fold(rates.omega.abs(), |m, v| m.max(v.abs()));
    if speed == 0.0 {
        return Ok(());
    }
    let scale = case.r.iter().fold(case.theta.abs(), |m, r| m.max(r.abs()));
    let tau = EPS.cbrt() * scale.max(1.0) / speed;
    let fd = richardson(tau, |s| {
        let theta = case.theta + s * rates.omega;
        let r: Vec<f64> = case
            .r
            .iter()
            .zip(&rates.v)
            .map(|(r, v)| r + s * v)
            .collect();
        case.value_at(theta, &r)
    })
    .map_err(|e| TestCaseError::fail(format!("the rate's difference left the domain: {e}")))?;
    // All terms of L̇ = Σ q̇_i ∂L/∂q_i have one sign, so |L̇| is the right scale.
    let tol = FD_TOL * rates.l_dot.abs() + rounding_floor(case, eval.value, tau);
    prop_assert!(
        (fd - rates.l_dot).abs() <= tol,
        "L̇ = {:e}, central difference along (ω, v) = {fd:e} (τ = {tau:e}), |diff| = {:e} > {tol:e}",
        rates.l_dot,
        (fd - rates.l_dot).abs()
    );
    Ok(())
}

fn check_dyn_rates(case: &Case) -> Result<(), TestCaseError> {
    let out = case
        .dyn_controller()
        .control(case.theta, &case.r)
        .map_err(|e| TestCaseError::fail(format!("controller: {e}")))?;
    let eval = Eval {
        value: out.scalars.value,
        d_theta: out.scalars.d_theta,
        d_r: out.d_r.clone(),
    };
    let rates = Rates {
        omega: out.scalars.omega,
        v: out.v.clone(),
        l_dot: out.scalars.l_dot,
    };
    check_rates(case, &eval, &rates)
}

/// Property 5a: rotating the scene and θ by `angle` leaves `L` and the gradient unchanged (up to
/// the rounding of the rotated coordinates: 1e-12 relative for `L`, 1e-10 of `‖∇L‖∞`).
fn check_rotation(case: &Case, angle: f64, kernel: Kernel<'_>) -> Result<(), TestCaseError> {
    let rotated = case.rotated(angle);
    let a = kernel(case).map_err(|e| TestCaseError::fail(format!("kernel: {e}")))?;
    let b = kernel(&rotated).map_err(|e| TestCaseError::fail(format!("rotated: {e}")))?;
    prop_assert!(
        relative_diff(b.value, a.value) <= 1e-12,
        "rotated by {angle}: L = {:e}, unrotated {:e}",
        b.value,
        a.value
    );
    let tol = 1e-10 * norm(&a);
    for (i, (x, y)) in b.gradient().zip(a.gradient()).enumerate() {
        prop_assert!(
            (x - y).abs() <= tol,
            "rotated by {angle}: {} = {x:e}, unrotated {y:e}, |diff| = {:e} > {tol:e}",
            coordinate(i),
            (x - y).abs()
        );
    }
    Ok(())
}

/// Which barrier a growth test approaches.
#[derive(Clone, Copy, Debug)]
enum Barrier {
    Retraction(usize),
    Extension(usize),
    Obstacle(usize),
}

/// Property 5b: `L` grows past `1e6·L₀` as the barrier is approached, staying in the domain.
///
/// * `S_k → 0⁺`: the state moves, `r_k ← r_k/4` (the covered segment only shrinks, so every
///   obstacle stays clear).
/// * `Q_k → 0⁺`: the state moves, `Q_k ← Q_k/4`, in the scene without obstacles (extending the
///   arm could cut one).
/// * `W_i → 0⁺`: obstacle `i` moves towards its closest point of the arm, clearance `/4`.
///
/// The target is moved far behind the base so that `H` stays bounded away from zero and the
/// growth is the barrier's, not an accident of the attraction.
fn check_growth(case: &Case, barrier: Barrier) -> Result<(), TestCaseError> {
    let mut case = case.clone();
    let far = 1e3 * (case.globals.base + case.links.iter().map(|l| l.r_max).sum::<f64>());
    (case.globals.a, case.globals.b) = (-far * case.theta.cos(), -far * case.theta.sin());
    if let Barrier::Extension(_) = barrier {
        case.obstacles.clear();
        case.regimes.clear();
    }
    let controller = |case: &Case| case.dyn_controller();
    let l0 = controller(&case)
        .value(case.theta, &case.r)
        .map_err(|e| TestCaseError::fail(format!("L₀: {e}")))?;
    let bound = 1e6 * l0;
    let mut last = l0;
    for step in 1..=400 {
        let what = match barrier {
            Barrier::Retraction(k) => {
                case.r[k] /= 4.0;
                format!("S_{k} = {:e}", case.r[k])
            }
            Barrier::Extension(k) => {
                let r_max = case.links[k].r_max;
                case.r[k] = r_max - (r_max - case.r[k]) / 4.0;
                format!("Q_{k} = {:e}", r_max - case.r[k])
            }
            Barrier::Obstacle(i) => {
                // Move the centre towards the closest point, a quarter of the clearance left.
                let pose = case.pose(case.theta, &case.r);
                let (cx, cy) = lbcs_model::closest_point(&pose, &case.obstacles[i], case.coverage);
                let o = &mut case.obstacles[i];
                let (dx, dy) = (o.ox - cx, o.oy - cy);
                let d = dx.hypot(dy);
                let clearance = (d - o.ro) / 4.0;
                let target = o.ro + clearance;
                (o.ox, o.oy) = (cx + dx * target / d, cy + dy * target / d);
                format!("obstacle {i} clearance ≈ {clearance:e}")
            }
        };
        let value = controller(&case).value(case.theta, &case.r).map_err(|e| {
            TestCaseError::fail(format!(
                "approaching {barrier:?}: left the domain at step {step} ({what}): {e}; \
                 L reached {last:e}, L₀ = {l0:e}"
            ))
        })?;
        prop_assert!(
            value.is_finite() && value > 0.0,
            "approaching {barrier:?} ({what}): L = {value:e}"
        );
        last = value;
        if value > bound {
            return Ok(());
        }
    }
    Err(TestCaseError::fail(format!(
        "approaching {barrier:?}: L = {last:e} stayed below 1e6·L₀ = {bound:e}"
    )))
}

fn check_every_growth(case: &Case) -> Result<(), TestCaseError> {
    for k in 0..case.n() {
        check_growth(case, Barrier::Retraction(k))?;
        check_growth(case, Barrier::Extension(k))?;
    }
    for i in 0..case.obstacles.len() {
        check_growth(case, Barrier::Obstacle(i))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The tests, stamped out for each n
// ---------------------------------------------------------------------------------------------

/// Extra states for a batch: the case's, then `draws` mapped onto the case's links, as fractions
/// of `r_max` in [−0.1, 1.1] (so some are outside the domain), plus one non-finite angle, and
/// angles in every quadrant where sine or cosine is ±0 or tiny, which the draws rarely reach.
fn batch_states<const N: usize>(case: &Case, draws: &[(f64, [f64; N])]) -> Vec<(f64, [f64; N])> {
    let r: [f64; N] = case.r.as_slice().try_into().expect("n = N");
    let mut states = vec![(case.theta, r)];
    let quadrants = [
        0.0,
        -0.0,
        1e-300,
        -1e-300,
        FRAC_PI_2,
        PI,
        -FRAC_PI_2,
        1.5 * PI,
        -PI,
    ];
    states.extend(quadrants.map(|theta| (theta, r)));
    for (theta, fractions) in draws {
        let r = std::array::from_fn(|k| fractions[k] * case.links[k].r_max);
        states.push((*theta, r));
    }
    if draws.len() % 3 == 1 {
        states.push((f64::NAN, r));
    }
    states
}

/// The instruction sets to test: all of them (a controller told to use one that this CPU lacks
/// runs the baseline, so this is every path the CPU can take).
const ISAS: [Isa; 2] = [Isa::Baseline, Isa::Avx2Fma];

/// On each instruction set, `Controller::control_batch` gives exactly what `Controller::control`
/// gives, state by state, errors included, and both give the baseline's `control`; so do the
/// `f32` controller and `DynController`. (Compared through `Debug`, which prints every float
/// exactly and NaN as NaN.)
fn check_batch<const N: usize>(
    case: &Case,
    draws: &[(f64, [f64; N])],
) -> Result<(), TestCaseError> {
    let Ok(controller) = Controller::<N>::from_model(&case.model(), case.mu, &case.phi) else {
        return Ok(());
    };
    let states = batch_states(case, draws);
    let baseline = controller.clone().with_isa(Isa::Baseline);
    for isa in ISAS {
        let controller = controller.clone().with_isa(isa);
        prop_assert_eq!(controller.isa(), isa.available_or_baseline());
        let batch = controller.control_batch(&states);
        prop_assert_eq!(batch.len(), states.len());
        let mut count = 0;
        for (got, (theta, r)) in batch.zip(&states) {
            let want = format!("{:?}", controller.control(*theta, r));
            let what = format!("state {count} of {} on {isa:?}", states.len());
            prop_assert_eq!(format!("{got:?}"), want.clone(), "batch, {}", what);
            let on_baseline = format!("{:?}", baseline.control(*theta, r));
            prop_assert_eq!(on_baseline, want, "control against the baseline, {}", what);
            count += 1;
        }
        prop_assert_eq!(count, states.len());
    }
    check_isas_f32_and_dyn(case, &states)
}

/// Both instruction sets give the same bits in `f32` (`Controller<N, f32>::control`) and in
/// `DynController::control`.
fn check_isas_f32_and_dyn<const N: usize>(
    case: &Case,
    states: &[(f64, [f64; N])],
) -> Result<(), TestCaseError> {
    let narrow = Controller::<N, f32>::from_model(&case.model(), case.mu, &case.phi).ok();
    let dynamic = case.dyn_controller();
    for (theta, r) in states {
        let r32 = r.map(|r| r as f32);
        let [on_baseline, on_avx2] = ISAS.map(|isa| {
            let f32_result = narrow
                .clone()
                .map(|c| c.with_isa(isa).control(*theta as f32, &r32));
            let dyn_result = dynamic.clone().with_isa(isa).control(*theta, r);
            (format!("{f32_result:?}"), format!("{dyn_result:?}"))
        });
        prop_assert_eq!(
            &on_avx2.0,
            &on_baseline.0,
            "f32 at θ = {}, r = {:?}",
            theta,
            r
        );
        prop_assert_eq!(
            &on_avx2.1,
            &on_baseline.1,
            "DynController at θ = {}, r = {:?}",
            theta,
            r
        );
    }
    Ok(())
}

/// Property 9: both controllers reject each state of [`batch_states`] exactly when the reference
/// does, with its error: the same barrier and index, and for an obstacle the same `W_i` to
/// rounding (the kernels compute it in another order).
fn check_domain_errors<const N: usize>(
    case: &Case,
    draws: &[(f64, [f64; N])],
) -> Result<(), TestCaseError> {
    let Ok(fixed) = Controller::<N>::from_model(&case.model(), case.mu, &case.phi) else {
        return Ok(());
    };
    let dynamic = case.dyn_controller();
    for (theta, r) in batch_states(case, draws) {
        let want = case.model().check_domain(theta, &r);
        let got = [
            ("Controller::control", fixed.control(theta, &r).map(drop)),
            ("Controller::value", fixed.value(theta, &r).map(drop)),
            (
                "DynController::control",
                dynamic.control(theta, &r).map(drop),
            ),
            ("DynController::value", dynamic.value(theta, &r).map(drop)),
        ];
        for (what, got) in got {
            let same = match (got, want) {
                (
                    Err(DomainError::Obstacle { obstacle, w }),
                    Err(DomainError::Obstacle {
                        obstacle: want_obstacle,
                        w: want_w,
                    }),
                ) => {
                    obstacle == want_obstacle && (w - want_w).abs() <= 1e-12 * want_w.abs().max(1.0)
                }
                _ => format!("{got:?}") == format!("{want:?}"),
            };
            prop_assert!(
                same,
                "{what} at θ = {theta}, r = {r:?}: {got:?}, reference {want:?}"
            );
        }
    }
    Ok(())
}

/// Up to 9 more states for [`check_batch`]: every chunk length, and a partial last chunk.
fn batch_draws<const N: usize>() -> impl Strategy<Value = Vec<(f64, [f64; N])>> {
    proptest::collection::vec(
        (-PI..PI, proptest::array::uniform::<_, N>(-0.1f64..1.1)),
        0..=9,
    )
}

/// The default config: it reads `PROPTEST_CASES` (256 when unset); failures persist in
/// `proptest-regressions/properties.txt` (relative to the package root, cargo test's directory),
/// and every test replays the seeds found there first.
fn config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/properties.txt",
        ))),
        ..ProptestConfig::default()
    }
}

/// Tests for `n` with a generated kernel: the direct kernel call, `Controller<N>` and
/// `DynController`.
macro_rules! generated {
    ($($name:ident: $n:literal => $value_gradient:ident, $value:ident;)*) => {$(
        mod $name {
            use super::*;

            const N: usize = $n;

            /// The generated kernel for `N`, called directly.
            fn kernel(case: &Case) -> Result<Eval, DomainError> {
                call_kernel!(kernels::$value_gradient, case)
            }

            /// The value-only kernel for `N`, called directly.
            fn value_kernel(case: &Case) -> Result<f64, DomainError> {
                let r = case.r.as_slice().try_into().expect("n = N");
                let links: &[Link<f64>; _] = case.links.as_slice().try_into().expect("n = N");
                kernels::$value(case.theta, r, links, &case.globals, |pose: &Pose<f64>| {
                    kernels::obstacle_value_sum(pose, &case.obstacles, case.coverage)
                })
            }

            /// `Controller<N>` for the case's model.
            fn fixed(case: &Case) -> Option<Controller<N>> {
                Controller::<N>::from_model(&case.model(), case.mu, &case.phi).ok()
            }

            proptest! {
                #![proptest_config(config())]

                #[test]
                fn value_matches_the_reference(case in any_case(N)) {
                    case.check()?;
                    check_value(&case, "value kernel", value_kernel(&case)?)?;
                    check_value(&case, "value+gradient kernel", kernel(&case)?.value)?;
                    check_value(&case, "value kernel for any n", any_n_value(&case)?)?;
                    check_value(&case, "DynController", case.dyn_controller().value(case.theta, &case.r)?)?;
                    if let Some(controller) = fixed(&case) {
                        let r: [f64; N] = case.r.as_slice().try_into().unwrap();
                        check_value(&case, "Controller<N>", controller.value(case.theta, &r)?)?;
                    }
                }

                #[test]
                fn gradient_matches_num_dual(case in any_case(N)) {
                    case.check()?;
                    check_against_num_dual(&case, &kernel)?;
                    check_against_num_dual(&case, &dyn_kernel)?;
                    check_against_num_dual(&case, &any_n_kernel)?;
                    check_controllers_agree::<N>(&case)?;
                }

                #[test]
                fn gradient_matches_central_differences(case in ordinary_case(N)) {
                    case.check()?;
                    check_against_differences(&case, &kernel)?;
                    check_against_differences(&case, &any_n_kernel)?;
                }

                #[test]
                fn batch_matches_control_bit_for_bit(case in any_case(N), draws in batch_draws::<N>()) {
                    case.check()?;
                    check_batch::<N>(&case, &draws)?;
                }

                #[test]
                fn l_dot_is_the_rate_of_l_along_the_controls(case in ordinary_case(N)) {
                    case.check()?;
                    check_dyn_rates(&case)?;
                    if let Some(controller) = fixed(&case) {
                        let r: [f64; N] = case.r.as_slice().try_into().unwrap();
                        let out = controller.control(case.theta, &r)?;
                        let eval = Eval { value: out.scalars.value, d_theta: out.scalars.d_theta, d_r: out.d_r.to_vec() };
                        let rates = Rates { omega: out.scalars.omega, v: out.v.to_vec(), l_dot: out.scalars.l_dot };
                        check_rates(&case, &eval, &rates)?;
                    }
                }

                #[test]
                fn rotation_leaves_l_and_its_gradient_unchanged(
                    case in ordinary_case(N),
                    angle in -PI..PI,
                ) {
                    case.check()?;
                    check_rotation(&case, angle, &kernel)?;
                }

                #[test]
                fn l_grows_without_bound_at_every_barrier(case in ordinary_case(N)) {
                    case.check()?;
                    check_every_growth(&case)?;
                }
            }
        }
    )*};
}

/// Tests for `n > N_MAX`: the kernels for any `n`, called directly and through `Controller<N>`
/// and `DynController`.
macro_rules! above_n_max {
    ($($name:ident: $n:literal;)*) => {$(
        mod $name {
            use super::*;

            const N: usize = $n;

            #[test]
            fn is_above_n_max() {
                assert!(N > lbcs::N_MAX);
            }

            /// `Controller<N>` for the case's model.
            fn fixed(case: &Case) -> Option<Controller<N>> {
                Controller::<N>::from_model(&case.model(), case.mu, &case.phi).ok()
            }

            proptest! {
                #![proptest_config(config())]

                #[test]
                fn value_matches_the_reference(case in any_case(N)) {
                    case.check()?;
                    check_value(&case, "value kernel for any n", any_n_value(&case)?)?;
                    check_value(&case, "DynController", case.dyn_controller().value(case.theta, &case.r)?)?;
                    check_value(&case, "DynController::control", dyn_kernel(&case)?.value)?;
                    if let Some(controller) = fixed(&case) {
                        let r: [f64; N] = case.r.as_slice().try_into().unwrap();
                        check_value(&case, "Controller<N>", controller.value(case.theta, &r)?)?;
                    }
                }

                #[test]
                fn gradient_matches_num_dual(case in any_case(N)) {
                    case.check()?;
                    check_against_num_dual(&case, &any_n_kernel)?;
                    check_against_num_dual(&case, &dyn_kernel)?;
                    check_controllers_agree::<N>(&case)?;
                }

                #[test]
                fn gradient_matches_central_differences(case in ordinary_case(N)) {
                    case.check()?;
                    check_against_differences(&case, &any_n_kernel)?;
                }

                #[test]
                fn batch_matches_control_bit_for_bit(case in any_case(N), draws in batch_draws::<N>()) {
                    case.check()?;
                    check_batch::<N>(&case, &draws)?;
                }

                #[test]
                fn domain_errors_match_the_reference(case in any_case(N), draws in batch_draws::<N>()) {
                    case.check()?;
                    check_domain_errors::<N>(&case, &draws)?;
                }

                #[test]
                fn l_dot_is_the_rate_of_l_along_the_controls(case in ordinary_case(N)) {
                    case.check()?;
                    check_dyn_rates(&case)?;
                }

                #[test]
                fn rotation_leaves_l_and_its_gradient_unchanged(
                    case in ordinary_case(N),
                    angle in -PI..PI,
                ) {
                    case.check()?;
                    check_rotation(&case, angle, &any_n_kernel)?;
                }

                #[test]
                fn l_grows_without_bound_at_every_barrier(case in ordinary_case(N)) {
                    case.check()?;
                    check_every_growth(&case)?;
                }
            }
        }
    )*};
}

generated! {
    n1: 1 => value_gradient_1, value_1;
    n2: 2 => value_gradient_2, value_2;
    n3: 3 => value_gradient_3, value_3;
    n4: 4 => value_gradient_4, value_4;
    n5: 5 => value_gradient_5, value_5;
    n6: 6 => value_gradient_6, value_6;
    n7: 7 => value_gradient_7, value_7;
    n8: 8 => value_gradient_8, value_8;
    n9: 9 => value_gradient_9, value_9;
    n10: 10 => value_gradient_10, value_10;
    n11: 11 => value_gradient_11, value_11;
    n12: 12 => value_gradient_12, value_12;
    n13: 13 => value_gradient_13, value_13;
    n14: 14 => value_gradient_14, value_14;
    n15: 15 => value_gradient_15, value_15;
    n16: 16 => value_gradient_16, value_16;
}

above_n_max! {
    n17: 17;
    n18: 18;
    n19: 19;
    n20: 20;
    n21: 21;
    n22: 22;
    n23: 23;
    n24: 24;
    n25: 25;
    n26: 26;
    n27: 27;
    n28: 28;
    n29: 29;
    n30: 30;
    n31: 31;
    n32: 32;
    n33: 33;
    n34: 34;
    n35: 35;
    n36: 36;
    n37: 37;
    n38: 38;
    n39: 39;
    n40: 40;
}

#[test]
fn every_generated_n_is_stamped_out() {
    // `generated!` lists 1..=16; a larger N_MAX would leave kernels untested here.
    assert_eq!(
        lbcs::N_MAX,
        16,
        "extend generated! and above_n_max! to the new N_MAX"
    );
}

// ---------------------------------------------------------------------------------------------
// The strategy covers what it promises
// ---------------------------------------------------------------------------------------------

#[test]
fn the_strategy_covers_every_regime_mode_and_barrier() {
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    let strategy = any_case(3);
    let (mut regimes, mut modes, mut near, mut obstacle_counts) = (
        std::collections::BTreeSet::new(),
        std::collections::BTreeSet::new(),
        0,
        std::collections::BTreeSet::new(),
    );
    for _ in 0..500 {
        let case = strategy.new_tree(&mut runner).unwrap().current();
        case.check().unwrap_or_else(|e| panic!("{e}: {case:#?}"));
        for &r in &case.regimes {
            regimes.insert(format!("{r:?}"));
        }
        modes.insert(case.coverage);
        obstacle_counts.insert(case.obstacles.len());
        near += usize::from(case.near_barrier);
    }
    assert_eq!(regimes.len(), 3, "{regimes:?}");
    assert_eq!(modes.len(), 2);
    assert_eq!(obstacle_counts.len(), 7, "q = 0..=6: {obstacle_counts:?}");
    assert!(
        (50..450).contains(&near),
        "{near} of 500 cases near a barrier"
    );
}

// ---------------------------------------------------------------------------------------------
// Property 6: the oracle through the fixed-N path
// ---------------------------------------------------------------------------------------------

macro_rules! oracle_fixed_n {
    ($($n:literal => $value_gradient:ident),*) => {
        #[test]
        fn oracle_through_the_fixed_n_kernels_and_controllers() {
            use common::{assert_oracle, cases, num};
            let mut through_controller = 0;
            for case in cases() {
                let (e, noise) = (&case.expected, &case.float64_noise);
                let id = &case.id;
                let (links, globals, obstacles) = (case.links(), case.globals(), case.obstacles());
                let (theta, r) = (case.state.theta, case.state.r.as_slice());
                let sum = |pose: &Pose<f64>| obstacle_sum(pose, &obstacles, Coverage::Prismatic);
                let model = lbcs::Model { links: &links, globals: &globals, obstacles: &obstacles, coverage: Coverage::Prismatic };
                match case.n {
                    $($n => {
                        // The generated kernel, called directly.
                        let g = kernels::$value_gradient(
                            theta,
                            r.try_into().unwrap(),
                            <&[Link<f64>; _]>::try_from(links.as_slice()).unwrap(),
                            &globals,
                            sum,
                        )
                        .unwrap_or_else(|err| panic!("{id}: {err}"));
                        assert_oracle(id, "L (kernel)", g.value, num(&e.l), noise.l);
                        assert_oracle(id, "∂L/∂θ (kernel)", g.d_theta, num(&e.dl_dtheta), noise.dl_dtheta);
                        for k in 0..$n {
                            assert_oracle(id, &format!("∂L/∂r_{k} (kernel)"), g.d_r[k], num(&e.dl_dr[k]), noise.dl_dr[k]);
                        }
                        // Controller<N>, built from the model (many oracle cases are not whole
                        // valid scenarios: their targets are out of reach).
                        {
                            let controller = Controller::<$n>::from_model(&model, case.params.mu, &case.params.phi)
                                .unwrap_or_else(|err| panic!("{id}: {err}"));
                            through_controller += 1;
                            let out = controller
                                .control(theta, r.try_into().unwrap())
                                .unwrap_or_else(|err| panic!("{id}: {err}"));
                            let s = out.scalars;
                            assert_oracle(id, "L (Controller<N>)", s.value, num(&e.l), noise.l);
                            assert_oracle(id, "∂L/∂θ (Controller<N>)", s.d_theta, num(&e.dl_dtheta), noise.dl_dtheta);
                            assert_oracle(id, "ω (Controller<N>)", s.omega, num(&e.omega), case.params.mu * noise.dl_dtheta);
                            assert_oracle(id, "L̇ (Controller<N>)", s.l_dot, num(&e.ldot), noise.ldot);
                            for k in 0..$n {
                                assert_oracle(id, &format!("∂L/∂r_{k} (Controller<N>)"), out.d_r[k], num(&e.dl_dr[k]), noise.dl_dr[k]);
                                assert_oracle(id, &format!("v_{k} (Controller<N>)"), out.v[k], num(&e.v[k]), case.params.phi[k] * noise.dl_dr[k]);
                            }
                            let value = controller.value(theta, r.try_into().unwrap()).unwrap();
                            assert_oracle(id, "L (Controller<N>::value)", value, num(&e.l), noise.l);
                        }
                    })*
                    n => panic!("{id}: the oracle has n = {n}, expected 1..=4"),
                }
            }
            assert_eq!(through_controller, 400, "every oracle case goes through Controller<N>");
        }
    };
}

oracle_fixed_n!(1 => value_gradient_1, 2 => value_gradient_2, 3 => value_gradient_3, 4 => value_gradient_4);

// ---------------------------------------------------------------------------------------------
// Property 7: the suite catches a dropped derivative term
// ---------------------------------------------------------------------------------------------

/// Runs `property` over `strategy` with a deterministic runner and asserts that it fails, with a
/// failure of the property itself (not of the strategy's own guard).
fn assert_caught(
    name: &str,
    strategy: BoxedStrategy<Case>,
    property: impl Fn(&Case) -> Result<(), TestCaseError>,
    expect: &str,
) {
    let config = Config {
        cases: 256,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    match runner.run(&strategy, |case| {
        case.check()?;
        property(&case)
    }) {
        Err(TestError::Fail(reason, case)) => {
            let reason = reason.to_string();
            assert!(
                reason.contains(expect),
                "{name}: failed, but not by the comparison ({reason}); case {case:#?}"
            );
        }
        Err(other) => panic!("{name}: {other}"),
        Ok(()) => panic!("{name}: the mutant passed {} cases", 256),
    }
}

/// A wrong kernel for `n = 3`, made by hand from the real one: it drops one term of the gradient.
/// These prove that properties 2 and 3 catch such errors; the generator's own mutants
/// (the test crate `lbcs_mutants`) are tested below.
fn hand_mutant(case: &Case, drop: Barrier) -> Result<Eval, DomainError> {
    let mut g = call_kernel!(kernels::value_gradient_3, case)?;
    let pose = case.pose(case.theta, &case.r);
    let h = lbcs_model::attraction(&pose, &case.globals);
    match drop {
        // Drop H·∂(Σ β/W)/∂R from every ∂L/∂r_k.
        Barrier::Obstacle(_) => {
            let sum = obstacle_sum(&pose, &case.obstacles, case.coverage)?;
            for d in &mut g.d_r {
                *d -= h * sum.d_prismatic;
            }
        }
        // Drop H·γ_k/Q_k² from ∂L/∂r_k.
        Barrier::Extension(k) => {
            let q = case.links[k].r_max - case.r[k];
            g.d_r[k] -= h * case.links[k].gamma / (q * q);
        }
        // Drop −H·Υ_k/S_k² from ∂L/∂r_k.
        Barrier::Retraction(k) => {
            g.d_r[k] += h * case.links[k].upsilon / (case.r[k] * case.r[k]);
        }
    }
    Ok(g)
}

#[test]
fn properties_2_and_3_catch_hand_made_mutants() {
    for drop in [
        Barrier::Obstacle(0),
        Barrier::Extension(0),
        Barrier::Retraction(2),
    ] {
        let mutant = move |case: &Case| hand_mutant(case, drop);
        assert_caught(
            &format!("{drop:?} vs num-dual"),
            any_case(3),
            |case| check_against_num_dual(case, &mutant),
            "gradient vs num-dual",
        );
        assert_caught(
            &format!("{drop:?} vs central differences"),
            ordinary_case(3),
            |case| check_against_differences(case, &mutant),
            "gradient vs central differences",
        );
    }
}

/// `Σ β_i/W_i` and its partials by a given obstacle kernel, in obstacle order, failing at the first
/// obstacle that the arm touches: the runtime's obstacle sum with the kernel as a parameter.
fn obstacle_sum_by(
    kernel: fn(&Pose<f64>, &Obstacle<f64>) -> ObstacleTerm,
    pose: &Pose<f64>,
    obstacles: &[Obstacle<f64>],
) -> Result<ObstacleSum, DomainError> {
    obstacles
        .iter()
        .enumerate()
        .try_fold(ObstacleSum::default(), |sum, (obstacle, o)| {
            let term = kernel(pose, o);
            if term.clearance > 0.0 {
                Ok(sum.plus(&term))
            } else {
                Err(DomainError::Obstacle {
                    obstacle,
                    w: term.clearance,
                })
            }
        })
}

/// The kernels for any `n`, with one of the two parts of `∂L/∂r_k = ∂L/∂R + H·ℓ_k'` dropped:
/// the common part (`common`) or the link's own.
fn any_n_mutant(case: &Case, common: bool) -> Result<Eval, DomainError> {
    let mut g = any_n_kernel(case)?;
    let terms: Vec<_> = case
        .r
        .iter()
        .zip(&case.links)
        .map(|(&r, link)| kernels::link_barrier_term(r, link))
        .collect();
    let prismatic = case.r.iter().sum();
    let link_sum = terms.iter().map(|term| term.value).sum();
    let pose = kernels::pose_value_gradient(
        case.theta,
        prismatic,
        link_sum,
        &case.globals,
        |pose: &Pose<f64>| obstacle_sum(pose, &case.obstacles, case.coverage),
    )?;
    for (d, term) in g.d_r.iter_mut().zip(&terms) {
        *d -= if common {
            pose.d_prismatic
        } else {
            pose.d_link_sum * term.d_r
        };
    }
    Ok(g)
}

/// Properties 2 and 3 catch each part of the gradient for any `n` dropped, above `N_MAX`.
#[test]
fn properties_2_and_3_catch_a_wrong_gradient_for_any_n() {
    const N: usize = 20;
    const { assert!(lbcs::N_MAX < N) };
    for common in [true, false] {
        let mutant = move |case: &Case| any_n_mutant(case, common);
        assert_caught(
            &format!("any n without the common part = {common}, vs num-dual"),
            any_case(N),
            |case| check_against_num_dual(case, &mutant),
            "gradient vs num-dual",
        );
        assert_caught(
            &format!("any n without the common part = {common}, vs central differences"),
            ordinary_case(N),
            |case| check_against_differences(case, &mutant),
            "gradient vs central differences",
        );
    }
}

/// The generator's own mutants (`lbcs_codegen::mutants`, generated into the test crate
/// `lbcs_mutants`): each drops one term of the derivative, and properties 2 and 3 must both catch
/// each one, on the same strategies as the real kernels.
#[test]
fn properties_2_and_3_catch_the_generator_mutants() {
    use lbcs_mutants as mutants;

    let obstacle_sum_prismatic =
        |case: &Case| call_kernel!(mutants::obstacle_sum_prismatic::value_gradient_3, case);
    let obstacle_sum_theta =
        |case: &Case| call_kernel!(mutants::obstacle_sum_theta::value_gradient_3, case);
    let first_link_barrier =
        |case: &Case| call_kernel!(mutants::first_link_barrier::value_gradient_3, case);
    // The obstacle mutant enters through the obstacle sum: the real per-n kernel, fed by a local
    // loop over the mutant obstacle kernel (prismatic coverage, so the strategy fixes that mode).
    let obstacle_theta_first_term = |case: &Case| {
        call_kernel!(
            kernels::value_gradient_3,
            case,
            |pose: &Pose<f64>, obstacles: &[Obstacle<f64>], coverage: Coverage| {
                assert_eq!(coverage, Coverage::Prismatic);
                obstacle_sum_by(
                    mutants::obstacle_theta_first_term::obstacle_prismatic,
                    pose,
                    obstacles,
                )
            }
        )
    };
    let mutants: [(&str, Kernel<'_>, Option<Coverage>); 4] = [
        ("obstacle_sum_prismatic", &obstacle_sum_prismatic, None),
        ("obstacle_sum_theta", &obstacle_sum_theta, None),
        ("first_link_barrier", &first_link_barrier, None),
        (
            "obstacle_theta_first_term",
            &obstacle_theta_first_term,
            Some(Coverage::Prismatic),
        ),
    ];
    for (name, mutant, coverage) in mutants {
        assert_caught(
            &format!("{name} vs num-dual"),
            case_strategy(3, true, coverage),
            |case| check_against_num_dual(case, mutant),
            "gradient vs num-dual",
        );
        assert_caught(
            &format!("{name} vs central differences"),
            case_strategy(3, false, coverage),
            |case| check_against_differences(case, mutant),
            "gradient vs central differences",
        );
    }
    // The local obstacle loop is faithful: with the real obstacle kernel it passes.
    let faithful = |case: &Case| {
        call_kernel!(
            kernels::value_gradient_3,
            case,
            |pose: &Pose<f64>, obstacles: &[Obstacle<f64>], _| obstacle_sum_by(
                kernels::obstacle_prismatic,
                pose,
                obstacles
            )
        )
    };
    let mut runner = TestRunner::new_with_rng(
        Config {
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    runner
        .run(&case_strategy(3, true, Some(Coverage::Prismatic)), |case| {
            check_against_num_dual(&case, &faithful)
        })
        .unwrap();
}

proptest! {
    #![proptest_config(config())]

    /// An obstacle term in the frame of θ's quarter turn (the arm at the residual angle, the
    /// obstacle turned back) has the bits of the same term in the plane's frame, in every quadrant
    /// and for both coverage modes, its partials included: the obstacle sums rely on it.
    #[test]
    fn obstacle_terms_in_the_quarter_frame_have_the_same_bits(
        theta in -20.0..20.0_f64,
        (base, prismatic) in (0.1..5.0_f64, 0.1..5.0_f64),
        (ox, oy, ro) in (-10.0..10.0_f64, -10.0..10.0_f64, 0.01..1.0_f64),
    ) {
        let quarter = lbcs::trig::quarter_turn(theta);
        let (sin, cos) = quarter.sin_cos();
        let pose = Pose { cos, sin, base, prismatic, quarter };
        let plain = Pose { quarter: lbcs::QuarterTurn::none(cos, sin), ..pose };
        let obstacle = Obstacle { ox, oy, ro, beta: 0.3 };
        let turned = kernels::in_quarter_frame(&pose, &obstacle);
        for coverage in Coverage::ALL {
            let want = kernels::obstacle_term(coverage, &plain, &obstacle);
            let got = kernels::obstacle_term(coverage, &pose.in_quarter_frame(), &turned);
            let bits = |t: &ObstacleTerm| {
                [t.clearance, t.value, t.d_theta, t.d_prismatic].map(f64::to_bits)
            };
            prop_assert_eq!(bits(&got), bits(&want), "{:?} at θ = {}", coverage, theta);
        }
    }
}
