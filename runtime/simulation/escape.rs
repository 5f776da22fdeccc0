//! Escaping a local minimum: when a run ends trapped, place an intermediate target by a fixed
//! geometric rule and continue from where the arm stopped, up to a number of attempts.
//!
//! The rule: the *blocking* obstacle is the one closest to the arm at the trapped state. Seen
//! from the base it spans the bearings `φ_o ± δ`, `δ = asin((ro + m)/|o|)` with a margin `m`. The
//! waypoint lies just past that span on the target's side, at bearing `φ_o ± (δ + m/|o|)`, and at
//! a radius that lets the arm pass the obstacle: half-way between `l` and the obstacle's near
//! edge `|o| − ro − m` when there is room under it (the arm retracts beneath it), else at the
//! target's radius. Each further attempt doubles the margin.

use crate::simulation::{Outcome, Run, Settings, simulate};
use crate::{Obstacle, Scenario, ScenarioError, Target};

/// The margin of the first attempt, in length units.
pub const ESCAPE_MARGIN: f64 = 0.1;

/// One attempt of [`escape`]: the waypoint it added (none for the first run) and its run, whose
/// times start at `start_time` of the whole escape.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Attempt {
    /// The intermediate target placed before this attempt.
    pub waypoint: Option<Target>,
    /// The waypoints this attempt drove through: the escape waypoint, then the scenario's own
    /// that the arm had not reached yet (for the first attempt, the scenario's).
    pub waypoints: Vec<Target>,
    /// When this attempt started, in the time of the whole escape.
    pub start_time: f64,
    /// The attempt's run, from the previous attempt's end state. Only the last attempt keeps its
    /// [`trajectory`](Run::trajectory); the others' are empty, so that
    /// [`Settings::memory_limit`] bounds the whole escape, not each attempt.
    pub run: Run,
}

/// Simulates `scenario`; while the run ends trapped (a verified local minimum, or a stall) and
/// attempts remain, places a waypoint by the module's rule and continues from the trapped state.
/// The escape waypoint goes before the scenario's own waypoints not reached yet, aimed at the
/// next of them (or the target): the route is still visited in order. A run in which the arm
/// collided is not continued: the escape ends unsafe, whatever a later attempt could reach. Nor is
/// an attempt repeated that would start where the last one did, with the same waypoint: it would
/// end the same way. Every attempt is reported; the last one tells how the whole escape ended
/// (its [`Run::class`] is the verdict), and keeps the one trajectory.
///
/// ```
/// use lbcs::simulation::{escape, OutcomeClass, Settings};
///
/// let mut trapped = lbcs::builtin("paper-rp3").unwrap();
/// (trapped.target.a, trapped.target.b) = (4.667, 4.667);
/// let attempts = escape(&trapped, &Settings::default(), 3)?;
/// assert!(attempts.len() >= 2);
/// assert_eq!(attempts.last().unwrap().run.class(), OutcomeClass::Arrived);
/// # Ok::<(), lbcs::ScenarioError>(())
/// ```
pub fn escape(
    scenario: &Scenario,
    settings: &Settings,
    attempts: usize,
) -> Result<Vec<Attempt>, ScenarioError> {
    let mut done = vec![Attempt {
        waypoint: None,
        waypoints: scenario.waypoints.clone(),
        start_time: 0.0,
        run: simulate(scenario, settings)?,
    }];
    let mut current = scenario.clone();
    for attempt in 0..attempts {
        let last = done.last().expect("one attempt at least");
        let trapped = matches!(
            last.run.outcome,
            Outcome::LocalMinimum { .. } | Outcome::Stalled { .. }
        );
        if !trapped || !last.run.summary.collisions.is_empty() {
            break;
        }
        // The scenario's waypoints still ahead: those the last attempt's route did not reach,
        // less its own escape waypoint.
        let reached = last.run.summary.waypoint_times.len();
        let ahead = last.waypoints.get(reached..).unwrap_or_default();
        let ahead = match (reached, last.waypoint) {
            (0, Some(_)) => ahead.get(1..).unwrap_or_default(),
            _ => ahead,
        };
        let start = last.run.summary.final_state.clone();
        let mut aimed = scenario.leg(ahead.first().copied().unwrap_or(scenario.target));
        aimed.initial = start.clone();
        let margin = ESCAPE_MARGIN * f64::from(1u32 << attempt.min(16));
        let Some(waypoint) = escape_waypoint(&aimed, margin) else {
            break;
        };
        if last.waypoint == Some(waypoint) && current.initial == start {
            break;
        }
        let start_time = last.start_time + last.run.summary.final_time;
        let waypoints: Vec<Target> = std::iter::once(waypoint)
            .chain(ahead.iter().copied())
            .collect();
        (current.initial, current.waypoints) = (start, waypoints.clone());
        let run = simulate(&current, settings)?;
        if let Some(previous) = done.last_mut() {
            previous.run.trajectory = Vec::new();
        }
        done.push(Attempt {
            waypoint: Some(waypoint),
            waypoints,
            start_time,
            run,
        });
    }
    Ok(done)
}

/// The module's rule: a waypoint past the blocking obstacle's angular span, at a radius that lets
/// the arm pass it; `None` without obstacles.
pub fn escape_waypoint(scenario: &Scenario, margin: f64) -> Option<Target> {
    let state = &scenario.initial;
    let pose = crate::Pose::new(state.theta, scenario.arm.base, &state.r);
    let blocking: &Obstacle<f64> = scenario.obstacles.iter().min_by(|a, b| {
        let clearance = |o| crate::geometry::arm_clearance(&pose, o, &state.r).0;
        clearance(a).total_cmp(&clearance(b))
    })?;
    let distance = blocking.ox.hypot(blocking.oy);
    let bearing = blocking.oy.atan2(blocking.ox);
    let half_width = ((blocking.ro + margin) / distance).min(1.0).asin();
    let target = &scenario.target;
    // The side of the obstacle the target is on, as a signed angle in (−π, π].
    let offset = (target.b.atan2(target.a) - bearing + std::f64::consts::PI)
        .rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    let past = bearing + offset.signum() * (half_width + margin / distance);
    let near_edge = distance - blocking.ro - margin;
    let base = scenario.arm.base;
    let radius = if near_edge > base + margin {
        0.5 * (base + near_edge)
    } else {
        target.a.hypot(target.b)
    };
    Some(Target {
        a: radius * past.cos(),
        b: radius * past.sin(),
        radius: target.radius.max(margin),
    })
}
