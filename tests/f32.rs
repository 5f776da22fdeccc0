//! The single-precision path: `trig::sin_cos_f32` against f64, and the generated kernel in f32
//! against the same kernel in f64, within a bound derived from the conditioning of `L`.
//!
//! **The bound.** With `u = 2⁻²⁴`, each f32 operation is exact times `(1 + δ)`, `|δ| ≤ u`, and the
//! inputs are rounded once. `L = H·B` with `H = ½(Δx² + Δy²)`, `Δx = x − a`, `Δy = y − b`, and
//! `B = α + Σ γ_k/Q_k + Σ Υ_k/S_k + Σ β_i/W_i`, every term of `B` positive. To first order:
//!
//! * `x = cos θ·(l + R)` has relative error `≤ (n + 5)u` (the sum `R` of `n` terms, `sin_cos` to
//!   2 ulp, one product); `Δx` then has `≤ (n + 6)u·(|x| + |a|)/|Δx|`, and `H` has
//!   `≤ 2(n + 7)u·κ_H` with `κ_H = ((|x| + |a|)|Δx| + (|y| + |b|)|Δy|)/(Δx² + Δy²)`;
//! * `γ_k/Q_k` has `≤ u(r_max + r)/Q_k + 2u = u·κ_Qk + 2u`; `β_i/W_i` has `≤ (n + 10)u·κ_W` with
//!   `κ_W = (d²(1 + 2κ_d) + ρ²)/(d² − ρ²)` (d the distance from the covered arm to the centre,
//!   whose components in the arm's frame, `across = o_y cos θ − o_x sin θ` and the gap along
//!   the arm, are differences: `κ_d = (|gap|·T_gap + |across|·T_across)/d²`, `T` the sums of
//!   their terms' sizes, so that an arm passing close to a centre far from the base, where
//!   `across` cancels, has `κ_d ≫ 1`); a sum of positive terms adds `≤ (2n + q)u` to the worst
//!   of them;
//! * so `|L₃₂ − L₆₄| ≤ u·|L|·(2(n + 7)κ_H + max κ_Qk + (n + 10)κ_W + 3n + 8)`, doubled for the
//!   second-order terms and the f64 reference's own error ([`value_bound`]).
//!
//! Each partial derivative is a sum of terms, each at most `|L|/m` with the margin
//! `m = min(|Δ|/2, Q_k, S_k, W_i/d_i)/(1 + l + R)` (for instance `∂H/∂r ≤ 2H/|Δ|`,
//! `∂(γ/Q)/∂r = (γ/Q)/Q`); a term's relative error is that of `L` plus the same again for the
//! extra factor, so `|∂L₃₂ − ∂L₆₄| ≤ 2·value_bound/m` ([`gradient_bound`]).

use lbcs::kernels::{self, ObstacleSum};
use lbcs::trig::{POLYNOMIAL_RANGE, POLYNOMIAL_RANGE_F32, sin_cos_f32};
use lbcs::{
    Controller, Coverage, DomainError, Globals, Link, Model, Obstacle, ParameterError, Pose,
};
use proptest::prelude::*;

const U: f64 = 1.0 / 16_777_216.0; // 2⁻²⁴
const N: usize = 3;

/// The spacing of f32 at `|x|`.
fn ulp32(x: f32) -> f64 {
    let magnitude = x.abs();
    f64::from(f32::from_bits(magnitude.to_bits() + 1) - magnitude)
}

/// One state and model in f64, far enough inside the domain that the f32 rounding of the inputs
/// cannot cross a barrier.
#[derive(Clone, Debug)]
struct Case {
    theta: f64,
    r: [f64; N],
    links: [Link<f64>; N],
    globals: Globals<f64>,
    obstacle: Obstacle<f64>,
}

fn case() -> impl Strategy<Value = Case> {
    (
        -3.0..3.0f64,
        prop::array::uniform3(0.001..0.999f64),
        prop::array::uniform3((0.5..2.0f64, 1e-4..1e-1f64, 1e-4..1e-1f64)),
        (0.2..1.0f64, 0.1..2.0f64, -3.0..3.0f64, -3.0..3.0f64),
        (-4.0..4.0f64, -4.0..4.0f64, 0.05..0.5f64, 1e-3..1e-1f64),
    )
        .prop_map(|(theta, fraction, links, globals, obstacle)| {
            let links = links.map(|(r_max, gamma, upsilon)| Link {
                r_max,
                gamma,
                upsilon,
            });
            let r = [0, 1, 2].map(|k| fraction[k] * links[k].r_max);
            let (base, alpha, a, b) = globals;
            let (ox, oy, ro, beta) = obstacle;
            Case {
                theta,
                r,
                links,
                globals: Globals { base, alpha, a, b },
                obstacle: Obstacle { ox, oy, ro, beta },
            }
        })
}

