//! The expression arena: a hash-consed DAG of scalar operations, the symbolic scalar [`Sym`] that
//! records the model into it, reverse-mode differentiation, and an interpreter for tests.

use core::cell::RefCell;
use core::ops::{Add, Div, Mul, Neg, Sub};
use std::collections::HashMap;

use lbcs_model::Scalar;

use crate::ClampRule;

/// A node of a [`Graph`]. Ids are creation order, which is also a topological order: every
/// operand has a smaller id than its user.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub(crate) u32);

impl NodeId {
    /// The position of the node in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One operation of the arena.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    /// A literal, stored as its bits so that the node can be hashed; `-0.0` is stored as `0.0`.
    Const(u64),
    /// A runtime value, by its index in [`Graph::input_names`].
    Input(u32),
    /// `a + b`.
    Add(NodeId, NodeId),
    /// `a - b`.
    Sub(NodeId, NodeId),
    /// `a * b`.
    Mul(NodeId, NodeId),
    /// `-a`.
    Neg(NodeId),
    /// `1 / a`. Division `a / b` is built as `a * (1 / b)` so that one reciprocal serves every use.
    Recip(NodeId),
    /// `sin a`.
    Sin(NodeId),
    /// `cos a`.
    Cos(NodeId),
    /// `min(max(a, lower), upper)`, for `lower ≤ upper`.
    Clamp(NodeId, NodeId, NodeId),
    /// `1` if `a ≤ b`, else `0`: which branch of an [`Op::Clamp`] is taken, for its derivative.
    AtMost(NodeId, NodeId),
    /// Output `output` of external call `call` (see [`ExternalCall`]).
    External { call: u32, output: u32 },
}

/// A call to a runtime function whose result the graph uses but does not see inside, such as the
/// caller-supplied obstacle sum. Its derivative is given by other outputs of the same call.
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalCall {
    /// The function called (a parameter of the kernel).
    pub callee: String,
    /// The local the result is bound to.
    pub binding: String,
    /// The struct the arguments are passed in, by reference, and its fields.
    pub argument_type: String,
    /// `(field, value)` of the argument struct.
    pub arguments: Vec<(String, NodeId)>,
    /// The field of the result that each output reads, or `None` for the result itself.
    pub outputs: Vec<Option<String>>,
    /// The reverse-mode rules: `(j, node, k)` means `∂(output j)/∂node = output k`. Rules for
    /// outputs other than 0 let the partials themselves be differentiated (second derivatives).
    pub partials: Vec<(u32, NodeId, u32)>,
}

/// A hash-consed expression DAG.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    nodes: Vec<Op>,
    lookup: HashMap<Op, NodeId>,
    inputs: Vec<String>,
    calls: Vec<ExternalCall>,
}

thread_local! {
    /// The graph that [`Sym`] arithmetic records into, set by [`Graph::trace`].
    static ACTIVE: RefCell<Option<Graph>> = const { RefCell::new(None) };
}

