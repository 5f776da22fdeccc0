//! The derivative of every op against central finite differences.

use super::fixtures::*;
use crate::ClampRule;
use crate::graph::{Graph, NodeId};

/// The derivative of each op against central finite differences of the interpreter.
#[test]
fn each_op_differentiates_correctly() {
    type Build = fn(&mut Graph, NodeId, NodeId) -> NodeId;
    let cases: [(&str, Build); 11] = [
        ("add", |g, x, y| g.add(x, y)),
        ("sub", |g, x, y| g.sub(x, y)),
        ("mul", |g, x, y| g.mul(x, y)),
        ("square", |g, x, _| g.mul(x, x)),
        ("neg", |g, x, _| g.neg(x)),
        ("recip", |g, x, _| g.recip(x)),
        ("div", |g, x, y| g.div(x, y)),
        ("sin", |g, x, _| g.sin(x)),
        ("cos", |g, x, _| g.cos(x)),
        ("powi", |g, x, y| {
            let cube = g.powi(x, 3);
            let inverse_square = g.powi(y, -2);
            g.mul(cube, inverse_square)
        }),
        ("clamp", |g, x, y| {
            // Bounds that move with y: the derivative flows to the active bound.
            let lower = g.neg(y);
            let c = g.clamp(x, lower, y);
            g.mul(c, y)
        }),
    ];
    for (name, build) in cases {
        for (xv, yv) in [(0.3, 1.7), (0.8, -0.6), (1.4, 2.2), (-0.4, 0.9)] {
            let (mut g, x, y) = graph_xy();
            let output = build(&mut g, x, y);
            let partials = g.gradient(output, &[x, y], ClampRule::ChainRule);
            let h = 1e-6;
            let fd_x = (g.eval(output, &[xv + h, yv]) - g.eval(output, &[xv - h, yv])) / (2.0 * h);
            let fd_y = (g.eval(output, &[xv, yv + h]) - g.eval(output, &[xv, yv - h])) / (2.0 * h);
            let dx = g.eval(partials[0], &[xv, yv]);
            let dy = g.eval(partials[1], &[xv, yv]);
            assert!(
                (dx - fd_x).abs() < 1e-6 * (1.0 + fd_x.abs()),
                "{name} ∂x: {dx} vs {fd_x}"
            );
            assert!(
                (dy - fd_y).abs() < 1e-6 * (1.0 + fd_y.abs()),
                "{name} ∂y: {dy} vs {fd_y}"
            );
        }
    }
}

/// `depends_only_through`: a function of `u = c·x + s·y` reads `c` and `s` only through `u`;
/// adding `c` itself gives it a second path.
#[test]
fn dependence_through_a_node_is_found_and_a_bypass_is_not_missed() {
    let mut g = Graph::new();
    let [c, s, x, y] = ["c", "s", "x", "y"].map(|name| g.input(name));
    let (cx, sy) = (g.mul(c, x), g.mul(s, y));
    let u = g.add(cx, sy);
    let square = g.mul(u, u);
    let f = g.mul(square, x);
    assert!(g.depends_only_through(f, &[c, s], &[u]));
    assert!(g.depends_only_through(f, &[c, s], &[square]));
    assert!(!g.depends_only_through(f, &[c, s], &[cx]));
    let bypass = g.add(f, c);
    assert!(!g.depends_only_through(bypass, &[c, s], &[u]));
    assert!(g.depends_only_through(bypass, &[s], &[u]));
}

/// The two parts of a link barrier's adjoint share the factor `H`, which comes out of their
/// difference: `∂/∂r [H·(γ/(m − r) + Υ/r)] = H·(γ/(m − r)² − Υ/r²)`, one product by `H`.
#[test]
fn a_common_factor_comes_out_of_an_adjoint() {
    let mut g = Graph::new();
    let [r, m, gamma, upsilon, h] = ["r", "m", "gamma", "upsilon", "h"].map(|name| g.input(name));
    let extension = g.sub(m, r);
    let inv_extension = g.recip(extension);
    let inv_r = g.recip(r);
    let first = g.mul(gamma, inv_extension);
    let second = g.mul(upsilon, inv_r);
    let barrier = g.add(first, second);
    let output = g.mul(h, barrier);
    let [partial] = g.gradient(output, &[r], ClampRule::ChainRule)[..] else {
        panic!("one partial")
    };
    match g.op(partial) {
        crate::Op::Mul(a, b) => assert!(a == h || b == h, "{:?}", g.op(partial)),
        other => panic!("H times the difference, not {other:?}"),
    }
    let inputs = [0.3, 1.1, 0.02, 0.05, 0.7];
    let expected = 0.7 * (0.02 / (1.1_f64 - 0.3).powi(2) - 0.05 / 0.3_f64.powi(2));
    assert!(relative_error(g.eval(partial, &inputs), expected) < 1e-15);
    // `γ/(m − r)² = (γ/(m − r))·(1/(m − r))`, on the value's own term: no square is built.
    for (term, inverse) in [(first, inv_extension), (second, inv_r)] {
        assert!(g.existing_product(inverse, inverse).is_none());
        assert!(
            g.existing_product(term, inverse).is_some(),
            "{:?}",
            g.op(term)
        );
    }
}
