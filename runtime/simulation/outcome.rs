//! What a run reports: how it ended, its class, its cost, its figures and its samples.

use std::fmt;

use crate::geometry::ArmPart;
use crate::{DomainError, JointState, ScenarioWarning};

/// A time as the outcomes print it: two decimals from 0.01 to 10⁹ (and at 0), as `{:.2}`;
/// outside, four significant digits in scientific notation, so that an arrival at 4.3·10⁻⁴ does
/// not read "0.00", nor one at 10³⁰⁰ as 301 digits.
///
/// ```
/// use lbcs::simulation::Time;
///
/// assert_eq!(Time(1509.234).to_string(), "1509.23");
/// assert_eq!(Time(4.3e-4).to_string(), "4.300e-4");
/// assert_eq!(Time(0.0).to_string(), "0.00");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Time(pub f64);

impl Time {
    /// Whether times of this magnitude print in decimals (else in scientific notation).
    fn in_decimals(magnitude: f64) -> bool {
        magnitude == 0.0 || (1e-2..1e9).contains(&magnitude) || !magnitude.is_finite()
    }
}

impl fmt::Display for Time {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.0;
        if Time::in_decimals(t.abs()) {
            write!(f, "{t:.2}")
        } else {
            write!(f, "{t:.3e}")
        }
    }
}

/// How the integration ended. Every run ends with one of these, never with a hang or a panic.
///
/// This is what the *controller's* closed loop did; whether the physical arm hit an obstacle on
/// the way is in [`Summary::collisions`], and [`Run::class`] combines both into one verdict.
///
/// ```
/// use lbcs::builtin;
/// use lbcs::simulation::{simulate, Outcome, Settings};
///
/// // Stopped long before the arm can arrive: the time limit.
/// let settings = Settings { t_final: 100.0, ..Settings::default() };
/// let run = simulate(&builtin("paper-rp3").unwrap(), &settings)?;
/// assert_eq!(run.outcome, Outcome::TimeLimit { time: 100.0 });
/// assert_eq!(run.outcome.time(), 100.0);
/// assert_eq!(run.outcome.to_string(), "reached t_final = 100.00 without arriving");
/// // A match names what the run did; `Outcome` is non-exhaustive, so keep a catch-all arm.
/// let arrived = match run.outcome {
///     Outcome::Arrived { time } | Outcome::Converged { time } => Some(time),
///     _ => None,
/// };
/// assert_eq!(arrived, None);
/// # Ok::<(), lbcs::ScenarioError>(())
/// ```
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Outcome {
    /// The end effector entered the target disk at `time` (located inside the step; the run's
    /// final state is the state at that instant). Also the outcome of a run that continued after
    /// arrival and then hit its time or step limit, stalled or settled at a local minimum (if
    /// outside the disk, a warning says so:
    /// [`LeftTargetAfterArrival`](crate::ScenarioWarning::LeftTargetAfterArrival)).
    Arrived {
        /// The first entry into the disk.
        time: f64,
    },
    /// Inside the target disk, `L` or `|∇L|` fell below its tolerance.
    Converged {
        /// When.
        time: f64,
    },
    /// The arm is trapped at a local minimum of `L` away from the target, verified by the
    /// Hessian ([`crate::analysis::verdict`]) at two stall checkpoints in a row: each time Newton
    /// from the current state converges to the same critical point, whose Hessian is positive
    /// definite (every eigenvalue above the tolerance), the Hessian is positive definite at the
    /// current state too, and `L − L*` is positive and shrinking. Reported long before the
    /// gradient vanishes. At one checkpoint when `L` stood still over the window before it: the
    /// flow has stopped in the basin.
    LocalMinimum {
        /// When it was verified.
        time: f64,
        /// The minimum `(θ, r)`.
        point: JointState,
        /// `L` there (positive: away from the target).
        value: f64,
        /// The eigenvalues of the Hessian there by the analysis coordinates `(θ, r_k/ℓ)`, in the
        /// units of `L` ([`CriticalPoint`](crate::analysis::CriticalPoint)), ascending, all
        /// positive.
        eigenvalues: Vec<f64>,
        /// `1/λ_min(K·∇²L)`: the time constant of the remaining approach.
        time_constant: f64,
    },
    /// Outside the target disk, the arm stopped making progress: the gradient vanished, or `L`
    /// fell by less than `stall_tolerance` over the stall window. No local minimum was verified
    /// there (the Hessian found a saddle, a degenerate point, or Newton did not converge). The arm is stuck at, or creeping
    /// towards, a critical point of `L` that is not the target.
    Stalled {
        /// When it was detected.
        time: f64,
        /// The state there.
        state: JointState,
        /// `L` there.
        value: f64,
        /// The Euclidean norm of `(∂L/∂θ, ∂L/∂r_k)` there.
        gradient_norm: f64,
        /// Which test fired.
        reason: StallReason,
    },
    /// `max_steps` accepted steps were taken.
    StepLimit {
        /// The steps.
        steps: u64,
        /// The time reached.
        time: f64,
    },
    /// `t_final` was reached before arrival.
    TimeLimit {
        /// `t_final`.
        time: f64,
    },
    /// The adaptive step size fell below the resolution of the time without meeting the error
    /// tolerances: the dynamics are too stiff here for these tolerances (rtol/atol at the edge
    /// of f64, late in a run, where the time resolves steps no shorter than `16·ε·t`). The state
    /// is in the domain.
    StepSizeUnderflow {
        /// The time reached.
        time: f64,
        /// The last step tried.
        step: f64,
    },
    /// Outside the target disk, `L` fell by less than `stall_tolerance` over a stall window (or
    /// rose) while accepted steps in it raised `L`, which the closed loop cannot do (`L̇ ≤ 0`):
    /// the integration no longer follows the flow (a fixed step too long for it, which may cycle;
    /// Dormand–Prince rejects steps that raise `L`), so this is no stall of the arm.
    ValueRose {
        /// When it was found, at the end of the window.
        time: f64,
        /// The start of the window.
        since: f64,
        /// `L` at the start of the window.
        from: f64,
        /// `L` at its end.
        to: f64,
        /// The accepted steps in the window that raised `L`.
        rises: u64,
    },
    /// A stage of a fixed step left the domain or was not finite; the run stops at the last state
    /// inside it. The adaptive integrator reports it only when no step, however small, stays in.
    LeftDomain {
        /// The time of the last state inside the domain.
        time: f64,
        /// The barrier that the step crossed.
        error: DomainError,
    },
}

