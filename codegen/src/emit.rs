//! From graph to Rust tokens: one `let` per emitted node, in arena (topological) order, and the op
//! counts of what was emitted and of the expression tree it stands for.

use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

use crate::graph::{Graph, NodeId, Op};
use crate::{Error, OpCounts, Options, Trig};

/// An identifier token.
pub(crate) fn ident(name: &str) -> Ident {
    Ident::new(name, Span::call_site())
}

/// A constant of the kernel's scalar type `S`, such as `S::constant(0.5_f64)`: the kernels are
/// generic over `S` (one state in `f64`, or several in lanes).
fn constant(value: f64) -> Result<TokenStream, Error> {
    if !value.is_finite() {
        return Err(Error::NonFinite(value));
    }
    let text = format!("{:?}_f64", value.abs());
    let literal = syn::LitFloat::new(&text, Span::call_site());
    Ok(if value.is_sign_negative() && value != 0.0 {
        quote!(S::constant(-#literal))
    } else {
        quote!(S::constant(#literal))
    })
}

/// The straight-line code of a kernel body.
pub(crate) struct Body {
    /// The statements, in order.
    pub statements: Vec<TokenStream>,
    /// An expression for each requested output.
    pub outputs: Vec<TokenStream>,
    /// Which inputs (by input index) the body reads.
    pub used_inputs: Vec<bool>,
    /// Operations actually emitted.
    pub emitted: OpCounts,
    /// Operations of the expression trees of the outputs, counted with multiplicity.
    pub tree: OpCounts,
}

/// How a node is referred to once emitted.
#[derive(Clone)]
enum Name {
    /// Not referable (not reachable, or folded into its single user).
    None,
    /// An atom that can appear as an operand as is: an identifier or a field access.
    Atom(TokenStream),
    /// A literal; negative ones need parentheses as operands.
    Literal(f64),
}

struct Emitter<'g> {
    graph: &'g Graph,
    names: Vec<Name>,
    /// Reciprocals printed inside their single `Mul` user as a division.
    inline_recip: Vec<bool>,
    next_temp: usize,
    statements: Vec<TokenStream>,
    emitted: OpCounts,
    emitted_calls: Vec<bool>,
}

impl Emitter<'_> {
    fn operand(&self, id: NodeId) -> Result<TokenStream, Error> {
        match &self.names[id.index()] {
            Name::Atom(tokens) => Ok(tokens.clone()),
            Name::Literal(value) => constant(*value),
            Name::None => Err(Error::Internal(format!(
                "node {} used before it is emitted",
                id.0
            ))),
        }
    }

    fn temp(&mut self) -> Ident {
        let name = ident(&format!("t{}", self.next_temp));
        self.next_temp += 1;
        name
    }

    fn bind(&mut self, id: NodeId, expression: TokenStream) {
        let name = self.temp();
        self.statements.push(quote!(let #name = #expression;));
        self.names[id.index()] = Name::Atom(quote!(#name));
    }

    fn emit_call(&mut self, call: u32) -> Result<(), Error> {
        if self.emitted_calls[call as usize] {
            return Ok(());
        }
        self.emitted_calls[call as usize] = true;
        let external = &self.graph.calls()[call as usize];
        let mut fields = Vec::new();
        for (field, id) in &external.arguments {
            let value = self.operand(*id)?;
            let field_ident = ident(field);
            // A field initialised by a local of the same name is written shorthand (clippy's
            // `redundant_field_names`).
            if value.to_string() == *field {
                fields.push(quote!(#field_ident));
            } else {
                fields.push(quote!(#field_ident: #value));
            }
        }
        let callee = ident(&external.callee);
        let binding = ident(&external.binding);
        let argument_type = ident(&external.argument_type);
        self.statements
            .push(quote!(let #binding = #callee(&#argument_type { #(#fields),* })?;));
        self.emitted.call += 1;
        Ok(())
    }
}

/// Emits the nodes that `outputs` need, in arena order. With `pair_reciprocals`, two reciprocals
/// share one division (see [`reciprocal_pairs`]); `trig` picks how a `sin_cos` pair is printed.
pub(crate) fn emit_body(
    graph: &Graph,
    outputs: &[NodeId],
    options: &Options,
) -> Result<Body, Error> {
    let Options {
        pair_reciprocals,
        trig,
        ..
    } = *options;
    let len = graph.len();
    let mut reachable = vec![false; len];
    let mut uses = vec![0_u32; len];
    for output in outputs {
        reachable[output.index()] = true;
        uses[output.index()] += 1;
    }
    for index in (0..len).rev() {
        if reachable[index] {
            for operand in graph.operands(NodeId(index as u32)) {
                reachable[operand.index()] = true;
                uses[operand.index()] += 1;
            }
        }
    }

    let partner = if pair_reciprocals {
        reciprocal_pairs(graph, &reachable)
    } else {
        vec![None; len]
    };
    let mut paired = vec![false; len];
    for (first, second) in partner.iter().enumerate() {
        if let Some(second) = second {
            paired[first] = true;
            paired[second.index()] = true;
        }
    }

    // An unpaired reciprocal with one use, by a product, prints as a division: `a / b` rather
    // than `let t = 1.0 / b; a * t`.
    let mut inline_recip = vec![false; len];
    for (index, _) in reachable
        .iter()
        .enumerate()
        .filter(|(_, reachable)| **reachable)
    {
        if let Op::Mul(a, b) = graph.op(NodeId(index as u32)) {
            let candidate = |id: NodeId| {
                matches!(graph.op(id), Op::Recip(_))
                    && uses[id.index()] == 1
                    && a != b
                    && !paired[id.index()]
            };
            if candidate(b) {
                inline_recip[b.index()] = true;
            } else if candidate(a) {
                inline_recip[a.index()] = true;
            }
        }
    }

    // For the second reciprocal of a pair: the first's operand and the shared `1/(a·b)`.
    let mut shared: Vec<Option<(NodeId, Ident)>> = vec![None; len];

    let mut emitter = Emitter {
        graph,
        names: vec![Name::None; len],
        inline_recip,
        next_temp: 0,
        statements: Vec::new(),
        emitted: OpCounts::default(),
        emitted_calls: vec![false; graph.calls().len()],
    };
    let mut used_inputs = vec![false; graph.input_names().len()];

    for index in 0..len {
        if !reachable[index] {
            continue;
        }
        let id = NodeId(index as u32);
        match graph.op(id) {
            Op::Const(bits) => {
                let value = f64::from_bits(bits);
                constant(value)?;
                emitter.names[index] = Name::Literal(value);
            }
            Op::Input(input) => {
                used_inputs[input as usize] = true;
                let name = ident(&graph.input_names()[input as usize]);
                emitter.names[index] = Name::Atom(quote!(#name));
            }
            Op::External { call, output } => {
                emitter.emit_call(call)?;
                let external = &graph.calls()[call as usize];
                let binding = ident(&external.binding);
                emitter.names[index] = Name::Atom(match &external.outputs[output as usize] {
                    Some(field) => {
                        let field = ident(field);
                        quote!(#binding.#field)
                    }
                    None => quote!(#binding),
                });
            }
            Op::Recip(_) if emitter.inline_recip[index] => {}
            Op::Add(a, b) => {
                let (a, b) = (emitter.operand(a)?, emitter.operand(b)?);
                emitter.emitted.add += 1;
                emitter.bind(id, quote!(#a + #b));
            }
            Op::Sub(a, b) => {
                let (a, b) = (emitter.operand(a)?, emitter.operand(b)?);
                emitter.emitted.sub += 1;
                emitter.bind(id, quote!(#a - #b));
            }
            Op::Mul(a, b) => {
                let (numerator, denominator) = match (graph.op(a), graph.op(b)) {
                    (_, Op::Recip(d)) if emitter.inline_recip[b.index()] => (a, Some(d)),
                    (Op::Recip(d), _) if emitter.inline_recip[a.index()] => (b, Some(d)),
                    _ => (a, None),
                };
                let numerator_tokens = emitter.operand(numerator)?;
                match denominator {
                    Some(d) => {
                        let d = emitter.operand(d)?;
                        emitter.emitted.div += 1;
                        emitter.bind(id, quote!(#numerator_tokens / #d));
                    }
                    None => {
                        let b = emitter.operand(b)?;
                        emitter.emitted.mul += 1;
                        emitter.bind(id, quote!(#numerator_tokens * #b));
                    }
                }
            }
            Op::Neg(a) => {
                let a = emitter.operand(a)?;
                emitter.emitted.neg += 1;
                emitter.bind(id, quote!(-#a));
            }
            Op::Recip(a) => {
                if let Some((first_operand, inverse)) = shared[index].take() {
                    // `1/b = a · (1/(a·b))`.
                    let a = emitter.operand(first_operand)?;
                    emitter.emitted.mul += 1;
                    emitter.bind(id, quote!(#a * #inverse));
                } else if let Some(second) = partner[index] {
                    // `1/a = b · (1/(a·b))`, and the partner's `1/b` is `a · (1/(a·b))`.
                    let Op::Recip(b) = graph.op(second) else {
                        return Err(Error::Internal("a reciprocal's partner is not one".into()));
                    };
                    let (a_tokens, b_tokens) = (emitter.operand(a)?, emitter.operand(b)?);
                    let product = emitter.temp();
                    let inverse = emitter.temp();
                    emitter
                        .statements
                        .push(quote!(let #product = #a_tokens * #b_tokens;));
                    let one = constant(1.0)?;
                    emitter
                        .statements
                        .push(quote!(let #inverse = #one / #product;));
                    emitter.emitted.mul += 2;
                    emitter.emitted.div += 1;
                    emitter.bind(id, quote!(#b_tokens * #inverse));
                    shared[second.index()] = Some((a, inverse));
                } else {
                    let a = emitter.operand(a)?;
                    let one = constant(1.0)?;
                    emitter.emitted.div += 1;
                    emitter.bind(id, quote!(#one / #a));
                }
            }
            Op::Sin(a) | Op::Cos(a) => {
                if !matches!(emitter.names[index], Name::None) {
                    continue; // named with its partner by `sin_cos`
                }
                let is_sin = matches!(graph.op(id), Op::Sin(_));
                let partner = graph.lookup_op(if is_sin { Op::Cos(a) } else { Op::Sin(a) });
                let receiver = emitter.operand(a)?;
                match partner.filter(|p| reachable[p.index()]) {
                    Some(partner) => {
                        let (sin_id, cos_id) = if is_sin { (id, partner) } else { (partner, id) };
                        let (sin, cos) = (emitter.temp(), emitter.temp());
                        emitter.statements.push(match trig {
                            Trig::Library => quote!(let (#sin, #cos) = #receiver.sin_cos();),
                            Trig::Polynomial => {
                                quote!(let (#sin, #cos) = #receiver.polynomial_sin_cos();)
                            }
                        });
                        emitter.names[sin_id.index()] = Name::Atom(quote!(#sin));
                        emitter.names[cos_id.index()] = Name::Atom(quote!(#cos));
                        emitter.emitted.sin += 1;
                        emitter.emitted.cos += 1;
                    }
                    None if is_sin => {
                        emitter.emitted.sin += 1;
                        emitter.bind(id, quote!(#receiver.sin()));
                    }
                    None => {
                        emitter.emitted.cos += 1;
                        emitter.bind(id, quote!(#receiver.cos()));
                    }
                }
            }
            Op::Clamp(a, lower, upper) => {
                let a = emitter.operand(a)?;
                let lower = emitter.operand(lower)?;
                let upper = emitter.operand(upper)?;
                emitter.emitted.clamp += 1;
                emitter.bind(id, quote!(#a.clamp_between(#lower, #upper)));
            }
            Op::AtMost(a, b) => {
                let a = emitter.operand(a)?;
                let b = emitter.operand(b)?;
                emitter.emitted.select += 1;
                emitter.bind(id, quote!(#a.le_indicator(#b)));
            }
        }
    }

    let tree = tree_counts_of(graph, outputs);
    let outputs = outputs
        .iter()
        .map(|output| match &emitter.names[output.index()] {
            Name::Literal(value) => constant(*value),
            _ => emitter.operand(*output),
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Body {
        statements: emitter.statements,
        outputs,
        used_inputs,
        emitted: emitter.emitted,
        tree,
    })
}

/// Pairs the reachable reciprocals: each with the next unpaired one whose operand is already
/// computed where the first is emitted, so that `1/a` and `1/b` come from one division, `1/(a·b)`.
///
/// A division costs several multiplications' throughput, and the link barriers need two
/// reciprocals per link (`1/Q_k`, `1/S_k`), which pair up. Each shared reciprocal costs about one
/// ulp more; `a·b` would underflow only for `a·b < 2⁻¹⁰²²`, and the runtime reports the resulting
/// infinity as an error, never as a number.
fn reciprocal_pairs(graph: &Graph, reachable: &[bool]) -> Vec<Option<NodeId>> {
    let standalone: Vec<NodeId> = (0..graph.len())
        .map(|index| NodeId(index as u32))
        .filter(|id| reachable[id.index()] && matches!(graph.op(*id), Op::Recip(_)))
        .collect();
    let mut partner = vec![None; graph.len()];
    let mut taken = vec![false; standalone.len()];
    for (i, &first) in standalone.iter().enumerate() {
        if taken[i] {
            continue;
        }
        let available = |id: &NodeId| match graph.op(*id) {
            Op::Recip(operand) => operand.index() < first.index(),
            _ => false,
        };
        if let Some(j) = (i + 1..standalone.len()).find(|&j| !taken[j] && available(&standalone[j]))
        {
            taken[i] = true;
            taken[j] = true;
            partner[first.index()] = Some(standalone[j]);
        }
    }
    partner
}

/// The op counts of the expression trees of `outputs`, each shared node counted once per path
/// (dynamic programming over the DAG, saturating, without expanding the tree).
pub(crate) fn tree_counts_of(graph: &Graph, outputs: &[NodeId]) -> OpCounts {
    let mut counts: Vec<OpCounts> = Vec::with_capacity(graph.len());
    for index in 0..graph.len() {
        let c = |id: NodeId| counts[id.index()];
        let mut own = OpCounts::default();
        let total = match graph.op(NodeId(index as u32)) {
            Op::Const(_) | Op::Input(_) => own,
            Op::Add(a, b) => {
                own.add = 1;
                own.plus(c(a)).plus(c(b))
            }
            Op::Sub(a, b) => {
                own.sub = 1;
                own.plus(c(a)).plus(c(b))
            }
            Op::Mul(a, b) => match (graph.op(a), graph.op(b)) {
                // `a · (1/d)` is the tree `a / d`: one division.
                (_, Op::Recip(d)) | (Op::Recip(d), _) => {
                    let other = if matches!(graph.op(b), Op::Recip(_)) {
                        a
                    } else {
                        b
                    };
                    own.div = 1;
                    own.plus(c(other)).plus(c(d))
                }
                _ => {
                    own.mul = 1;
                    own.plus(c(a)).plus(c(b))
                }
            },
            Op::Neg(a) => {
                own.neg = 1;
                own.plus(c(a))
            }
            Op::Recip(a) => {
                own.div = 1;
                own.plus(c(a))
            }
            Op::Sin(a) => {
                own.sin = 1;
                own.plus(c(a))
            }
            Op::Cos(a) => {
                own.cos = 1;
                own.plus(c(a))
            }
            Op::Clamp(a, lower, upper) => {
                own.clamp = 1;
                own.plus(c(a)).plus(c(lower)).plus(c(upper))
            }
            Op::AtMost(a, b) => {
                own.select = 1;
                own.plus(c(a)).plus(c(b))
            }
            Op::External { .. } => {
                own.call = 1;
                graph
                    .operands(NodeId(index as u32))
                    .into_iter()
                    .fold(own, |acc, operand| acc.plus(c(operand)))
            }
        };
        counts.push(total);
    }
    outputs.iter().fold(OpCounts::default(), |acc, output| {
        acc.plus(counts[output.index()])
    })
}