/// `L` and its gradient from the generated kernel, one obstacle with whole-arm coverage, in `S`.
fn evaluate<S: kernels::Real>(case: &Case, to: impl Fn(f64) -> S) -> Option<(S, S, [S; N])> {
    let link = |l: &Link<f64>| Link {
        r_max: to(l.r_max),
        gamma: to(l.gamma),
        upsilon: to(l.upsilon),
    };
    let g = &case.globals;
    let o = &case.obstacle;
    let obstacle = Obstacle {
        ox: to(o.ox),
        oy: to(o.oy),
        ro: to(o.ro),
        beta: to(o.beta),
    };
    let globals = Globals {
        base: to(g.base),
        alpha: to(g.alpha),
        a: to(g.a),
        b: to(g.b),
    };
    let sum = |pose: &Pose<S>| {
        let term = kernels::obstacle_whole_arm(pose, &obstacle);
        Ok::<_, ()>(ObstacleSum {
            value: term.value,
            d_theta: term.d_theta,
            d_prismatic: term.d_prismatic,
        })
    };
    let out = kernels::value_gradient_3(
        to(case.theta),
        &case.r.map(&to),
        &case.links.each_ref().map(link),
        &globals,
        sum,
    )
    .ok()?;
    Some((out.value, out.d_theta, out.d_r))
}

/// The conditioning of the case, in f64: `(κ_H, max κ_Qk, κ_W, margin m)`, or `None` outside
/// the region where first-order analysis holds (within 1e-3 of a barrier or the target).
fn conditioning(case: &Case) -> Option<(f64, f64, f64, f64)> {
    let g = &case.globals;
    let reach = g.base + case.r.iter().sum::<f64>();
    let (sin, cos) = case.theta.sin_cos();
    let (x, y) = (cos * reach, sin * reach);
    let (dx, dy) = (x - g.a, y - g.b);
    let h2 = dx * dx + dy * dy;
    let kappa_h = ((x.abs() + g.a.abs()) * dx.abs() + (y.abs() + g.b.abs()) * dy.abs()) / h2;
    let mut kappa_q: f64 = 1.0;
    let mut margin = h2.sqrt() / 2.0;
    for (r, link) in case.r.iter().zip(&case.links) {
        let q = link.r_max - r;
        kappa_q = kappa_q.max((link.r_max + r) / q);
        margin = margin.min(q).min(*r);
    }
    let o = &case.obstacle;
    // Distance from the centre to the segment from the base to the end effector, by its
    // components in the arm's frame, and the cancellation in each.
    let (along, across) = (o.ox * cos + o.oy * sin, o.oy * cos - o.ox * sin);
    let nearest = along.clamp(0.0, reach);
    let gap = along - nearest;
    let d = gap.hypot(across);
    let across_terms = (o.ox * sin).abs() + (o.oy * cos).abs();
    let gap_terms = (o.ox * cos).abs() + (o.oy * sin).abs() + nearest;
    let kappa_d = ((gap.abs() * gap_terms + across.abs() * across_terms) / (d * d)).max(1.0);
    let w = 0.5 * (d * d - o.ro * o.ro);
    let kappa_w = (d * d * (1.0 + 2.0 * kappa_d) + o.ro * o.ro) / (d * d - o.ro * o.ro);
    margin = margin.min(w / d);
    (margin > 1e-3 && w > 1e-3).then_some((kappa_h, kappa_q, kappa_w, margin / (1.0 + reach)))
}

/// The error of `sin_cos_f32(x)` against f64's `sin_cos`, in f32 ulps of `max(|value|, 1/16)`.
fn sin_cos_f32_error(x: f32) -> f64 {
    let (sin, cos) = sin_cos_f32(x);
    let (sin64, cos64) = f64::from(x).sin_cos();
    let error = |ours: f32, exact: f64| {
        (f64::from(ours) - exact).abs() / ulp32(exact.abs().max(1.0 / 16.0) as f32)
    };
    error(sin, sin64).max(error(cos, cos64))
}

