//! The physical audit of a run: every part of the real arm against every obstacle, at every
//! accepted state and between them, whatever the controller's coverage.
//!
//! At each accepted state the clearance of every (obstacle, part) pair is exact
//! ([`crate::geometry`]). Between two audited states `a`, `b` of the interpolant, every point of a
//! part moves by at most `D = max(|Δstart|, |Δend|) + end·|Δθ|` along the chord, so the clearance
//! cannot fall below `(c_a + c_b − D)/2` there. With a safety factor of 2 on `D` (the path may be
//! longer than its chord), an interval is bisected while that bound leaves room for a collision not
//! yet seen, for a sign change to locate, or for a new closest approach; at most [`MAX_DEPTH`]
//! times. A large step therefore cannot jump over an obstacle unseen, and the cost is one test per
//! pair on every step that stays clear.

use crate::geometry::{ArmPart, part_span, span_clearance};
use crate::simulation::interpolant::Interpolant;
use crate::simulation::{ClosestApproach, Collision};
use crate::{Pose, Scenario};

/// The most collision intervals a run stores; more are counted.
pub const MAX_COLLISIONS: usize = 1024;

/// How many times an interval of a step may be halved: locates a contact to 2⁻³⁰ of its step.
const MAX_DEPTH: u32 = 30;

/// The safety factor on the chord's displacement bound.
const PATH_FACTOR: f64 = 2.0;

/// Displacements below this (in length units) are not resolved further.
const RESOLUTION: f64 = 1e-9;

/// The closest approach is resolved to this fraction of its clearance.
const RELATIVE_TOLERANCE: f64 = 1e-3;

/// The most interpolated states the collision scan examines per (obstacle, part) pair and step:
/// bounds the cost of a near-tangent contact, where the bound converges slowly.
const BUDGET: u32 = 256;

/// The most interpolated states the search for the closest approach examines per pair and step.
const SEARCH_BUDGET: usize = 64;

/// One audited state of one (obstacle, part) pair.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// Fraction of the step.
    s: f64,
    theta: f64,
    span: (f64, f64),
    clearance: f64,
}

/// Whether a pair is in contact now, and where its collision is recorded.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Contact {
    Clear,
    Stored(usize),
    Dropped,
}

/// The audit's running record.
pub(super) struct Audit<'a> {
    scenario: &'a Scenario,
    /// θ at the last audited state.
    theta: f64,
    /// Per part, its span at the last audited state, and at the new one.
    spans: Vec<(f64, f64)>,
    next_spans: Vec<(f64, f64)>,
    /// Per (obstacle, part), the clearance at the last audited state.
    clearances: Vec<f64>,
    contact: Vec<Contact>,
    pub min: Vec<ClosestApproach>,
    pub collisions: Vec<Collision>,
    pub dropped: u64,
    /// Interpolated states examined.
    pub samples: u64,
    /// What is left of the current pair's [`BUDGET`].
    budget: u32,
    /// The open intervals of the search for the closest approach (capacity `SEARCH_BUDGET + 2`).
    queue: Vec<(Node, Node)>,
    scratch: Vec<f64>,
}

/// A bound on how far any point of the part moved from `a` to `b` (with the path's safety factor).
fn moved(a: &Node, b: &Node) -> f64 {
    PATH_FACTOR
        * ((b.span.0 - a.span.0).abs().max((b.span.1 - a.span.1).abs())
            + a.span.1.max(b.span.1) * (b.theta - a.theta).abs())
}

/// The lowest clearance the part can have between `a` and `b`.
fn lower_bound(a: &Node, b: &Node) -> f64 {
    0.5 * (a.clearance + b.clearance - moved(a, b))
}

/// Each part's span along the arm at extensions `r`, from the base outwards.
fn spans_into(base: f64, r: &[f64], out: &mut [(f64, f64)]) {
    out[0] = (0.0, base);
    let mut end = base;
    for (span, &r) in out[1..].iter_mut().zip(r) {
        *span = (end, end + r);
        end += r;
    }
}

