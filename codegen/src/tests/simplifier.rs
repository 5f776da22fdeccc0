//! The rewrite rules: folding, identities, hash-consing.

use super::fixtures::*;
use super::interpreter::*;
use crate::graph::{Graph, Op};
use crate::{Options, Trig};

#[test]
fn constants_fold() {
    let mut g = Graph::new();
    let two = g.constant(2.0);
    let three = g.constant(3.0);
    let sum = g.add(two, three);
    let product = g.mul(two, three);
    let difference = g.sub(two, three);
    let quotient = g.div(three, two);
    let negated = g.neg(two);
    let sin = g.sin(two);
    let one = g.constant(1.0);
    let clamp = g.clamp(three, one, two);
    let at_most = g.le_indicator(two, three);
    assert_eq!(g.const_value(sum), Some(5.0));
    assert_eq!(g.const_value(product), Some(6.0));
    assert_eq!(g.const_value(difference), Some(-1.0));
    assert_eq!(g.const_value(quotient), Some(1.5));
    assert_eq!(g.const_value(negated), Some(-2.0));
    assert_eq!(g.const_value(sin), Some(2.0_f64.sin()));
    assert_eq!(g.const_value(clamp), Some(2.0));
    assert_eq!(g.const_value(at_most), Some(1.0));
}

#[test]
fn folding_never_makes_nan_or_infinity() {
    let mut g = Graph::new();
    let zero = g.constant(0.0);
    let inverse = g.recip(zero);
    assert_eq!(g.op(inverse), Op::Recip(zero), "1/0 stays a node");
    let huge = g.constant(f64::MAX);
    let overflow = g.mul(huge, huge);
    assert!(g.const_value(overflow).is_none(), "MAX·MAX stays a node");
}

#[test]
fn negative_zero_is_canonical() {
    let mut g = Graph::new();
    assert_eq!(g.constant(-0.0), g.constant(0.0));
    let zero = g.constant(0.0);
    let negated = g.neg(zero);
    assert_eq!(negated, zero);
}

#[test]
fn additive_identities() {
    let (mut g, x, _) = graph_xy();
    let zero = g.constant(0.0);
    assert_eq!(g.add(x, zero), x);
    assert_eq!(g.add(zero, x), x);
    assert_eq!(g.sub(x, zero), x);
    assert_eq!(g.sub(x, x), zero);
    let minus_x = g.sub(zero, x);
    assert_eq!(g.op(minus_x), Op::Neg(x));
}

#[test]
fn multiplicative_identities() {
    let (mut g, x, y) = graph_xy();
    let zero = g.constant(0.0);
    let one = g.constant(1.0);
    assert_eq!(g.mul(x, one), x);
    assert_eq!(g.mul(one, x), x);
    assert_eq!(g.mul(x, zero), zero);
    assert_eq!(g.mul(zero, x), zero);
    let inverse = g.recip(y);
    assert_eq!(g.mul(y, inverse), one);
    let minus_one = g.constant(-1.0);
    let negated = g.mul(x, minus_one);
    assert_eq!(g.op(negated), Op::Neg(x));
}

#[test]
fn literal_factors_gather() {
    let (mut g, x, _) = graph_xy();
    let half = g.constant(0.5);
    let two = g.constant(2.0);
    let half_x = g.mul(half, x);
    assert_eq!(g.mul(two, half_x), x);
    let minus_x = g.neg(x);
    let product = g.mul(two, minus_x);
    let minus_two = g.constant(-2.0);
    assert_eq!(g.op(product), Op::Mul(minus_two, x));
}

#[test]
fn negation_identities() {
    let (mut g, x, y) = graph_xy();
    let minus_x = g.neg(x);
    assert_eq!(g.neg(minus_x), x);
    let difference = g.sub(x, y);
    let flipped = g.neg(difference);
    assert_eq!(g.op(flipped), Op::Sub(y, x));
    // x + (−y) = x − y and x − (−y) = x + y.
    let minus_y = g.neg(y);
    assert_eq!(g.add(x, minus_y), difference);
    let sum = g.add(x, y);
    assert_eq!(g.sub(x, minus_y), sum);
    let minus_three = g.constant(-3.0);
    let shifted = g.add(x, minus_three);
    assert!(matches!(g.op(shifted), Op::Sub(a, _) if a == x));
}

#[test]
fn reciprocal_of_reciprocal() {
    let (mut g, x, _) = graph_xy();
    let inverse = g.recip(x);
    assert_eq!(g.recip(inverse), x);
    let y = g.input("y");
    let quotient = g.div(x, y);
    let inverse_y = g.recip(y);
    assert_eq!(g.op(quotient), Op::Mul(x, inverse_y), "a/b is a·(1/b)");
}

/// `1/(c·x) = (1/c)·(1/x)` for a power of two `c`, where it is exact; other literals stay inside.
#[test]
fn a_power_of_two_comes_out_of_a_reciprocal() {
    let (mut g, x, _) = graph_xy();
    let half = g.constant(0.5);
    let half_x = g.mul(half, x);
    let inverse = g.recip(half_x);
    let (two, inverse_x) = (g.constant(2.0), g.recip(x));
    assert_eq!(g.op(inverse), Op::Mul(two, inverse_x));
    for (literal, why) in [
        (1.0 / 3.0, "1/(x/3) is not 3·(1/x) in floating point"),
        (
            f64::MIN_POSITIVE / 4.0,
            "a subnormal power of two scales inexactly",
        ),
    ] {
        let c = g.constant(literal);
        let product = g.mul(c, x);
        let inverse = g.recip(product);
        assert_eq!(g.op(inverse), Op::Recip(product), "{why}");
    }
}