/// Every 31st f32 of `[0, 4π]`, both signs (about 3.5 million arguments): the worst error is under
/// 2 ulp (1.54 measured over the whole range, sampled every 13th f32).
#[test]
fn sin_cos_f32_is_within_two_ulp_over_two_turns() {
    let top = (4.0 * std::f32::consts::PI).to_bits();
    let worst = (0..=top / 31)
        .map(|i| f32::from_bits(31 * i))
        .flat_map(|x| [x, -x])
        .map(sin_cos_f32_error)
        .fold(0.0, f64::max);
    assert!(worst <= 2.0, "worst {worst} ulp");
    assert!(
        worst > 1.0,
        "the sweep reaches the polynomials' worst cases ({worst} ulp)"
    );
}

/// The derived bound on `|L₃₂ − L₆₄|` (module doc).
fn value_bound(value: f64, (kappa_h, kappa_q, kappa_w, _): (f64, f64, f64, f64)) -> f64 {
    let n = N as f64;
    2.0 * U
        * value.abs()
        * (2.0 * (n + 7.0) * kappa_h + kappa_q + (n + 10.0) * kappa_w + 3.0 * n + 8.0)
}

/// The derived bound on each `|∂L₃₂ − ∂L₆₄|` (module doc).
fn gradient_bound(value: f64, conditioning: (f64, f64, f64, f64)) -> f64 {
    2.0 * value_bound(value, conditioning) / conditioning.3
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4096, failure_persistence: None, ..ProptestConfig::default() })]

    /// Computed in f32: within 2 ulp of `max(|value|, 1/16)` of f64's `sin_cos` (module doc of
    /// `trig::sin_cos_f32`).
    #[test]
    fn sin_cos_f32_is_within_two_ulp(x in -POLYNOMIAL_RANGE_F32..POLYNOMIAL_RANGE_F32) {
        prop_assert!(sin_cos_f32_error(x) <= 2.0, "x = {x:e}: {} ulp", sin_cos_f32_error(x));
    }

    /// Beyond its range, `sin_cos_f32` rounds the f64 `sin_cos`: within 1 ulp.
    #[test]
    fn sin_cos_f32_beyond_its_range_is_within_one_ulp(
        x in POLYNOMIAL_RANGE_F32..(POLYNOMIAL_RANGE as f32),
        negative: bool,
    ) {
        let x = if negative { -x } else { x };
        let (sin, cos) = sin_cos_f32(x);
        let (sin64, cos64) = f64::from(x).sin_cos();
        prop_assert!((f64::from(sin) - sin64).abs() <= ulp32(sin64 as f32), "sin {x}");
        prop_assert!((f64::from(cos) - cos64).abs() <= ulp32(cos64 as f32), "cos {x}");
    }

    /// The f32 kernel agrees with the f64 kernel within the derived bound, for `L` and each
    /// partial derivative.
    #[test]
    fn f32_kernel_is_within_the_derived_bound(case in case()) {
        let Some(conditioning) = conditioning(&case) else { return Ok(()) };
        let (Some(wide), Some(narrow)) = (evaluate(&case, |x| x), evaluate(&case, |x| x as f32))
        else {
            return Ok(());
        };
        let (value, d_theta, d_r) = wide;
        let bound = value_bound(value, conditioning);
        prop_assert!((f64::from(narrow.0) - value).abs() <= bound, "L {} vs {value}, bound {bound}", narrow.0);
        let bound = gradient_bound(value, conditioning);
        let pairs = std::iter::once((narrow.1, d_theta)).chain(narrow.2.into_iter().zip(d_r));
        for (k, (ours, reference)) in pairs.enumerate() {
            prop_assert!(
                (f64::from(ours) - reference).abs() <= bound,
                "partial {k}: {ours} vs {reference}, bound {bound:e}"
            );
        }
    }
}