impl<'a> Audit<'a> {
    /// Starts the audit at the initial state `y = (θ, r)` at time 0.
    pub fn new(scenario: &'a Scenario, y: &[f64]) -> Self {
        let parts = scenario.links() + 1;
        let pairs = parts * scenario.obstacles.len();
        let mut audit = Audit {
            scenario,
            theta: y[0],
            spans: vec![(0.0, 0.0); parts],
            next_spans: vec![(0.0, 0.0); parts],
            clearances: vec![f64::INFINITY; pairs],
            contact: vec![Contact::Clear; pairs],
            min: vec![
                ClosestApproach {
                    clearance: f64::INFINITY,
                    time: 0.0,
                    part: ArmPart::Base,
                };
                scenario.obstacles.len()
            ],
            collisions: Vec::new(),
            dropped: 0,
            samples: 0,
            budget: BUDGET,
            queue: Vec::with_capacity(SEARCH_BUDGET + 2),
            scratch: vec![0.0; y.len()],
        };
        spans_into(scenario.arm.base, &y[1..], &mut audit.spans);
        let pose = Pose::new(y[0], scenario.arm.base, &y[1..]);
        for (i, obstacle) in scenario.obstacles.iter().enumerate() {
            for p in 0..parts {
                let c = span_clearance(&pose, audit.spans[p], obstacle);
                audit.clearances[i * parts + p] = c;
                audit.visit(i, p, 0.0, c);
            }
        }
        audit
    }

    /// Audits the step from the last audited state (fraction 0 of `path`) to fraction `s_end`,
    /// whose state is `y_end`; the step starts at time `t0`.
    pub fn step(&mut self, path: &Interpolant<'_>, t0: f64, s_end: f64, y_end: &[f64]) {
        let scenario = self.scenario;
        let parts = self.spans.len();
        spans_into(scenario.arm.base, &y_end[1..], &mut self.next_spans);
        let pose = Pose::new(y_end[0], scenario.arm.base, &y_end[1..]);
        for (i, obstacle) in scenario.obstacles.iter().enumerate() {
            for p in 0..parts {
                let pair = i * parts + p;
                let a = Node {
                    s: 0.0,
                    theta: self.theta,
                    span: self.spans[p],
                    clearance: self.clearances[pair],
                };
                let span = self.next_spans[p];
                let clearance = span_clearance(&pose, span, obstacle);
                let b = Node {
                    s: s_end,
                    theta: y_end[0],
                    span,
                    clearance,
                };
                self.budget = BUDGET;
                self.scan((i, p), path, t0, a, b, 0);
                self.search((i, p), path, t0, a, b);
                self.clearances[pair] = clearance;
            }
        }
        self.theta = y_end[0];
        std::mem::swap(&mut self.spans, &mut self.next_spans);
    }

    /// Visits the states strictly after `a` up to `b`, in time order, bisecting where a collision
    /// may hide or a contact's start or end is to be located.
    fn scan(
        &mut self,
        (i, p): (usize, usize),
        path: &Interpolant<'_>,
        t0: f64,
        a: Node,
        b: Node,
        depth: u32,
    ) {
        let (clear_a, clear_b) = (a.clearance > 0.0, b.clearance > 0.0);
        let split = clear_a != clear_b || (clear_a && clear_b && lower_bound(&a, &b) <= 0.0);
        if split && depth < MAX_DEPTH && self.budget > 0 && moved(&a, &b) > RESOLUTION {
            self.budget -= 1;
            let mid = self.node_at(i, p, path, 0.5 * (a.s + b.s));
            self.scan((i, p), path, t0, a, mid, depth + 1);
            self.scan((i, p), path, t0, mid, b, depth + 1);
        } else {
            self.visit(i, p, t0 + b.s * path.h, b.clearance);
        }
    }

