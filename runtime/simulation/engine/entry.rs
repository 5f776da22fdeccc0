//! Where the end effector enters the current leg's disk (a waypoint's, or the target's) within
//! an accepted step: the first entry along the integrator's interpolant, not only an entry seen
//! at the step's end. A path that enters the disk and leaves it again inside one step has
//! arrived, as the audit finds a collision inside a step.

use super::{Engine, Point, derivative, interpolant};
use crate::simulation::audit::RELATIVE_RESOLUTION;

/// The most interpolated states the scan for an entry examines per step. It splits only where
/// the end effector's speed bound leaves an entry possible, so a step far from the disk costs
/// none; a graze near tangent early in a step may spend it all, and an entry later in the same
/// step is then not seen (the path is read as clear of the disk there).
const ENTRY_BUDGET: u32 = 256;

/// How many times an interval of a step may be halved: to 2⁻³⁰ of the step, and to 2⁻⁶⁴ of it
/// in the bisection that locates the entry.
const ENTRY_DEPTH: u32 = 30;
const LOCATE_DEPTH: u32 = 64;

/// A state of the scan: its fraction `s` of the step and its gap, the end effector's distance
/// to the disk's centre less the radius (`≤ 0` inside).
#[derive(Clone, Copy, Debug)]
struct Gap {
    s: f64,
    gap: f64,
}

/// The step being scanned, and what the scan may still spend on it.
struct Scan {
    h: f64,
    last: usize,
    /// A bound on the rate of the gap in `s` over the step.
    lipschitz: f64,
    budget: u32,
}

/// How an accepted step ends: the fraction of its first entry into the leg's disk, if any, and
/// the state there with its point if the step is cut at it.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct StepEnd {
    pub entry: Option<f64>,
    pub end: Option<(f64, Point)>,
}

impl Engine<'_> {
    /// How the step of size `h` ends: at its first entry into the leg's disk if it is cut there
    /// (a waypoint's entry, or the target's when the run stops on arrival), the state evaluated
    /// into `end_y` (at the step's end, `y1` itself); the target's first entry is recorded as the
    /// arrival time. A cut at a state where the controller cannot be evaluated (the interpolant
    /// outside the domain there) moves to the step's end if that is inside the disk, and is no
    /// entry otherwise.
    pub(super) fn step_end(&mut self, h: f64, last: usize) -> StepEnd {
        let Some(s) = self.first_entry(h, last) else {
            return StepEnd::default();
        };
        let waypoint = self.on_waypoint();
        let cut = waypoint || !self.settings.continue_after_arrival;
        let end = if cut && s < 1.0 {
            self.evaluate_end(h, last, s)
        } else {
            None
        };
        let s = match end {
            None if cut && s < 1.0 && !self.inside_leg(&self.y1) => return StepEnd::default(),
            None if cut => 1.0,
            _ => s,
        };
        if !waypoint {
            self.summary.arrival_time = Some(self.t + s * h);
        }
        StepEnd {
            entry: Some(s),
            end,
        }
    }

    /// The fraction of the step at which the end effector first enters the current leg's disk,
    /// if it does (for the final target, only before the arrival): a state inside is found by
    /// bisecting, in time order, where the end effector's speed bound leaves an entry possible
    /// (the step's end, if inside, is one); the entry before it is then located by bisection,
    /// each outside midpoint searched for an earlier entry first. A graze that the bound cannot
    /// rule out within the budget, the depth or the audit's resolution is no entry: an arrival
    /// is a state found inside.
    fn first_entry(&mut self, h: f64, last: usize) -> Option<f64> {
        if !self.on_waypoint() && self.summary.arrival_time.is_some() {
            return None;
        }
        let radius = self.target().radius;
        let start = Gap {
            s: 0.0,
            gap: self.distance(&self.y0) - radius,
        };
        if start.gap <= 0.0 {
            return Some(0.0);
        }
        let end = Gap {
            s: 1.0,
            gap: self.distance(&self.y1) - radius,
        };
        let mut scan = Scan {
            h,
            last,
            lipschitz: self.end_effector_speed(),
            budget: ENTRY_BUDGET,
        };
        let (mut outside, mut inside) = self.first_inside(&mut scan, start, end, 0)?;
        for _ in 0..LOCATE_DEPTH {
            let s = 0.5 * (outside.s + inside.s);
            if !(outside.s < s && s < inside.s) {
                break;
            }
            let mid = self.gap_at(&scan, s);
            if mid.gap <= 0.0 {
                inside = mid;
            } else if let Some(earlier) = self.first_inside(&mut scan, outside, mid, 0) {
                (outside, inside) = earlier;
            } else {
                outside = mid;
            }
        }
        Some(inside.s)
    }

    /// A bound on the end effector's speed in `s` over the step: the links' speed bounds (the
    /// audit's, [`Audit::speeds`](crate::simulation::audit::Audit::speeds)), and the base
    /// angle's times the farthest the end effector can be from the base.
    fn end_effector_speed(&self) -> f64 {
        let (theta, links) = self.audit.speeds().split_first().expect("θ and the links");
        let extension: f64 = links.iter().sum();
        let start = self.scenario.arm.base + self.y0[1..].iter().sum::<f64>();
        extension + (start.abs() + extension) * theta
    }

    /// The first state inside the disk in `a..b` (`a` outside) with the last outside before it,
    /// by [`first_entry`](Self::first_entry)'s bisection.
    fn first_inside(&mut self, scan: &mut Scan, a: Gap, b: Gap, depth: u32) -> Option<(Gap, Gap)> {
        if b.gap <= 0.0 {
            return Some((a, b));
        }
        let moved = scan.lipschitz * (b.s - a.s);
        let possible = 0.5 * (a.gap + b.gap - moved) <= 0.0;
        let resolved = moved <= RELATIVE_RESOLUTION * self.length;
        if !possible || resolved || depth >= ENTRY_DEPTH || scan.budget == 0 {
            return None;
        }
        scan.budget -= 1;
        let mid = self.gap_at(scan, 0.5 * (a.s + b.s));
        self.first_inside(scan, a, mid, depth + 1)
            .or_else(|| self.first_inside(scan, mid, b, depth + 1))
    }

    /// The gap at fraction `s` of the scanned step.
    fn gap_at(&mut self, scan: &Scan, s: f64) -> Gap {
        interpolant(&self.y0, &self.y1, &self.k, &self.dense, scan.h, scan.last)
            .at(s, &mut self.scratch);
        Gap {
            s,
            gap: self.distance(&self.scratch) - self.target().radius,
        }
    }

    /// The state at fraction `s` of the step, into `end_y`, with its point; `None` should the
    /// interpolant be outside the domain there.
    fn evaluate_end(&mut self, h: f64, last: usize, s: f64) -> Option<(f64, Point)> {
        interpolant(&self.y0, &self.y1, &self.k, &self.dense, h, last).at(s, &mut self.end_y);
        self.stats.sample_evaluations += 1;
        derivative(
            &self.controller,
            &self.end_y,
            &mut self.out,
            &mut self.end_dy,
        )
        .ok()
        .map(|point| (s, point))
    }
}