/// Runs `f` on the graph of the innermost active [`Graph::trace`].
///
/// # Panics
/// When no trace is active: a `Sym` only means something inside the trace that made it.
pub(crate) fn with_active<R>(f: impl FnOnce(&mut Graph) -> R) -> R {
    ACTIVE.with_borrow_mut(|graph| f(graph.as_mut().expect("Sym used outside Graph::trace")))
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Runs `f` with a fresh graph active for [`Sym`] arithmetic and returns the recorded graph.
    ///
    /// Traces nest; the previous graph is restored even if `f` panics.
    pub fn trace<T>(f: impl FnOnce() -> T) -> (Graph, T) {
        struct Restore(Option<Graph>);
        impl Drop for Restore {
            fn drop(&mut self) {
                let previous = self.0.take();
                ACTIVE.with_borrow_mut(|graph| *graph = previous);
            }
        }
        let restore = Restore(ACTIVE.with_borrow_mut(|graph| graph.replace(Graph::new())));
        let value = f();
        let graph = ACTIVE
            .with_borrow_mut(Option::take)
            .expect("the traced graph is still installed");
        drop(restore);
        (graph, value)
    }

    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The operation of a node.
    pub fn op(&self, id: NodeId) -> Op {
        self.nodes[id.index()]
    }

    /// The names of the inputs, by input index.
    pub fn input_names(&self) -> &[String] {
        &self.inputs
    }

    /// The input index of `name`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|input| input == name)
    }

    /// The external calls, by call index.
    pub fn calls(&self) -> &[ExternalCall] {
        &self.calls
    }

    /// The value of a constant node.
    pub fn const_value(&self, id: NodeId) -> Option<f64> {
        match self.op(id) {
            Op::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    /// The node of `op`, if the graph has one.
    pub fn lookup_op(&self, op: Op) -> Option<NodeId> {
        self.lookup.get(&op).copied()
    }

    fn intern(&mut self, op: Op) -> NodeId {
        if let Some(&id) = self.lookup.get(&op) {
            return id;
        }
        let id = NodeId(u32::try_from(self.nodes.len()).expect("graph has fewer than 2^32 nodes"));
        self.nodes.push(op);
        self.lookup.insert(op, id);
        id
    }

    /// A literal. Non-finite values are kept (the printer rejects them), but folding never makes one.
    pub fn constant(&mut self, value: f64) -> NodeId {
        let value = if value == 0.0 { 0.0 } else { value };
        self.intern(Op::Const(value.to_bits()))
    }

    /// The constant `value` if it is finite: folding must not invent NaN or infinity.
    fn fold(&mut self, value: f64) -> Option<NodeId> {
        value.is_finite().then(|| self.constant(value))
    }

    fn is_const(&self, id: NodeId, value: f64) -> bool {
        self.const_value(id) == Some(value)
    }

    /// The runtime value `name`; the same name gives the same node.
    pub fn input(&mut self, name: &str) -> NodeId {
        let index = match self.input_index(name) {
            Some(index) => index,
            None => {
                self.inputs.push(name.to_owned());
                self.inputs.len() - 1
            }
        };
        self.intern(Op::Input(
            u32::try_from(index).expect("fewer than 2^32 inputs"),
        ))
    }

    /// The operand order of a commutative op, so that `a ∘ b` and `b ∘ a` share a node: literals
    /// first (they read as coefficients), then by id.
    fn canonical_order(&self, a: NodeId, b: NodeId) -> (NodeId, NodeId) {
        let key = |id: NodeId| (self.const_value(id).is_none(), id);
        if key(a) <= key(b) { (a, b) } else { (b, a) }
    }

    /// `a + b`, simplified.
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        if let (Some(x), Some(y)) = (self.const_value(a), self.const_value(b))
            && let Some(folded) = self.fold(x + y)
        {
            return folded;
        }
        if self.is_const(a, 0.0) {
            return b;
        }
        if self.is_const(b, 0.0) {
            return a;
        }
        // x + (−y) = x − y, for negated nodes and negative literals alike.
        if let Op::Neg(y) = self.op(b) {
            return self.sub(a, y);
        }
        if let Op::Neg(x) = self.op(a) {
            return self.sub(b, x);
        }
        if let Some(c) = self.const_value(b).filter(|c| *c < 0.0) {
            let positive = self.constant(-c);
            return self.sub(a, positive);
        }
        if let Some(c) = self.const_value(a).filter(|c| *c < 0.0) {
            let positive = self.constant(-c);
            return self.sub(b, positive);
        }
        let (a, b) = self.canonical_order(a, b);
        self.intern(Op::Add(a, b))
    }

    /// `a - b`, simplified.
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        if let (Some(x), Some(y)) = (self.const_value(a), self.const_value(b))
            && let Some(folded) = self.fold(x - y)
        {
            return folded;
        }
        if a == b {
            return self.constant(0.0);
        }
        if self.is_const(b, 0.0) {
            return a;
        }
        if self.is_const(a, 0.0) {
            return self.neg(b);
        }
        // x − (−y) = x + y.
        if let Op::Neg(y) = self.op(b) {
            return self.add(a, y);
        }
        if let Some(c) = self.const_value(b).filter(|c| *c < 0.0) {
            let positive = self.constant(-c);
            return self.add(a, positive);
        }
        self.intern(Op::Sub(a, b))
    }

    /// `a * b`, simplified.
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        if let (Some(x), Some(y)) = (self.const_value(a), self.const_value(b))
            && let Some(folded) = self.fold(x * y)
        {
            return folded;
        }
        if self.is_const(a, 0.0) || self.is_const(b, 0.0) {
            return self.constant(0.0);
        }
        if self.is_const(a, 1.0) {
            return b;
        }
        if self.is_const(b, 1.0) {
            return a;
        }
        if self.is_const(a, -1.0) {
            return self.neg(b);
        }
        if self.is_const(b, -1.0) {
            return self.neg(a);
        }
        // x · (1/x) = 1 (the model only divides by quantities that the domain keeps nonzero).
        if self.op(b) == Op::Recip(a) || self.op(a) == Op::Recip(b) {
            return self.constant(1.0);
        }
        // Gather literal factors: c·(−x) = (−c)·x and c·(d·x) = (cd)·x, so that the adjoints'
        // ½·2 and sign flips fold away.
        let literal = |graph: &Graph, id: NodeId| graph.const_value(id);
        let (factor, other) = match (literal(self, a), literal(self, b)) {
            (Some(c), None) => (Some(c), b),
            (None, Some(c)) => (Some(c), a),
            _ => (None, a),
        };
        if let Some(c) = factor {
            match self.op(other) {
                Op::Neg(x) => {
                    let minus = self.constant(-c);
                    return self.mul(minus, x);
                }
                Op::Mul(p, q) => {
                    let inner = match (literal(self, p), literal(self, q)) {
                        (Some(d), None) => Some((d, q)),
                        (None, Some(d)) => Some((d, p)),
                        _ => None,
                    };
                    if let Some((d, x)) = inner
                        && (c * d).is_finite()
                    {
                        let product = self.constant(c * d);
                        return self.mul(product, x);
                    }
                }
                _ => {}
            }
        }
        let (a, b) = self.canonical_order(a, b);
        self.intern(Op::Mul(a, b))
    }

    /// `-a`, simplified.
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        if let Some(x) = self.const_value(a) {
            return self.constant(-x);
        }
        match self.op(a) {
            Op::Neg(x) => x,
            Op::Sub(x, y) => self.sub(y, x),
            _ => self.intern(Op::Neg(a)),
        }
    }

    /// `1 / a`, simplified.
    pub fn recip(&mut self, a: NodeId) -> NodeId {
        if let Some(x) = self.const_value(a)
            && let Some(folded) = self.fold(1.0 / x)
        {
            return folded;
        }
        match self.op(a) {
            Op::Recip(x) => x,
            _ => self.intern(Op::Recip(a)),
        }
    }

    /// `a / b`, built as `a · (1/b)`.
    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        let inverse = self.recip(b);
        self.mul(a, inverse)
    }

    /// `sin a`.
    pub fn sin(&mut self, a: NodeId) -> NodeId {
        match self
            .const_value(a)
            .and_then(|x| x.sin().is_finite().then(|| x.sin()))
        {
            Some(value) => self.constant(value),
            None => self.intern(Op::Sin(a)),
        }
    }

    /// `cos a`.
    pub fn cos(&mut self, a: NodeId) -> NodeId {
        match self
            .const_value(a)
            .and_then(|x| x.cos().is_finite().then(|| x.cos()))
        {
            Some(value) => self.constant(value),
            None => self.intern(Op::Cos(a)),
        }
    }

    /// `min(max(a, lower), upper)`; folded when all three are constants.
    pub fn clamp(&mut self, a: NodeId, lower: NodeId, upper: NodeId) -> NodeId {
        let constants = (
            self.const_value(a),
            self.const_value(lower),
            self.const_value(upper),
        );
        match constants {
            (Some(x), Some(lo), Some(hi)) => self.constant(x.max(lo).min(hi)),
            _ => self.intern(Op::Clamp(a, lower, upper)),
        }
    }

    /// `1` if `a ≤ b`, else `0`; folded when both are constants.
    pub fn at_most(&mut self, a: NodeId, b: NodeId) -> NodeId {
        match (self.const_value(a), self.const_value(b)) {
            (Some(x), Some(y)) => self.constant(if x <= y { 1.0 } else { 0.0 }),
            _ => self.intern(Op::AtMost(a, b)),
        }
    }

    /// `a^k` by multiplications (repeated squaring); a negative `k` takes the reciprocal.
    pub fn powi(&mut self, a: NodeId, k: i32) -> NodeId {
        if k < 0 {
            let positive = self.powi(a, k.unsigned_abs().try_into().unwrap_or(i32::MAX));
            return self.recip(positive);
        }
        match k {
            0 => self.constant(1.0),
            1 => a,
            _ => {
                let half = self.powi(a, k / 2);
                let square = self.mul(half, half);
                if k % 2 == 0 {
                    square
                } else {
                    self.mul(square, a)
                }
            }
        }
    }

    /// Records an external call and returns one node per output.
    pub fn external(&mut self, call: ExternalCall) -> Vec<NodeId> {
        let index = u32::try_from(self.calls.len()).expect("fewer than 2^32 calls");
        let outputs = u32::try_from(call.outputs.len()).expect("fewer than 2^32 outputs");
        self.calls.push(call);
        (0..outputs)
            .map(|output| {
                self.intern(Op::External {
                    call: index,
                    output,
                })
            })
            .collect()
    }

    /// The operands of a node (for an external output, the call's arguments).
    pub fn operands(&self, id: NodeId) -> Vec<NodeId> {
        match self.op(id) {
            Op::Const(_) | Op::Input(_) => Vec::new(),
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::AtMost(a, b) => vec![a, b],
            Op::Clamp(a, lower, upper) => vec![a, lower, upper],
            Op::Neg(a) | Op::Recip(a) | Op::Sin(a) | Op::Cos(a) => vec![a],
            Op::External { call, .. } => self.calls[call as usize]
                .arguments
                .iter()
                .map(|(_, id)| *id)
                .collect(),
        }
    }

    /// The partials `∂output/∂wrt` by reverse-mode differentiation, built into this graph so that
    /// they share subexpressions with `output`.
    ///
    /// `skip` names a node whose contribution to its operands' adjoints is dropped (a test-only
    /// mutation, see [`crate::Mutation`]).
    pub fn gradient(
        &mut self,
        output: NodeId,
        wrt: &[NodeId],
        clamp: ClampRule,
        skip: Option<NodeId>,
    ) -> Vec<NodeId> {
        let mut adjoint: Vec<Option<NodeId>> = vec![None; output.index() + 1];
        adjoint[output.index()] = Some(self.constant(1.0));
        for index in (0..=output.index()).rev() {
            let Some(bar) = adjoint[index] else { continue };
            let id = NodeId(index as u32);
            if Some(id) == skip {
                continue;
            }
            let mut contributions: Vec<(NodeId, NodeId)> = Vec::new();
            match self.op(id) {
                Op::Const(_) | Op::Input(_) | Op::AtMost(..) => {}
                Op::Add(a, b) => {
                    contributions.push((a, bar));
                    contributions.push((b, bar));
                }
                Op::Sub(a, b) => {
                    contributions.push((a, bar));
                    let minus = self.neg(bar);
                    contributions.push((b, minus));
                }
                Op::Mul(a, b) if a == b => {
                    let two = self.constant(2.0);
                    let scaled = self.mul(two, bar);
                    contributions.push((a, self.mul(scaled, a)));
                }
                Op::Mul(a, b) => {
                    contributions.push((a, self.mul(bar, b)));
                    contributions.push((b, self.mul(bar, a)));
                }
                Op::Neg(a) => contributions.push((a, self.neg(bar))),
                Op::Recip(a) => {
                    // d(1/a) = −(1/a)² da, reusing the reciprocal node itself.
                    let square = self.mul(id, id);
                    let scaled = self.mul(bar, square);
                    contributions.push((a, self.neg(scaled)));
                }
                Op::Sin(a) => {
                    let cos = self.cos(a);
                    contributions.push((a, self.mul(bar, cos)));
                }
                Op::Cos(a) => {
                    let sin = self.sin(a);
                    let scaled = self.mul(bar, sin);
                    contributions.push((a, self.neg(scaled)));
                }
                Op::Clamp(a, lower, upper) => {
                    // A clamped bound passes its derivative on: at `a ≤ lower` the value is
                    // `lower`, at `a ≥ upper` it is `upper`.
                    let at_lower = self.at_most(a, lower);
                    let at_upper = self.at_most(upper, a);
                    contributions.push((lower, self.mul(bar, at_lower)));
                    contributions.push((upper, self.mul(bar, at_upper)));
                    match clamp {
                        // The clamp projects onto the covered segment the point that minimises
                        // the distance to the obstacle, and the value enters L only through that
                        // distance. Where the projection is interior the distance is stationary
                        // in it (envelope theorem: ∂W/∂t = 0), so the path through `a` adds
                        // nothing, and the whole projection subgraph drops out of the derivative.
                        ClampRule::Envelope => {}
                        ClampRule::ChainRule => {
                            let one = self.constant(1.0);
                            let outside = self.add(at_lower, at_upper);
                            let interior = self.sub(one, outside);
                            contributions.push((a, self.mul(bar, interior)));
                        }
                    }
                }
                Op::External { call, output } => {
                    let partials = self.calls[call as usize].partials.clone();
                    for (_, node, k) in partials.into_iter().filter(|(j, ..)| *j == output) {
                        let partial = self.intern(Op::External { call, output: k });
                        contributions.push((node, self.mul(bar, partial)));
                    }
                }
            }
            for (node, contribution) in contributions {
                let slot = &mut adjoint[node.index()];
                *slot = Some(match *slot {
                    None => contribution,
                    Some(previous) => self.add(previous, contribution),
                });
            }
        }
        wrt.iter()
            .map(|node| match adjoint.get(node.index()).copied().flatten() {
                Some(partial) => partial,
                None => self.constant(0.0),
            })
            .collect()
    }

    /// The value of every node, for `inputs` by input index; `external(call, arguments)` returns the
    /// outputs of an external call. The interpreter that tests compare emitted code and
    /// derivatives against.
    pub fn eval_all(
        &self,
        inputs: &[f64],
        external: &mut dyn FnMut(usize, &[f64]) -> Vec<f64>,
    ) -> Vec<f64> {
        let mut values: Vec<f64> = Vec::with_capacity(self.nodes.len());
        let mut results: HashMap<u32, Vec<f64>> = HashMap::new();
        for op in &self.nodes {
            let v = |id: &NodeId| values[id.index()];
            let value = match op {
                Op::Const(bits) => f64::from_bits(*bits),
                Op::Input(index) => inputs[*index as usize],
                Op::Add(a, b) => v(a) + v(b),
                Op::Sub(a, b) => v(a) - v(b),
                Op::Mul(a, b) => v(a) * v(b),
                Op::Neg(a) => -v(a),
                Op::Recip(a) => 1.0 / v(a),
                Op::Sin(a) => v(a).sin(),
                Op::Cos(a) => v(a).cos(),
                Op::Clamp(a, lower, upper) => v(a).max(v(lower)).min(v(upper)),
                Op::AtMost(a, b) => {
                    if v(a) <= v(b) {
                        1.0
                    } else {
                        0.0
                    }
                }
                Op::External { call, output } => {
                    let call_ref = &self.calls[*call as usize];
                    let arguments: Vec<f64> =
                        call_ref.arguments.iter().map(|(_, id)| v(id)).collect();
                    let outputs = results
                        .entry(*call)
                        .or_insert_with(|| external(*call as usize, &arguments));
                    outputs[*output as usize]
                }
            };
            values.push(value);
        }
        values
    }

    /// The value of `node` for a graph without external calls.
    pub fn eval(&self, node: NodeId, inputs: &[f64]) -> f64 {
        self.eval_all(inputs, &mut |_, _| {
            panic!("eval: the graph has external calls")
        })[node.index()]
    }
}

