//! An interpreter of emitted code, so that tests can run what the printer prints.

use std::collections::HashMap;

use quote::quote;

use crate::emit::emit_body;
use crate::graph::{Graph, NodeId};
use crate::{Error, Options, Trig};

/// Evaluates the straight-line Rust that the printer emits (lets, arithmetic, `sin_cos`, `clamp`,
/// the `max`/`min` clamp, the indicator `if`, field accesses, `?` calls and the result struct), so that tests can check
/// the printed code against the graph. `env` holds the inputs; `call` answers external calls.
/// Answers an external call: `(field, value)` of its result (field `""` for a plain `f64`).
pub(super) type Call<'a> = &'a mut dyn FnMut(&[f64]) -> Vec<(String, f64)>;

/// `a op b` for the operators the printer emits.
fn binary_op(op: &syn::BinOp, a: f64, b: f64) -> f64 {
    match op {
        syn::BinOp::Add(_) => a + b,
        syn::BinOp::Sub(_) => a - b,
        syn::BinOp::Mul(_) => a * b,
        syn::BinOp::Div(_) => a / b,
        syn::BinOp::Gt(_) => f64::from(u8::from(a > b)),
        syn::BinOp::Lt(_) => f64::from(u8::from(a < b)),
        syn::BinOp::Le(_) => f64::from(u8::from(a <= b)),
        syn::BinOp::And(_) => f64::from(u8::from(a != 0.0 && b != 0.0)),
        op => panic!("unexpected operator {}", quote!(#op)),
    }
}

pub(super) struct Interpreter<'a> {
    env: HashMap<String, f64>,
    call: Call<'a>,
}

impl Interpreter<'_> {
    pub(super) fn expr(&mut self, expr: &syn::Expr) -> Vec<f64> {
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
                one(binary_op(&binary.op, a, b))
            }
            Expr::If(branch) => self.if_branch(branch),
            Expr::MethodCall(call) => self.method_call(call),
            Expr::Struct(structure) => structure
                .fields
                .iter()
                .flat_map(|field| self.expr(&field.expr))
                .collect(),
            Expr::Array(array) => array.elems.iter().flat_map(|e| self.expr(e)).collect(),
            Expr::Call(call) => {
                // `Ok(result)`, `S::constant(literal)` or `QuarterTurn::none(cos, sin)`
                let callee = &call.func;
                match quote!(#callee).to_string().replace(' ', "").as_str() {
                    "Ok" | "S::constant" if call.args.len() == 1 => self.expr(&call.args[0]),
                    "QuarterTurn::none" if call.args.len() == 2 => {
                        let (cos, sin) = (self.scalar(&call.args[0]), self.scalar(&call.args[1]));
                        vec![1.0, 0.0, cos, sin]
                    }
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

    fn if_branch(&mut self, branch: &syn::ExprIf) -> Vec<f64> {
        let condition = self.scalar(&branch.cond);
        let taken = if condition != 0.0 {
            &branch.then_branch
        } else {
            match branch.else_branch.as_ref().map(|(_, e)| &**e) {
                Some(syn::Expr::Block(block)) => &block.block,
                _ => panic!("if without else block"),
            }
        };
        self.block(taken)
    }

    fn method_call(&mut self, call: &syn::ExprMethodCall) -> Vec<f64> {
        let receiver = self.scalar(&call.receiver);
        let args: Vec<f64> = call.args.iter().map(|a| self.scalar(a)).collect();
        match call.method.to_string().as_str() {
            "sin_cos" => vec![receiver.sin(), receiver.cos()],
            // The quarter turn stands for its angle here: its `sin_cos` follows.
            "polynomial_quarter_turn" => vec![receiver],
            "sin" => vec![receiver.sin()],
            "cos" => vec![receiver.cos()],
            "clamp_between" => vec![receiver.max(args[0]).min(args[1])],
            "le_indicator" => vec![f64::from(u8::from(receiver <= args[0]))],
            other => panic!("unexpected method {other}"),
        }
    }

    pub(super) fn scalar(&mut self, expr: &syn::Expr) -> f64 {
        let values = self.expr(expr);
        assert_eq!(values.len(), 1, "expected a scalar: {}", quote!(#expr));
        values[0]
    }

    pub(super) fn block(&mut self, block: &syn::Block) -> Vec<f64> {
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
pub(super) fn run_emitted(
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
pub(super) fn body_source(graph: &Graph, outputs: &[NodeId]) -> Result<String, Error> {
    body_source_with(graph, outputs, false)
}

pub(super) fn body_source_with(
    graph: &Graph,
    outputs: &[NodeId],
    pair: bool,
) -> Result<String, Error> {
    let options = Options {
        pair_reciprocals: pair,
        trig: Trig::Library,
        reassociate_products: false,
        ..Options::default()
    };
    let body = emit_body(graph, outputs, &options)?;
    let statements = &body.statements;
    let results = &body.outputs;
    let tokens = quote! {
        fn f() -> [f64; 0] { #(#statements)* [#(#results),*] }
    };
    let file: syn::File = syn::parse2(tokens).map_err(|e| Error::Syntax(e.to_string()))?;
    Ok(crate::comments_from_markers(&prettyplease::unparse(&file)))
}
