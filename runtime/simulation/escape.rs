//! Escaping a local minimum: when a run ends trapped, place an intermediate target by a fixed
//! geometric rule and continue from where the arm stopped, up to a number of attempts.
//!
//! The rule: the *blocking* obstacle is the one closest to the arm at the trapped state. Seen
//! from the base it spans the bearings `φ_o ± δ`, `δ = asin((ro + m)/|o|)` with a margin `m`. The
//! waypoint lies just past that span on the target's side, at bearing `φ_o ± (δ + m/|o|)`, and at
//! a radius that lets the arm pass the obstacle: half-way between `l` and the obstacle's near
//! edge `|o| − ro − m` when there is room under it (the arm retracts beneath it), else at the
//! target's radius. Each further attempt doubles the margin, up to its cap
//! ([`MARGIN_DOUBLINGS`]), so an escape makes at most [`MAX_ESCAPE_ATTEMPTS`].

use core::fmt;

use crate::simulation::{Outcome, Run, Settings, simulate};
use crate::{Obstacle, Scenario, ScenarioError, Target};

/// The first attempt's margin is the arm's length `l + Σ r_k,max` over this: 0.1 on paper-rp3's
/// arm of 11.5. A fraction of the arm rather than a length, so that the same arm in other units
/// escapes the same way.
pub const LENGTHS_PER_MARGIN: f64 = 115.0;

/// How many times the margin doubles: from the first ([`LENGTHS_PER_MARGIN`]) up to its cap,
/// `2^16` times the first (6553.6 on paper-rp3, 570 times the arm's length).
pub const MARGIN_DOUBLINGS: u32 = 16;

/// The most attempts [`escape`] makes, whatever it is asked: one per margin, each twice the one
/// before up to the cap. A further attempt would have no margin of its own (on one trap, 9984
/// of 10000 attempts placed the same waypoint of radius 6553.6 and fell back into one minimum).
pub const MAX_ESCAPE_ATTEMPTS: usize = MARGIN_DOUBLINGS as usize + 1;

/// What [`escape`] did: every attempt, and why it made no more.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Escape {
    /// The first run, then one per waypoint placed; the last tells how the whole escape ended
    /// (its [`Run::class`] is the verdict).
    pub attempts: Vec<Attempt>,
    /// Why no further attempt was made.
    pub end: EscapeEnd,
}

/// Why [`escape`] made no further attempt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EscapeEnd {
    /// The last attempt did not end trapped (it arrived, or hit a limit): its verdict is the
    /// escape's.
    NotTrapped,
    /// The arm collided in the last attempt: a later arrival would hide the collision.
    Collided,
    /// The last attempt's path took a link beyond its travel ([`Summary::beyond_travel`]): a
    /// later arrival would hide that the run left the domain.
    ///
    /// [`Summary::beyond_travel`]: crate::simulation::Summary::beyond_travel
    LeftDomain,
    /// The attempts asked for were made, and the last still ended trapped.
    Attempts,
    /// The scenario has no obstacle to place a waypoint past (none, or the blocking one covers
    /// the base: [`escape_waypoint`]).
    NoObstacle,
    /// Every margin up to the cap was placed. `passed` waypoints (over the whole escape) were not
    /// tried: their disk held the end effector where the attempt would start, so it would have
    /// passed the waypoint at t = 0 and driven on as without it.
    Margins {
        /// The waypoints not tried.
        passed: usize,
    },
}

impl EscapeEnd {
    /// A short name: `not_trapped`, `collided`, `left_domain`, `attempts`, `no_obstacle`,
    /// `margins`.
    pub fn name(&self) -> &'static str {
        match self {
            EscapeEnd::NotTrapped => "not_trapped",
            EscapeEnd::Collided => "collided",
            EscapeEnd::LeftDomain => "left_domain",
            EscapeEnd::Attempts => "attempts",
            EscapeEnd::NoObstacle => "no_obstacle",
            EscapeEnd::Margins { .. } => "margins",
        }
    }
}