/// The bound is not vacuous: at a well-conditioned state the f32 kernel is far inside it, and
/// the bound itself is a few thousand ulps at most.
#[test]
fn the_bound_is_tight_enough_to_mean_something() {
    let case = Case {
        theta: 0.3,
        r: [0.5, 0.5, 0.5],
        links: [Link {
            r_max: 1.0,
            gamma: 0.01,
            upsilon: 0.01,
        }; N],
        globals: Globals {
            base: 0.5,
            alpha: 0.5,
            a: -1.0,
            b: 1.5,
        },
        obstacle: Obstacle {
            ox: 3.0,
            oy: -3.0,
            ro: 0.2,
            beta: 0.01,
        },
    };
    let conditioning = conditioning(&case).unwrap();
    let (value, ..) = evaluate(&case, |x| x).unwrap();
    let bound = value_bound(value, conditioning);
    assert!(bound < 1e-4 * value, "bound {bound:e} for L = {value}");
    let narrow = evaluate(&case, |x| x as f32).unwrap();
    assert!((f64::from(narrow.0) - value).abs() < bound / 4.0);
}

/// An arm passing 0.09 from the centre of an obstacle 2.5 from the base: `across` is the
/// difference of two terms near 1.2, so f32 loses about 5 bits there. The bound without that
/// cancellation (`κ_W = (d² + ρ²)/(d² − ρ²)`) was 1.13e-3 against an error of 1.25e-3.
#[test]
fn an_arm_passing_close_to_a_far_centre_is_within_the_bound() {
    let link = |r_max| Link {
        r_max,
        gamma: 1e-4,
        upsilon: 1e-4,
    };
    let case = Case {
        theta: 2.5348345001783796,
        r: [1.6195152078149475, 1.332643761162412, 0.3718049177728506],
        links: [
            link(1.8322090060099647),
            link(1.4213108175180196),
            link(0.5),
        ],
        globals: Globals {
            base: 0.2,
            alpha: 0.1,
            a: 0.0,
            b: 0.0,
        },
        obstacle: Obstacle {
            ox: -2.0128510018346724,
            oy: 1.5116789673427877,
            ro: 0.05,
            beta: 0.05267957285707907,
        },
    };
    let conditioning = conditioning(&case).unwrap();
    let (value, ..) = evaluate(&case, |x| x).unwrap();
    let narrow = evaluate(&case, |x| x as f32).unwrap();
    let error = (f64::from(narrow.0) - value).abs();
    assert!(error > 1e-3, "the case still cancels: {error:e}");
    assert!(error <= value_bound(value, conditioning));
}

/// Most generated cases are checked, not skipped as ill-conditioned or outside the domain.
#[test]
fn most_cases_are_checked() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strategy = case();
    let checked = (0..1000)
        .filter(|_| {
            let case = strategy.new_tree(&mut runner).unwrap().current();
            conditioning(&case).is_some() && evaluate(&case, |x| x as f32).is_some()
        })
        .count();
    assert!(checked > 500, "{checked} of 1000 checked");
}

/// Gains of the control law: `μ` and `φ_k`.
fn gains() -> impl Strategy<Value = (f64, [f64; N])> {
    (0.1..2.0f64, prop::array::uniform3(0.1..2.0f64))
}

/// The f64 and f32 controllers of a case, with whole-arm coverage.
fn controllers(case: &Case, (mu, phi): (f64, [f64; N])) -> (Controller<N>, Controller<N, f32>) {
    let obstacles = [case.obstacle];
    let model = Model {
        links: &case.links,
        globals: &case.globals,
        obstacles: &obstacles,
        coverage: Coverage::WholeArm,
    };
    let wide = Controller::<N>::from_model(&model, mu, &phi).unwrap();
    let narrow = Controller::<N, f32>::from_model(&model, mu, &phi).unwrap();
    (wide, narrow)
}

