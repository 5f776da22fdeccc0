//! The physical audit of a run: every part of the real arm against every obstacle, at every
//! accepted state and between them, whatever the controller's coverage.
//!
//! At each accepted state the clearance of every (obstacle, part) pair is exact
//! ([`crate::geometry`]). Inside a step the state is the integrator's interpolant, a polynomial in
//! the step fraction `s`, whose coordinates have speed bounds `|θ'(s)| ≤ M_θ`, `|r_j'(s)| ≤ M_j`
//! ([`Interpolant::speed_bounds`]). A point of part `k` (the span `[start, end]` along the arm)
//! then moves at most `L_k = E_k + end_max·M_θ` per unit `s`, with `E_k = Σ_{j ≤ k} M_j` the
//! bound on the speed of its ends; so its clearance is `L_k`-Lipschitz in `s`, and between two
//! audited states `a`, `b` it cannot fall below `(c_a + c_b − L_k (s_b − s_a))/2`.
//!
//! An interval is bisected while that bound leaves room for a collision not yet seen or holds a
//! contact's start or end to locate (in time order, for the collision intervals), and, best first,
//! while it leaves room for an approach more than [`RELATIVE_TOLERANCE`] (0.1 %) closer than the
//! closest seen; down to displacements of [`RELATIVE_RESOLUTION`] of the arm's length, at most
//! [`MAX_DEPTH`] levels, within a budget of states per pair and step. A large step therefore
//! cannot jump over an obstacle unseen, and a step that stays clear costs one test per pair. Where
//! the resolution, the budget or the depth runs out before the bound clears an interval, the
//! interval is recorded as a collision that is not [`proven`](Collision::proven), as deep as the
//! bound allows: a contact the audit cannot rule out is never reported as clear.
//!
//! The bound converges slowly near a minimum, so the branch and bound only brackets it: the
//! lowest state it found is then polished, by Brent's method over the intervals beside it, to the
//! local minimum of the clearance on the interpolant, to [`POLISH_TOLERANCE`] of its clearance
//! (or the resolution). So the closest approach and the depth of a proven collision are those of
//! the interpolated path to near rounding, whatever the recording. A lowest state at an end of the
//! step is polished only where the clearance's rate there says it falls into the step, which an
//! approach still under way does not. Polished states are exact geometry at interpolated states;
//! they change no interval's verdict. (Two local minima in one step within 0.1 % of each other:
//! the polished one is the one beside the lowest state found.)

use crate::geometry::{ArmPart, span_clearance, span_clearance_rate};
use crate::simulation::interpolant::{Interpolant, Track};
use crate::simulation::polish::minimize;
use crate::simulation::{ClosestApproach, Collision};
use crate::{Pose, Scenario};

/// The most collision intervals a run stores; more are counted.
pub const MAX_COLLISIONS: usize = 1024;

/// How many times an interval of a step may be halved: locates a contact to 2⁻³⁰ of its step.
const MAX_DEPTH: u32 = 30;

/// Displacements below this fraction of the arm's length `l + Σ r_k,max` are not resolved further:
/// a few hundred ulp of the arm's coordinates. (An absolute 1e-9 left an obstacle of radius
/// 1e-10, which the base link swept through, reported clear, and on an arm 10⁻⁶ long, one of
/// 10⁻⁴ of its length.)
pub(crate) const RELATIVE_RESOLUTION: f64 = 1e-13;

/// The closest approach is resolved to this fraction of its clearance.
const RELATIVE_TOLERANCE: f64 = 1e-3;

/// The most interpolated states the collision scan examines per (obstacle, part) pair and step:
/// bounds the cost of a near-tangent contact, where the bound converges slowly. (256 left a
/// 0.002-wide obstacle, swept by the base link inside one RK4 step of 200, unresolved.)
const BUDGET: u32 = 4096;

/// The states of a pair's budget kept for each later piece of the search's partition while an
/// earlier one is scanned: a near-tangent graze may spend the rest, and the later pieces, whose
/// loose bounds need a few splits to clear, still get them.
const PIECE_RESERVE: u32 = 16;

/// The most interpolated states the search for the closest approach examines per pair and step.
const SEARCH_BUDGET: usize = 64;

/// The closest approach and a collision's depth are polished to this fraction of their clearance
/// (or to the resolution, if larger): near rounding, so that no recorded sample lies closer.
const POLISH_TOLERANCE: f64 = 1e-10;