impl fmt::Display for EscapeEnd {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EscapeEnd::NotTrapped => f.write_str("the last attempt did not end trapped"),
            EscapeEnd::Collided => {
                f.write_str("the arm collided in the last attempt, which is not continued")
            }
            EscapeEnd::LeftDomain => f.write_str(
                "the last attempt's path took a link beyond its travel, and is not continued",
            ),
            EscapeEnd::Attempts => f.write_str("the attempts asked for were made"),
            EscapeEnd::NoObstacle => f.write_str(
                "no obstacle to place a waypoint past (none, or the blocking one covers the base)",
            ),
            EscapeEnd::Margins { passed } => write!(
                f,
                "the margin reached its cap, 2^{MARGIN_DOUBLINGS} times the first ({passed} \
                 waypoints not tried: their disk held the end effector at the start, so the \
                 attempt would pass them at t = 0)"
            ),
        }
    }
}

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
/// collided is not continued: the escape ends unsafe, whatever a later attempt could reach.
///
/// Each attempt doubles the margin, so at most [`MAX_ESCAPE_ATTEMPTS`] are made, however many
/// are asked. A waypoint whose disk holds the end effector at the trapped state is not tried (the
/// arm would pass it at t = 0 and drive on as without it); the next margin's is. Every attempt
/// made is reported, and [`Escape::end`] says why there was no other.
///
/// ```
/// use lbcs::simulation::{escape, EscapeEnd, OutcomeClass, Settings};
///
/// let mut trapped = lbcs::builtin("paper-rp3").unwrap();
/// (trapped.target.a, trapped.target.b) = (4.667, 4.667);
/// let escaped = escape(&trapped, &Settings::default(), 3)?;
/// assert!(escaped.attempts.len() >= 2);
/// assert_eq!(escaped.attempts.last().unwrap().run.class(), OutcomeClass::Arrived);
/// assert_eq!(escaped.end, EscapeEnd::NotTrapped);
/// # Ok::<(), lbcs::ScenarioError>(())
/// ```
pub fn escape(
    scenario: &Scenario,
    settings: &Settings,
    attempts: usize,
) -> Result<Escape, ScenarioError> {
    let mut done = vec![Attempt {
        waypoint: None,
        waypoints: scenario.waypoints.clone(),
        start_time: 0.0,
        run: simulate(scenario, settings)?,
    }];
    let mut current = scenario.clone();
    // The next margin's power of two, and the waypoints not tried so far.
    let (mut doubling, mut passed) = (0, 0);
    let end = loop {
        let last = done.last().expect("one attempt at least");
        let trapped = matches!(
            last.run.outcome,
            Outcome::LocalMinimum { .. } | Outcome::Stalled { .. }
        );
        if !last.run.summary.collisions.is_empty() {
            break EscapeEnd::Collided;
        }
        if last.run.summary.beyond_travel.is_some() {
            break EscapeEnd::LeftDomain;
        }
        if !trapped {
            break EscapeEnd::NotTrapped;
        }
        if done.len() > attempts {
            break EscapeEnd::Attempts;
        }
        // The scenario's waypoints still ahead: those the last attempt's route did not reach,
        // less its own escape waypoint.
        let reached = last.run.summary.waypoint_times.len();
        let ahead = last.waypoints.get(reached..).unwrap_or_default();
        let ahead = match (reached, last.waypoint) {
            (0, Some(_)) => ahead.get(1..).unwrap_or_default(),
            _ => ahead,
        };
        let mut aimed = scenario.leg(ahead.first().copied().unwrap_or(scenario.target));
        aimed.initial = last.run.summary.final_state.clone();
        let waypoint = match place(&aimed, &mut doubling, &mut passed) {
            Ok(waypoint) => waypoint,
            Err(end) => break end,
        };
        let start_time = last.start_time + last.run.summary.final_time;
        let waypoints: Vec<Target> = std::iter::once(waypoint)
            .chain(ahead.iter().copied())
            .collect();
        (current.initial, current.waypoints) = (aimed.initial, waypoints.clone());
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
    };
    Ok(Escape {
        attempts: done,
        end,
    })
}

/// The waypoint of the next margin not used yet (advancing `doubling`) whose disk leaves out the
/// end effector at `aimed`'s start; those whose disk holds it are counted in `passed`, since the
/// run would switch past them at t = 0, by the engine's own test ([`Target::holds`]).
fn place(aimed: &Scenario, doubling: &mut u32, passed: &mut usize) -> Result<Target, EscapeEnd> {
    let start = &aimed.initial;
    while *doubling <= MARGIN_DOUBLINGS {
        let margin = aimed.arm.length() / LENGTHS_PER_MARGIN * f64::from(1u32 << *doubling);
        *doubling += 1;
        let waypoint = escape_waypoint(aimed, margin).ok_or(EscapeEnd::NoObstacle)?;
        if !waypoint.holds(aimed.arm.base, start.theta, &start.r) {
            return Ok(waypoint);
        }
        *passed += 1;
    }
    Err(EscapeEnd::Margins { passed: *passed })
}

/// The module's rule: a waypoint past the blocking obstacle's angular span, at a radius that lets
/// the arm pass it. `None` without obstacles, where the blocking one covers the base (no side to
/// pass it by: its bearing may not even be defined), for a margin that is not finite and
/// non-negative, or one whose waypoint would not be (`f64::MAX` beside an obstacle at 0.3).
pub fn escape_waypoint(scenario: &Scenario, margin: f64) -> Option<Target> {
    let state = &scenario.initial;
    let pose = crate::Pose::new(state.theta, scenario.arm.base, &state.r);
    let blocking: &Obstacle<f64> = scenario.obstacles.iter().min_by(|a, b| {
        let clearance = |o| crate::geometry::arm_clearance(&pose, o, &state.r).0;
        clearance(a).total_cmp(&clearance(b))
    })?;
    let distance = blocking.ox.hypot(blocking.oy);
    if !(distance > blocking.ro && margin.is_finite() && margin >= 0.0) {
        return None;
    }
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
    let waypoint = Target {
        a: radius * past.cos(),
        b: radius * past.sin(),
        radius: target.radius.max(margin),
    };
    // A margin so large beside the obstacle's distance that the angle past it overflows.
    [waypoint.a, waypoint.b]
        .iter()
        .all(|x| x.is_finite())
        .then_some(waypoint)
}
