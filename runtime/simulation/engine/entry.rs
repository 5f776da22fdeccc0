//! Where the end effector enters the current leg's disk (a waypoint's, or the target's) within
//! an accepted step: the first entry along the integrator's interpolant, not only an entry seen
//! at the step's end. A path that enters the disk and leaves it again inside one step has
//! arrived, as the audit finds a collision inside a step.

use super::{Engine, interpolant};
use crate::simulation::audit::RELATIVE_RESOLUTION;

/// The most interpolated states the scan for an entry examines per step. It splits only where
/// the end effector's speed bound leaves an entry possible, so a step far from the disk costs
/// none.
const ENTRY_BUDGET: u32 = 256;

/// How many times an interval of a step may be halved: to 2⁻³⁰ of the step.
const ENTRY_DEPTH: u32 = 30;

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

impl Engine<'_> {
    /// The fraction of the step at which the end effector first enters the current leg's disk,
    /// if it does in this step; for the final target, only the first time (recorded as the
    /// arrival time).
    pub(super) fn entry_in_step(&mut self, h: f64, last: usize) -> Option<f64> {
        if !self.on_waypoint() && self.summary.arrival_time.is_some() {
            return None;
        }
        let (outside, inside) = self.entry_bracket(h, last)?;
        let s = self.locate_entry(h, last, outside, inside);
        if !self.on_waypoint() {
            self.summary.arrival_time = Some(self.t + s * h);
        }
        Some(s)
    }

    /// The fractions of the step between which its first entry lies, outside the disk at the
    /// first and inside at the second, if the path enters it: the step's end inside, or a state
    /// inside found by bisecting, in time order, where the end effector's speed bound leaves an
    /// entry possible. A graze that the bound cannot rule out within the budget, the depth or
    /// the audit's resolution is no entry: an arrival is a state found inside.
    fn entry_bracket(&mut self, h: f64, last: usize) -> Option<(f64, f64)> {
        let radius = self.target().radius;
        let start = Gap {
            s: 0.0,
            gap: self.distance(&self.y0) - radius,
        };
        if start.gap <= 0.0 {
            return Some((0.0, 0.0));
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
        self.first_inside(&mut scan, start, end, 0)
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

    /// [`entry_bracket`](Self::entry_bracket)'s bisection of `a..b`, `a` outside.
    fn first_inside(&mut self, scan: &mut Scan, a: Gap, b: Gap, depth: u32) -> Option<(f64, f64)> {
        if b.gap <= 0.0 {
            return Some((a.s, b.s));
        }
        let moved = scan.lipschitz * (b.s - a.s);
        let possible = 0.5 * (a.gap + b.gap - moved) <= 0.0;
        let resolved = moved <= RELATIVE_RESOLUTION * self.length;
        if !possible || resolved || depth >= ENTRY_DEPTH || scan.budget == 0 {
            return None;
        }
        scan.budget -= 1;
        let s = 0.5 * (a.s + b.s);
        interpolant(&self.y0, &self.y1, &self.k, &self.dense, scan.h, scan.last)
            .at(s, &mut self.scratch);
        self.stats.sample_evaluations += 1;
        let mid = Gap {
            s,
            gap: self.distance(&self.scratch) - self.target().radius,
        };
        self.first_inside(scan, a, mid, depth + 1)
            .or_else(|| self.first_inside(scan, mid, b, depth + 1))
    }

    /// The fraction of the step at which the end effector first enters the current leg's disk,
    /// between `outside` and `inside` (a bracket of the first entry), by the Illinois variant of
    /// regula falsi on `distance² − r_τ²` along the interpolant.
    fn locate_entry(&mut self, h: f64, last: usize, outside: f64, inside: f64) -> f64 {
        let radius = self.target().radius;
        let g = |engine: &mut Self, s: f64| {
            interpolant(&engine.y0, &engine.y1, &engine.k, &engine.dense, h, last)
                .at(s, &mut engine.scratch);
            engine.distance(&engine.scratch).powi(2) - radius * radius
        };
        let (mut a, mut b) = (outside, inside);
        let (mut ga, mut gb) = (g(self, a), g(self, b));
        if ga <= 0.0 {
            return a;
        }
        let mut side = 0;
        for _ in 0..100 {
            if b - a <= 1e-15 {
                break;
            }
            let c = ((a * gb - b * ga) / (gb - ga)).clamp(a, b);
            let gc = g(self, c);
            if gc > 0.0 {
                (a, ga) = (c, gc);
                if side == -1 {
                    gb *= 0.5;
                }
                side = -1;
            } else {
                (b, gb) = (c, gc);
                if side == 1 {
                    ga *= 0.5;
                }
                side = 1;
            }
            if gc == 0.0 {
                break;
            }
        }
        b
    }
}
