//! The expression arena: a hash-consed DAG of scalar operations.
//!
//! The arena and its ops live here; the rewrite rules that every op passes through on its way in
//! are in [`simplify`], reverse-mode differentiation in [`differentiate`], the order of each
//! product's factors in [`reassociate`], and the symbolic scalar that records the model into an
//! arena in [`trace`].

use std::collections::HashMap;

mod differentiate;
#[cfg(test)]
mod eval;
mod reassociate;
mod simplify;
mod trace;

pub use trace::Sym;
pub(crate) use trace::with_active;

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
    /// `1` if `a ≤ b`, else `0`: which branch of an [`Op::Clamp`] is taken, for its derivative
    /// (the runtime's `Real::le_indicator`).
    LeIndicator(NodeId, NodeId),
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
    /// An angle whose quarter turn the argument struct also takes, as its field `quarter` (a
    /// `Pose`'s, by `Real::polynomial_quarter_turn`), beside the angle's cosine and sine among
    /// `arguments`.
    pub quarter_of: Option<NodeId>,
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
    /// What the model calls a node (`q_0`, `rho`, `w`), for the emitted identifiers.
    labels: HashMap<NodeId, String>,
    /// A one-line comment for the statement that computes a node.
    notes: HashMap<NodeId, &'static str>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The id the next new node gets: every node from it on is newer than those now in the graph.
    pub(crate) fn next_id(&self) -> NodeId {
        NodeId(u32::try_from(self.nodes.len()).expect("graph has fewer than 2^32 nodes"))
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

    /// What the model calls node `id`, if it named it (see [`lbcs_model::Scalar::named`]).
    pub fn label(&self, id: NodeId) -> Option<&str> {
        self.labels.get(&id).map(String::as_str)
    }

    /// Names node `id` `label`, unless it has a name: the first name wins where hash-consing
    /// merges two quantities. Inputs, literals and call results keep the names they print as.
    pub fn set_label(&mut self, id: NodeId, label: String) {
        if matches!(
            self.op(id),
            Op::Const(_) | Op::Input(_) | Op::External { .. }
        ) {
            return;
        }
        self.labels.entry(id).or_insert(label);
    }

    /// The comment on the statement that computes node `id`, if any.
    pub(crate) fn note(&self, id: NodeId) -> Option<&'static str> {
        self.notes.get(&id).copied()
    }

    /// Comments the statement that computes node `id` (the first comment wins).
    pub(crate) fn set_note(&mut self, id: NodeId, note: &'static str) {
        self.notes.entry(id).or_insert(note);
    }

    /// The node of `op`, if the graph has one.
    pub fn lookup_op(&self, op: Op) -> Option<NodeId> {
        self.lookup.get(&op).copied()
    }

    /// The node of `op`, added if the graph has none: hash-consing, so equal ops share a node.
    pub(crate) fn intern(&mut self, op: Op) -> NodeId {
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

    /// Whether `output` depends on `inputs` only through the nodes `through`: every path from
    /// `output` down to one of `inputs` passes one of them.
    pub(crate) fn depends_only_through(
        &self,
        output: NodeId,
        inputs: &[NodeId],
        through: &[NodeId],
    ) -> bool {
        let mut seen = vec![false; output.index() + 1];
        let mut pending = vec![output];
        while let Some(id) = pending.pop() {
            if through.contains(&id) || std::mem::replace(&mut seen[id.index()], true) {
                continue;
            }
            if inputs.contains(&id) {
                return false;
            }
            pending.extend(self.operands(id));
        }
        true
    }

    /// The operands of a node (for an external output, the call's arguments).
    pub fn operands(&self, id: NodeId) -> Vec<NodeId> {
        match self.op(id) {
            Op::Const(_) | Op::Input(_) => Vec::new(),
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::LeIndicator(a, b) => vec![a, b],
            Op::Clamp(a, lower, upper) => vec![a, lower, upper],
            Op::Neg(a) | Op::Recip(a) | Op::Sin(a) | Op::Cos(a) => vec![a],
            Op::External { call, .. } => self.calls[call as usize]
                .arguments
                .iter()
                .map(|(_, id)| *id)
                .collect(),
        }
    }
}
