//! Unit tests: the simplifier, the printer, the derivative of every op, and the kernels against
//! the model in f64 (finite differences) in all three regimes of the clamp.

use std::collections::HashMap;

use lbcs_model::{Coverage, Globals, Link, Obstacle, Pose};
use quote::quote;

use crate::emit::emit_body;
use crate::graph::{Graph, NodeId, Op};
use crate::{ClampRule, Error, Mutation, Options, Trig, trace_links, trace_obstacle};

// ---------------------------------------------------------------- an interpreter of emitted code

/// Evaluates the straight-line Rust that the printer emits (lets, arithmetic, `sin_cos`, `clamp`,
/// the `max`/`min` clamp, the indicator `if`, field accesses, `?` calls and the result struct), so that tests can check
/// the printed code against the graph. `env` holds the inputs; `call` answers external calls.
/// Answers an external call: `(field, value)` of its result (field `""` for a plain `f64`).
type Call<'a> = &'a mut dyn FnMut(&[f64]) -> Vec<(String, f64)>;

struct Interpreter<'a> {
    env: HashMap<String, f64>,
    call: Call<'a>,
}

impl Interpreter<'_> {
    fn expr(&mut self, expr: &syn::Expr) -> Vec<f64> {
        use syn::Expr;
        let one = |v: f64| vec![v];
        match expr {
            Expr::Lit(lit) => match &lit.lit {
                syn::Lit::Float(f) => one(f.base10_parse::<f64>().unwrap()),
                other => panic!("unexpected literal {}", quote!(#other)),
            },
            Expr::Path(path) => {
                let name = quote!(#path).to_string();
                one(*self
                    .env
                    .get(&name)
                    .unwrap_or_else(|| panic!("unbound {name}")))
            }
            Expr::Field(field) => {
                let name = quote!(#field).to_string().replace(' ', "");
                one(*self
                    .env
                    .get(&name)
                    .unwrap_or_else(|| panic!("unbound {name}")))
            }
            Expr::Paren(inner) => self.expr(&inner.expr),
            Expr::Unary(unary) => one(-self.scalar(&unary.expr)),
            Expr::Binary(binary) => {
                let (a, b) = (self.scalar(&binary.left), self.scalar(&binary.right));
                one(match binary.op {
                    syn::BinOp::Add(_) => a + b,
                    syn::BinOp::Sub(_) => a - b,
                    syn::BinOp::Mul(_) => a * b,
                    syn::BinOp::Div(_) => a / b,
                    syn::BinOp::Gt(_) => f64::from(u8::from(a > b)),
                    syn::BinOp::Lt(_) => f64::from(u8::from(a < b)),
                    syn::BinOp::Le(_) => f64::from(u8::from(a <= b)),
                    syn::BinOp::And(_) => f64::from(u8::from(a != 0.0 && b != 0.0)),
                    ref op => panic!("unexpected operator {}", quote!(#op)),
                })
            }
            Expr::If(branch) => {
                let condition = self.scalar(&branch.cond);
                let taken = if condition != 0.0 {
                    &branch.then_branch
                } else {
                    match branch.else_branch.as_ref().map(|(_, e)| &**e) {
                        Some(Expr::Block(block)) => &block.block,
                        _ => panic!("if without else block"),
                    }
                };
                self.block(taken)
            }
            Expr::MethodCall(call) => {
                let receiver = self.scalar(&call.receiver);
                let args: Vec<f64> = call.args.iter().map(|a| self.scalar(a)).collect();
                match call.method.to_string().as_str() {
                    "sin_cos" | "polynomial_sin_cos" => vec![receiver.sin(), receiver.cos()],
                    "sin" => one(receiver.sin()),
                    "cos" => one(receiver.cos()),
                    "clamp_between" => one(receiver.max(args[0]).min(args[1])),
                    "le_indicator" => one(f64::from(u8::from(receiver <= args[0]))),
                    other => panic!("unexpected method {other}"),
                }
            }
            Expr::Struct(structure) => structure
                .fields
                .iter()
                .flat_map(|field| self.expr(&field.expr))
                .collect(),
            Expr::Array(array) => array.elems.iter().flat_map(|e| self.expr(e)).collect(),
            Expr::Call(call) => {
                // `Ok(result)` or `S::constant(literal)`
                assert_eq!(call.args.len(), 1);
                let callee = &call.func;
                match quote!(#callee).to_string().replace(' ', "").as_str() {
                    "Ok" | "S::constant" => self.expr(&call.args[0]),
                    other => panic!("unexpected call {other}"),
                }
            }
            Expr::Reference(reference) => self.expr(&reference.expr),
            Expr::Try(attempt) => {
                let Expr::Call(call) = &*attempt.expr else {
                    panic!("? on a non-call")
                };
                let arguments = self.expr(&call.args[0]);
                let results = (self.call)(&arguments);
                results.into_iter().map(|(_, v)| v).collect()
            }
            other => panic!("unexpected expression {}", quote!(#other)),
        }
    }

    fn scalar(&mut self, expr: &syn::Expr) -> f64 {
        let values = self.expr(expr);
        assert_eq!(values.len(), 1, "expected a scalar: {}", quote!(#expr));
        values[0]
    }

    fn block(&mut self, block: &syn::Block) -> Vec<f64> {
        let mut result = Vec::new();
        for statement in &block.stmts {
            match statement {
                syn::Stmt::Local(local) => {
                    let init = &local.init.as_ref().expect("let with a value").expr;
                    match &local.pat {
                        syn::Pat::Ident(name) => {
                            let name = name.ident.to_string();
                            if let syn::Expr::Try(attempt) = &**init {
                                let syn::Expr::Call(call) = &*attempt.expr else {
                                    panic!()
                                };
                                let arguments = self.expr(&call.args[0]);
                                for (field, value) in (self.call)(&arguments) {
                                    let key = if field.is_empty() {
                                        name.clone()
                                    } else {
                                        format!("{name}.{field}")
                                    };
                                    self.env.insert(key, value);
                                }
                            } else {
                                let value = self.scalar(init);
                                self.env.insert(name, value);
                            }
                        }
                        syn::Pat::Tuple(tuple) => {
                            let values = self.expr(init);
                            for (pattern, value) in tuple.elems.iter().zip(values) {
                                self.env.insert(quote!(#pattern).to_string(), value);
                            }
                        }
                        // Destructuring of the inputs: the tests bind those by name.
                        _ => {}
                    }
                }
                syn::Stmt::Expr(expr, None) => result = self.expr(expr),
                other => panic!("unexpected statement {}", quote!(#other)),
            }
        }
        result
    }
}

/// Runs function `name` of `source` with `inputs`.
fn run_emitted(
    source: &str,
    name: &str,
    inputs: &HashMap<String, f64>,
    call: Call<'_>,
) -> Vec<f64> {
    let file = syn::parse_file(source).expect("generated code parses");
    let function = file
        .items
        .iter()
        .find_map(|item| match item {
            syn::Item::Fn(function) if function.sig.ident == name => Some(function),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no function {name}"));
    let mut interpreter = Interpreter {
        env: inputs.clone(),
        call,
    };
    interpreter.block(&function.block)
}

/// A function around an emitted body with outputs `[o0, o1, …]`.
fn body_source(graph: &Graph, outputs: &[NodeId]) -> Result<String, Error> {
    body_source_with(graph, outputs, false)
}

fn body_source_with(graph: &Graph, outputs: &[NodeId], pair: bool) -> Result<String, Error> {
    let options = Options {
        pair_reciprocals: pair,
        trig: Trig::Library,
        ..Options::default()
    };
    let body = emit_body(graph, outputs, &options)?;
    let statements = &body.statements;
    let results = &body.outputs;
    let tokens = quote! {
        fn f() -> [f64; 0] { #(#statements)* [#(#results),*] }
    };
    let file: syn::File = syn::parse2(tokens).map_err(|e| Error::Syntax(e.to_string()))?;
    Ok(prettyplease::unparse(&file))
}

// ---------------------------------------------------------------------------------- simplifier

fn graph_xy() -> (Graph, NodeId, NodeId) {
    let mut graph = Graph::new();
    let x = graph.input("x");
    let y = graph.input("y");
    (graph, x, y)
}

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
    let at_most = g.at_most(two, three);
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
        polynomial.contains("= theta.polynomial_sin_cos();"),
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

// ------------------------------------------------------------------------------------- printer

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
    assert!(printed(|g, x, _| g.recip(x)).contains("let t0 = S::constant(1.0_f64) / x;"));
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
    let indicator = printed(|g, x, y| g.at_most(x, y));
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
        source.contains("let t0 = S::constant(1.0_f64) / y;"),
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
    assert!(paired.contains("let t0 = x * y;"), "{paired}");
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
    let indicator = g.at_most(y, one); // AtMost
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

// ----------------------------------------------------------------------------- differentiation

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
            let partials = g.gradient(output, &[x, y], ClampRule::ChainRule, None);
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

/// A tiny deterministic generator (xorshift), so tests need no extra dependency.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, low: f64, high: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        low + (high - low) * ((self.0 >> 11) as f64 / (1_u64 << 53) as f64)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Regime {
    Interior,
    ClampedAtZero,
    ClampedAtOne,
}

const REGIMES: [Regime; 3] = [
    Regime::Interior,
    Regime::ClampedAtZero,
    Regime::ClampedAtOne,
];

/// An obstacle next to the arm at pose `(theta, base, prismatic)` whose closest point is in
/// `regime`, with a clearance well inside the domain and away from the clamp's kinks.
fn obstacle_in(
    rng: &mut Rng,
    theta: f64,
    base: f64,
    prismatic: f64,
    coverage: Coverage,
    regime: Regime,
) -> Obstacle<f64> {
    let reach = base + prismatic;
    let start = match coverage {
        Coverage::Prismatic => base,
        Coverage::WholeArm => 0.0,
    };
    let length = reach - start;
    // Distance along the arm from the base: λ = (reach − along)/length.
    let along = match regime {
        Regime::Interior => start + length * rng.uniform(0.2, 0.8),
        Regime::ClampedAtZero => reach + rng.uniform(0.3, 1.0),
        Regime::ClampedAtOne => start - rng.uniform(0.3, 1.0),
    };
    let side = rng.uniform(0.8, 1.5)
        * if rng.uniform(0.0, 1.0) < 0.5 {
            -1.0
        } else {
            1.0
        };
    let (s, c) = theta.sin_cos();
    Obstacle {
        ox: along * c - side * s,
        oy: along * s + side * c,
        ro: rng.uniform(0.1, 0.5),
        beta: rng.uniform(0.5, 2.0),
    }
}

fn obstacle_inputs(graph: &Graph, pose: &Pose<f64>, obstacle: &Obstacle<f64>) -> Vec<f64> {
    let by_name = |name: &str| match name {
        "cos" => pose.cos,
        "sin" => pose.sin,
        "base" => pose.base,
        "prismatic" => pose.prismatic,
        "ox" => obstacle.ox,
        "oy" => obstacle.oy,
        "ro" => obstacle.ro,
        "beta" => obstacle.beta,
        other => panic!("unknown input {other}"),
    };
    graph
        .input_names()
        .iter()
        .map(|name| by_name(name))
        .collect()
}

/// `[W, β/W, ∂/∂θ, ∂/∂R]` from the traced obstacle graph.
fn obstacle_outputs(
    traced: &crate::Traced,
    pose: &Pose<f64>,
    obstacle: &Obstacle<f64>,
) -> Vec<f64> {
    let inputs = obstacle_inputs(&traced.graph, pose, obstacle);
    let values = traced.graph.eval_all(&inputs, &mut |_, _| unreachable!());
    traced.outputs.iter().map(|o| values[o.index()]).collect()
}

fn relative_error(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + b.abs())
}

/// The largest relative error of the obstacle kernel's partials against finite differences of the
/// model, over random poses in all three regimes.
fn obstacle_kernel_error(options: &Options) -> f64 {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut worst: f64 = 0.0;
    for coverage in Coverage::ALL {
        let traced = trace_obstacle(coverage, true, options);
        for regime in REGIMES {
            for _ in 0..20 {
                let theta = rng.uniform(-3.0, 3.0);
                let base = rng.uniform(1.0, 4.0);
                let prismatic = rng.uniform(0.5, 3.0);
                let obstacle = obstacle_in(&mut rng, theta, base, prismatic, coverage, regime);
                let pose = Pose::new(theta, base, &[prismatic]);
                let outputs = obstacle_outputs(&traced, &pose, &obstacle);
                let barrier = |theta: f64, prismatic: f64| {
                    lbcs_model::obstacle_barrier(
                        &Pose::new(theta, base, &[prismatic]),
                        &obstacle,
                        coverage,
                    )
                };
                let lambda =
                    lbcs_model::closest_point_parameter(&pose, &obstacle, coverage).clamp(0.0, 1.0);
                match regime {
                    Regime::Interior => assert!(lambda > 0.0 && lambda < 1.0),
                    Regime::ClampedAtZero => assert_eq!(lambda, 0.0),
                    Regime::ClampedAtOne => assert_eq!(lambda, 1.0),
                }
                let w = lbcs_model::obstacle_clearance(&pose, &obstacle, coverage);
                assert!(w > 0.0);
                assert!(relative_error(outputs[0], w) < 1e-12);
                assert!(relative_error(outputs[1], barrier(theta, prismatic)) < 1e-12);
                let h = 1e-6;
                let fd_theta =
                    (barrier(theta + h, prismatic) - barrier(theta - h, prismatic)) / (2.0 * h);
                let fd_r =
                    (barrier(theta, prismatic + h) - barrier(theta, prismatic - h)) / (2.0 * h);
                worst = worst
                    .max(relative_error(outputs[2], fd_theta))
                    .max(relative_error(outputs[3], fd_r));
            }
        }
    }
    worst
}

#[test]
fn obstacle_kernels_match_finite_differences_in_every_regime() {
    for clamp in [ClampRule::Envelope, ClampRule::ChainRule] {
        let error = obstacle_kernel_error(&Options {
            clamp,
            ..Options::default()
        });
        assert!(error < 1e-6, "{clamp:?}: {error}");
    }
}

#[test]
fn obstacle_mutation_is_caught() {
    let options = Options {
        mutation: Some(Mutation::ObstacleThetaSinTerm),
        ..Options::default()
    };
    assert!(obstacle_kernel_error(&options) > 1e-3);
}

#[test]
fn envelope_and_chain_rule_agree() {
    let mut rng = Rng(42);
    for coverage in Coverage::ALL {
        let envelope = trace_obstacle(coverage, true, &Options::default());
        let chain = trace_obstacle(
            coverage,
            true,
            &Options {
                clamp: ClampRule::ChainRule,
                ..Options::default()
            },
        );
        assert!(
            envelope.graph.len() < chain.graph.len(),
            "the envelope rule prunes Ω"
        );
        for regime in REGIMES {
            for _ in 0..20 {
                let theta = rng.uniform(-3.0, 3.0);
                let (base, prismatic) = (rng.uniform(1.0, 4.0), rng.uniform(0.5, 3.0));
                let obstacle = obstacle_in(&mut rng, theta, base, prismatic, coverage, regime);
                let pose = Pose::new(theta, base, &[prismatic]);
                let a = obstacle_outputs(&envelope, &pose, &obstacle);
                let b = obstacle_outputs(&chain, &pose, &obstacle);
                for (a, b) in a.iter().zip(&b) {
                    assert!(relative_error(*a, *b) < 1e-12, "{regime:?}: {a} vs {b}");
                }
            }
        }
    }
}

/// A random arm of `n` links in the domain, with obstacles in the given regimes.
struct Scene {
    theta: f64,
    r: Vec<f64>,
    links: Vec<Link<f64>>,
    globals: Globals<f64>,
    obstacles: Vec<Obstacle<f64>>,
    coverage: Coverage,
}

fn scene(rng: &mut Rng, n: usize, coverage: Coverage, regimes: &[Regime]) -> Scene {
    let links: Vec<Link<f64>> = (0..n)
        .map(|_| Link {
            r_max: rng.uniform(1.0, 2.0),
            gamma: rng.uniform(0.01, 0.5),
            upsilon: rng.uniform(0.01, 0.5),
        })
        .collect();
    let r: Vec<f64> = links
        .iter()
        .map(|l| l.r_max * rng.uniform(0.2, 0.8))
        .collect();
    let globals = Globals {
        base: rng.uniform(1.0, 3.0),
        alpha: rng.uniform(0.1, 1.0),
        a: rng.uniform(-3.0, 3.0),
        b: rng.uniform(-3.0, 3.0),
    };
    let theta = rng.uniform(-3.0, 3.0);
    let prismatic: f64 = r.iter().sum();
    let obstacles = regimes
        .iter()
        .map(|regime| obstacle_in(rng, theta, globals.base, prismatic, coverage, *regime))
        .collect();
    Scene {
        theta,
        r,
        links,
        globals,
        obstacles,
        coverage,
    }
}

impl Scene {
    fn lyapunov(&self, theta: f64, r: &[f64]) -> f64 {
        lbcs_model::lyapunov(
            theta,
            r,
            &self.links,
            &self.globals,
            &self.obstacles,
            self.coverage,
        )
    }

    fn inputs(&self, graph: &Graph) -> Vec<f64> {
        graph
            .input_names()
            .iter()
            .map(|name| self.input(name))
            .collect()
    }

    fn input(&self, name: &str) -> f64 {
        match name {
            "theta" => self.theta,
            "base" => self.globals.base,
            "alpha" => self.globals.alpha,
            "a" => self.globals.a,
            "b" => self.globals.b,
            _ => {
                let (field, k) = name.rsplit_once('_').expect("indexed input");
                let k: usize = k.parse().unwrap();
                match field {
                    "r" => self.r[k],
                    "r_max" => self.links[k].r_max,
                    "gamma" => self.links[k].gamma,
                    "upsilon" => self.links[k].upsilon,
                    other => panic!("unknown input {other}"),
                }
            }
        }
    }

    /// The obstacle sum and its partials at `pose` from the traced obstacle kernel.
    fn obstacle_sum(&self, kernel: &crate::Traced, pose: &[f64]) -> Vec<f64> {
        let pose = Pose {
            cos: pose[0],
            sin: pose[1],
            base: pose[2],
            prismatic: pose[3],
        };
        self.obstacles.iter().fold(vec![0.0; 3], |sum, obstacle| {
            let term = obstacle_outputs(kernel, &pose, obstacle);
            vec![sum[0] + term[1], sum[1] + term[2], sum[2] + term[3]]
        })
    }
}

/// The largest relative error of the per-`n` kernel (fed by the obstacle kernel) against finite
/// differences of `lbcs_model::lyapunov`.
fn link_kernel_error(n: usize, options: &Options) -> f64 {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d ^ n as u64);
    let traced = trace_links(n, true, options);
    let mut worst: f64 = 0.0;
    for coverage in Coverage::ALL {
        let obstacle_kernel = trace_obstacle(coverage, true, &Options::default());
        for regimes in [
            &[][..],
            &[Regime::Interior],
            &[Regime::ClampedAtZero, Regime::ClampedAtOne],
        ] {
            for _ in 0..10 {
                let scene = scene(&mut rng, n, coverage, regimes);
                let values = traced
                    .graph
                    .eval_all(&scene.inputs(&traced.graph), &mut |_, pose| {
                        scene.obstacle_sum(&obstacle_kernel, pose)
                    });
                let outputs: Vec<f64> = traced.outputs.iter().map(|o| values[o.index()]).collect();
                let value = scene.lyapunov(scene.theta, &scene.r);
                assert!(
                    relative_error(outputs[0], value) < 1e-12,
                    "{} vs {value}",
                    outputs[0]
                );
                let h = 1e-6;
                let fd_theta = (scene.lyapunov(scene.theta + h, &scene.r)
                    - scene.lyapunov(scene.theta - h, &scene.r))
                    / (2.0 * h);
                worst = worst.max(relative_error(outputs[1], fd_theta));
                for k in 0..n {
                    let shifted = |delta: f64| {
                        let mut r = scene.r.clone();
                        r[k] += delta;
                        scene.lyapunov(scene.theta, &r)
                    };
                    let fd = (shifted(h) - shifted(-h)) / (2.0 * h);
                    worst = worst.max(relative_error(outputs[2 + k], fd));
                }
            }
        }
    }
    worst
}

#[test]
fn link_kernels_match_finite_differences() {
    for n in 1..=3 {
        let error = link_kernel_error(n, &Options::default());
        assert!(error < 1e-6, "n = {n}: {error}");
    }
}

#[test]
fn link_mutations_are_caught() {
    for mutation in [
        Mutation::ObstacleSumPrismatic,
        Mutation::ObstacleSumTheta,
        Mutation::FirstLinkBarrier,
    ] {
        let options = Options {
            mutation: Some(mutation),
            ..Options::default()
        };
        assert!(
            link_kernel_error(2, &options) > 1e-3,
            "{mutation:?} not caught"
        );
    }
}

// ------------------------------------------------------------------ the emitted kernels, whole

/// Printed code may round differently from the graph (`a / b` for `a · (1/b)`), by an ulp or so.
fn assert_close(printed: &[f64], expected: &[f64]) {
    assert_eq!(printed.len(), expected.len());
    for (p, e) in printed.iter().zip(expected) {
        assert!(
            (p - e).abs() < 1e-13 * (1.0 + e.abs()),
            "{printed:?} vs {expected:?}"
        );
    }
}

/// The printed per-`n` kernels compute what the graph computes.
#[test]
fn printed_link_kernels_match_the_graph() {
    let mut rng = Rng(7);
    for n in 1..=3 {
        let source = crate::link_kernels(n, &Options::default()).unwrap();
        let traced = trace_links(n, true, &Options::default());
        let obstacle_kernel = trace_obstacle(Coverage::Prismatic, true, &Options::default());
        let scene = scene(&mut rng, n, Coverage::Prismatic, &[Regime::Interior]);
        let inputs: HashMap<String, f64> = traced
            .graph
            .input_names()
            .iter()
            .map(|name| (name.clone(), scene.input(name)))
            .collect();
        let printed = run_emitted(
            &source,
            &format!("value_gradient_{n}"),
            &inputs,
            &mut |pose| {
                let sum = scene.obstacle_sum(&obstacle_kernel, pose);
                ["value", "d_theta", "d_prismatic"]
                    .iter()
                    .map(|f| f.to_string())
                    .zip(sum)
                    .collect()
            },
        );
        let values = traced
            .graph
            .eval_all(&scene.inputs(&traced.graph), &mut |_, pose| {
                scene.obstacle_sum(&obstacle_kernel, pose)
            });
        let expected: Vec<f64> = traced.outputs.iter().map(|o| values[o.index()]).collect();
        assert_close(&printed, &expected);
        let value = run_emitted(&source, &format!("value_{n}"), &inputs, &mut |pose| {
            vec![(String::new(), scene.obstacle_sum(&obstacle_kernel, pose)[0])]
        });
        assert!(relative_error(value[0], expected[0]) < 1e-14);
    }
}

/// The printed obstacle kernels compute what the model computes.
#[test]
fn printed_obstacle_kernels_match_the_graph() {
    let source = crate::obstacle_kernels(&Options::default()).unwrap();
    let mut rng = Rng(11);
    for coverage in Coverage::ALL {
        let traced = trace_obstacle(coverage, true, &Options::default());
        for regime in REGIMES {
            let (theta, base, prismatic) = (0.7, 2.0, 1.5);
            let obstacle = obstacle_in(&mut rng, theta, base, prismatic, coverage, regime);
            let pose = Pose::new(theta, base, &[prismatic]);
            let inputs: HashMap<String, f64> = traced
                .graph
                .input_names()
                .iter()
                .cloned()
                .zip(obstacle_inputs(&traced.graph, &pose, &obstacle))
                .collect();
            let name = format!("obstacle_{}", coverage.name());
            let printed = run_emitted(&source, &name, &inputs, &mut |_| unreachable!());
            assert_close(&printed, &obstacle_outputs(&traced, &pose, &obstacle));
        }
    }
}

#[test]
fn generation_is_deterministic() {
    let options = Options::default();
    assert_eq!(
        crate::link_kernels(3, &options),
        crate::link_kernels(3, &options)
    );
    assert_eq!(
        crate::obstacle_kernels(&options),
        crate::obstacle_kernels(&options)
    );
    assert_eq!(crate::dispatch(4), crate::dispatch(4));
}

#[test]
fn generated_files_parse_and_carry_the_header() {
    let options = Options::default();
    let files = [
        crate::link_kernels(2, &options).unwrap(),
        crate::obstacle_kernels(&options).unwrap(),
        crate::dispatch(3).unwrap(),
        crate::dispatch(0).unwrap(),
    ];
    for file in &files {
        assert!(file.starts_with("// @generated by lbcs-codegen "), "{file}");
        assert!(
            !file.contains("//!") && !file.contains("#!["),
            "no inner attributes"
        );
        assert!(
            !file.contains("NaN") && !file.contains("inf"),
            "no non-finite literal"
        );
        syn::parse_file(file).expect("parses");
    }
    assert!(files[0].contains("before CSE") && files[0].contains("after CSE"));
    assert!(files[2].contains("<&[Link<S>; 3]>::try_from(links)"));
}

#[test]
fn no_kernel_for_zero_links() {
    assert_eq!(
        crate::link_kernels(0, &Options::default()),
        Err(Error::InvalidLinkCount(0))
    );
}

#[test]
fn tracing_nests_and_restores() {
    use lbcs_model::Scalar;
    let (outer, inner_len) = Graph::trace(|| {
        let x = crate::Sym::input("x");
        let (inner, ()) = Graph::trace(|| {
            let _ = crate::Sym::input("y") + crate::Sym::constant(1.0);
        });
        let _ = x * x;
        inner.len()
    });
    assert_eq!(inner_len, 3);
    assert_eq!(outer.len(), 2);
}