/// Why a run counts as stalled.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum StallReason {
    /// `|∇L| ≤ converged_gradient` outside the target disk.
    GradientVanished,
    /// `L` fell by less than `stall_tolerance` (relative) over `stall_window`.
    NoProgress,
    /// No step, however small, lowers `L` measurably.
    Stationary,
    /// No progress over `stall_window`, beside a saddle of `L` that the Hessian found: the flow
    /// leaves it along its unstable directions, but at the rate `1/escape_time`, slower than the
    /// window shows (a run stalled so at t = 4000 arrived at t = 176122).
    BesideSaddle {
        /// The saddle's unstable directions.
        unstable_directions: usize,
        /// `1/|λ|` of the fastest unstable rate of `K·∇²L` there.
        escape_time: f64,
    },
}

impl StallReason {
    /// A short name: `GradientVanished`, `NoProgress`, `Stationary`, `BesideSaddle`.
    pub fn name(&self) -> &'static str {
        match self {
            StallReason::GradientVanished => "GradientVanished",
            StallReason::NoProgress => "NoProgress",
            StallReason::Stationary => "Stationary",
            StallReason::BesideSaddle { .. } => "BesideSaddle",
        }
    }
}

impl Outcome {
    /// A short name: `arrived`, `converged`, `local_minimum`, `stalled`, `step_limit`,
    /// `time_limit`, `step_size_underflow`, `value_rose`, `left_domain`.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Arrived { .. } => "arrived",
            Outcome::Converged { .. } => "converged",
            Outcome::LocalMinimum { .. } => "local_minimum",
            Outcome::Stalled { .. } => "stalled",
            Outcome::StepLimit { .. } => "step_limit",
            Outcome::TimeLimit { .. } => "time_limit",
            Outcome::StepSizeUnderflow { .. } => "step_size_underflow",
            Outcome::ValueRose { .. } => "value_rose",
            Outcome::LeftDomain { .. } => "left_domain",
        }
    }

    /// The time at which the outcome was decided.
    pub fn time(&self) -> f64 {
        match *self {
            Outcome::Arrived { time }
            | Outcome::Converged { time }
            | Outcome::LocalMinimum { time, .. }
            | Outcome::Stalled { time, .. }
            | Outcome::StepLimit { time, .. }
            | Outcome::TimeLimit { time }
            | Outcome::StepSizeUnderflow { time, .. }
            | Outcome::ValueRose { time, .. }
            | Outcome::LeftDomain { time, .. } => time,
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = Time(self.time());
        match self {
            Outcome::Arrived { .. } => write!(f, "arrived in the target disk at t = {at}"),
            Outcome::Converged { .. } => write!(f, "converged at the target at t = {at}"),
            Outcome::LocalMinimum {
                value,
                eigenvalues,
                time_constant,
                ..
            } => write!(
                f,
                "trapped in a verified local minimum of L at t = {at} (L = {value:.3e}, \
                 smallest Hessian eigenvalue {:.3e}, time constant {time_constant:.3e})",
                eigenvalues.first().copied().unwrap_or(f64::NAN)
            ),
            Outcome::Stalled {
                value,
                gradient_norm,
                reason,
                ..
            } => {
                let why = match reason {
                    StallReason::GradientVanished => "the gradient vanished".to_string(),
                    StallReason::NoProgress => "L stopped decreasing".to_string(),
                    StallReason::Stationary => "no step lowers L".to_string(),
                    StallReason::BesideSaddle {
                        unstable_directions: k,
                        escape_time,
                    } => format!(
                        "L stopped decreasing beside a saddle of L with {k} unstable \
                         direction{}, which the flow leaves with the time constant \
                         {escape_time:.3e}, longer than the stall window",
                        if *k == 1 { "" } else { "s" }
                    ),
                };
                write!(
                    f,
                    "stalled outside the target at t = {at} ({why}: L = {value:.3e}, \
                     |∇L| = {gradient_norm:.2e})"
                )
            }
            Outcome::StepLimit { steps, .. } => {
                write!(f, "stopped at the step limit ({steps} steps) at t = {at}")
            }
            Outcome::TimeLimit { .. } => {
                write!(f, "reached t_final = {at} without arriving")
            }
            Outcome::StepSizeUnderflow { step, .. } => write!(
                f,
                "the step size underflowed at t = {at} (h = {step:.2e}): the dynamics are \
                 too stiff for these tolerances"
            ),
            Outcome::ValueRose {
                since,
                from,
                to,
                rises,
                ..
            } => write!(
                f,
                "the integration stopped following the closed loop by t = {at}: over the stall \
                 window from t = {}, L went from {from:.3e} to {to:.3e} while {rises} accepted \
                 steps raised it, which the closed loop cannot do (L̇ ≤ 0); a shorter step, or \
                 dormand_prince, follows it",
                Time(*since)
            ),
            Outcome::LeftDomain { error, .. } => {
                write!(f, "the integration left the domain at t = {at}: {error}")
            }
        }
    }
}

