//! From graph to Rust tokens: one `let` per emitted node, in arena (topological) order, and the op
//! counts of what was emitted and of the expression tree it stands for.

use std::collections::HashSet;

use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

use crate::graph::{Graph, NodeId, Op};
use crate::stats::tree_counts_of;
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
    /// How many of `statements` come up to and including the first external call (all of them
    /// without a call), and which inputs those read: a kernel reads its other inputs after the
    /// call, so that they are not held across it ([`crate::kernels`]).
    pub before_call: (usize, Vec<bool>),
    /// Operations actually emitted.
    pub emitted: OpCounts,
    /// Operations of the expression trees of the outputs, counted with multiplicity.
    pub tree: OpCounts,
}

/// How a node is referred to once emitted.
#[derive(Clone)]
enum Ref {
    /// Not referable (not reachable, or folded into its single user).
    None,
    /// An atom that can appear as an operand as is: an identifier or a field access.
    Atom(TokenStream),
    /// A literal; negative ones need parentheses as operands.
    Literal(f64),
}

/// What the emitter decides before it prints: which nodes the outputs need, how often each is
/// used, and how reciprocals print.
pub(crate) struct Plan {
    pub(crate) reachable: Vec<bool>,
    /// For the first reciprocal of a pair, the second (see [`reciprocal_pairs`]).
    partner: Vec<Option<NodeId>>,
    /// Reciprocals printed inside their single `Mul` user as a division.
    inline_recip: Vec<bool>,
}

impl Plan {
    pub(crate) fn new(graph: &Graph, outputs: &[NodeId], pair_reciprocals: bool) -> Plan {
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
        for index in (0..len).filter(|index| reachable[*index]) {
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
        Plan {
            reachable,
            partner,
            inline_recip,
        }
    }
}

/// The name of the statement-level comment marker that [`crate::render`] turns into `// …`
/// lines (a token stream carries no comments).
pub(crate) const COMMENT_MARKER: &str = "__lbcs_comment";

/// The kernels' parameters and other names a temporary must not shadow.
const RESERVED: [&str; 8] = [
    "theta",
    "r",
    "links",
    "globals",
    "obstacles",
    "pose",
    "obstacle",
    "S",
];

struct Emitter<'g> {
    graph: &'g Graph,
    plan: Plan,
    trig: Trig,
    refs: Vec<Ref>,
    /// The identifiers bound so far (and the inputs'), so that a repeated name gets a suffix.
    taken: HashSet<String>,
    next_temp: usize,
    /// For the second reciprocal of a pair: the first's operand and the shared `1/(a·b)`.
    shared: Vec<Option<(NodeId, Ident)>>,
    statements: Vec<TokenStream>,
    emitted: OpCounts,
    emitted_calls: Vec<bool>,
    used_inputs: Vec<bool>,
    before_call: Option<(usize, Vec<bool>)>,
    /// For an angle whose `sin_cos` pair is emitted: its quarter turn, as a call passes it on
    /// (`ExternalCall::quarter_of`).
    quarter_turns: Vec<Option<TokenStream>>,
}

impl<'g> Emitter<'g> {
    fn new(graph: &'g Graph, plan: Plan, trig: Trig) -> Self {
        let len = graph.len();
        let taken = graph
            .input_names()
            .iter()
            .cloned()
            .chain(graph.calls().iter().map(|call| call.binding.clone()))
            .chain(RESERVED.iter().map(|name| (*name).to_owned()))
            .collect();
        Emitter {
            graph,
            plan,
            trig,
            refs: vec![Ref::None; len],
            taken,
            next_temp: 0,
            shared: vec![None; len],
            statements: Vec::new(),
            emitted: OpCounts::default(),
            emitted_calls: vec![false; graph.calls().len()],
            used_inputs: vec![false; graph.input_names().len()],
            before_call: None,
            quarter_turns: vec![None; len],
        }
    }