/// The most interpolated states one polish examines: Brent's method needs a dozen at a smooth
/// minimum, and golden sections at a kink (a part through an obstacle's centre) about 60.
const POLISH_BUDGET: u32 = 100;

/// One audited state of one (obstacle, part) pair: its fraction of the step and its clearance.
#[derive(Clone, Copy, Debug)]
struct Node {
    s: f64,
    clearance: f64,
}

/// The pair being audited and the Lipschitz constant of its clearance in `s` over this step.
#[derive(Clone, Copy, Debug)]
struct Pair {
    obstacle: usize,
    part: usize,
    lipschitz: f64,
}

impl Pair {
    /// How far the part can move between `a` and `b`.
    fn moved(&self, a: &Node, b: &Node) -> f64 {
        self.lipschitz * (b.s - a.s)
    }

    /// The lowest clearance the part can have between `a` and `b`.
    fn lower_bound(&self, a: &Node, b: &Node) -> f64 {
        0.5 * (a.clearance + b.clearance - self.moved(a, b))
    }

    /// The highest clearance the part can have between `a` and `b`.
    fn upper_bound(&self, a: &Node, b: &Node) -> f64 {
        0.5 * (a.clearance + b.clearance + self.moved(a, b))
    }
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
    /// Per part, its span at the last audited state.
    spans: Vec<(f64, f64)>,
    /// Per coordinate, the interpolant's speed bound over the current step.
    speeds: Vec<f64>,
    /// Per (obstacle, part), the clearance at the last audited state.
    clearances: Vec<f64>,
    contact: Vec<Contact>,
    /// Per (obstacle, part), the collision that closed last in this step, and whether it is
    /// `adjacent` (no interval audited clear since): a contact not ruled out beside it is its
    /// edge, and one of several not ruled out in a step is one near pass.
    closed: Vec<Option<(usize, bool)>>,
    pub min: Vec<ClosestApproach>,
    pub collisions: Vec<Collision>,
    pub dropped: u64,
    /// Interpolated states examined.
    pub samples: u64,
    /// The states the scan may examine per pair and step ([`BUDGET`]).
    pair_budget: u32,
    /// What is left of the current pair's budget.
    budget: u32,
    /// The open intervals of the search for the closest approach (capacity `SEARCH_BUDGET + 2`).
    queue: Vec<(Node, Node)>,
    /// Per part, the Lipschitz constant of its clearance over the current step.
    lipschitz: Vec<f64>,
    /// Displacements not resolved further ([`RELATIVE_RESOLUTION`] of the arm's length).
    resolution: f64,
    /// The longest collision not proven that a crossing beside it takes as its entry's edge:
    /// 16 of the finest intervals of the current step (`2⁻³⁰` of it each).
    edge: f64,
    /// The arm's pose at the start and at the end of the current step (for the clearance's
    /// rate there).
    poses: [Pose<f64>; 2],
    /// Per part, its span at the start of the current step.
    start_spans: Vec<(f64, f64)>,
    /// Over the current step, θ, and the ends of the links along the arm, `l + Σ_{j<k} r_j` for
    /// `k = 0..=n`, as tracks of the interpolant: a part's span at any state in O(1).
    theta: Track,
    ends: Vec<Track>,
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
            spans: vec![(0.0, 0.0); parts],
            speeds: vec![0.0; y.len()],
            lipschitz: vec![0.0; parts],
            clearances: vec![f64::INFINITY; pairs],
            contact: vec![Contact::Clear; pairs],
            closed: vec![None; pairs],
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
            pair_budget: BUDGET,
            budget: BUDGET,
            queue: Vec::with_capacity(SEARCH_BUDGET + 2),
            resolution: RELATIVE_RESOLUTION * scenario.arm.length(),
            edge: 0.0,
            poses: [Pose::new(y[0], scenario.arm.base, &y[1..]); 2],
            start_spans: vec![(0.0, 0.0); parts],
            theta: Track::default(),
            ends: vec![Track::default(); parts],
        };
        spans_into(scenario.arm.base, &y[1..], &mut audit.spans);
        let pose = audit.poses[1];
        for (i, obstacle) in scenario.obstacles.iter().enumerate() {
            for p in 0..parts {
                let c = span_clearance(&pose, audit.spans[p], obstacle);
                audit.clearances[i * parts + p] = c;
                audit.visit(i, p, 0.0, 0.0, c, true);
            }
        }
        audit
    }

    /// Audits the step from the last audited state (fraction 0 of `path`) to fraction `s_end`,
    /// whose state is `y_end`; the step starts at time `t0`, and
    /// [`begin_step`](Self::begin_step) has bounded its speeds.
    pub fn step(&mut self, path: &Interpolant<'_>, t0: f64, s_end: f64, y_end: &[f64]) {
        let scenario = self.scenario;
        let parts = self.spans.len();
        self.edge = path.h * (16.0 / f64::from(1u32 << MAX_DEPTH));
        self.track_ends(path);
        self.start_spans.copy_from_slice(&self.spans);
        spans_into(scenario.arm.base, &y_end[1..], &mut self.spans);
        let pose = Pose::new(y_end[0], scenario.arm.base, &y_end[1..]);
        self.poses = [self.poses[1], pose];
        for (i, obstacle) in scenario.obstacles.iter().enumerate() {
            for p in 0..parts {
                let slot = i * parts + p;
                let pair = Pair {
                    obstacle: i,
                    part: p,
                    lipschitz: self.lipschitz[p],
                };
                let a = Node {
                    s: 0.0,
                    clearance: self.clearances[slot],
                };
                let clearance = span_clearance(&pose, self.spans[p], obstacle);
                let b = Node {
                    s: s_end,
                    clearance,
                };
                self.audit_pair(pair, path, t0, a, b);
                self.clearances[slot] = clearance;
            }
        }
    }

    /// The interpolant's speed bound per coordinate over the whole step, from
    /// [`begin_step`](Self::begin_step): the entry scan bounds the end effector with them too.
    pub fn speeds(&self) -> &[f64] {
        &self.speeds
    }

    /// Begins auditing the step of `path`: each coordinate's speed bound over the step (an
    /// expensive bound, computed once per step), and from them each part's Lipschitz constant,
    /// from the spans at the step's start.
    pub fn begin_step(&mut self, path: &Interpolant<'_>) {
        path.speed_bounds(&mut self.speeds);
        let (theta_speed, link_speeds) = (self.speeds[0], &self.speeds[1..]);
        let base = self.scenario.arm.base;
        self.lipschitz[0] = base * theta_speed;
        let mut end_speed = 0.0;
        for (k, &speed) in link_speeds.iter().enumerate() {
            end_speed += speed;
            let farthest = self.spans[k + 1].1.abs() + end_speed;
            self.lipschitz[k + 1] = end_speed + farthest * theta_speed;
        }
    }

    /// θ and the links' ends over the step of `path`, as prefix sums of its tracks.
    fn track_ends(&mut self, path: &Interpolant<'_>) {
        self.theta = path.track(0);
        let mut end = Track::constant(self.scenario.arm.base);
        for (k, slot) in self.ends.iter_mut().enumerate() {
            *slot = end;
            if k + 1 < path.y0.len() {
                end = end + path.track(k + 1);
            }
        }
    }

    /// The span of part `part` at fraction `s` of the step, and the rates of its ends.
    fn span_at(&self, part: usize, s: f64) -> ((f64, f64), (f64, f64)) {
        match ArmPart::from_index(part) {
            ArmPart::Base => ((0.0, self.scenario.arm.base), (0.0, 0.0)),
            ArmPart::Link(k) => {
                let (start, end) = (self.ends[k], self.ends[k + 1]);
                ((start.at(s), end.at(s)), (start.rate(s), end.rate(s)))
            }
        }
    }

    /// Visits the states strictly after `a` up to `b`, in time order, bisecting where a collision
    /// may hide, where a part inside at both ends may have left in between (two crossings, not
    /// one), or where a contact's start or end is to be located.
    fn scan(&mut self, pair: Pair, path: &Interpolant<'_>, t0: f64, a: Node, b: Node, depth: u32) {
        let (clear_a, clear_b) = (a.clearance > 0.0, b.clearance > 0.0);
        let split = clear_a != clear_b
            || (clear_a && clear_b && pair.lower_bound(&a, &b) <= 0.0)
            || (!clear_a && !clear_b && pair.upper_bound(&a, &b) > 0.0);
        let resolved = pair.moved(&a, &b) <= self.resolution;
        if split && depth < MAX_DEPTH && self.budget > 0 && !resolved {
            self.budget -= 1;
            let mid = self.node_at(pair, 0.5 * (a.s + b.s));
            self.scan(pair, path, t0, a, mid, depth + 1);
            self.scan(pair, path, t0, mid, b, depth + 1);
            return;
        }
        if split && clear_a && clear_b {
            // Out of resolution, budget or depth with a contact not ruled out: one as deep as
            // the bound.
            let bound = pair.lower_bound(&a, &b);
            let (since, t) = (t0 + a.s * path.h, t0 + b.s * path.h);
            self.visit(pair.obstacle, pair.part, since, t, bound, false);
        }
        // An entry not located further opens its collision at `a`, the last state seen clear.
        let entry_s = if clear_a && !clear_b { a.s } else { b.s };
        let since = t0 + entry_s * path.h;
        let t = t0 + b.s * path.h;
        self.visit(pair.obstacle, pair.part, since, t, b.clearance, true);
        if !split {
            // Clear throughout (or in contact throughout): what comes next is no edge of it.
            let slot = pair.obstacle * self.spans.len() + pair.part;
            if let Some((_, adjacent)) = &mut self.closed[slot] {
                *adjacent = false;
            }
        }
    }

    /// Audits one pair over `a..b`: first the search for its closest approach, whose states
    /// partition the interval, then the scan of the pieces in time order. Each piece may spend
    /// what is left of the budget but [`PIECE_RESERVE`] for each later one, so that a
    /// near-tangent graze early in the step cannot leave the later pieces none (they then read as
    /// contacts not ruled out).
    fn audit_pair(&mut self, pair: Pair, path: &Interpolant<'_>, t0: f64, a: Node, b: Node) {
        self.search(pair, a, b);
        let mut pieces = std::mem::take(&mut self.queue);
        pieces.sort_unstable_by(|x, y| x.0.s.total_cmp(&y.0.s));
        let slot = pair.obstacle * self.spans.len() + pair.part;
        let before = self.contact[slot];
        self.closed[slot] = None;
        let mut left = self.pair_budget;
        for (k, &(a, b)) in pieces.iter().enumerate() {
            let later = (pieces.len() - k - 1) as u32;
            let share = (left.saturating_sub(later * PIECE_RESERVE)).max(left.div_ceil(later + 1));
            self.budget = share;
            self.scan(pair, path, t0, a, b, 0);
            left -= share - self.budget;
        }
        self.queue = pieces;
        self.polish(pair, path, t0, before);
    }

    /// Best-first branch and bound for a closer approach inside `a..b`: bisects the interval with
    /// the lowest bound while that bound is more than the tolerance below the closest seen. Leaves
    /// the pieces in `queue`; what they show is recorded by the scan.
    fn search(&mut self, pair: Pair, a: Node, b: Node) {
        self.queue.clear();
        self.queue.push((a, b));
        let mut closest = (self.min[pair.obstacle].clearance)
            .min(a.clearance)
            .min(b.clearance);
        for _ in 0..SEARCH_BUDGET {
            let lowest = (self.queue.iter().enumerate())
                .filter(|(_, (a, b))| pair.moved(a, b) > self.resolution)
                .map(|(k, (a, b))| (k, pair.lower_bound(a, b)))
                .min_by(|x, y| x.1.total_cmp(&y.1));
            let tolerance = self.resolution + RELATIVE_TOLERANCE * closest.abs();
            let Some((k, _)) = lowest.filter(|&(_, bound)| bound < closest - tolerance) else {
                return;
            };
            let (a, b) = self.queue.swap_remove(k);
            let mid = self.node_at(pair, 0.5 * (a.s + b.s));
            closest = closest.min(mid.clearance);
            self.queue.push((a, mid));
            self.queue.push((mid, b));
        }
    }

    /// Polishes the lowest state of the search's partition (`queue`, in order) to the local
    /// minimum of the clearance over the pieces beside it, where that may lie below what it would
    /// improve: the deepest state of the collision it is inside (the pair was in contact
    /// `before` the step, or the scan found it), else the obstacle's closest approach. The
    /// branch and bound alone leaves both up to [`RELATIVE_TOLERANCE`] short.
    fn polish(&mut self, pair: Pair, path: &Interpolant<'_>, t0: f64, before: Contact) {
        let Some((lo, best, hi)) = self.lowest_with_neighbours() else {
            return;
        };
        let slot = pair.obstacle * self.spans.len() + pair.part;
        let t_best = t0 + best.s * path.h;
        let inside = (best.clearance <= 0.0)
            .then(|| self.collision_at(slot, t_best, before))
            .flatten();
        let reference = match inside {
            Some(index) => -self.collisions[index].depth,
            None => self.min[pair.obstacle].clearance,
        };
        let tolerance = self.resolution.max(POLISH_TOLERANCE * reference.abs());
        let lowest = pair
            .lower_bound(&lo, &best)
            .min(pair.lower_bound(&best, &hi));
        let s_tolerance = tolerance / pair.lipschitz;
        if lowest >= reference - tolerance || s_tolerance.is_nan() || s_tolerance >= hi.s - lo.s {
            return;
        }
        let polished = self.descend(pair, (lo, best, hi), s_tolerance);
        self.fold_polished(pair, t0 + polished.s * path.h, polished.clearance, inside);
    }

    /// The lowest node of the partition in `queue` and the nodes beside it (itself at an end).
    fn lowest_with_neighbours(&self) -> Option<(Node, Node, Node)> {
        let first = self.queue.first()?.0;
        let nodes = |k: usize| match k {
            0 => first,
            k => self.queue[k - 1].1,
        };
        let last = self.queue.len();
        let lowest = (0..=last).min_by(|&j, &k| nodes(j).clearance.total_cmp(&nodes(k).clearance));
        let k = lowest?;
        Some((
            nodes(k.saturating_sub(1)),
            nodes(k),
            nodes((k + 1).min(last)),
        ))
    }

    /// The local minimum of the clearance in `lo..hi` from `best`, to `tolerance` in `s`, by
    /// Brent's method. From an end of the step it starts `tolerance` inside, and only where the
    /// clearance falls inwards: while an approach goes on, each step ends at its closest state,
    /// and costs none.
    fn descend(&mut self, pair: Pair, (lo, best, hi): (Node, Node, Node), tolerance: f64) -> Node {
        let mut start = best;
        let at_start = best.s == lo.s;
        if at_start || best.s == hi.s {
            if !self.falls_inwards(pair, best, at_start) {
                return best;
            }
            let inwards = if at_start { tolerance } else { -tolerance };
            let probe = self.node_at(pair, best.s + inwards);
            if probe.clearance >= best.clearance {
                return best;
            }
            start = probe;
        }
        let clearance_at = |s| self.node_at(pair, s).clearance;
        let bracket = (lo.s, hi.s);
        let (s, clearance) = minimize(
            clearance_at,
            bracket,
            (start.s, start.clearance),
            tolerance,
            POLISH_BUDGET,
        );
        Node { s, clearance }
    }

    /// Whether the clearance falls from `node`, the step's start (`at_start`) or its end, into the
    /// step, by its rate there: else that end is the lowest state beside it, found without
    /// examining another. (A clearance that falls into the step's end is taken up by the next.)
    fn falls_inwards(&self, pair: Pair, node: Node, at_start: bool) -> bool {
        let end = usize::from(!at_start);
        let span = [&self.start_spans, &self.spans][end][pair.part];
        let (_, span_rate) = self.span_at(pair.part, node.s);
        let theta_rate = self.theta.rate(node.s);
        let obstacle = &self.scenario.obstacles[pair.obstacle];
        let rate = span_clearance_rate(&self.poses[end], span, span_rate, theta_rate, obstacle);
        rate.is_some_and(|rate| if at_start { rate < 0.0 } else { rate > 0.0 })
    }

    /// The proven collision of the pair at `slot` whose interval holds `t`, among those it was in
    /// `before` the step, closed last in it, or is in now.
    fn collision_at(&self, slot: usize, t: f64, before: Contact) -> Option<usize> {
        let stored = |contact| match contact {
            Contact::Stored(index) => Some(index),
            _ => None,
        };
        let closed = self.closed[slot].map(|(index, _)| index);
        [stored(before), closed, stored(self.contact[slot])]
            .into_iter()
            .flatten()
            .find(|&index| {
                let collision = &self.collisions[index];
                collision.proven && collision.start <= t && t <= collision.end
            })
    }

    /// Folds a polished state at `t` into the obstacle's closest approach and, inside collision
    /// `inside` still, into its depth.
    fn fold_polished(&mut self, pair: Pair, t: f64, clearance: f64, inside: Option<usize>) {
        let closest = &mut self.min[pair.obstacle];
        if clearance < closest.clearance {
            *closest = ClosestApproach {
                clearance,
                time: t,
                part: ArmPart::from_index(pair.part),
            };
        }
        let Some(collision) = inside.map(|index| &mut self.collisions[index]) else {
            return;
        };
        let within = collision.start <= t && t <= collision.end;
        if within && -clearance > collision.depth {
            collision.depth = -clearance;
            collision.deepest_at = t;
        }
    }

    /// The pair's node at fraction `s` of the step: O(1), whatever the number of links.
    fn node_at(&mut self, pair: Pair, s: f64) -> Node {
        self.samples += 1;
        let (span, _) = self.span_at(pair.part, s);
        // The span is given, so the pose needs only the angle (its prismatic length is unused).
        let pose = Pose::new(self.theta.at(s), self.scenario.arm.base, &[]);
        let obstacle = &self.scenario.obstacles[pair.obstacle];
        Node {
            s,
            clearance: span_clearance(&pose, span, obstacle),
        }
    }

    /// Folds one audited clearance into the closest approach and the collision intervals:
    /// `exact` for a state's clearance, not for the lower bound of an interval the audit could
    /// not clear (which opens or extends a collision but proves none; see [`joins`](Self::joins)).
    /// A collision it opens starts at `since` (at most `t`; a bound covers `since..t`).
    fn visit(&mut self, i: usize, p: usize, since: f64, t: f64, clearance: f64, exact: bool) {
        let part = ArmPart::from_index(p);
        if exact && clearance < self.min[i].clearance {
            self.min[i] = ClosestApproach {
                clearance,
                time: t,
                part,
            };
        }
        let slot = i * self.spans.len() + p;
        match (self.contact[slot], clearance > 0.0) {
            (Contact::Clear, false) => match self.closed[slot].take() {
                Some((index, adjacent)) if self.joins(index, adjacent, exact, t - since) => {
                    self.contact[slot] = Contact::Stored(index);
                    self.extend(index, t, clearance, exact);
                }
                _ => self.open(slot, (i, part), (since, t), clearance, exact),
            },
            (Contact::Stored(index), clear) => {
                self.extend(index, t, clearance, exact);
                if clear {
                    self.contact[slot] = Contact::Clear;
                    self.closed[slot] = Some((index, true));
                }
            }
            (Contact::Dropped, true) => self.contact[slot] = Contact::Clear,
            _ => {}
        }
    }

    /// Whether a contact over `extent` of time joins collision `index`, which closed before it in
    /// this step (`adjacent`: no interval audited clear between). A bound joins one not proven
    /// as more of one near pass. A proven collision and a contact beside it, one proven and one
    /// not, join only when the one not proven is an edge, no longer than [`edge`](Self::edge):
    /// a crossing claims no uncleared time around it, and two crossings stay two.
    fn joins(&self, index: usize, adjacent: bool, exact: bool, extent: f64) -> bool {
        let before = &self.collisions[index];
        match (before.proven, exact) {
            (false, false) => true,
            (true, true) => false,
            (true, false) => adjacent && extent <= self.edge,
            (false, true) => adjacent && before.end - before.start <= self.edge,
        }
    }

    /// A new collision of the pair at `slot`, obstacle `i` and `part`, from `since`, deepest at
    /// `t`, if there is room for it.
    fn open(
        &mut self,
        slot: usize,
        (i, part): (usize, ArmPart),
        (since, t): (f64, f64),
        clearance: f64,
        exact: bool,
    ) {
        if self.collisions.len() >= MAX_COLLISIONS {
            self.contact[slot] = Contact::Dropped;
            self.dropped += 1;
            return;
        }
        self.contact[slot] = Contact::Stored(self.collisions.len());
        self.collisions.push(Collision {
            obstacle: i,
            part,
            start: since,
            end: t,
            ongoing: false,
            depth: -clearance,
            deepest_at: t,
            proven: exact,
        });
    }

    /// Extends collision `index` to the audited `clearance` at `t`. Its depth is the deepest
    /// state inside once one is (a proof), else the deepest bound.
    fn extend(&mut self, index: usize, t: f64, clearance: f64, exact: bool) {
        let collision = &mut self.collisions[index];
        collision.end = t;
        let proof = exact && clearance <= 0.0;
        let deeper = -clearance > collision.depth;
        if (proof && !collision.proven) || (deeper && (exact || !collision.proven)) {
            collision.depth = -clearance;
            collision.deepest_at = t;
        }
        collision.proven |= proof;
    }

    /// Folds a recorded sample's state `(θ, r)` at `t` into the closest approaches, so that no
    /// recorded sample is closer: the audit polishes them to [`POLISH_TOLERANCE`], and a sample,
    /// exact at its state (for the whole arm), may lie closer by rounding.
    pub fn observe(&mut self, t: f64, theta: f64, r: &[f64]) {
        let pose = Pose::new(theta, self.scenario.arm.base, r);
        for (closest, obstacle) in self.min.iter_mut().zip(&self.scenario.obstacles) {
            let (clearance, part) = crate::geometry::arm_clearance(&pose, obstacle, r);
            if clearance < closest.clearance {
                *closest = ClosestApproach {
                    clearance,
                    time: t,
                    part,
                };
            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Obstacle;

    /// The base link (l = 4) sweeping θ from 0 to 0.8 in one step, at constant speed, past an
    /// obstacle 0.002 across at bearing 0.4 and distance 2.
    fn sweep_past_a_small_obstacle(pair_budget: u32) -> Vec<Collision> {
        sweep_past(0.001, 0.5, 1.0, pair_budget)
    }

    /// [`sweep_past_a_small_obstacle`] with an obstacle of radius `ro` met at fraction `met` of
    /// the step, every length × `scale`.
    fn sweep_past(ro: f64, met: f64, scale: f64, pair_budget: u32) -> Vec<Collision> {
        sweep_at(2.0, ro, met, scale, pair_budget)
    }

    /// [`sweep_past`] with the obstacle's centre at `distance` from the base.
    fn sweep_at(distance: f64, ro: f64, met: f64, scale: f64, budget: u32) -> Vec<Collision> {
        audit_sweep(distance, ro, met, scale, budget).0
    }

    /// The collisions and the closest approach of [`sweep_at`], and the states it examined.
    fn audit_sweep(
        distance: f64,
        ro: f64,
        met: f64,
        scale: f64,
        budget: u32,
    ) -> (Vec<Collision>, ClosestApproach, u64) {
        let mut scenario = crate::builtin("paper-rp3").unwrap();
        scenario.arm.base *= scale;
        scenario.arm.r_max.iter_mut().for_each(|r| *r *= scale);
        let (bearing, distance) = (0.8 * met, distance * scale);
        scenario.obstacles = vec![Obstacle {
            ox: distance * bearing.cos(),
            oy: distance * bearing.sin(),
            ro: ro * scale,
            beta: 0.01,
        }];
        let r = [0.7 * scale, 0.6 * scale, 0.5 * scale];
        let (y0, y1) = ([0.0, r[0], r[1], r[2]], [0.8, r[0], r[1], r[2]]);
        let f = [0.8, 0.0, 0.0, 0.0];
        let path = Interpolant {
            y0: &y0,
            y1: &y1,
            f0: &f,
            f1: &f,
            dense: &[0.0; 4],
            h: 1.0,
        };
        let mut audit = Audit::new(&scenario, &y0);
        audit.pair_budget = budget;
        audit.begin_step(&path);
        audit.step(&path, 0.0, 1.0, &y1);
        audit.finish(1.0);
        (audit.collisions, audit.min[0], audit.samples)
    }

    /// The arm's tip passes 0.05 from an obstacle beyond its reach (5.8) at s = 1/π, no dyadic
    /// fraction: the closest approach is 0.05, which the branch and bound alone found only to
    /// 0.1 %. Polished, it is exact to 1e-10, for a few more states.
    #[test]
    fn the_closest_approach_inside_a_step_is_polished_to_the_geometry() {
        let (met, ro) = (core::f64::consts::FRAC_1_PI, 0.3);
        let (collisions, closest, samples) = audit_sweep(5.8 + ro + 0.05, ro, met, 1.0, BUDGET);
        assert!(collisions.is_empty(), "{collisions:?}");
        assert_eq!(closest.part, ArmPart::Link(2));
        assert!(
            (closest.clearance - 0.05).abs() <= 1e-10 * 0.05,
            "{closest:?}"
        );
        assert!((closest.time - met).abs() < 1e-4, "{closest:?}");
        // The search's states for the four parts, and a dozen for the polish.
        assert!(samples <= 4 * SEARCH_BUDGET as u64 + 32, "{samples} states");
    }

    /// The base link sweeps through the centre of an obstacle of radius 0.001 inside one step:
    /// the collision's depth is the radius, to the resolution (1e-13 of the arm's length), and
    /// so is the closest approach.
    #[test]
    fn a_collisions_depth_is_polished_to_the_geometry() {
        let collisions = sweep_past(0.001, core::f64::consts::FRAC_1_PI, 1.0, BUDGET);
        let [collision] = collisions[..] else {
            panic!("one crossing: {collisions:?}");
        };
        let resolution = RELATIVE_RESOLUTION * (4.0 + 7.5);
        assert!(
            (collision.depth - 0.001).abs() <= 2.0 * resolution,
            "{collision:?}"
        );
        let (_, closest, _) = audit_sweep(2.0, 0.001, core::f64::consts::FRAC_1_PI, 1.0, BUDGET);
        assert_eq!(closest.clearance, -collision.depth);
    }

    /// The resolution is relative to the arm: an absolute 1e-9 read a crossing of an obstacle of
    /// radius 1e-10 as clear, and on an arm 10⁻⁶ as long, one of 10⁻⁴ of the arm. Each crossing is
    /// one proven collision, its edges (located to the finest resolution) part of it.
    #[test]
    fn a_crossing_of_a_tiny_obstacle_is_found_at_any_scale() {
        let met = core::f64::consts::FRAC_1_PI; // no dyadic fraction: no bisection lands on it
        for (ro, scale) in [(1e-10, 1.0), (1e-10, 1e-6), (1e-4, 1e-6), (1e-3, 1e6)] {
            let collisions = sweep_past(ro, met, scale, BUDGET);
            assert_eq!(collisions.len(), 1, "{ro}, {scale}: {collisions:?}");
            let collision = collisions[0];
            assert!(collision.proven, "{collision:?}");
            assert!((collision.start - met).abs() < 1e-3, "{collision:?}");
            let deepest = ro * scale;
            assert!(
                collision.depth > 0.0 && collision.depth <= deepest,
                "{collision:?}"
            );
        }
    }

    #[test]
    fn a_crossing_inside_one_step_is_found() {
        let collisions = sweep_past_a_small_obstacle(BUDGET);
        assert_eq!(collisions.len(), 1, "{collisions:?}");
        let collision = collisions[0];
        assert!(collision.proven && collision.part == ArmPart::Base);
        assert!((collision.start - 0.5).abs() < 1e-3, "{collision:?}");
        assert!((collision.depth - 0.001).abs() < 1e-4, "{collision:?}");
    }

    #[test]
    fn an_interval_the_budget_cannot_clear_is_one_collision_not_proven() {
        // Three states per pair: the base link (l = 4) grazing an obstacle 1e-9 beyond its end,
        // which the scan cannot clear, is one collision, not proven, around the graze.
        let (met, ro) = (core::f64::consts::FRAC_1_PI, 0.01);
        let collisions = sweep_at(4.0 + ro + 1e-9, ro, met, 1.0, 3);
        let base = collisions.iter().filter(|c| c.part == ArmPart::Base);
        let [unresolved] = base.collect::<Vec<_>>()[..] else {
            panic!("an interval the scan could not clear read as clear: {collisions:?}")
        };
        assert!(
            !unresolved.proven && unresolved.depth > 0.0,
            "{unresolved:?}"
        );
        assert!(
            unresolved.start <= met && met <= unresolved.end,
            "{unresolved:?}"
        );
        // Beside a proven crossing, the time the scan could not clear before its entry and after
        // its exit is not claimed by it: each a collision not proven of its own. The crossing
        // brackets s = 0.5 ± 0.001/1.6.
        let collisions = sweep_past_a_small_obstacle(3);
        let [before, crossing, after] = collisions[..] else {
            panic!("uncleared, the crossing, uncleared: {collisions:?}")
        };
        assert!(!before.proven && before.end <= crossing.start, "{before:?}");
        assert!(!after.proven && crossing.end <= after.start, "{after:?}");
        let half = 0.001 / 1.6;
        assert!(
            crossing.proven && crossing.start <= 0.5 - half,
            "{crossing:?}"
        );
        assert!(crossing.end >= 0.5 + half, "{crossing:?}");
        assert!((crossing.depth - 0.001).abs() < 1e-4, "{crossing:?}");
    }
}
