//! The printer: every op as Rust, literals, reciprocals, unreachable nodes.

use std::collections::HashMap;

use super::fixtures::*;
use super::interpreter::*;
use crate::Error;
use crate::graph::{Graph, NodeId};

fn printed(build: impl FnOnce(&mut Graph, NodeId, NodeId) -> NodeId) -> String {
    let (mut g, x, y) = graph_xy();
    let output = build(&mut g, x, y);
    body_source(&g, &[output]).unwrap()
}

#[test]
fn each_op_prints_as_rust() {
    assert!(printed(|g, x, y| g.add(x, y)).contains("let t0 = x + y;"));
    assert!(printed(|g, x, y| g.sub(x, y)).contains("let t0 = x - y;"));
    assert!(printed(|g, x, y| g.mul(x, y)).contains("let t0 = x * y;"));
    assert!(printed(|g, x, _| g.neg(x)).contains("let t0 = -x;"));
    assert!(printed(|g, x, _| g.recip(x)).contains("let inv_x = S::constant(1.0_f64) / x;"));
    assert!(printed(|g, x, y| g.div(x, y)).contains("let t0 = x / y;"));
    assert!(printed(|g, x, _| g.cos(x)).contains("let t0 = x.cos();"));
    let clamp = printed(|g, x, y| {
        let zero = g.constant(0.0);
        g.clamp(x, zero, y)
    });
    assert!(
        clamp.contains("let t0 = x.clamp_between(S::constant(0.0_f64), y);"),
        "{clamp}"
    );
    let indicator = printed(|g, x, y| g.le_indicator(x, y));
    assert!(
        indicator.contains("let t0 = x.le_indicator(y);"),
        "{indicator}"
    );
    let half = printed(|g, x, _| {
        let half = g.constant(0.5);
        g.mul(half, x)
    });
    assert!(half.contains("S::constant(0.5_f64) * x"), "{half}");
}

#[test]
fn a_shared_reciprocal_is_bound_once() {
    let source = printed(|g, x, y| {
        let a = g.div(x, y);
        let z = g.input("z");
        let b = g.div(z, y);
        g.add(a, b)
    });
    assert!(
        source.contains("let inv_y = S::constant(1.0_f64) / y;"),
        "{source}"
    );
    assert_eq!(source.matches('/').count(), 1, "{source}");
}

#[test]
fn literals_are_constants_of_the_scalar_type() {
    let source = printed(|g, x, _| {
        let minus_two = g.constant(-2.0);
        g.mul(x, minus_two)
    });
    assert!(
        source.contains("S::constant(-2.0_f64) * x")
            || source.contains("x * S::constant(-2.0_f64)"),
        "{source}"
    );
    let mut g = Graph::new();
    let minus_half = g.constant(-0.5);
    let source = body_source(&g, &[minus_half]).unwrap();
    assert!(source.contains("[S::constant(-0.5_f64)]"), "{source}");
}

#[test]
fn nan_and_infinity_are_never_emitted() {
    for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut g = Graph::new();
        let x = g.input("x");
        let bad = g.constant(value);
        let output = g.add(x, bad);
        assert!(matches!(
            body_source(&g, &[output]),
            Err(Error::NonFinite(_))
        ));
    }
}

#[test]
fn unreachable_nodes_are_not_emitted() {
    let source = printed(|g, x, y| {
        let _unused = g.sin(y);
        g.add(x, x)
    });
    assert!(!source.contains("sin"), "{source}");
}

/// Two reciprocals share one division when paired, and the printed code still evaluates to both.
#[test]
fn paired_reciprocals_share_one_division() {
    let mut g = Graph::new();
    let x = g.input("x");
    let y = g.input("y");
    let (rx, ry) = (g.recip(x), g.recip(y));
    // Each reciprocal is used twice, so neither is folded into a division.
    let (sx, sy) = (g.mul(rx, rx), g.mul(ry, ry));
    let outputs = [rx, ry, sx, sy];
    let paired = body_source_with(&g, &outputs, true).unwrap();
    assert_eq!(paired.matches(" / ").count(), 1, "{paired}");
    assert!(paired.contains("let x_y = x * y;"), "{paired}");
    assert!(
        paired.contains("    // 1/x and 1/y by one division: y/(x·y) and x/(x·y)\n"),
        "{paired}"
    );
    let unpaired = body_source_with(&g, &outputs, false).unwrap();
    assert_eq!(unpaired.matches(" / ").count(), 2, "{unpaired}");
    for (xv, yv) in [(0.3, 1.7), (-2.5, 4.0e-3)] {
        let inputs = HashMap::from([("x".to_owned(), xv), ("y".to_owned(), yv)]);
        let values = run_emitted(&paired, "f", &inputs, &mut |_| unreachable!());
        let expected = [1.0 / xv, 1.0 / yv, 1.0 / (xv * xv), 1.0 / (yv * yv)];
        for (got, want) in values.iter().zip(expected) {
            assert!(
                (got - want).abs() <= 4.0 * f64::EPSILON * want.abs(),
                "{got} vs {want}"
            );
        }
    }
}

/// Builds an expression that uses every op, prints it, parses it, and evaluates the printed code
/// against the graph interpreter and against plain f64 arithmetic.
#[test]
fn every_op_round_trips_through_the_printer() {
    let mut g = Graph::new();
    let x = g.input("x");
    let y = g.input("y");
    let three = g.constant(3.0);
    let minus_half = g.constant(-0.5);
    let sum = g.add(x, y); // Add
    let difference = g.sub(x, three); // Sub
    let product = g.mul(sum, difference); // Mul
    let negated = g.neg(product); // Neg
    let inverse = g.recip(sum); // Recip (shared: printed as 1/x)
    let quotient = g.mul(negated, inverse); // Mul by a reciprocal
    let sin = g.sin(x); // Sin and Cos of one argument: sin_cos
    let cos = g.cos(x);
    let cos_y = g.cos(y); // Cos alone
    let zero = g.constant(0.0);
    let one = g.constant(1.0);
    let clamped = g.clamp(difference, zero, one); // Clamp
    let indicator = g.le_indicator(y, one); // LeIndicator
    let scaled = g.mul(minus_half, clamped); // negative literal operand
    let terms = [quotient, inverse, sin, cos, cos_y, scaled, indicator];
    let output = terms[1..]
        .iter()
        .fold(terms[0], |acc, term| g.add(acc, *term));
    let source = body_source(&g, &[output]).unwrap();
    syn::parse_file(&source).expect("parses");
    let direct = |x: f64, y: f64| {
        -((x + y) * (x - 3.0)) / (x + y)
            + 1.0 / (x + y)
            + x.sin()
            + x.cos()
            + y.cos()
            + -0.5 * (x - 3.0).clamp(0.0, 1.0)
            + if y <= 1.0 { 1.0 } else { 0.0 }
    };
    for (xv, yv) in [(3.4, 0.5), (1.0, 2.0), (3.7, -0.3), (5.0, 0.99)] {
        let inputs = HashMap::from([("x".to_owned(), xv), ("y".to_owned(), yv)]);
        let printed = run_emitted(&source, "f", &inputs, &mut |_| unreachable!())[0];
        let interpreted = g.eval(output, &[xv, yv]);
        assert!(
            (printed - interpreted).abs() < 1e-12,
            "{printed} vs {interpreted}"
        );
        assert!((interpreted - direct(xv, yv)).abs() < 1e-12);
    }
}