/// The symbolic scalar: a handle to a node of the graph of the active [`Graph::trace`].
///
/// It implements [`Scalar`], so the model's generic functions, run on `Sym`, record themselves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sym(pub NodeId);

impl Sym {
    /// The runtime value `name`, in the active trace.
    pub fn input(name: &str) -> Sym {
        Sym(with_active(|graph| graph.input(name)))
    }

    /// `self^k` by multiplications.
    pub fn powi(self, k: i32) -> Sym {
        Sym(with_active(|graph| graph.powi(self.0, k)))
    }

    /// The node.
    pub fn id(self) -> NodeId {
        self.0
    }
}

macro_rules! binary {
    ($($trait:ident $method:ident),*) => {$(
        impl $trait for Sym {
            type Output = Sym;
            fn $method(self, rhs: Sym) -> Sym {
                Sym(with_active(|graph| graph.$method(self.0, rhs.0)))
            }
        }
    )*};
}
binary!(Add add, Sub sub, Mul mul, Div div);

impl Neg for Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        Sym(with_active(|graph| graph.neg(self.0)))
    }
}

impl Scalar for Sym {
    fn constant(value: f64) -> Self {
        Sym(with_active(|graph| graph.constant(value)))
    }
    fn sin_cos(self) -> (Self, Self) {
        with_active(|graph| (Sym(graph.sin(self.0)), Sym(graph.cos(self.0))))
    }
    fn clamp_between(self, lower: Self, upper: Self) -> Self {
        Sym(with_active(|graph| graph.clamp(self.0, lower.0, upper.0)))
    }
}