/// The verdict on a run: the controller's [`Outcome`] and the physical audit together. A
/// collision outranks every outcome, so a run that arrived *through* an obstacle is `Collided`;
/// a path beyond a link's travel outranks every outcome but a collision (`LeftDomain`).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum OutcomeClass {
    /// The end effector reached the target (arrived or converged there), without a collision.
    Arrived,
    /// The arm is trapped at a local minimum of `L` that the Hessian verified.
    LocalMinimum,
    /// The arm stalled outside the target at no verified minimum.
    Stalled,
    /// The time or step limit came first.
    Limit,
    /// The integrator could not continue (step-size underflow), or stopped following the
    /// closed loop (`L` rose).
    IntegrationFailed,
    /// A part of the physical arm touched or crossed an obstacle, or the audit could not rule
    /// that out ([`Collision::proven`]).
    Collided,
    /// The integrator stepped out of the model's domain: a stage of a fixed step, or every step
    /// however small, crossed a barrier, or the interpolated path between two accepted states
    /// took a link beyond its travel ([`Summary::beyond_travel`]). The integration failed there:
    /// its result is not the physical arm's (every accepted state is inside the domain, and the
    /// path is audited against the obstacles).
    LeftDomain,
}

impl OutcomeClass {
    /// The name used in files: `arrived`, `local_minimum`, `stalled`, `limit`,
    /// `integration_failed`, `collided`, `left_domain`.
    pub fn name(self) -> &'static str {
        match self {
            OutcomeClass::Arrived => "arrived",
            OutcomeClass::LocalMinimum => "local_minimum",
            OutcomeClass::Stalled => "stalled",
            OutcomeClass::Limit => "limit",
            OutcomeClass::IntegrationFailed => "integration_failed",
            OutcomeClass::Collided => "collided",
            OutcomeClass::LeftDomain => "left_domain",
        }
    }

    /// Whether the run did what it was for: reach the target, safely.
    pub fn is_success(self) -> bool {
        self == OutcomeClass::Arrived
    }

    /// Whether the physical arm touched an obstacle, or the audit could not rule it out (as
    /// opposed to ending short of the target, or an integration that failed).
    pub fn is_unsafe(self) -> bool {
        self == OutcomeClass::Collided
    }
}

