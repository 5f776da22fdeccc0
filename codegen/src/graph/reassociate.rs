//! Products and sums reassociated for latency.
//!
//! The reverse sweep multiplies each adjoint into the partials below it as it goes, so a value
//! that is ready late (the obstacle sum, the bracket `α + Σ γ/Q + …`) enters a product first and
//! then waits through every factor after it: `sin·(ρ·(bracket·dx))`. A compiler keeps the written
//! order of floating-point products (another order rounds differently), so the generator picks
//! it: the factors of each product are multiplied earliest first, by an estimate of when each is
//! ready, and the latest waits for one multiplication, `bracket·(sin·(ρ·dx))`; the terms of a sum
//! likewise. The products are built as grouped (`Graph::mul_as_grouped`), which `Graph::mul`'s
//! regrouping through existing products would undo. Only operations near the critical path are
//! rebuilt (the others could not shorten it), and a shared sum stays whole. That changes the
//! rounding, not the value; the property tests hold the kernels to num-dual, to finite
//! differences and to the oracle.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, HashSet};

use super::{Graph, NodeId, Op};

/// Cycles of an addition or a multiplication.
const ARITHMETIC: u32 = 3;

/// Cycles from an op's operands to its result, about those of a current x86-64 core. Only the
/// order of the estimates matters.
fn latency(op: Op) -> u32 {
    match op {
        Op::Const(_) | Op::Input(_) => 0,
        Op::Neg(_) | Op::LeIndicator(..) => 1,
        Op::Clamp(..) => 2,
        Op::Add(..) | Op::Sub(..) | Op::Mul(..) => ARITHMETIC,
        // A division, with the products of a paired reciprocal.
        Op::Recip(_) => 19,
        // A reduction and a polynomial, or a library call.
        Op::Sin(_) | Op::Cos(_) => 50,
        // An obstacle kernel.
        Op::External { .. } => 40,
    }
}

/// Products this close to the critical path are reassociated; the others could not shorten it,
/// and opening a shared product into its factors costs a multiplication.
const CRITICAL_SLACK: u32 = 6;

/// At most this many passes of reassociation: each shortens the critical path, and the kernels'
/// paths are few.
const MAX_PASSES: usize = 4;

/// When each node of a graph is ready, by node index, extended as nodes are added.
#[derive(Default)]
struct ReadyTimes(Vec<u32>);

impl ReadyTimes {
    fn of(&mut self, graph: &Graph, id: NodeId) -> u32 {
        while self.0.len() <= id.index() {
            let node = NodeId(self.0.len() as u32);
            let operands = graph.operands(node);
            let start = operands.iter().map(|operand| self.0[operand.index()]).max();
            self.0.push(start.unwrap_or(0) + latency(graph.op(node)));
        }
        self.0[id.index()]
    }
}

/// When the product (or sum) of operands ready at `times` is ready, combined two earliest first.
fn combined_ready(times: Vec<u32>) -> u32 {
    let mut pending: BinaryHeap<Reverse<u32>> = times.into_iter().map(Reverse).collect();
    loop {
        let Reverse(first) = pending.pop().expect("a product has factors");
        let Some(Reverse(second)) = pending.pop() else {
            return first;
        };
        pending.push(Reverse(first.max(second) + ARITHMETIC));
    }
}

impl Graph {
    /// `outputs` with the products and sums of the nodes from `first` on reassociated for latency
    /// (see the module doc): those that differentiation added, so that a value keeps the bits of
    /// the kernel that computes it alone. The new nodes are added to the graph; those they replace
    /// stay, unreachable from the result. A pass reassociates the operations near the critical
    /// path, which may leave another path the critical one: a few passes, until one changes
    /// nothing.
    pub(crate) fn reassociated_for_latency(
        &mut self,
        outputs: &[NodeId],
        first: NodeId,
    ) -> Vec<NodeId> {
        let mut outputs = outputs.to_vec();
        for _ in 0..MAX_PASSES {
            let next = self.reassociate_critical(&outputs, first);
            if next == outputs {
                break;
            }
            outputs = next;
        }
        outputs
    }