/// Which barrier a domain error names (its values differ between the precisions).
fn barrier(error: &DomainError) -> (&'static str, usize) {
    match *error {
        DomainError::Retraction { link, .. } => ("retraction", link),
        DomainError::Extension { link, .. } => ("extension", link),
        DomainError::Obstacle { obstacle, .. } => ("obstacle", obstacle),
        DomainError::Angle { .. } => ("angle", 0),
        DomainError::LinkCount { .. } => ("link count", 0),
        _ => ("not finite", 0),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2048, failure_persistence: None, ..ProptestConfig::default() })]

    /// `Controller::<3, f32>` agrees with `Controller::<3>` within the derived bounds: `L` and
    /// its partials as for the kernel, and the control law on them. With `g` a partial and `e`
    /// its bound, `ω = −μ ∂L/∂θ` and `v_k = −φ_k ∂L/∂r_k` add one rounding and the gain's,
    /// `|Δω| ≤ μ e + 4u|ω|`; each term `p g²` of `−L̇` is off by `p (2|g| e + e²) + 4u p g²`, and
    /// summing `n + 1` positive terms adds `(n + 1)u|L̇|`.
    #[test]
    fn f32_controller_is_within_the_derived_bound(case in case(), gains in gains()) {
        let Some(conditioning) = conditioning(&case) else { return Ok(()) };
        let (wide, narrow) = controllers(&case, gains);
        let (Ok(c64), Ok(c32)) = (
            wide.control(case.theta, &case.r),
            narrow.control(case.theta as f32, &case.r.map(|r| r as f32)),
        ) else {
            return Ok(());
        };
        let (mu, phi) = gains;
        let close = |name: &str, ours: f32, reference: f64, bound: f64| {
            let error = (f64::from(ours) - reference).abs();
            prop_assert!(error <= bound, "{name}: {ours} vs {reference}, bound {bound:e}");
            Ok(())
        };
        let s = &c64.scalars;
        close("L", c32.scalars.value, s.value, value_bound(s.value, conditioning))?;
        let e = gradient_bound(s.value, conditioning);
        close("dL/dθ", c32.scalars.d_theta, s.d_theta, e)?;
        close("ω", c32.scalars.omega, s.omega, mu * e + 4.0 * U * s.omega.abs())?;
        let mut rate_bound = mu * (2.0 * s.d_theta.abs() * e + e * e)
            + (N as f64 + 5.0) * U * s.l_dot.abs();
        for (k, phi) in phi.into_iter().enumerate() {
            close("dL/dr", c32.d_r[k], c64.d_r[k], e)?;
            close("v", c32.v[k], c64.v[k], phi * e + 4.0 * U * c64.v[k].abs())?;
            rate_bound += phi * (2.0 * c64.d_r[k].abs() * e + e * e);
        }
        close("L̇", c32.scalars.l_dot, s.l_dot, rate_bound)?;
        let value = narrow.value(case.theta as f32, &case.r.map(|r| r as f32)).unwrap();
        close("value()", value, s.value, value_bound(s.value, conditioning))?;
    }

    /// Both controllers reject the same states, naming the same barrier, whenever the state is
    /// further than 10⁻³ (relative) from every barrier: the f32 rounding of the state and the
    /// parameters cannot move it across one.
    #[test]
    fn f32_and_f64_controllers_reject_the_same_states(
        case in case(),
        fraction in prop::array::uniform3(-0.3..1.3f64),
        gains in gains(),
    ) {
        let mut case = case;
        case.r = [0, 1, 2].map(|k| fraction[k] * case.links[k].r_max);
        let margin = 1e-3;
        for (r, link) in case.r.iter().zip(&case.links) {
            if r.abs() < margin * link.r_max || (link.r_max - r).abs() < margin * link.r_max {
                return Ok(());
            }
        }
        let pose = Pose::new(case.theta, case.globals.base, &case.r);
        let w = lbcs::lbcs_model::obstacle_clearance(&pose, &case.obstacle, Coverage::WholeArm);
        let (x, y) = pose.end_effector();
        let scale = case.obstacle.ox.hypot(case.obstacle.oy).max(x.hypot(y)) + case.obstacle.ro;
        if w.abs() < margin * scale * scale {
            return Ok(());
        }
        let (wide, narrow) = controllers(&case, gains);
        let r32 = case.r.map(|r| r as f32);
        match (wide.control(case.theta, &case.r), narrow.control(case.theta as f32, &r32)) {
            (Ok(_), Ok(_)) => {}
            (Err(a), Err(b)) => prop_assert_eq!(barrier(&a), barrier(&b), "{} / {}", a, b),
            (a, b) => prop_assert!(false, "f64 {:?}, f32 {:?}", a.map(|_| ()), b.map(|_| ())),
        }
    }
}

/// The f32 controller reports a crossed barrier with the f32 state's numbers, exactly.
#[test]
fn f32_domain_errors_carry_the_f32_state() {
    let scenario = lbcs::builtin("paper-rp3").unwrap();
    let narrow = Controller::<3, f32>::new(&scenario).unwrap();
    let r_max = scenario.arm.r_max[2] as f32;
    let error = narrow.control(0.0, &[0.7, 0.6, r_max + 0.1]).unwrap_err();
    assert_eq!(
        error,
        DomainError::Extension {
            link: 2,
            r: f64::from(r_max + 0.1),
            r_max: f64::from(r_max)
        }
    );
    assert!(matches!(
        narrow.control(f32::NAN, &[0.7, 0.6, 0.5]),
        Err(DomainError::Angle { theta }) if theta.is_nan()
    ));
}

