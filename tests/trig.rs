//! `lbcs::trig::sin_cos` (the generator's `Trig::Polynomial` option) against `f64::sin_cos`.

use core::f64::consts::{FRAC_PI_2, PI};

use lbcs::trig::{POLYNOMIAL_RANGE, sin_cos};
use proptest::prelude::*;

/// The bound on the distance from `f64::sin_cos`, in units in the last place of the std result.
/// Measured: 1 ulp over a dense sweep of one turn and next to every multiple of π/2, 2 ulp at
/// 2052 of 4·10^7 random arguments over the range (std is itself up to about half an ulp from
/// the correctly rounded result).
const MAX_ULPS: f64 = 2.0;

/// `|ours − std|` in ulps of `std` (the spacing of doubles at `|std|`).
fn ulps(ours: f64, std: f64) -> f64 {
    if ours == std {
        return 0.0;
    }
    let magnitude = std.abs();
    let spacing = f64::from_bits(magnitude.to_bits() + 1) - magnitude;
    (ours - std).abs() / spacing
}

/// The larger of `sin x`'s and `cos x`'s distance from std, in ulps.
fn error(x: f64) -> f64 {
    let (sin, cos) = sin_cos(x);
    let (std_sin, std_cos) = x.sin_cos();
    ulps(sin, std_sin).max(ulps(cos, std_cos))
}

fn assert_close(x: f64) -> Result<(), TestCaseError> {
    let (sin, cos) = sin_cos(x);
    let (std_sin, std_cos) = x.sin_cos();
    let (sin_ulps, cos_ulps) = (ulps(sin, std_sin), ulps(cos, std_cos));
    prop_assert!(
        sin_ulps <= MAX_ULPS && cos_ulps <= MAX_ULPS,
        "x = {x:e}: sin {sin:e} vs {std_sin:e} ({sin_ulps} ulp), cos {cos:e} vs {std_cos:e} ({cos_ulps} ulp)"
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 20_000,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// The range the controllers see: a few turns either way.
    #[test]
    fn matches_std_on_a_few_turns(x in -4.0 * PI..4.0 * PI) {
        assert_close(x)?;
    }

    /// Every quadrant up to the end of the polynomial range.
    #[test]
    fn matches_std_over_the_polynomial_range(x in -POLYNOMIAL_RANGE..POLYNOMIAL_RANGE) {
        assert_close(x)?;
    }

    /// Next to the multiples of π/2, where `sin` or `cos` is near zero and the reduction cancels.
    #[test]
    fn matches_std_near_multiples_of_half_pi(k in -4096i32..=4096, offset in -1e-6..1e-6f64) {
        assert_close(f64::from(k) * FRAC_PI_2 + offset)?;
    }

    /// Tiny arguments, down to subnormals: `sin x = x`, `cos x = 1`.
    #[test]
    fn matches_std_on_tiny_arguments(exponent in -1074i32..-10, negative: bool) {
        let x = 2f64.powi(exponent);
        assert_close(if negative { -x } else { x })?;
    }

    /// Beyond the polynomial range the library function answers: equal bits.
    #[test]
    fn defers_to_std_beyond_the_range(x in POLYNOMIAL_RANGE * 1.000_001..1e300, negative: bool) {
        let x = if negative { -x } else { x };
        let (sin, cos) = sin_cos(x);
        let (std_sin, std_cos) = x.sin_cos();
        prop_assert_eq!((sin.to_bits(), cos.to_bits()), (std_sin.to_bits(), std_cos.to_bits()));
    }
}

#[test]
fn exact_points() {
    assert_eq!(sin_cos(0.0), (0.0, 1.0));
    assert_eq!(sin_cos(-0.0), (0.0, 1.0)); // sin(−0) is +0 here: the kernels do not care
    for x in [
        FRAC_PI_2,
        PI,
        -FRAC_PI_2,
        3.0 * FRAC_PI_2,
        POLYNOMIAL_RANGE,
        -POLYNOMIAL_RANGE,
    ] {
        assert_close(x).unwrap();
    }
}

#[test]
fn non_finite_arguments_give_nan() {
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (sin, cos) = sin_cos(x);
        assert!(
            sin.is_nan() && cos.is_nan(),
            "sin_cos({x}) = ({sin}, {cos})"
        );
    }
}

/// The doubles nearest every multiple of π/2 in the polynomial range, where `r` is smallest and
/// the reduction's tail decides the digits of `sin` or `cos`.
#[test]
fn closest_to_the_multiples_of_half_pi() {
    let last = (POLYNOMIAL_RANGE / FRAC_PI_2) as i32;
    let mut worst = 0.0_f64;
    for k in -last..=last {
        let mut x = f64::from(k) * FRAC_PI_2;
        for _ in 0..8 {
            x = x.next_down();
        }
        for _ in 0..16 {
            worst = worst.max(error(x));
            x = x.next_up();
        }
    }
    assert!(worst <= MAX_ULPS, "worst error {worst} ulp");
    eprintln!("worst error next to the multiples of π/2: {worst} ulp");
}

/// The worst case over a dense sweep of one turn, so that a regression shows as a number.
#[test]
fn worst_error_over_a_dense_sweep() {
    let steps = 1_000_000;
    let worst = (0..=steps)
        .map(|i| -PI + 2.0 * PI * f64::from(i) / f64::from(steps))
        .map(error)
        .fold(0.0, f64::max);
    assert!(worst <= MAX_ULPS, "worst error {worst} ulp");
    eprintln!("worst error over one turn: {worst} ulp");
}
