//! Reverse-mode differentiation in the arena: the partials are built into the same graph as the
//! value, so they share its subexpressions.

use super::{Graph, NodeId, Op};
use crate::ClampRule;

/// The comment on the indicators of a clamp differentiated by the envelope rule.
const ENVELOPE_NOTE: &str =
    "envelope step: ∂W/∂t = 0 inside the segment, so only a clamped end passes its derivative on";

impl Graph {
    /// The partials `∂output/∂wrt` by reverse-mode differentiation, built into this graph so that
    /// they share subexpressions with `output`. Where `output` is named (a value of the model),
    /// the adjoint `x̄ = ∂output/∂x` of a named node or input `x` is named `x_bar`.
    pub fn gradient(&mut self, output: NodeId, wrt: &[NodeId], clamp: ClampRule) -> Vec<NodeId> {
        self.gradient_skipping(output, wrt, clamp, None)
    }

    /// [`Graph::gradient`], dropping the contribution of node `skip` to its operands' adjoints (a
    /// deliberate error in the derivative, for the mutation tests).
    pub(crate) fn gradient_skipping(
        &mut self,
        output: NodeId,
        wrt: &[NodeId],
        clamp: ClampRule,
        skip: Option<NodeId>,
    ) -> Vec<NodeId> {
        let name_adjoints = self.label(output).is_some();
        let mut adjoint: Vec<Option<NodeId>> = vec![None; output.index() + 1];
        adjoint[output.index()] = Some(self.constant(1.0));
        for index in (0..=output.index()).rev() {
            let Some(bar) = adjoint[index] else { continue };
            let id = NodeId(index as u32);
            if name_adjoints && let Some(name) = self.name_of(id) {
                let label = format!("{name}_bar");
                self.set_label(bar, label);
            }
            if Some(id) == skip {
                continue;
            }
            for (node, contribution) in self.contributions(id, bar, clamp) {
                let slot = &mut adjoint[node.index()];
                *slot = Some(match *slot {
                    None => contribution,
                    Some(previous) => self.accumulate(previous, contribution),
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

    /// `previous + contribution`, two parts of one adjoint. Where they are a product and a
    /// negated product, their common factors come out ([`Graph::difference_of_products`]): the
    /// link barriers' `(γ·H)·(1/Q)² − (Υ·H)·(1/S)²` becomes `H·(γ·(1/Q)² − Υ·(1/S)²)`, one
    /// multiplication fewer, and what `H` multiplies is ready before `H` is.
    fn accumulate(&mut self, previous: NodeId, contribution: NodeId) -> NodeId {
        let product = |graph: &Graph, id: NodeId| match graph.op(id) {
            Op::Mul(a, b) => Some([a, b]),
            _ => None,
        };
        let negated = |graph: &Graph, id: NodeId| match graph.op(id) {
            Op::Neg(x) => product(graph, x),
            _ => None,
        };
        match (
            product(self, previous),
            negated(self, contribution),
            negated(self, previous),
            product(self, contribution),
        ) {
            (Some(plus), Some(minus), ..) | (.., Some(minus), Some(plus)) => {
                self.difference_of_products(plus, minus)
            }
            _ => self.add(previous, contribution),
        }
    }

    /// The name of node `id` for its adjoint's: its label, or an input's name.
    fn name_of(&self, id: NodeId) -> Option<&str> {
        match self.op(id) {
            Op::Input(index) => Some(&self.inputs[index as usize]),
            _ => self.label(id),
        }
    }

    /// What node `id`, whose adjoint is `bar`, adds to the adjoints of its operands:
    /// `(operand, bar·∂id/∂operand)`.
    fn contributions(
        &mut self,
        id: NodeId,
        bar: NodeId,
        clamp: ClampRule,
    ) -> Vec<(NodeId, NodeId)> {
        match self.op(id) {
            Op::Const(_) | Op::Input(_) | Op::LeIndicator(..) => Vec::new(),
            Op::Add(a, b) => vec![(a, bar), (b, bar)],
            Op::Sub(a, b) => vec![(a, bar), (b, self.neg(bar))],
            Op::Mul(a, b) if a == b => {
                let two = self.constant(2.0);
                let scaled = self.mul(two, bar);
                vec![(a, self.mul(scaled, a))]
            }
            Op::Mul(a, b) => vec![(a, self.mul(bar, b)), (b, self.mul(bar, a))],
            Op::Neg(a) => vec![(a, self.neg(bar))],
            Op::Recip(a) => {
                // d(1/a) = −(1/a)² da as `(bar·(1/a))·(1/a)`, reusing the reciprocal node itself
                // and `bar·(1/a)` where the graph has it or can regroup it through a product it
                // has (`γ·(1/Q)`, `(γ·H)·(1/Q)` as `(γ/Q)·H`). Never `bar·(1/a)²`: that square
                // underflows to 0 once `|a|` passes 1e154 (an obstacle's `2W` in large units),
                // where `bar·(1/a)` is still the size of the result's other factor.
                let existing = self.existing_product(bar, id);
                let once = existing
                    .or_else(|| self.through_existing_product(bar, id))
                    .unwrap_or_else(|| self.mul(bar, id));
                let scaled = self.mul(once, id);
                vec![(a, self.neg(scaled))]
            }
            Op::Sin(a) => {
                let cos = self.cos(a);
                vec![(a, self.mul(bar, cos))]
            }
            Op::Cos(a) => {
                let sin = self.sin(a);
                let scaled = self.mul(bar, sin);
                vec![(a, self.neg(scaled))]
            }
            Op::Clamp(a, lower, upper) => self.clamp_contributions(a, lower, upper, bar, clamp),
            Op::External { call, output } => {
                let partials = self.calls[call as usize].partials.clone();
                partials
                    .into_iter()
                    .filter(|(j, ..)| *j == output)
                    .map(|(_, node, k)| {
                        let partial = self.intern(Op::External { call, output: k });
                        (node, self.mul(bar, partial))
                    })
                    .collect()
            }
        }
    }

    /// The adjoints of `clamp(a, lower, upper)`. A clamped bound passes its derivative on: at
    /// `a ≤ lower` the value is `lower`, at `a ≥ upper` it is `upper`.
    fn clamp_contributions(
        &mut self,
        a: NodeId,
        lower: NodeId,
        upper: NodeId,
        bar: NodeId,
        clamp: ClampRule,
    ) -> Vec<(NodeId, NodeId)> {
        let at_lower = self.le_indicator(a, lower);
        let at_upper = self.le_indicator(upper, a);
        self.set_label(at_lower, "at_start".to_owned());
        self.set_label(at_upper, "at_end".to_owned());
        let mut contributions = vec![
            (lower, self.mul(bar, at_lower)),
            (upper, self.mul(bar, at_upper)),
        ];
        match clamp {
            // The clamp projects onto the covered segment the point that minimises the distance
            // to the obstacle, and the value enters L only through that distance. Where the
            // projection is interior the distance is stationary in it (envelope theorem:
            // ∂W/∂t = 0), so the path through `a` adds nothing, and the whole projection subgraph
            // drops out of the derivative.
            ClampRule::Envelope => {
                for indicator in [at_lower, at_upper] {
                    self.set_note(indicator, ENVELOPE_NOTE);
                }
            }
            ClampRule::ChainRule => {
                let one = self.constant(1.0);
                let outside = self.add(at_lower, at_upper);
                let interior = self.sub(one, outside);
                contributions.push((a, self.mul(bar, interior)));
            }
        }
        contributions
    }
}