    /// Best-first branch and bound for a closer approach inside `a..b`: bisects the interval with
    /// the lowest bound while that bound is more than the tolerance below the closest seen.
    fn search(
        &mut self,
        (i, p): (usize, usize),
        path: &Interpolant<'_>,
        t0: f64,
        a: Node,
        b: Node,
    ) {
        self.queue.clear();
        self.queue.push((a, b));
        for _ in 0..SEARCH_BUDGET {
            let lowest = (self.queue.iter().enumerate())
                .filter(|(_, (a, b))| moved(a, b) > RESOLUTION)
                .map(|(k, (a, b))| (k, lower_bound(a, b)))
                .min_by(|x, y| x.1.total_cmp(&y.1));
            let closest = self.min[i].clearance;
            let tolerance = RESOLUTION + RELATIVE_TOLERANCE * closest.abs();
            let Some((k, _)) = lowest.filter(|&(_, bound)| bound < closest - tolerance) else {
                return;
            };
            let (a, b) = self.queue.swap_remove(k);
            let mid = self.node_at(i, p, path, 0.5 * (a.s + b.s));
            self.closer(i, p, t0 + mid.s * path.h, mid.clearance);
            self.queue.push((a, mid));
            self.queue.push((mid, b));
        }
    }

    /// A clearance found by the search: a closer approach, and a deeper point of a collision.
    fn closer(&mut self, i: usize, p: usize, t: f64, clearance: f64) {
        let part = ArmPart::from_index(p);
        if clearance < self.min[i].clearance {
            self.min[i] = ClosestApproach {
                clearance,
                time: t,
                part,
            };
        }
        let deepest = self
            .collisions
            .iter_mut()
            .rev()
            .find(|c| c.obstacle == i && c.part == part && c.start <= t && t <= c.end);
        if let Some(collision) = deepest.filter(|c| -clearance > c.depth) {
            collision.depth = -clearance;
            collision.deepest_at = t;
        }
    }

    /// The pair's node at fraction `s` of the step.
    fn node_at(&mut self, i: usize, p: usize, path: &Interpolant<'_>, s: f64) -> Node {
        self.samples += 1;
        self.budget -= 1;
        path.at(s, &mut self.scratch);
        let base = self.scenario.arm.base;
        let (theta, r) = (self.scratch[0], &self.scratch[1..]);
        let span = part_span(base, r, ArmPart::from_index(p));
        let pose = Pose::new(theta, base, r);
        Node {
            s,
            theta,
            span,
            clearance: span_clearance(&pose, span, &self.scenario.obstacles[i]),
        }
    }

    /// Folds one audited clearance into the closest approach and the collision intervals.
    fn visit(&mut self, i: usize, p: usize, t: f64, clearance: f64) {
        let part = ArmPart::from_index(p);
        if clearance < self.min[i].clearance {
            self.min[i] = ClosestApproach {
                clearance,
                time: t,
                part,
            };
        }
        let slot = i * self.spans.len() + p;
        match (self.contact[slot], clearance > 0.0) {
            (Contact::Clear, false) if self.collisions.len() < MAX_COLLISIONS => {
                self.contact[slot] = Contact::Stored(self.collisions.len());
                self.collisions.push(Collision {
                    obstacle: i,
                    part,
                    start: t,
                    end: t,
                    ongoing: false,
                    depth: -clearance,
                    deepest_at: t,
                });
            }
            (Contact::Clear, false) => {
                self.contact[slot] = Contact::Dropped;
                self.dropped += 1;
            }
            (Contact::Stored(index), inside) => {
                let collision = &mut self.collisions[index];
                collision.end = t;
                if -clearance > collision.depth {
                    collision.depth = -clearance;
                    collision.deepest_at = t;
                }
                if inside {
                    self.contact[slot] = Contact::Clear;
                }
            }
            (Contact::Dropped, true) => self.contact[slot] = Contact::Clear,
            _ => {}
        }
    }

    /// Closes the intervals still open at the end of the run, at time `t`, and orders them.
    pub fn finish(&mut self, t: f64) {
        for contact in &self.contact {
            if let Contact::Stored(index) = *contact {
                self.collisions[index].end = t;
                self.collisions[index].ongoing = true;
            }
        }
        self.collisions.sort_by(|a, b| {
            a.start
                .total_cmp(&b.start)
                .then(a.obstacle.cmp(&b.obstacle))
        });
    }
}