impl fmt::Display for OutcomeClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The cost and the health of a run.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct Stats {
    /// Controller (gradient) evaluations by the integrator, rejected steps included.
    pub gradient_evaluations: u64,
    /// Extra controller evaluations made only to record interpolated samples and the located
    /// arrival state.
    pub sample_evaluations: u64,
    /// Accepted steps.
    pub accepted_steps: u64,
    /// Rejected steps (error too large, a stage outside the domain, or `L` rose).
    pub rejected_steps: u64,
    /// Of the rejected steps, those with a stage outside the domain (DP's first guard).
    pub domain_rejections: u64,
    /// Of the rejected steps, those that would have raised `L` (DP's second guard).
    pub rise_rejections: u64,
    /// Accepted steps on which `L` rose: zero for DP by construction, a warning sign for RK4.
    pub value_rises: u64,
    /// States of the interpolant that the physical audit examined inside steps.
    pub audit_samples: u64,
    /// Hessian verifications of a suspected local minimum (at slow stall checkpoints).
    pub verifications: u64,
}

impl fmt::Display for Stats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} gradient evaluations, {} accepted / {} rejected steps ({} outside the domain, \
             {} raising L), {} accepted steps where L rose",
            self.gradient_evaluations,
            self.accepted_steps,
            self.rejected_steps,
            self.domain_rejections,
            self.rise_rejections,
            self.value_rises
        )
    }
}

/// An interval of time during which a part of the physical arm overlapped an obstacle, or may
/// have: see [`Collision::proven`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Collision {
    /// The obstacle (index into the scenario's list).
    pub obstacle: usize,
    /// The part of the arm.
    pub part: ArmPart,
    /// When the part first touched the obstacle (located to a fraction 2⁻³⁰ of its step).
    pub start: f64,
    /// When it was clear again, or the end of the run.
    pub end: f64,
    /// Whether the run ended with the part still inside the obstacle.
    pub ongoing: bool,
    /// The deepest penetration: minus the most negative clearance seen; for a proven collision,
    /// the local minimum of the clearance on the interpolant, to a relative 1e-10.
    pub depth: f64,
    /// When the deepest penetration was seen.
    pub deepest_at: f64,
    /// Whether an audited state lay inside the obstacle. `false`: the audit could not clear the
    /// interval within its budget of states (a large step, a part sweeping a tiny obstacle), so
    /// a contact there is not ruled out, and `depth` is the most the clearance's bound allows. A
    /// smaller step resolves it.
    pub proven: bool,
}

impl fmt::Display for Collision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let until = if self.ongoing {
            " (still inside at the end)"
        } else {
            ""
        };
        let times = [self.start, self.end, self.deepest_at];
        let [start, end, deepest] = interval_times(times, (self.end - self.start).abs());
        // A touch is +0 deep, not −0.
        let depth = self.depth + 0.0;
        if !self.proven {
            return write!(
                f,
                "{} may have crossed obstacle {} between t = {start} and t = {end}{until}, \
                 up to {depth:.3e} deep: the audit could not rule out a contact there (a smaller \
                 step may resolve it)",
                self.part, self.obstacle
            );
        }
        write!(
            f,
            "{} crossed obstacle {} from t = {start} to t = {end}{until}, {depth:.3e} \
             deep at t = {deepest}",
            self.part, self.obstacle
        )
    }
}

