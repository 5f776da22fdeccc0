//! What a kernel costs: its operations by kind, in the expression trees and as emitted.

use core::fmt;

use crate::emit::Plan;
use crate::graph::{Graph, NodeId, Op};

/// Arithmetic operations by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct OpCounts {
    /// Additions.
    pub add: u64,
    /// Subtractions.
    pub sub: u64,
    /// Multiplications.
    pub mul: u64,
    /// Divisions (including reciprocals `1/x`).
    pub div: u64,
    /// Negations.
    pub neg: u64,
    /// Sines (a `sin_cos` counts one sine and one cosine).
    pub sin: u64,
    /// Cosines.
    pub cos: u64,
    /// Clamps (the projection onto the covered segment).
    pub clamp: u64,
    /// Indicators `a ≤ b` (which branch of a clamp is taken, for its derivative).
    pub le_indicator: u64,
    /// Calls of a caller-supplied function (the obstacle sum).
    pub call: u64,
}

impl OpCounts {
    /// The sum, saturating.
    pub fn plus(self, other: OpCounts) -> OpCounts {
        OpCounts {
            add: self.add.saturating_add(other.add),
            sub: self.sub.saturating_add(other.sub),
            mul: self.mul.saturating_add(other.mul),
            div: self.div.saturating_add(other.div),
            neg: self.neg.saturating_add(other.neg),
            sin: self.sin.saturating_add(other.sin),
            cos: self.cos.saturating_add(other.cos),
            clamp: self.clamp.saturating_add(other.clamp),
            le_indicator: self.le_indicator.saturating_add(other.le_indicator),
            call: self.call.saturating_add(other.call),
        }
    }

    /// The counts with their names, in the order of the generated headers.
    pub fn by_kind(&self) -> [(&'static str, u64); 10] {
        [
            ("add", self.add),
            ("sub", self.sub),
            ("mul", self.mul),
            ("div", self.div),
            ("neg", self.neg),
            ("sin", self.sin),
            ("cos", self.cos),
            ("clamp", self.clamp),
            ("le_indicator", self.le_indicator),
            ("call", self.call),
        ]
    }

    /// All operations, saturating.
    pub fn total(&self) -> u64 {
        self.by_kind()
            .into_iter()
            .fold(0, |total, (_, count)| total.saturating_add(count))
    }
}

impl fmt::Display for OpCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (index, (kind, count)) in self.by_kind().into_iter().enumerate() {
            let separator = if index == 0 { "" } else { ", " };
            write!(f, "{separator}{kind} {count}")?;
        }
        write!(f, " (total {})", self.total())
    }
}

/// The op counts of one generated kernel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KernelStats {
    /// The kernel's function name.
    pub name: String,
    /// The operations of the outputs' expression trees, shared subexpressions counted once per
    /// use; the obstacle sum is one call (its outputs are fields of one result), counted once.
    pub before_cse: OpCounts,
    /// The operations actually emitted.
    pub after_cse: OpCounts,
}

impl fmt::Display for KernelStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: before CSE: {}; after CSE: {}",
            self.name, self.before_cse, self.after_cse
        )
    }
}

/// The op counts of the expression trees of `outputs`, each shared node counted once per path
/// (dynamic programming over the DAG, saturating, without expanding the tree). An external call
/// is made once whatever its outputs' uses: its outputs are leaves of the trees, and each call the
/// outputs reach counts once, with its arguments' trees.
pub(crate) fn tree_counts_of(graph: &Graph, outputs: &[NodeId]) -> OpCounts {
    let mut counts: Vec<OpCounts> = Vec::with_capacity(graph.len());
    for index in 0..graph.len() {
        let c = |id: NodeId| counts[id.index()];
        let one = |kind: fn(&mut OpCounts) -> &mut u64| {
            let mut own = OpCounts::default();
            *kind(&mut own) = 1;
            own
        };
        let total = match graph.op(NodeId(index as u32)) {
            Op::Const(_) | Op::Input(_) | Op::External { .. } => OpCounts::default(),
            Op::Add(a, b) => one(|o| &mut o.add).plus(c(a)).plus(c(b)),
            Op::Sub(a, b) => one(|o| &mut o.sub).plus(c(a)).plus(c(b)),
            // `a · (1/d)` is the tree `a / d`: one division.
            Op::Mul(a, b) => match (graph.op(a), graph.op(b)) {
                (_, Op::Recip(d)) => one(|o| &mut o.div).plus(c(a)).plus(c(d)),
                (Op::Recip(d), _) => one(|o| &mut o.div).plus(c(b)).plus(c(d)),
                _ => one(|o| &mut o.mul).plus(c(a)).plus(c(b)),
            },
            Op::Neg(a) => one(|o| &mut o.neg).plus(c(a)),
            Op::Recip(a) => one(|o| &mut o.div).plus(c(a)),
            Op::Sin(a) => one(|o| &mut o.sin).plus(c(a)),
            Op::Cos(a) => one(|o| &mut o.cos).plus(c(a)),
            Op::Clamp(a, lower, upper) => one(|o| &mut o.clamp)
                .plus(c(a))
                .plus(c(lower))
                .plus(c(upper)),
            Op::LeIndicator(a, b) => one(|o| &mut o.le_indicator).plus(c(a)).plus(c(b)),
        };
        counts.push(total);
    }
    let trees = outputs.iter().fold(OpCounts::default(), |acc, output| {
        acc.plus(counts[output.index()])
    });
    let calls = Plan::new(graph, outputs, false)
        .reachable
        .iter()
        .enumerate()
        .filter_map(|(index, reachable)| match graph.op(NodeId(index as u32)) {
            Op::External { call, .. } if *reachable => Some(call),
            _ => None,
        })
        .collect::<std::collections::BTreeSet<u32>>();
    calls.into_iter().fold(trees, |acc, call| {
        let arguments = &graph.calls()[call as usize].arguments;
        let own = OpCounts {
            call: 1,
            ..OpCounts::default()
        };
        arguments
            .iter()
            .fold(acc.plus(own), |acc, (_, id)| acc.plus(counts[id.index()]))
    })
}