/// A gain that is valid in f64 but not in f32 is an error naming it, in `from_model` and in the
/// allocation-free `from_parameters`.
#[test]
fn f32_controllers_refuse_parameters_lost_in_rounding() {
    let links = [Link {
        r_max: 1.0,
        gamma: 1e300,
        upsilon: 0.01,
    }; N];
    let globals = Globals {
        base: 0.5,
        alpha: 0.5,
        a: 1.2,
        b: 1.2,
    };
    let model = Model {
        links: &links,
        globals: &globals,
        obstacles: &[],
        coverage: Coverage::WholeArm,
    };
    assert!(Controller::<N>::from_model(&model, 1.0, &[1.0; N]).is_ok());
    let error = Controller::<N, f32>::from_model(&model, 1.0, &[1.0; N]).unwrap_err();
    assert_eq!(
        error.to_string(),
        "gains.gamma[0] = 1e300 is not representable in f32: it rounds to inf"
    );
    let error = Controller::<N, f32, [Obstacle<f32>; 0]>::from_parameters(&model, 1.0, &[1.0; N])
        .unwrap_err();
    assert!(matches!(
        error,
        ParameterError::NotRepresentable {
            field: lbcs::Field {
                name: "gains.gamma",
                index: Some(0)
            },
            ..
        }
    ));
    // A storage of the wrong size is refused, not truncated.
    let links = [Link {
        gamma: 0.01,
        ..links[0]
    }; N];
    let model = Model {
        links: &links,
        ..model
    };
    let error = Controller::<N, f32, [Obstacle<f32>; 2]>::from_parameters(&model, 1.0, &[1.0; N]);
    assert!(matches!(
        error,
        Err(ParameterError::ObstacleCount { got: 0, .. })
    ));
}

/// The f32 controller runs the same kernel as `Controller::<3>` on the rounded inputs: at a
/// built-in's start it matches the f64 controller to single precision.
#[test]
fn f32_controller_matches_at_a_builtin_start() {
    let scenario = lbcs::builtin("paper-rp3").unwrap();
    let (theta, r) = (scenario.initial.theta, &scenario.initial.r);
    let r: [f64; 3] = r.as_slice().try_into().unwrap();
    let wide = Controller::<3>::new(&scenario)
        .unwrap()
        .control(theta, &r)
        .unwrap();
    let narrow = Controller::<3, f32>::new(&scenario)
        .unwrap()
        .control(theta as f32, &r.map(|r| r as f32))
        .unwrap();
    let relative = |a: f32, b: f64| (f64::from(a) - b).abs() / b.abs();
    assert!(relative(narrow.scalars.value, wide.scalars.value) < 1e-5);
    assert!(relative(narrow.scalars.l_dot, wide.scalars.l_dot) < 1e-4);
}

/// The rejection test sees both outcomes often: states inside the domain and states outside it
/// by each kind of barrier.
#[test]
fn the_rejection_test_sees_both_outcomes() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strategy = (case(), prop::array::uniform3(-0.3..1.3f64));
    let mut seen = std::collections::BTreeMap::new();
    for _ in 0..1000 {
        let (mut case, fraction) = strategy.new_tree(&mut runner).unwrap().current();
        case.r = [0, 1, 2].map(|k| fraction[k] * case.links[k].r_max);
        let (wide, _) = controllers(&case, (1.0, [1.0; N]));
        let kind = wide
            .control(case.theta, &case.r)
            .err()
            .map_or("inside", |e| barrier(&e).0);
        *seen.entry(kind).or_insert(0) += 1;
    }
    // The link barriers are checked first, so an obstacle is the named barrier less often.
    for (kind, least) in [
        ("inside", 100),
        ("retraction", 100),
        ("extension", 100),
        ("obstacle", 5),
    ] {
        assert!(seen.get(kind).copied().unwrap_or(0) >= least, "{seen:?}");
    }
}

#[test]
fn gains_that_overflow_f32_at_the_start_are_an_error_naming_the_gain() {
    let mut scenario = lbcs::builtin("paper-rp3").unwrap();
    scenario.gains.gamma = vec![1e30; 3];
    // Valid in f64, where φ(∂L/∂r)² is about 1e59, and every number is an f32.
    assert!(Controller::<3>::new(&scenario).is_ok());
    match Controller::<3, f32>::new(&scenario) {
        Err(lbcs::ScenarioError::Overflow {
            field, precision, ..
        }) => assert_eq!((field.as_str(), precision), ("gains.gamma[0]", "f32")),
        other => panic!("expected an f32 overflow, got {other:?}"),
    }
}