    /// One pass of [`Graph::reassociated_for_latency`].
    fn reassociate_critical(&mut self, outputs: &[NodeId], first: NodeId) -> Vec<NodeId> {
        let mut reachable = vec![false; self.len()];
        let mut pending = outputs.to_vec();
        while let Some(id) = pending.pop() {
            if !std::mem::replace(&mut reachable[id.index()], true) {
                pending.extend(self.operands(id));
            }
        }
        let mut ready = ReadyTimes::default();
        let slack = self.slack(outputs, &reachable, &mut ready);
        let mut shared = self.shared(outputs, &reachable);
        let mut new: HashMap<NodeId, NodeId> = HashMap::new();
        for index in (0..reachable.len()).filter(|&index| reachable[index]) {
            let id = NodeId(index as u32);
            let critical = id >= first && slack[index] < CRITICAL_SLACK;
            let rebuilt = self.rebuilt(id, critical, &new, &shared, &mut ready);
            if rebuilt != id {
                if let Some(label) = self.label(id).map(str::to_owned) {
                    self.set_label(rebuilt, label);
                }
                if let Some(note) = self.note(id) {
                    self.set_note(rebuilt, note);
                }
                if shared.contains(&id) {
                    shared.insert(rebuilt);
                }
                new.insert(id, rebuilt);
            }
        }
        outputs
            .iter()
            .map(|output| new.get(output).copied().unwrap_or(*output))
            .collect()
    }

    /// Node `id` on the rebuilt operands `new`: reassociated if it is `critical`, else the same
    /// op (itself, if no operand changed).
    fn rebuilt(
        &mut self,
        id: NodeId,
        critical: bool,
        new: &HashMap<NodeId, NodeId>,
        shared: &HashSet<NodeId>,
        ready: &mut ReadyTimes,
    ) -> NodeId {
        let map = |operand: NodeId| new.get(&operand).copied().unwrap_or(operand);
        match self.op(id) {
            Op::Mul(a, b) if critical => self.product_for_latency(map(a), map(b), ready),
            Op::Add(a, b) if critical => {
                self.sum_for_latency(vec![(map(a), false), (map(b), false)], shared, ready)
            }
            Op::Sub(a, b) if critical => {
                self.sum_for_latency(vec![(map(a), false), (map(b), true)], shared, ready)
            }
            Op::Mul(a, b) if (map(a), map(b)) != (a, b) => self.mul_as_grouped(map(a), map(b)),
            Op::Add(a, b) if (map(a), map(b)) != (a, b) => self.add(map(a), map(b)),
            Op::Sub(a, b) if (map(a), map(b)) != (a, b) => self.sub(map(a), map(b)),
            Op::Neg(a) if map(a) != a => self.neg(map(a)),
            Op::Recip(a) if map(a) != a => self.recip(map(a)),
            Op::Clamp(a, lower, upper) if [map(a), map(lower), map(upper)] != [a, lower, upper] => {
                self.clamp(map(a), map(lower), map(upper))
            }
            Op::LeIndicator(a, b) if (map(a), map(b)) != (a, b) => {
                self.le_indicator(map(a), map(b))
            }
            // Sin, cos and the calls are built before differentiation, on nodes that stay.
            _ => id,
        }
    }

    /// The reachable nodes with more than one use (an output counts as a use).
    fn shared(&self, outputs: &[NodeId], reachable: &[bool]) -> HashSet<NodeId> {
        let mut uses = vec![0_u32; reachable.len()];
        let operands = (0..reachable.len())
            .filter(|&index| reachable[index])
            .flat_map(|index| self.operands(NodeId(index as u32)));
        for id in operands.chain(outputs.iter().copied()) {
            uses[id.index()] += 1;
        }
        (0..reachable.len())
            .filter(|&index| uses[index] > 1)
            .map(|index| NodeId(index as u32))
            .collect()
    }

    /// How much later than it is ready each reachable node could be without delaying the last of
    /// `outputs`, by node index.
    fn slack(&self, outputs: &[NodeId], reachable: &[bool], ready: &mut ReadyTimes) -> Vec<u32> {
        let last = outputs.iter().map(|&output| ready.of(self, output)).max();
        let mut required = vec![u32::MAX; reachable.len()];
        for &output in outputs {
            required[output.index()] = last.unwrap_or(0);
        }
        for index in (0..reachable.len()).rev().filter(|&index| reachable[index]) {
            let id = NodeId(index as u32);
            let start = required[index].saturating_sub(latency(self.op(id)));
            for operand in self.operands(id) {
                required[operand.index()] = required[operand.index()].min(start);
            }
        }
        (0..reachable.len())
            .map(|index| required[index].saturating_sub(ready.of(self, NodeId(index as u32))))
            .collect()
    }

