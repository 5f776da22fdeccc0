//! An interpreter of the arena in f64: what the tests compare emitted code and derivatives
//! against (test only).

use std::collections::HashMap;

use super::{Graph, NodeId, Op};

impl Graph {
    /// The value of every node, for `inputs` by input index; `external(call, arguments)` returns the
    /// outputs of an external call.
    pub(crate) fn eval_all(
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
                Op::LeIndicator(a, b) => {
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
    pub(crate) fn eval(&self, node: NodeId, inputs: &[f64]) -> f64 {
        self.eval_all(inputs, &mut |_, _| {
            panic!("eval: the graph has external calls")
        })[node.index()]
    }
}