/// A start so close to a link's limit that its barrier overflows f32 (but not f64) is blamed on
/// the extension, in f32: the message said f64.
#[test]
fn a_start_whose_link_barrier_overflows_f32_is_an_error_naming_f32() {
    let mut scenario = lbcs::builtin("paper-rp3").unwrap();
    scenario.initial.r[1] = 1e-40;
    assert!(Controller::<3>::new(&scenario).is_ok());
    match Controller::<3, f32>::new(&scenario) {
        Err(error @ lbcs::ScenarioError::OverflowAtLimit { .. }) => {
            let message = error.to_string();
            assert!(message.starts_with("initial.r[1] = "), "{message}");
            assert!(message.contains("overflows f32"), "{message}");
        }
        other => panic!("expected an f32 overflow at the limit, got {other:?}"),
    }
    // Closer still, L itself overflows f32 (Υ/S = 4e38), and the error says so.
    scenario.initial.r[1] = 1e-42;
    let message = Controller::<3, f32>::new(&scenario)
        .err()
        .unwrap()
        .to_string();
    assert!(
        message.contains("L = H·(α + Σ γ/Q + Σ Υ/S + Σ β/W) overflows f32"),
        "{message}"
    );
}

/// A start inside the domain in f64 that rounding to f32 puts outside it (an extension onto its
/// limit or onto 0, an angle beyond f32's range) is an error naming the initial field, not a
/// controller that refuses its first state.
#[test]
fn a_start_that_rounds_out_of_the_domain_in_f32_is_an_error_naming_the_field() {
    type Change = fn(&mut lbcs::Scenario);
    let cases: [(Change, &str, &str); 3] = [
        (
            |s| s.initial.r[0] = 2.499_999_99,
            "initial.r[0]",
            "not below r_max",
        ),
        (|s| s.initial.r[1] = 1e-46, "initial.r[1]", "not above 0"),
        (|s| s.initial.theta = 1e39, "initial.theta", "not finite"),
    ];
    for (change, field, reason) in cases {
        let mut scenario = lbcs::builtin("paper-rp3").unwrap();
        change(&mut scenario);
        assert!(
            Controller::<3>::new(&scenario).is_ok(),
            "{field}: valid in f64"
        );
        let error = Controller::<3, f32>::new(&scenario).err();
        let message = error.as_ref().map(ToString::to_string).unwrap_or_default();
        assert!(
            matches!(&error, Some(lbcs::ScenarioError::StartOutsideInPrecision { field: f, precision: "f32", .. }) if f == field)
                && message.contains(reason),
            "{field}: {error:?}"
        );
    }
}

/// An obstacle so far that its `W` (a difference of squares) overflows f32 is an overflow naming
/// the obstacle, not a controller whose every state "touches" it: `inf − inf` is NaN, no contact.
#[test]
fn an_obstacle_whose_barrier_overflows_f32_is_an_error_naming_it() {
    let mut scenario = lbcs::builtin("paper-rp3").unwrap();
    scenario.obstacles.push(lbcs::Obstacle {
        ox: 3e19,
        oy: 0.0,
        ro: 2e19,
        beta: 0.01,
    });
    assert!(Controller::<3>::new(&scenario).is_ok());
    match Controller::<3, f32>::new(&scenario) {
        Err(lbcs::ScenarioError::Overflow {
            field, precision, ..
        }) => assert_eq!((field.as_str(), precision), ("obstacles[1].ox", "f32")),
        other => panic!("expected an f32 overflow, got {other:?}"),
    }
    // In f64 the same would happen at 1e200, somewhere in the arm's reach if not at the start:
    // the model's own check refuses an obstacle that far, naming it.
    scenario.obstacles[1] = lbcs::Obstacle {
        ox: 1e201,
        oy: 0.0,
        ro: 1e200,
        beta: 0.01,
    };
    match scenario.controller() {
        Err(lbcs::ScenarioError::OutOfRange { field, .. }) => {
            assert_eq!(field, "obstacles[1].ox");
        }
        other => panic!("expected the obstacle refused, got {other:?}"),
    }
}