    /// Signed `operands` (`true`: negated, or subtracted), read through the latest one as long
    /// as that makes their combination ready sooner: `open` gives an operand's own operands, or
    /// `None` for one that stays whole. The one loop of [`Graph::product_for_latency`] and
    /// [`Graph::sum_for_latency`].
    fn opened_while_sooner(
        &self,
        mut operands: Vec<(NodeId, bool)>,
        ready: &mut ReadyTimes,
        open: impl Fn(&Graph, NodeId, bool) -> Option<Vec<(NodeId, bool)>>,
    ) -> Vec<(NodeId, bool)> {
        loop {
            let times: Vec<u32> = operands.iter().map(|&(o, _)| ready.of(self, o)).collect();
            let latest = (0..operands.len())
                .max_by_key(|&i| (times[i], operands[i].0))
                .expect("an operation has operands");
            let (operand, negative) = operands[latest];
            let Some(inner) = open(self, operand, negative) else {
                return operands;
            };
            let mut opened = operands.clone();
            opened.swap_remove(latest);
            opened.extend(inner);
            let opened_times = opened.iter().map(|&(o, _)| ready.of(self, o)).collect();
            if combined_ready(opened_times) >= combined_ready(times) {
                return operands;
            }
            operands = opened;
        }
    }

    /// `a·b` with the factors of both read through nested products and negations as long as that
    /// makes the product ready sooner (always the latest factor, so that a shared product is
    /// opened only where its late factor would otherwise wait), then multiplied earliest first.
    fn product_for_latency(&mut self, a: NodeId, b: NodeId, ready: &mut ReadyTimes) -> NodeId {
        let signed = self.opened_while_sooner(
            vec![(a, false), (b, false)],
            ready,
            |graph, factor, negative| match graph.op(factor) {
                Op::Mul(p, q) => Some(vec![(p, negative), (q, false)]),
                Op::Neg(p) => Some(vec![(p, !negative)]),
                _ => None,
            },
        );
        let negative = signed
            .iter()
            .fold(false, |sign, &(_, negated)| sign ^ negated);
        let mut factors: Vec<NodeId> = signed.into_iter().map(|(factor, _)| factor).collect();
        if negative {
            // On the earliest factor, where the sign costs nothing on the way to the result.
            let earliest = (0..factors.len())
                .min_by_key(|&i| (ready.of(self, factors[i]), factors[i]))
                .expect("a product has factors");
            factors[earliest] = self.neg(factors[earliest]);
        }
        let mut pending: BinaryHeap<Reverse<(u32, NodeId)>> = factors
            .into_iter()
            .map(|f| Reverse((ready.of(self, f), f)))
            .collect();
        loop {
            let Reverse((_, first)) = pending.pop().expect("a product has factors");
            let Some(Reverse((_, second))) = pending.pop() else {
                return first;
            };
            let product = self.mul_as_grouped(first, second);
            pending.push(Reverse((ready.of(self, product), product)));
        }
    }

    /// The sum of signed `terms` (`true`: subtracted), read through nested sums, differences and
    /// negations as long as that makes it ready sooner, then added earliest first: the sum form
    /// of [`Graph::product_for_latency`].
    fn sum_for_latency(
        &mut self,
        terms: Vec<(NodeId, bool)>,
        shared: &HashSet<NodeId>,
        ready: &mut ReadyTimes,
    ) -> NodeId {
        // A shared sum stays whole: opening it would add it up again for every user (the adjoint
        // of R in each link's partial).
        let terms = self.opened_while_sooner(terms, ready, |graph, term, minus| {
            if shared.contains(&term) {
                return None;
            }
            match graph.op(term) {
                Op::Add(p, q) => Some(vec![(p, minus), (q, minus)]),
                Op::Sub(p, q) => Some(vec![(p, minus), (q, !minus)]),
                Op::Neg(p) => Some(vec![(p, !minus)]),
                _ => None,
            }
        });
        let mut pending: BinaryHeap<Reverse<(u32, NodeId, bool)>> = terms
            .into_iter()
            .map(|(t, minus)| Reverse((ready.of(self, t), t, minus)))
            .collect();
        loop {
            let Reverse((_, first, first_minus)) = pending.pop().expect("a sum has terms");
            let Some(Reverse((_, second, second_minus))) = pending.pop() else {
                return if first_minus { self.neg(first) } else { first };
            };
            let (sum, minus) = match (first_minus, second_minus) {
                (false, false) => (self.add(first, second), false),
                (true, true) => (self.add(first, second), true),
                (false, true) => (self.sub(first, second), false),
                (true, false) => (self.sub(second, first), false),
            };
            pending.push(Reverse((ready.of(self, sum), sum, minus)));
        }
    }
}
