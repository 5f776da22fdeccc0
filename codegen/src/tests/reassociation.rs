//! The reassociation for latency: the late factor (or term) is combined last, values are kept
//! within rounding, and nothing before `first` or off the critical path is rebuilt.

use super::fixtures::*;
use crate::graph::{Graph, NodeId, Op};

/// `late·x·y·z` as the reverse sweep writes it, `((late·x)·y)·z`, with `late = sin(s)` ready long
/// after the inputs: `[graph, late, product, first]`, `first` the first node of the product.
fn late_product() -> (Graph, NodeId, NodeId, NodeId) {
    let mut g = Graph::new();
    let [s, x, y, z] = ["s", "x", "y", "z"].map(|name| g.input(name));
    let late = g.sin(s);
    let first = g.next_id();
    let p = g.mul(late, x);
    let p = g.mul(p, y);
    let product = g.mul(p, z);
    (g, late, product, first)
}

#[test]
fn the_latest_factor_is_multiplied_last() {
    let (mut g, late, product, first) = late_product();
    let [rebuilt] = g.reassociated_for_latency(&[product], first)[..] else {
        panic!("one output")
    };
    let Op::Mul(a, b) = g.op(rebuilt) else {
        panic!("a product: {:?}", g.op(rebuilt))
    };
    assert!(
        a == late || b == late,
        "late enters last: {:?}",
        g.op(rebuilt)
    );
    let mut rng = Rng(7);
    for _ in 0..100 {
        let inputs: Vec<f64> = (0..4).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let (before, after) = (g.eval(product, &inputs), g.eval(rebuilt, &inputs));
        assert!(relative_error(after, before) < 1e-15, "{after} vs {before}");
    }
}

#[test]
fn nodes_before_first_are_kept() {
    let (mut g, _, product, _) = late_product();
    let after_product = g.next_id();
    assert_eq!(
        g.reassociated_for_latency(&[product], after_product),
        [product]
    );
}

/// A late term is added last, through a difference: `((late − x) + y) − z` becomes
/// `late − ((x − y) + z)` or an equal order with `late` at the root.
#[test]
fn the_latest_term_is_added_last() {
    let mut g = Graph::new();
    let [s, x, y, z] = ["s", "x", "y", "z"].map(|name| g.input(name));
    let late = g.sin(s);
    let first = g.next_id();
    let d = g.sub(late, x);
    let d = g.add(d, y);
    let sum = g.sub(d, z);
    let [rebuilt] = g.reassociated_for_latency(&[sum], first)[..] else {
        panic!("one output")
    };
    match g.op(rebuilt) {
        Op::Add(a, b) | Op::Sub(a, b) => assert!(a == late || b == late, "{:?}", g.op(rebuilt)),
        other => panic!("a sum: {other:?}"),
    }
    let mut rng = Rng(11);
    for _ in 0..100 {
        let inputs: Vec<f64> = (0..4).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let (before, after) = (g.eval(sum, &inputs), g.eval(rebuilt, &inputs));
        assert!((after - before).abs() < 1e-14, "{after} vs {before}");
    }
}

/// Of two outputs, the one that ends long before the other is off the critical path: its
/// product keeps the written order (reassociating it would shorten nothing).
#[test]
fn products_off_the_critical_path_are_kept() {
    let mut g = Graph::new();
    let [s, x, y, z] = ["s", "x", "y", "z"].map(|name| g.input(name));
    let early = g.recip(x);
    let late = g.sin(s);
    let critical = {
        let sin_sin = g.sin(late);
        g.mul(sin_sin, y)
    };
    let first = g.next_id();
    let p = g.mul(early, y);
    let off_path = g.mul(p, z);
    let outputs = g.reassociated_for_latency(&[critical, off_path], first);
    assert_eq!(outputs, [critical, off_path]);
}

/// The chosen grouping stands although the graph has another product to regroup through:
/// `((late·y)·x)` with the value's `late·x` is `late·(x·y)`, not `(late·x)·y`, where `late` would
/// wait for two multiplications.
#[test]
fn the_chosen_grouping_is_not_regrouped() {
    let mut g = Graph::new();
    let [s, x, y] = ["s", "x", "y"].map(|name| g.input(name));
    let late = g.sin(s);
    let late_x = g.mul(late, x);
    let first = g.next_id();
    let p = g.mul_as_grouped(late, y);
    let product = g.mul_as_grouped(p, x);
    let [rebuilt, _] = g.reassociated_for_latency(&[product, late_x], first)[..] else {
        panic!("two outputs")
    };
    let x_y = g.mul_as_grouped(x, y);
    assert_eq!(rebuilt, g.mul_as_grouped(late, x_y), "{:?}", g.op(rebuilt));
}
