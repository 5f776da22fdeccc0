//! The rewrite rules: every op passes through one of these on its way into the arena, which folds
//! constants, drops identities and puts commutative operands in one order, so that equal
//! expressions share a node.

use super::{Graph, NodeId, Op};

impl Graph {
    /// The constant `value` if it is finite: folding must not invent NaN or infinity.
    fn fold(&mut self, value: f64) -> Option<NodeId> {
        value.is_finite().then(|| self.constant(value))
    }

    fn is_const(&self, id: NodeId, value: f64) -> bool {
        self.const_value(id) == Some(value)
    }

    /// The operand order of a commutative op, so that `a ∘ b` and `b ∘ a` share a node: literals
    /// first (they read as coefficients), then by id.
    fn canonical_order(&self, a: NodeId, b: NodeId) -> (NodeId, NodeId) {
        let key = |id: NodeId| (self.const_value(id).is_none(), id);
        if key(a) <= key(b) { (a, b) } else { (b, a) }
    }

    /// The node of `a·b`, if the graph has one (in either operand order).
    pub(crate) fn existing_product(&self, a: NodeId, b: NodeId) -> Option<NodeId> {
        let (a, b) = self.canonical_order(a, b);
        self.lookup_op(Op::Mul(a, b))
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
        // x + (y − x) = y: the obstacle terms' `along + gap`, with `gap = t − along`.
        if let Op::Sub(y, x) = self.op(b)
            && x == a
        {
            return y;
        }
        if let Op::Sub(y, x) = self.op(a)
            && x == b
        {
            return y;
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

    /// `a * b`, simplified, and regrouped through a product the graph already has: `a·(c·d)` as
    /// `(a·c)·d` where it has `a·c`.
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        match self.through_existing_product(a, b) {
            Some(regrouped) => regrouped,
            None => self.mul_as_grouped(a, b),
        }
    }

    /// `a * b`, simplified, with the grouping as given: for the reassociation, whose groupings
    /// are chosen for latency and which [`Graph::mul`]'s regrouping would undo.
    pub(crate) fn mul_as_grouped(&mut self, a: NodeId, b: NodeId) -> NodeId {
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

    /// `a·(c·d)` as `(a·c)·d` where the graph already has `a·c` (and likewise for `d`, and with
    /// the operands swapped), so that it needs no `c·d` of its own: in the link barrier's
    /// partial, `(γ·H)·(1/Q)` is `(γ/Q)·H` on the value's own term `γ/Q`, and `cos·(ρ·dy)` is
    /// `x·dy`. `None` where the graph has no such product.
    pub(super) fn through_existing_product(&mut self, a: NodeId, b: NodeId) -> Option<NodeId> {
        for (single, product) in [(a, b), (b, a)] {
            let Op::Mul(c, d) = self.op(product) else {
                continue;
            };
            // Literal factors are gathered instead (see `mul_as_grouped`).
            if [single, c, d]
                .iter()
                .any(|&id| self.const_value(id).is_some())
            {
                continue;
            }
            for (inner, outer) in [(c, d), (d, c)] {
                if let Some(existing) = self.existing_product(single, inner)
                    && existing != product
                {
                    let (x, y) = self.canonical_order(existing, outer);
                    return Some(self.intern(Op::Mul(x, y)));
                }
            }
        }
        None
    }

    /// `a·x − b·y`, with the factors common to both products taken out: `c·(a'·x' − b'·y')`.
    /// A product's factors are read through nested products and negations, as deep as a common
    /// factor lies. The factors are multiplied in the order of their ids, which is the order in
    /// which they are computed, so that the last one to be ready waits for one multiplication.
    /// Without a common factor, the two products as they are.
    pub fn difference_of_products(&mut self, [a, x]: [NodeId; 2], [b, y]: [NodeId; 2]) -> NodeId {
        let common = self.factor_tree(&[a, x]);
        let common: Vec<NodeId> = self
            .factor_tree(&[b, y])
            .into_iter()
            .filter(|id| common.contains(id))
            .collect();
        if common.is_empty() {
            let (first, second) = (self.mul(a, x), self.mul(b, y));
            return self.sub(first, second);
        }
        let (mut left, left_negative) = self.factors_down_to(&[a, x], &common);
        let (mut right, right_negative) = self.factors_down_to(&[b, y], &common);
        let mut shared = Vec::new();
        left.retain(
            |factor| match right.iter().position(|other| other == factor) {
                Some(index) => {
                    shared.push(right.swap_remove(index));
                    false
                }
                None => true,
            },
        );
        let (left, right) = (self.product(left), self.product(right));
        let rest = match (left_negative, right_negative) {
            (false, false) => self.sub(left, right),
            (false, true) => self.add(left, right),
            (true, false) => {
                let sum = self.add(left, right);
                self.neg(sum)
            }
            (true, true) => self.sub(right, left),
        };
        shared.push(rest);
        self.product(shared)
    }

    /// Every node of the product of `terms` that is a factor of it, through nested products and
    /// negations.
    fn factor_tree(&self, terms: &[NodeId]) -> Vec<NodeId> {
        let mut tree = Vec::new();
        let mut pending = terms.to_vec();
        while let Some(id) = pending.pop() {
            if !tree.contains(&id) {
                tree.push(id);
                match self.op(id) {
                    Op::Mul(p, q) => pending.extend([p, q]),
                    Op::Neg(p) => pending.push(p),
                    _ => {}
                }
            }
        }
        tree
    }

    /// The factors of the product of `terms`, expanded through products and negations down to
    /// the nodes of `common` (or to factors that hold none of them), and whether an odd number
    /// of negations was passed.
    fn factors_down_to(&self, terms: &[NodeId], common: &[NodeId]) -> (Vec<NodeId>, bool) {
        let (mut factors, mut negative) = (Vec::new(), false);
        let mut pending = terms.to_vec();
        while let Some(id) = pending.pop() {
            let holds_common = || self.factor_tree(&[id]).iter().any(|id| common.contains(id));
            match self.op(id) {
                _ if common.contains(&id) || !holds_common() => factors.push(id),
                Op::Mul(p, q) => pending.extend([p, q]),
                Op::Neg(p) => {
                    negative = !negative;
                    pending.push(p);
                }
                _ => factors.push(id),
            }
        }
        (factors, negative)
    }

    /// The product of `factors` (1 if there are none), multiplied in the order of their ids.
    fn product(&mut self, mut factors: Vec<NodeId>) -> NodeId {
        factors.sort_unstable();
        let one = self.constant(1.0);
        factors
            .into_iter()
            .fold(one, |product, factor| self.mul(product, factor))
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
        // 1/(c·x) = (1/c)·(1/x), exactly for a power of two `c`: the obstacle's
        // `1/W = 2/(d² − ρ²)` divides without first waiting for `W = ½(d² − ρ²)`.
        if let Op::Mul(c, x) = self.op(a)
            && let Some(c) = self.const_value(c).filter(|&c| is_power_of_two(c))
        {
            let scale = self.constant(1.0 / c);
            let inverse = self.recip(x);
            return self.mul(scale, inverse);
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
        self.folded_or(a, f64::sin, Op::Sin(a))
    }

    /// `cos a`.
    pub fn cos(&mut self, a: NodeId) -> NodeId {
        self.folded_or(a, f64::cos, Op::Cos(a))
    }

    /// `f(a)` folded when `a` is a constant and the result finite, else the node `op`.
    fn folded_or(&mut self, a: NodeId, f: fn(f64) -> f64, op: Op) -> NodeId {
        match self.const_value(a).map(f).filter(|value| value.is_finite()) {
            Some(value) => self.constant(value),
            None => self.intern(op),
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
    pub fn le_indicator(&mut self, a: NodeId, b: NodeId) -> NodeId {
        match (self.const_value(a), self.const_value(b)) {
            (Some(x), Some(y)) => self.constant(if x <= y { 1.0 } else { 0.0 }),
            _ => self.intern(Op::LeIndicator(a, b)),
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
}

/// `±2^k` with `2^-k` normal too, so that scaling by `x` or by `1/x` is exact (short of overflow).
fn is_power_of_two(x: f64) -> bool {
    const MANTISSA: u64 = (1 << 52) - 1;
    x.is_normal() && x.to_bits() & MANTISSA == 0 && (1.0 / x).is_normal()
}