/// `x·(y·z)` is `(x·y)·z` where the graph has `x·y`, so that only one product is new; without
/// it, and with a literal among the factors (which gather on the outside), the grouping stays.
#[test]
fn a_product_regroups_through_one_the_graph_has() {
    let (mut g, x, y) = graph_xy();
    let z = g.input("z");
    let yz = g.mul(y, z);
    let kept = g.mul(x, yz);
    assert_eq!(g.op(kept), Op::Mul(x, yz), "no x·y or x·z yet");
    let xy = g.mul(x, y);
    let x_yz = g.mul(x, yz);
    assert!(
        matches!(g.op(x_yz), Op::Mul(a, b) if [a, b] == [z, xy] || [a, b] == [xy, z]),
        "{:?}",
        g.op(x_yz)
    );
    assert_eq!(g.mul(yz, x), x_yz, "either operand order");
    let three = g.constant(3.0);
    let three_x = g.mul(three, x);
    let kept = g.mul(y, three_x);
    assert_eq!(
        g.op(kept),
        Op::Mul(y, three_x),
        "not (x·y)·3: literals gather outside"
    );
}

#[test]
fn hash_consing_shares_commuted_operands() {
    let (mut g, x, y) = graph_xy();
    let before = g.len();
    let xy = g.add(x, y);
    assert_eq!(g.add(y, x), xy);
    assert_eq!(g.mul(x, y), g.mul(y, x));
    assert_eq!(g.len(), before + 2);
    assert_ne!(g.sub(x, y), g.sub(y, x));
    assert_eq!(g.input("x"), x, "inputs are shared by name");
}

#[test]
fn powi_builds_products() {
    let (mut g, x, _) = graph_xy();
    let zeroth = g.powi(x, 0);
    assert_eq!(g.const_value(zeroth), Some(1.0));
    assert_eq!(g.powi(x, 1), x);
    let square = g.powi(x, 2);
    assert_eq!(g.op(square), Op::Mul(x, x));
    let fourth = g.powi(x, 4);
    assert_eq!(g.op(fourth), Op::Mul(square, square));
    let minus_two = g.powi(x, -2);
    assert_eq!(g.op(minus_two), Op::Recip(square));
    for k in -4..=5 {
        let power = g.powi(x, k);
        assert!((g.eval(power, &[1.3, 0.0]) - 1.3_f64.powi(k)).abs() < 1e-12);
    }
}

#[test]
fn sin_and_cos_of_one_argument_print_one_sin_cos() {
    let (mut g, x, _) = graph_xy();
    let sin = g.sin(x);
    let cos = g.cos(x);
    let source = body_source(&g, &[sin, cos]).unwrap();
    assert!(source.contains("let (t0, t1) = x.sin_cos();"), "{source}");
    assert_eq!(source.matches("sin").count(), 1, "{source}");
    let only_sin = body_source(&g, &[sin]).unwrap();
    assert!(only_sin.contains("let t0 = x.sin();"), "{only_sin}");
}

#[test]
fn trig_option_picks_the_sin_cos_printed() {
    let polynomial = crate::link_kernels(1, &Options::default()).unwrap();
    assert!(
        polynomial.contains("= theta.polynomial_quarter_turn();"),
        "{polynomial}"
    );
    assert!(polynomial.contains("trig = polynomial"), "{polynomial}");
    let library = Options {
        trig: Trig::Library,
        ..Options::default()
    };
    let library = crate::link_kernels(1, &library).unwrap();
    assert!(library.contains("= theta.sin_cos();"), "{library}");
    assert!(!library.contains("polynomial"), "{library}");
}

#[test]
fn a_sum_that_undoes_a_difference_is_its_first_term() {
    let (mut g, x, y) = graph_xy();
    let difference = g.sub(y, x);
    assert_eq!(g.add(x, difference), y);
    assert_eq!(g.add(difference, x), y);
    let other = g.sub(x, y);
    assert_ne!(g.add(x, other), y, "x + (x − y) is not y");
}

/// The obstacle terms' θ-partial: `u·(v·w̄) − v·(−(g·w̄))` with `g = t − u` is `(v·t)·w̄`, and a
/// difference without a common factor stays two products. Each form has the value of the
/// original, at random points.
#[test]
fn common_factors_come_out_of_a_difference_of_products() {
    let mut g = Graph::new();
    let [u, v, t, k, z] = ["u", "v", "t", "k", "z"].map(|name| g.input(name));
    let w_bar = g.mul(k, z);
    let gap = g.sub(t, u);
    let v_bar = g.mul(v, w_bar);
    let gap_bar = g.mul(gap, w_bar);
    let u_bar = g.neg(gap_bar);
    let factored = g.difference_of_products([u, v_bar], [v, u_bar]);
    let v_t = g.mul(v, t);
    assert_eq!(
        factored,
        g.mul(v_t, w_bar),
        "v·t first, the latest factor last"
    );
    let plain = g.difference_of_products([u, t], [v, z]);
    let (ut, vz) = (g.mul(u, t), g.mul(v, z));
    assert_eq!(plain, g.sub(ut, vz));
    // Negated left factors and a common factor at the top of one product only.
    let minus_v_bar = g.neg(v_bar);
    let mixed = g.difference_of_products([minus_v_bar, u], [w_bar, z]);
    let mut rng = Rng(7);
    for _ in 0..100 {
        let inputs: Vec<f64> = (0..5).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let [u, v, t, k, z] = [0, 1, 2, 3, 4].map(|i| inputs[i]);
        let w_bar = k * z;
        let expected = u * (v * w_bar) - v * (-((t - u) * w_bar));
        assert!((g.eval(factored, &inputs) - expected).abs() < 1e-12);
        let expected = -(v * w_bar) * u - w_bar * z;
        assert!((g.eval(mixed, &inputs) - expected).abs() < 1e-12);
    }
}