/// Times of an interval `span` long, with enough digits to tell its ends apart (a graze lasts
/// 1e-9 of a step): decimals where [`Time`] writes decimals, else significant digits.
fn interval_times<const K: usize>(times: [f64; K], span: f64) -> [String; K] {
    let scale = times.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
    if Time::in_decimals(scale) {
        let digits = if span > 0.0 {
            1 - span.log10().floor() as i32
        } else {
            2
        };
        let p = digits.clamp(2, 12) as usize;
        return times.map(|t| format!("{t:.p$}"));
    }
    let digits = if span > 0.0 {
        (scale / span).log10().ceil() as i32 + 1
    } else {
        3
    };
    let p = digits.clamp(3, 15) as usize;
    times.map(|t| format!("{t:.p$e}"))
}

/// The physical arm's closest approach to one obstacle over the whole run.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ClosestApproach {
    /// The smallest clearance (signed distance from the arm to the obstacle's edge; negative is a
    /// penetration), over the accepted states and the interpolant between them.
    pub clearance: f64,
    /// When.
    pub time: f64,
    /// Which part of the arm came closest.
    pub part: ArmPart,
}

/// Figures of the whole run, taken over every accepted state and, for the obstacles and the
/// links' travel, the interpolant between them.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The first entry into the target disk, if any.
    pub arrival_time: Option<f64>,
    /// When the end effector entered each waypoint's disk (and the controller switched to the
    /// next target), in order; shorter than the waypoint list if the run ended before.
    pub waypoint_times: Vec<f64>,
    /// The time of the final state: the located arrival for a run that stops on arrival, else
    /// the last accepted state.
    pub final_time: f64,
    /// The final state.
    pub final_state: JointState,
    /// `L` there.
    pub final_value: f64,
    /// The end effector's distance to the target centre there.
    pub final_distance: f64,
    /// Per obstacle, the physical arm's closest approach: the audit's, the minimum of the
    /// clearance on the integrator's interpolant to a relative 1e-10 (or 1e-13 of the arm's
    /// length), or a recorded sample's where that is closer (so no sample of the trajectory is).
    pub min_clearance: Vec<ClosestApproach>,
    /// Every interval in which a part of the arm overlapped an obstacle, by start time (at most
    /// [`MAX_COLLISIONS`](crate::simulation::MAX_COLLISIONS); more are counted in
    /// `collisions_dropped`).
    pub collisions: Vec<Collision>,
    /// Collisions beyond the stored ones.
    pub collisions_dropped: u64,
    /// The minimum `S_k = r_k` over links and the integrator's path: the accepted states, the
    /// interpolant between them (its exact minimum, to rounding) and the recorded samples. The
    /// accepted states are inside the travel; `≤ 0` where the path between two of them passed a
    /// link's limit (a sample there has no `L`: see [`Sample::value`]).
    pub min_retraction: f64,
    /// The minimum `Q_k = r_k,max − r_k` over links and the path likewise (`≤ 0` likewise).
    pub min_extension: f64,
    /// The first step whose interpolated path took a link to or past its limit, if one did: the
    /// run then left the model's domain between accepted states ([`OutcomeClass::LeftDomain`]).
    #[cfg_attr(feature = "serde", serde(default))]
    pub beyond_travel: Option<BeyondTravel>,
}

/// Where the integrator's path between two accepted states took a link to or past a limit of its
/// travel, `0 < r_k < r_k,max`: the furthest point of that step. The physical arm cannot follow
/// such a path (its link would meet its stop), so the run's result is not the arm's.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeyondTravel {
    /// The link, from 0.
    pub link: usize,
    /// When the path was furthest beyond the limit in that step.
    pub time: f64,
    /// The link's extension there: `≤ 0`, or `≥ r_max`.
    pub r: f64,
    /// The link's `r_max`.
    pub r_max: f64,
}

impl fmt::Display for BeyondTravel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (link, time, r) = (self.link, Time(self.time), self.r);
        let limit = if r <= 0.0 {
            "0".to_string()
        } else {
            format!("r_max = {}", self.r_max)
        };
        write!(
            f,
            "the path between accepted steps took link {link} to r = {r:.6e}, at or beyond its \
             limit {limit}, at t = {time} (tighter tolerances or a shorter step may resolve it)"
        )
    }
}