    /// How the statements refer to node `id` (marking an input as read).
    fn operand(&mut self, id: NodeId) -> Result<TokenStream, Error> {
        if let Op::Input(input) = self.graph.op(id) {
            self.used_inputs[input as usize] = true;
        }
        match &self.refs[id.index()] {
            Ref::Atom(tokens) => Ok(tokens.clone()),
            Ref::Literal(value) => constant(*value),
            Ref::None => Err(Error::Internal(format!(
                "node {} used before it is emitted",
                id.0
            ))),
        }
    }

    /// A fresh identifier: `name`, or `name_2`, `name_3`… where it is taken; `t0, t1…` without one.
    fn fresh(&mut self, name: Option<String>) -> Ident {
        let name = match name {
            Some(name) => (1..)
                .map(|k| {
                    if k == 1 {
                        name.clone()
                    } else {
                        format!("{name}_{k}")
                    }
                })
                .find(|candidate| !self.taken.contains(candidate))
                .unwrap_or(name),
            None => loop {
                let candidate = format!("t{}", self.next_temp);
                self.next_temp += 1;
                if !self.taken.contains(&candidate) {
                    break candidate;
                }
            },
        };
        self.taken.insert(name.clone());
        ident(&name)
    }

    /// The identifier of node `id`: its model name, `inv_x` for the reciprocal of a named `x`, or
    /// a numbered temporary.
    fn name_of(&mut self, id: NodeId) -> Ident {
        let name = self.graph.label(id).map(str::to_owned).or_else(|| {
            let Op::Recip(a) = self.graph.op(id) else {
                return None;
            };
            let operand = self.operand(a).ok()?.to_string();
            is_identifier(&operand).then(|| format!("inv_{operand}"))
        });
        self.fresh(name)
    }

