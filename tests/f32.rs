//! The single-precision path: `trig::sin_cos_f32` against f64, and the generated kernel in f32
//! against the same kernel in f64, within a bound derived from the conditioning of `L`.
//!
//! **The bound.** With `u = 2⁻²⁴`, each f32 operation is exact times `(1 + δ)`, `|δ| ≤ u`, and the
//! inputs are rounded once. `L = H·B` with `H = ½(Δx² + Δy²)`, `Δx = x − a`, `Δy = y − b`, and
//! `B = α + Σ γ_k/Q_k + Σ Υ_k/S_k + Σ β_i/W_i`, every term of `B` positive. To first order:
//!
//! * `x = cos θ·(l + R)` has relative error `≤ (n + 3)u` (the sum `R` of `n` terms, `sin_cos` to
//!   1 ulp, one product); `Δx` then has `≤ (n + 4)u·(|x| + |a|)/|Δx|`, and `H` has
//!   `≤ 2(n + 5)u·κ_H` with `κ_H = ((|x| + |a|)|Δx| + (|y| + |b|)|Δy|)/(Δx² + Δy²)`;
//! * `γ_k/Q_k` has `≤ u(r_max + r)/Q_k + 2u = u·κ_Qk + 2u`; `β_i/W_i` has `≤ (n + 8)u·κ_W` with
//!   `κ_W = (d² + ρ²)/(d² − ρ²)` (d the distance from the covered arm to the centre); a sum of
//!   positive terms adds `≤ (2n + q)u` to the worst of them;
//! * so `|L₃₂ − L₆₄| ≤ u·|L|·(2(n + 5)κ_H + max κ_Qk + (n + 8)κ_W + 3n + 8)`, doubled for the
//!   second-order terms and the f64 reference's own error ([`value_bound`]).
//!
//! Each partial derivative is a sum of terms, each at most `|L|/m` with the margin
//! `m = min(|Δ|/2, Q_k, S_k, W_i/d_i)/(1 + l + R)` (for instance `∂H/∂r ≤ 2H/|Δ|`,
//! `∂(γ/Q)/∂r = (γ/Q)/Q`); a term's relative error is that of `L` plus the same again for the
//! extra factor, so `|∂L₃₂ − ∂L₆₄| ≤ 2·value_bound/m` ([`gradient_bound`]).

use lbcs::kernels::{self, ObstacleSum};
use lbcs::trig::{POLYNOMIAL_RANGE, sin_cos_f32};
use lbcs::{Globals, Link, Obstacle, Pose};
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
    // Distance from the centre to the segment from the base to the end effector.
    let along = ((o.ox * cos + o.oy * sin).clamp(0.0, reach), 0.0);
    let d = (o.ox - along.0 * cos).hypot(o.oy - along.0 * sin);
    let w = 0.5 * (d * d - o.ro * o.ro);
    let kappa_w = (d * d + o.ro * o.ro) / (d * d - o.ro * o.ro);
    margin = margin.min(w / d);
    (margin > 1e-3 && w > 1e-3).then_some((kappa_h, kappa_q, kappa_w, margin / (1.0 + reach)))
}

/// The derived bound on `|L₃₂ − L₆₄|` (module doc).
fn value_bound(value: f64, (kappa_h, kappa_q, kappa_w, _): (f64, f64, f64, f64)) -> f64 {
    let n = N as f64;
    2.0 * U
        * value.abs()
        * (2.0 * (n + 5.0) * kappa_h + kappa_q + (n + 8.0) * kappa_w + 3.0 * n + 8.0)
}

/// The derived bound on each `|∂L₃₂ − ∂L₆₄|` (module doc).
fn gradient_bound(value: f64, conditioning: (f64, f64, f64, f64)) -> f64 {
    2.0 * value_bound(value, conditioning) / conditioning.3
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4096, failure_persistence: None, ..ProptestConfig::default() })]

    /// Within 1 f32 ulp of f64's `sin_cos` (module doc of `trig::sin_cos_f32`).
    #[test]
    fn sin_cos_f32_is_within_one_ulp(x in -(POLYNOMIAL_RANGE as f32)..(POLYNOMIAL_RANGE as f32)) {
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