/// One recorded state.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Time.
    pub t: f64,
    /// θ.
    pub theta: f64,
    /// `r_k`.
    pub r: Vec<f64>,
    /// End-effector x.
    pub x: f64,
    /// End-effector y.
    pub y: f64,
    /// `L`; `None` where it has no value: the state is outside the model's domain (or `L`
    /// overflows there). A state recorded between
    /// accepted steps is read from the integrator's interpolant, which a loose tolerance or a
    /// long step can carry through a barrier the accepted states keep clear of; the sample keeps
    /// that state, at its own time, for the audit to judge ([`Summary::collisions`], the link
    /// minima), while `L` has no value there.
    pub value: Option<f64>,
    /// `L̇`; `None` where `value` is.
    pub l_dot: Option<f64>,
    /// Per obstacle, the physical arm's clearance (signed distance to its edge).
    pub clearance: Vec<f64>,
    /// The accepted step that contains (or ends at) this sample.
    pub step: f64,
    /// The leg of the route: the index of the waypoint being driven to, or the number of
    /// waypoints once the controller drives to the target.
    pub leg: usize,
}

/// The result of [`simulate`](crate::simulation::simulate).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// How the integration ended.
    pub outcome: Outcome,
    /// Its cost.
    pub stats: Stats,
    /// Its figures, with the physical audit.
    pub summary: Summary,
    /// The scenario's warnings ([`Scenario::check`](crate::Scenario::check)) and the settings'
    /// ([`Settings::warnings`](crate::simulation::Settings::warnings)): they travel with the
    /// result.
    pub warnings: Vec<ScenarioWarning>,
    /// The recorded samples; empty with [`Recording::Nothing`](crate::simulation::Recording).
    pub trajectory: Vec<Sample>,
}

impl Run {
    /// The verdict: a collision outranks everything, then a path beyond a link's travel (the
    /// run left the domain), then the outcome decides.
    ///
    /// ```
    /// use lbcs::simulation::{simulate, OutcomeClass, Settings};
    ///
    /// let run = simulate(&lbcs::builtin("paper-rp3").unwrap(), &Settings::default())?;
    /// assert_eq!(run.class(), OutcomeClass::Arrived);
    /// assert!(run.summary.collisions.is_empty());
    /// # Ok::<(), lbcs::ScenarioError>(())
    /// ```
    pub fn class(&self) -> OutcomeClass {
        if !self.summary.collisions.is_empty() {
            return OutcomeClass::Collided;
        }
        if self.summary.beyond_travel.is_some() {
            return OutcomeClass::LeftDomain;
        }
        match self.outcome {
            Outcome::Arrived { .. } | Outcome::Converged { .. } => OutcomeClass::Arrived,
            Outcome::LocalMinimum { .. } => OutcomeClass::LocalMinimum,
            Outcome::Stalled { .. } => OutcomeClass::Stalled,
            Outcome::StepLimit { .. } | Outcome::TimeLimit { .. } => OutcomeClass::Limit,
            Outcome::StepSizeUnderflow { .. } | Outcome::ValueRose { .. } => {
                OutcomeClass::IntegrationFailed
            }
            Outcome::LeftDomain { .. } => OutcomeClass::LeftDomain,
        }
    }

    /// One line that says what happened to the physical arm first: the collision if there was
    /// one (the first proven one, else the first not ruled out), else a path beyond a link's
    /// travel, then the controller's outcome.
    pub fn headline(&self) -> String {
        let collisions = &self.summary.collisions;
        match collisions.iter().find(|c| c.proven).or(collisions.first()) {
            Some(first) => {
                let more =
                    self.summary.collisions.len() as u64 - 1 + self.summary.collisions_dropped;
                let more = if more > 0 {
                    format!(" (and {more} more)")
                } else {
                    String::new()
                };
                let what = if first.proven {
                    "COLLIDED"
                } else {
                    "COLLISION NOT RULED OUT"
                };
                let controller = self.controller_after(first.start);
                format!("{what}: {first}{more}; {controller}")
            }
            None => match self.summary.beyond_travel {
                Some(beyond) => {
                    let controller = self.controller_after(beyond.time);
                    format!("LEFT THE DOMAIN: {beyond}; {controller}")
                }
                None => self.outcome.to_string(),
            },
        }
    }

    /// The controller's outcome told after an event of the arm at time `event`, in the order
    /// they happened: an arrival before a collision (a run that goes on after arriving) came
    /// "before that".
    fn controller_after(&self, event: f64) -> String {
        if self.outcome.time() < event {
            format!("before that, the controller {}", self.outcome)
        } else {
            format!("the controller then {}", self.outcome)
        }
    }
}