    fn comment(&mut self, text: &str) {
        let marker = ident(COMMENT_MARKER);
        self.statements.push(quote!(#marker!(#text);));
    }

    fn bind(&mut self, id: NodeId, expression: TokenStream) {
        if let Some(note) = self.graph.note(id) {
            self.comment(note);
        }
        let name = self.name_of(id);
        self.statements.push(quote!(let #name = #expression;));
        self.refs[id.index()] = Ref::Atom(quote!(#name));
    }

    fn emit_node(&mut self, id: NodeId) -> Result<(), Error> {
        let graph = self.graph;
        let index = id.index();
        match graph.op(id) {
            Op::Const(bits) => {
                let value = f64::from_bits(bits);
                constant(value)?;
                self.refs[index] = Ref::Literal(value);
            }
            Op::Input(input) => {
                let name = ident(&graph.input_names()[input as usize]);
                self.refs[index] = Ref::Atom(quote!(#name));
            }
            Op::External { call, output } => self.emit_external(id, call, output)?,
            Op::Recip(_) if self.plan.inline_recip[index] => {}
            Op::Recip(a) => self.emit_recip(id, a)?,
            Op::Mul(a, b) => self.emit_mul(id, a, b)?,
            Op::Sin(a) | Op::Cos(a) => self.emit_sin_cos(id, a)?,
            Op::Add(a, b) => {
                let (a, b) = (self.operand(a)?, self.operand(b)?);
                self.emitted.add += 1;
                self.bind(id, quote!(#a + #b));
            }
            Op::Sub(a, b) => {
                let (a, b) = (self.operand(a)?, self.operand(b)?);
                self.emitted.sub += 1;
                self.bind(id, quote!(#a - #b));
            }
            Op::Neg(a) => {
                let a = self.operand(a)?;
                self.emitted.neg += 1;
                self.bind(id, quote!(-#a));
            }
            Op::Clamp(a, lower, upper) => {
                let a = self.operand(a)?;
                let (lower, upper) = (self.operand(lower)?, self.operand(upper)?);
                self.emitted.clamp += 1;
                self.bind(id, quote!(#a.clamp_between(#lower, #upper)));
            }
            Op::LeIndicator(a, b) => {
                let (a, b) = (self.operand(a)?, self.operand(b)?);
                self.emitted.le_indicator += 1;
                self.bind(id, quote!(#a.le_indicator(#b)));
            }
        }
        Ok(())
    }

    /// An output of an external call, emitting the call on first use.
    fn emit_external(&mut self, id: NodeId, call: u32, output: u32) -> Result<(), Error> {
        self.emit_call(call)?;
        let external = &self.graph.calls()[call as usize];
        let binding = ident(&external.binding);
        self.refs[id.index()] = Ref::Atom(match &external.outputs[output as usize] {
            Some(field) => {
                let field = ident(field);
                quote!(#binding.#field)
            }
            None => quote!(#binding),
        });
        Ok(())
    }

    /// `a * b`, or `a / d` where `b = 1/d` is printed inline.
    fn emit_mul(&mut self, id: NodeId, a: NodeId, b: NodeId) -> Result<(), Error> {
        let inline = |node: NodeId| self.plan.inline_recip[node.index()];
        let (numerator, denominator) = match (self.graph.op(a), self.graph.op(b)) {
            (_, Op::Recip(d)) if inline(b) => (a, Some(d)),
            (Op::Recip(d), _) if inline(a) => (b, Some(d)),
            _ => (a, None),
        };
        let numerator_tokens = self.operand(numerator)?;
        match denominator {
            Some(d) => {
                let d = self.operand(d)?;
                self.emitted.div += 1;
                self.bind(id, quote!(#numerator_tokens / #d));
            }
            None => {
                let b = self.operand(b)?;
                self.emitted.mul += 1;
                self.bind(id, quote!(#numerator_tokens * #b));
            }
        }
        Ok(())
    }

    /// `1/a`: alone, or as the first of a pair (one division for both), or as the second.
    fn emit_recip(&mut self, id: NodeId, a: NodeId) -> Result<(), Error> {
        if let Some((first_operand, inverse)) = self.shared[id.index()].take() {
            // `1/b = a · (1/(a·b))`.
            let a = self.operand(first_operand)?;
            self.emitted.mul += 1;
            self.bind(id, quote!(#a * #inverse));
            return Ok(());
        }
        let one = constant(1.0)?;
        let Some(second) = self.plan.partner[id.index()] else {
            let a = self.operand(a)?;
            self.emitted.div += 1;
            self.bind(id, quote!(#one / #a));
            return Ok(());
        };
        // `1/a = b · (1/(a·b))`, and the partner's `1/b` is `a · (1/(a·b))`.
        let Op::Recip(b) = self.graph.op(second) else {
            return Err(Error::Internal("a reciprocal's partner is not one".into()));
        };
        let (a_tokens, b_tokens) = (self.operand(a)?, self.operand(b)?);
        let (a_text, b_text) = (a_tokens.to_string(), b_tokens.to_string());
        self.comment(&format!(
            "1/{a_text} and 1/{b_text} by one division: {b_text}/({a_text}·{b_text}) and \
             {a_text}/({a_text}·{b_text})"
        ));
        let pair_name = (is_identifier(&a_text) && is_identifier(&b_text))
            .then(|| format!("{a_text}_{b_text}"));
        let product = self.fresh(pair_name.clone());
        let inverse = self.fresh(pair_name.map(|name| format!("inv_{name}")));
        self.statements
            .push(quote!(let #product = #a_tokens * #b_tokens;));
        self.statements
            .push(quote!(let #inverse = #one / #product;));
        self.emitted.mul += 2;
        self.emitted.div += 1;
        self.bind(id, quote!(#b_tokens * #inverse));
        self.shared[second.index()] = Some((a, inverse));
        Ok(())
    }

    /// `sin a` or `cos a`; with both reachable, one `sin_cos` call names the pair.
    fn emit_sin_cos(&mut self, id: NodeId, a: NodeId) -> Result<(), Error> {
        let graph = self.graph;
        if !matches!(self.refs[id.index()], Ref::None) {
            return Ok(()); // named with its partner by `sin_cos`
        }
        let is_sin = matches!(graph.op(id), Op::Sin(_));
        let partner = graph.lookup_op(if is_sin { Op::Cos(a) } else { Op::Sin(a) });
        let receiver = self.operand(a)?;
        match partner.filter(|p| self.plan.reachable[p.index()]) {
            Some(partner) => {
                let (sin_id, cos_id) = if is_sin { (id, partner) } else { (partner, id) };
                let (sin, cos) = (self.name_of(sin_id), self.name_of(cos_id));
                let quarter = match self.trig {
                    Trig::Library => {
                        self.statements
                            .push(quote!(let (#sin, #cos) = #receiver.sin_cos();));
                        quote!(QuarterTurn::none(#cos, #sin))
                    }
                    Trig::Polynomial => {
                        let quarter = self.fresh(Some("quarter".to_owned()));
                        self.statements.extend([
                            quote!(let #quarter = #receiver.polynomial_quarter_turn();),
                            quote!(let (#sin, #cos) = #quarter.sin_cos();),
                        ]);
                        quote!(#quarter)
                    }
                };
                self.quarter_turns[a.index()] = Some(quarter);
                self.refs[sin_id.index()] = Ref::Atom(quote!(#sin));
                self.refs[cos_id.index()] = Ref::Atom(quote!(#cos));
                self.emitted.sin += 1;
                self.emitted.cos += 1;
            }
            None if is_sin => {
                self.emitted.sin += 1;
                self.bind(id, quote!(#receiver.sin()));
            }
            None => {
                self.emitted.cos += 1;
                self.bind(id, quote!(#receiver.cos()));
            }
        }
        Ok(())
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
        if let Some(angle) = external.quarter_of {
            let quarter = self.quarter_turns[angle.index()].clone().ok_or_else(|| {
                Error::Internal(format!(
                    "the quarter turn of node {} is not emitted",
                    angle.0
                ))
            })?;
            fields.push(if quarter.to_string() == "quarter" {
                quarter
            } else {
                quote!(quarter: #quarter)
            });
        }
        let callee = ident(&external.callee);
        let binding = ident(&external.binding);
        let argument_type = ident(&external.argument_type);
        self.statements
            .push(quote!(let #binding = #callee(&#argument_type { #(#fields),* })?;));
        self.emitted.call += 1;
        if self.before_call.is_none() {
            self.before_call = Some((self.statements.len(), self.used_inputs.clone()));
        }
        Ok(())
    }
}

/// Whether `text` (a printed operand) is a plain identifier, fit to build a name from.
fn is_identifier(text: &str) -> bool {
    !text.is_empty() && text.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Emits the nodes that `outputs` need, in arena (topological) order, named by the model where it
/// named them. With `pair_reciprocals`, two reciprocals share one division (see
/// [`reciprocal_pairs`]); `trig` picks how a `sin_cos` pair is printed.
pub(crate) fn emit_body(
    graph: &Graph,
    outputs: &[NodeId],
    options: &Options,
) -> Result<Body, Error> {
    let plan = Plan::new(graph, outputs, options.pair_reciprocals);
    let mut emitter = Emitter::new(graph, plan, options.trig);
    for index in 0..graph.len() {
        if emitter.plan.reachable[index] {
            emitter.emit_node(NodeId(index as u32))?;
        }
    }
    let tree = tree_counts_of(graph, outputs);
    let outputs = outputs
        .iter()
        .map(|output| emitter.operand(*output))
        .collect::<Result<Vec<_>, _>>()?;
    let before_call = emitter
        .before_call
        .unwrap_or_else(|| (emitter.statements.len(), emitter.used_inputs.clone()));
    Ok(Body {
        statements: emitter.statements,
        outputs,
        used_inputs: emitter.used_inputs,
        before_call,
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
