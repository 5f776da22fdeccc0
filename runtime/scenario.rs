//! A scenario: the arm, its gains, the target, the obstacles and the initial state, with validation.

use crate::error::Number;
use crate::validation::{model_errors, require_finite};
use crate::{
    Controller, Coverage, DomainError, DynController, Globals, Link, Model, Obstacle, Pose,
    ScenarioError,
};
use crate::{ObstacleStorage, Precision};

/// The arm: a revolute base link of length `l` and `n` prismatic links.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct Arm {
    /// `l`, the revolute base link.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::required"))]
    pub base: f64,
    /// `r_k,max` for each prismatic link.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::list"))]
    pub r_max: Vec<f64>,
}

impl Arm {
    /// `l + Σ r_k,max`: the arm fully extended, its farthest reach and its scale.
    pub fn length(&self) -> f64 {
        self.base + self.r_max.iter().sum::<f64>()
    }
}

/// Every gain of the controller. Per-link gains are per-link numbers.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct Gains {
    /// `α`, the constant of the bracket.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::required"))]
    pub alpha: f64,
    /// `μ`, the angular gain: `ω = −μ ∂L/∂θ`.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::required"))]
    pub mu: f64,
    /// `γ_k`, the extension-barrier gains.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::list"))]
    pub gamma: Vec<f64>,
    /// `Υ_k`, the retraction-barrier gains.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::list"))]
    pub upsilon: Vec<f64>,
    /// `φ_k`, the link gains: `v_k = −φ_k ∂L/∂r_k`.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::list"))]
    pub phi: Vec<f64>,
}

/// The target disk: centre `(a, b)` and radius `r_τ`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct Target {
    /// x of the centre.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::required"))]
    pub a: f64,
    /// y of the centre.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::required"))]
    pub b: f64,
    /// `r_τ`: the end effector has arrived once it is inside this disk.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::required"))]
    pub radius: f64,
}

impl Target {
    /// Whether the end effector of the arm with base link `base` at `(θ, r)` is inside this closed
    /// disk: the arrival test of a run, and of the switch past a waypoint.
    ///
    /// ```
    /// let target = lbcs::Target { a: 2.0, b: 0.0, radius: 0.5 };
    /// assert!(target.holds(1.0, 0.0, &[0.5])); // on the edge: x = 1.5
    /// assert!(!target.holds(1.0, 0.0, &[0.25]));
    /// ```
    #[must_use]
    pub fn holds(&self, base: f64, theta: f64, r: &[f64]) -> bool {
        crate::geometry::distance_to(self, base, theta, r) <= self.radius
    }
}

/// A joint state `q = (θ, r_1, …, r_n)` with `n` known at run time.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct JointState {
    /// θ, the base angle.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::required"))]
    pub theta: f64,
    /// `r_k`, the extensions of the prismatic links.
    #[cfg_attr(feature = "serde", serde(with = "crate::file::number::list"))]
    pub r: Vec<f64>,
}

/// Everything that defines a control problem: the model's parameters and the initial state.
///
/// Start from a built-in or a file (`Scenario::from_toml_str`, `from_json_str`, `from_path`, with
/// the `serde`/`toml` features), change what you need, and validate:
///
/// ```
/// use lbcs::{builtin, Obstacle, ScenarioError};
///
/// let mut scenario = builtin("paper-rp3").unwrap();
/// scenario.obstacles.push(Obstacle { ox: -3.0, oy: 3.0, ro: 0.5, beta: 0.1 });
/// assert!(scenario.validate().is_ok());
///
/// scenario.obstacles[1].ro = -0.5;
/// let error = scenario.validate().unwrap_err();
/// assert!(matches!(error, ScenarioError::NotPositive { .. }));
/// assert_eq!(error.to_string(), "obstacles[1].ro = -0.5 must be positive");
/// ```
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(from = "crate::file::FileRepr", into = "crate::file::FileRepr")
)]
pub struct Scenario {
    /// The arm.
    pub arm: Arm,
    /// The gains.
    pub gains: Gains,
    /// The target disk.
    pub target: Target,
    /// Intermediate targets, visited in order before `target`: the controller drives to each in
    /// turn with the same barriers, switching when the end effector enters its disk.
    pub waypoints: Vec<Target>,
    /// The obstacles, each with its own `β_i`.
    pub obstacles: Vec<Obstacle<f64>>,
    /// Which part of the arm the obstacle terms protect.
    pub coverage: Coverage,
    /// The initial joint state.
    pub initial: JointState,
}

/// The coarsest resolution of the initial angle, in radians, that passes without a
/// [`ScenarioWarning::CoarseAngle`]: one ulp of θ is above it from `|θ| = 2²³` (8.4·10⁶ rad) on.
const ANGLE_RESOLUTION: f64 = 1e-9;

/// A problem of the task's feasibility or of the physical arm's safety: the model and the control
/// law are defined, so a run or an evaluation goes ahead, and the outcome tells what happened.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioWarning {
    /// The whole target disk is outside the arm's reach `(l, l + Σ r_k,max)`: the arm can at best
    /// end at the edge of its reach, outside the disk.
    #[error(
        "target: its disk lies outside the arm's reach ({1}, {2}), its centre at distance {0} from the base: the arm cannot arrive",
        Number(*.distance),
        Number(*.min),
        Number(*.max)
    )]
    TargetUnreachable {
        /// `|(a, b)|`.
        distance: f64,
        /// `l`.
        min: f64,
        /// `l + Σ r_k,max`.
        max: f64,
    },
    /// Part of the target disk lies outside the arm's reach; only the rest can be reached. (With
    /// the centre outside, `L` cannot reach 0: the arm ends near the edge of its reach, where the
    /// link barriers balance the attraction, inside the disk only if enough of it is in reach.)
    #[error(
        "target: part of the disk lies outside the arm's reach ({}, {})",
        Number(*.min),
        Number(*.max)
    )]
    TargetDiskPartlyUnreachable {
        /// `l`.
        min: f64,
        /// `l + Σ r_k,max`.
        max: f64,
    },
    /// A target's or waypoint's disk is smaller than a few units in the last place of the end
    /// effector's coordinates there: the arm's position is not resolved finely enough to enter
    /// it but by rounding, and a run is likely to end at a limit just outside.
    #[error(
        "{field}: its radius {} is below the resolution of the end effector's position there (about {}): the arm enters it only by rounding",
        Number(*.radius),
        Number(*.resolution)
    )]
    DiskBelowResolution {
        /// `target` or `waypoints[i]`.
        field: String,
        /// The disk's radius.
        radius: f64,
        /// Four units in the last place of the larger of the disk's distance and the reach.
        resolution: f64,
    },
    /// The target centre lies inside an obstacle: `L` cannot reach 0 there, and the arm can at
    /// best reach the disk's part outside the obstacle.
    #[error("target: its centre lies inside obstacles[{obstacle}]")]
    TargetInsideObstacle {
        /// The obstacle.
        obstacle: usize,
    },
    /// The straight line from the base to the target centre crosses an obstacle: the arm cannot
    /// point at the target, so the controller can converge only to the edge of the target disk,
    /// if at all.
    #[error("obstacles[{obstacle}] blocks the line of sight from the base to the target centre")]
    LineOfSight {
        /// The obstacle.
        obstacle: usize,
    },
    /// An obstacle covers the arm's base at the origin: the physical arm collides with it in
    /// every pose (only the paper's coverage, which ignores the base link, lets `L` be defined).
    #[error(
        "obstacles[{obstacle}] covers the arm's base at the origin: the arm collides with it in every pose"
    )]
    ObstacleOverBase {
        /// The obstacle.
        obstacle: usize,
    },
    /// With the paper's coverage the revolute base link is not protected, and this obstacle
    /// reaches inside radius `l`, where the base link can sweep through it.
    #[error(
        "obstacles[{obstacle}] reaches inside radius l = {}: the paper's coverage does not protect the base link there, which can sweep through it (consider coverage = \"whole_arm\")",
        Number(*.base)
    )]
    UnprotectedBaseLink {
        /// The obstacle.
        obstacle: usize,
        /// `l`.
        base: f64,
    },
    /// The physical arm starts in contact with an obstacle through a part the coverage does not
    /// protect (the model's barrier is positive, so the run can start): the run is unsafe from
    /// `t = 0`, and its audit reports that collision.
    #[error(
        "obstacles[{obstacle}]: the physical arm starts in contact with it ({part} {} inside, a part the coverage does not protect): the run collides at t = 0",
        // 0 − c, not −c: a part that touches the edge is 0 inside, not −0.
        Number(0.0 - *.clearance)
    )]
    StartInCollision {
        /// The obstacle.
        obstacle: usize,
        /// The part that comes closest.
        part: crate::geometry::ArmPart,
        /// The physical arm's clearance at the start, at most 0.
        clearance: f64,
    },
    /// The initial angle is so far from `[−π, π]` that `f64` resolves it only coarsely (one ulp
    /// above 1e-9 rad, from `|θ| = 2²³` on): the controller's small turns are lost to rounding,
    /// and the run can stall where the physical arm, at the same angle modulo 2π, would turn.
    #[error(
        "initial.theta = {}: at this size an angle is resolved only to {} rad, and smaller turns are lost (reduce it modulo 2π)",
        Number(*.theta),
        Number(*.resolution)
    )]
    CoarseAngle {
        /// The initial θ.
        theta: f64,
        /// Its ulp, the smallest turn it can take.
        resolution: f64,
    },
    /// A waypoint's centre lies inside an obstacle: that leg's `L` cannot reach 0, and the arm
    /// can at best reach the disk's part outside the obstacle, or stays on that leg.
    #[error("waypoints[{waypoint}]: its centre lies inside obstacles[{obstacle}]")]
    WaypointInsideObstacle {
        /// The waypoint.
        waypoint: usize,
        /// The obstacle.
        obstacle: usize,
    },
    /// The straight line from the base to a waypoint's centre crosses an obstacle: the arm
    /// cannot point at it, so that leg converges only to the disk's edge, if at all.
    #[error(
        "obstacles[{obstacle}] blocks the line of sight from the base to waypoints[{waypoint}]"
    )]
    WaypointLineOfSight {
        /// The waypoint.
        waypoint: usize,
        /// The obstacle.
        obstacle: usize,
    },
    /// Every run that does not end sooner stops at the step limit before `t_final`:
    /// `max_steps` accepted steps, none longer than RK4's `step` or Dormand–Prince's
    /// `max_step`, end by `reachable`.
    #[error(
        "simulation.max_steps = {max_steps}: that many steps of at most {step_field} = {} end by t = {}, before t_final = {}: a run that does not end sooner stops at the step limit",
        Number(*.step),
        Number(*.reachable),
        Number(*.t_final)
    )]
    StepLimitBeforeTFinal {
        /// The field that bounds a step: `step` (RK4) or `max_step` (Dormand–Prince).
        step_field: String,
        /// The longest step.
        step: f64,
        /// `simulation.max_steps`.
        max_steps: u64,
        /// `max_steps·step`, the latest time a run reaches.
        reachable: f64,
        /// `simulation.t_final`.
        t_final: f64,
    },
    /// The run recorded fewer than [`MIN_RECORDED_SAMPLES`](crate::simulation::MIN_RECORDED_SAMPLES)
    /// samples over more accepted steps: `record_every` is long beside the run, and the recorded
    /// trajectory (and a figure of it) joins the samples by straight lines where the path bends.
    /// Known only after the run, in [`Run::warnings`](crate::simulation::Run::warnings).
    #[error(
        "simulation.record_every = {}: the run lasted {} and recorded {samples} samples over {steps} steps, joined by straight lines where the path bends; a record_every of {} or less records its path",
        Number(*.record_every),
        crate::simulation::Time(*.duration),
        Number(power_of_ten_below(*.duration / 100.0))
    )]
    SparseRecording {
        /// `simulation.record_every`.
        record_every: f64,
        /// The run's final time.
        duration: f64,
        /// The samples recorded.
        samples: usize,
        /// The accepted steps.
        steps: u64,
    },
    /// The Hessian overflowed `f64` where the run's progress slowed
    /// ([`DomainError::HessianNotFinite`](crate::DomainError::HessianNotFinite)), or underflowed
    /// ([`AnalysisError::Underflow`](crate::analysis::AnalysisError::Underflow)): the check
    /// for a local minimum could not run there, so a run trapped in one ends as stalled instead.
    /// Known only after the run, in [`Run::warnings`](crate::simulation::Run::warnings).
    #[error(
        "simulation.verify_below: from t = {}, the Hessian of L overflowed or underflowed f64 where the run slowed (a state a hair's breadth from a barrier, lengths too large or too small for f64, or gains near its subnormal range: rescale), so a local minimum there could not be verified and the run would end as stalled",
        crate::simulation::Time(*.time)
    )]
    MinimumNotVerifiable {
        /// The run's time at the first check that could not run.
        time: f64,
    },
    /// `L` rose on accepted steps of the fixed-step integrator, which the closed loop cannot do
    /// (`L̇ ≤ 0`): the step is too long for the flow there, and the run's path is the
    /// integrator's rather than the arm's. Known only after the run, in
    /// [`Run::warnings`](crate::simulation::Run::warnings).
    #[error(
        "simulation.step = {}: L rose on {rises} of {steps} accepted steps, which the closed loop cannot do (L̇ ≤ 0): the step is too long for this flow, and the path is the integrator's rather than the arm's; a shorter step, or dormand_prince, follows it",
        Number(*.step)
    )]
    RisingSteps {
        /// `simulation.step`.
        step: f64,
        /// The accepted steps on which `L` rose.
        rises: u64,
        /// The accepted steps.
        steps: u64,
    },
    /// A run that continued after its arrival (`simulation.continue_after_arrival`) ended with
    /// the end effector outside the target's disk: the flow carried it out again (its outcome is
    /// the arrival unless a failure outranks it). Known only after the run, in
    /// [`Run::warnings`](crate::simulation::Run::warnings).
    #[error(
        "target: the end effector entered its disk at t = {} and left it again: the run ended at t = {} at distance {} from its centre, outside the radius {}",
        crate::simulation::Time(*.arrival),
        crate::simulation::Time(*.time),
        Number(*.distance),
        Number(*.radius)
    )]
    LeftTargetAfterArrival {
        /// The arrival time.
        arrival: f64,
        /// The run's final time.
        time: f64,
        /// The end effector's final distance to the target centre.
        distance: f64,
        /// The target's radius.
        radius: f64,
    },
    /// A waypoint's whole disk is outside the arm's reach: the arm cannot enter it, and stays on
    /// that leg.
    #[error(
        "waypoints[{waypoint}]: its disk lies outside the arm's reach, its centre at distance {} from the base",
        Number(*.distance)
    )]
    WaypointUnreachable {
        /// The waypoint.
        waypoint: usize,
        /// `|(a, b)|`.
        distance: f64,
    },
    /// A waypoint's centre is outside the arm's reach, but part of its disk is inside: the leg's
    /// `L` cannot reach 0, and the arm enters the disk only if enough of it is in reach (else it
    /// stays on that leg).
    #[error(
        "waypoints[{waypoint}]: its centre is at distance {} from the base, outside the arm's reach; only part of its disk is in reach",
        Number(*.distance)
    )]
    WaypointPartlyUnreachable {
        /// The waypoint.
        waypoint: usize,
        /// `|(a, b)|`.
        distance: f64,
    },
}

impl ScenarioWarning {
    /// Whether only a run can find it (its recording, its checks for a local minimum, its path
    /// and its steps), so that [`Run::warnings`](crate::simulation::Run::warnings) holds it
    /// beside the scenario's own.
    #[must_use]
    pub fn found_by_run(&self) -> bool {
        matches!(
            self,
            ScenarioWarning::SparseRecording { .. }
                | ScenarioWarning::MinimumNotVerifiable { .. }
                | ScenarioWarning::LeftTargetAfterArrival { .. }
                | ScenarioWarning::RisingSteps { .. }
        )
    }

    /// The field of the scenario file that the warning is about.
    pub fn field(&self) -> String {
        match self {
            ScenarioWarning::TargetUnreachable { .. }
            | ScenarioWarning::TargetDiskPartlyUnreachable { .. }
            | ScenarioWarning::TargetInsideObstacle { .. }
            | ScenarioWarning::LeftTargetAfterArrival { .. } => "target".into(),
            ScenarioWarning::LineOfSight { obstacle }
            | ScenarioWarning::ObstacleOverBase { obstacle }
            | ScenarioWarning::UnprotectedBaseLink { obstacle, .. }
            | ScenarioWarning::StartInCollision { obstacle, .. } => {
                format!("obstacles[{obstacle}]")
            }
            ScenarioWarning::CoarseAngle { .. } => "initial.theta".into(),
            ScenarioWarning::DiskBelowResolution { field, .. } => field.clone(),
            ScenarioWarning::StepLimitBeforeTFinal { .. } => "simulation.max_steps".into(),
            ScenarioWarning::SparseRecording { .. } => "simulation.record_every".into(),
            ScenarioWarning::MinimumNotVerifiable { .. } => "simulation.verify_below".into(),
            ScenarioWarning::RisingSteps { .. } => "simulation.step".into(),
            ScenarioWarning::WaypointUnreachable { waypoint, .. }
            | ScenarioWarning::WaypointPartlyUnreachable { waypoint, .. }
            | ScenarioWarning::WaypointInsideObstacle { waypoint, .. }
            | ScenarioWarning::WaypointLineOfSight { waypoint, .. } => {
                format!("waypoints[{waypoint}]")
            }
        }
    }
}

/// The largest power of ten at most `x > 0` (a spacing to suggest: a round number, and not more
/// than the one asked for).
fn power_of_ten_below(x: f64) -> f64 {
    let ten = 10f64.powi(x.log10().floor() as i32);
    if ten > x { ten / 10.0 } else { ten }
}

/// The outcome of [`Scenario::check`]: every error and every warning.
#[derive(Clone, Debug, Default, PartialEq)]
#[must_use]
#[non_exhaustive]
pub struct Report {
    /// Problems that make the scenario invalid.
    pub errors: Vec<ScenarioError>,
    /// Problems worth knowing.
    pub warnings: Vec<ScenarioWarning>,
}

impl Scenario {
    /// The number of prismatic links, `n`.
    #[must_use]
    pub fn links(&self) -> usize {
        self.arm.r_max.len()
    }

    /// An upper bound on the bytes a copy of this scenario holds: five lists of `n` numbers
    /// (`r_max`, `r` and the per-link gains), four per obstacle, three per waypoint, and the rest.
    #[must_use]
    pub fn size_bytes(&self) -> f64 {
        let (n, q, w) = (self.links(), self.obstacles.len(), self.waypoints.len());
        8.0 * (5 * n + 4 * q + 3 * w + 16) as f64
    }

    /// Checks the scenario and returns its warnings, or the first error.
    pub fn validate(&self) -> Result<Vec<ScenarioWarning>, ScenarioError> {
        let report = self.check();
        match report.errors.into_iter().next() {
            Some(error) => Err(error),
            None => Ok(report.warnings),
        }
    }

    /// Checks the scenario and reports every error and warning.
    ///
    /// Errors are what makes `L` or the control law undefined or meaningless: a number that is
    /// not finite or not positive, a length mismatch, a start outside the domain, gains that
    /// overflow f64 at the start (the controller is evaluated there). Everything about the task's
    /// feasibility is a warning. Geometric checks run only once the numbers are sound, so that one
    /// bad number yields one error rather than a cascade.
    ///
    /// ```
    /// use lbcs::{builtin, ScenarioWarning};
    ///
    /// let mut scenario = builtin("paper-rp3").unwrap();
    /// scenario.target.a = 30.0; // far out of reach: a warning, not an error
    /// let report = scenario.check();
    /// assert!(report.errors.is_empty());
    /// assert!(matches!(report.warnings[0], ScenarioWarning::TargetUnreachable { .. }));
    /// assert_eq!(report.warnings[0].field(), "target");
    /// ```
    #[must_use = "check only reports the problems; `validate` returns the first as an error"]
    pub fn check(&self) -> Report {
        let mut report = Report::default();
        self.check_numbers(&mut report.errors);
        if report.errors.is_empty() {
            self.check_start(&mut report.errors);
            self.check_feasibility(&mut report.warnings);
        }
        if report.errors.is_empty() {
            self.check_evaluation(&mut report.errors);
        }
        report
    }

    /// The scenario with `target` as its target and no waypoints: one leg of a route.
    #[must_use]
    pub fn leg(&self, target: Target) -> Scenario {
        Scenario {
            target,
            waypoints: Vec::new(),
            ..self.clone()
        }
    }

    /// The targets in the order the controller visits them: the waypoints, then the target.
    pub fn route(&self) -> impl Iterator<Item = &Target> {
        self.waypoints.iter().chain([&self.target])
    }

    /// The leg of [`route`](Self::route) that a run starting at `(θ, r)` drives on: the closed
    /// loop switches at once past every waypoint, in order, whose disk holds the end effector
    /// there. The index of the first waypoint that does not, or `waypoints.len()` for the target.
    ///
    /// ```
    /// let mut scenario = lbcs::builtin("paper-rp3").expect("a built-in scenario");
    /// let (theta, r) = (scenario.initial.theta, scenario.initial.r.clone());
    /// assert_eq!(scenario.starting_leg(theta, &r), 0); // no waypoints: the target's leg
    /// let (x, y) = lbcs::Pose::new(theta, scenario.arm.base, &r).end_effector();
    /// let start = lbcs::Target { a: x, b: y, radius: 0.1 };
    /// scenario.waypoints = vec![start, scenario.target];
    /// assert_eq!(scenario.starting_leg(theta, &r), 1); // past the waypoint at the start
    /// ```
    #[must_use]
    pub fn starting_leg(&self, theta: f64, r: &[f64]) -> usize {
        let base = self.arm.base;
        (self.waypoints.iter())
            .take_while(|w| w.holds(base, theta, r))
            .count()
    }

    /// The controller of this scenario's model, checking only what the model needs (its numbers
    /// and lengths), not the initial state or the task's feasibility: for evaluating `L` at any
    /// state in the domain.
    pub fn controller(&self) -> Result<DynController, ScenarioError> {
        let mut errors = Vec::new();
        self.check_lengths(&mut errors);
        match errors.into_iter().next() {
            Some(error) => Err(error),
            None => {
                let (links, globals) = self.model_parts();
                let model = self.model(&links, &globals);
                DynController::from_model(&model, self.gains.mu, &self.gains.phi)
            }
        }
    }

    /// The per-link parameters and the globals of the model (lengths must agree).
    fn model_parts(&self) -> (Vec<Link<f64>>, Globals<f64>) {
        let g = &self.gains;
        let links = (self.arm.r_max.iter().zip(&g.gamma).zip(&g.upsilon))
            .map(|((&r_max, &gamma), &upsilon)| Link {
                r_max,
                gamma,
                upsilon,
            })
            .collect();
        let globals = Globals {
            base: self.arm.base,
            alpha: g.alpha,
            a: self.target.a,
            b: self.target.b,
        };
        (links, globals)
    }

    fn model<'a>(&'a self, links: &'a [Link<f64>], globals: &'a Globals<f64>) -> Model<'a> {
        Model {
            links,
            globals,
            obstacles: &self.obstacles,
            coverage: self.coverage,
        }
    }

    fn check_lengths(&self, errors: &mut Vec<ScenarioError>) {
        let n = self.links();
        if n == 0 {
            errors.push(ScenarioError::NoLinks);
            return;
        }
        let lengths = self
            .per_link_gains()
            .map(|(name, list)| (format!("gains.{name}"), list.len()))
            .into_iter()
            .chain([("initial.r".to_string(), self.initial.r.len())]);
        for (field, len) in lengths {
            if len != n {
                errors.push(ScenarioError::LengthMismatch {
                    field,
                    len,
                    expected: n,
                });
            }
        }
    }

    fn check_numbers(&self, errors: &mut Vec<ScenarioError>) {
        self.check_lengths(errors);
        if !errors.is_empty() {
            return;
        }
        let (links, globals) = self.model_parts();
        model_errors(
            &self.model(&links, &globals),
            self.gains.mu,
            &self.gains.phi,
            errors,
        );
        let targets = std::iter::once(("target".to_string(), &self.target)).chain(
            (self.waypoints.iter().enumerate()).map(|(i, w)| (format!("waypoints[{i}]"), w)),
        );
        for (name, target) in targets {
            let positive = crate::validation::require_positive;
            errors.extend(positive(|| format!("{name}.radius"), target.radius).err());
            if name != "target" {
                errors.extend(require_finite(|| format!("{name}.a"), target.a).err());
                errors.extend(require_finite(|| format!("{name}.b"), target.b).err());
            }
        }
        errors.extend(require_finite(|| "initial.theta".into(), self.initial.theta).err());
        for (k, (&r, &r_max)) in self.initial.r.iter().zip(&self.arm.r_max).enumerate() {
            let field = format!("initial.r[{k}]");
            // A travel whose own limit is wrong is `arm.r_max[k]`'s error: then only the sign of
            // the extension is checked.
            let travel = r_max > 0.0 && r_max.is_finite();
            if !r.is_finite() {
                errors.push(ScenarioError::NotFinite { field, value: r });
            } else if !travel && r <= 0.0 {
                errors.push(ScenarioError::NotPositive { field, value: r });
            } else if travel && !(r > 0.0 && r < r_max) {
                errors.push(ScenarioError::LinkOutOfRange {
                    field,
                    value: r,
                    r_max,
                });
            }
        }
    }

    /// The start must be inside the domain: every covered segment clear of every obstacle.
    fn check_start(&self, errors: &mut Vec<ScenarioError>) {
        let pose = Pose::new(self.initial.theta, self.arm.base, &self.initial.r);
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            let clearance = lbcs_model::obstacle_clearance(&pose, obstacle, self.coverage);
            if clearance.is_nan() {
                // `W`, half a difference of squares, is ∞ − ∞: not a contact but a disk too
                // far or too large for f64.
                errors.push(obstacle_overflow(self, i, f64::NAME));
            } else if !(clearance > 0.0) {
                errors.push(ScenarioError::StartInsideObstacle {
                    obstacle: i,
                    w: clearance,
                });
            }
        }
    }

    /// The controller at the start: `L`, its gradient and the control law of every leg (each
    /// waypoint, then the target) must be finite there. The first leg runs from the start; a
    /// later one has the same barriers, and a target too far for f64 would overflow at its
    /// switch. One controller at a time, retargeted: O(n + q) memory for any route.
    fn check_evaluation(&self, errors: &mut Vec<ScenarioError>) {
        let mut route = self.route_fields();
        let (field, first) = route.next().expect("the route ends at the target");
        let mut controller = match self.leg(*first).controller() {
            Ok(controller) => controller,
            Err(error) => return errors.push(error),
        };
        let (theta, r) = (self.initial.theta, &self.initial.r);
        if let Err(DomainError::NotFinite) = controller.control(theta, r) {
            return errors.push(diagnose_overflow::<f64>(self, &field, first));
        }
        for (field, target) in route {
            controller = controller.with_target(target);
            if let Err(DomainError::NotFinite) = controller.control(theta, r) {
                return errors.push(diagnose_overflow::<f64>(self, &field, target));
            }
        }
    }

    /// Warns if the physical arm starts in contact with obstacle `i` where the model does not see
    /// it (its `W` at the start is positive: the base link, which the paper's coverage leaves out).
    fn check_start_contact(&self, i: usize, warnings: &mut Vec<ScenarioWarning>) {
        let (obstacle, initial) = (&self.obstacles[i], &self.initial);
        let pose = Pose::new(initial.theta, self.arm.base, &initial.r);
        let modelled = lbcs_model::obstacle_clearance(&pose, obstacle, self.coverage);
        let (clearance, part) = crate::geometry::arm_clearance(&pose, obstacle, &initial.r);
        if modelled > 0.0 && clearance <= 0.0 {
            warnings.push(ScenarioWarning::StartInCollision {
                obstacle: i,
                part,
                clearance,
            });
        }
    }

    /// The route's targets with their field paths: `waypoints[i]`, then `target`.
    fn route_fields(&self) -> impl Iterator<Item = (String, &Target)> {
        let waypoints = self.waypoints.iter().enumerate();
        (waypoints.map(|(i, w)| (format!("waypoints[{i}]"), w)))
            .chain([("target".to_string(), &self.target)])
    }

    fn check_feasibility(&self, warnings: &mut Vec<ScenarioWarning>) {
        let base = self.arm.base;
        let max = self.arm.length();
        let target = &self.target;
        let distance = target.a.hypot(target.b);
        if !overlaps_reach(target, base, max) {
            warnings.push(ScenarioWarning::TargetUnreachable {
                distance,
                min: base,
                max,
            });
        } else if distance - target.radius <= base || distance + target.radius >= max {
            warnings.push(ScenarioWarning::TargetDiskPartlyUnreachable { min: base, max });
        }
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            let centre_distance = obstacle.ox.hypot(obstacle.oy);
            if centre_distance <= obstacle.ro {
                warnings.push(ScenarioWarning::ObstacleOverBase { obstacle: i });
            } else if self.coverage == Coverage::Prismatic && centre_distance - obstacle.ro < base {
                warnings.push(ScenarioWarning::UnprotectedBaseLink { obstacle: i, base });
                self.check_start_contact(i, warnings);
            }
            if inside(target, obstacle) {
                warnings.push(ScenarioWarning::TargetInsideObstacle { obstacle: i });
            }
            if blocks_sight(target, obstacle) {
                warnings.push(ScenarioWarning::LineOfSight { obstacle: i });
            }
        }
        for (field, disk) in self.route_fields() {
            let scale = disk.a.hypot(disk.b).max(max);
            let resolution = 4.0 * (scale.next_up() - scale);
            if disk.radius < resolution {
                let radius = disk.radius;
                warnings.push(ScenarioWarning::DiskBelowResolution {
                    field,
                    radius,
                    resolution,
                });
            }
        }
        let theta = self.initial.theta;
        // The spacing of f64 above |θ|; at f64::MAX, above which is ∞, the spacing below.
        let magnitude = theta.abs();
        let above = magnitude.next_up() - magnitude;
        let resolution = if above.is_finite() {
            above
        } else {
            magnitude - magnitude.next_down()
        };
        if resolution > ANGLE_RESOLUTION {
            warnings.push(ScenarioWarning::CoarseAngle { theta, resolution });
        }
        for (i, w) in self.waypoints.iter().enumerate() {
            let distance = w.a.hypot(w.b);
            if !overlaps_reach(w, base, max) {
                warnings.push(ScenarioWarning::WaypointUnreachable {
                    waypoint: i,
                    distance,
                });
            } else if !(distance > base && distance < max) {
                warnings.push(ScenarioWarning::WaypointPartlyUnreachable {
                    waypoint: i,
                    distance,
                });
            }
            if let Some(obstacle) = self.obstacles.iter().position(|o| inside(w, o)) {
                warnings.push(ScenarioWarning::WaypointInsideObstacle {
                    waypoint: i,
                    obstacle,
                });
            } else if let Some(obstacle) = self.obstacles.iter().position(|o| blocks_sight(w, o)) {
                warnings.push(ScenarioWarning::WaypointLineOfSight {
                    waypoint: i,
                    obstacle,
                });
            }
        }
    }

    fn per_link_gains(&self) -> [(&'static str, &Vec<f64>); 3] {
        [
            ("gamma", &self.gains.gamma),
            ("upsilon", &self.gains.upsilon),
            ("phi", &self.gains.phi),
        ]
    }
}

/// The controllers of a scenario. (Here rather than beside the controllers: a scenario builds
/// on the controllers, which know nothing of scenarios.)
impl<const N: usize, S: Precision, O: ObstacleStorage<S>> Controller<N, S, O> {
    /// Validates the scenario and builds its controller; the scenario must have `N` links. As
    /// validation does in f64, it evaluates the controller at the initial state, in `S`: gains
    /// that overflow f32 there are an error naming the gain, and a start that rounding to `S`
    /// puts outside the domain one naming the initial field.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        let (links, globals) = scenario.model_parts();
        let model = scenario.model(&links, &globals);
        let controller = Controller::from_model(&model, scenario.gains.mu, &scenario.gains.phi)?;
        let initial = &scenario.initial;
        let r = core::array::from_fn(|k| S::from_f64(initial.r[k]));
        match controller.control(S::from_f64(initial.theta), &r) {
            Err(DomainError::NotFinite) => {
                Err(diagnose_overflow::<S>(scenario, "target", &scenario.target))
            }
            Err(error) => Err(ScenarioError::StartOutsideInPrecision {
                field: start_field(&error),
                precision: S::NAME,
                error,
            }),
            Ok(_) => Ok(controller),
        }
    }
}

/// The scenario field that a domain error at the initial state points at.
fn start_field(error: &DomainError) -> String {
    match error {
        DomainError::Angle { .. } => "initial.theta".to_owned(),
        DomainError::Retraction { link, .. } | DomainError::Extension { link, .. } => {
            format!("initial.r[{link}]")
        }
        DomainError::Obstacle { obstacle, .. } => format!("obstacles[{obstacle}]"),
        _ => "initial".to_owned(),
    }
}

impl DynController {
    /// Validates the scenario and builds its controller.
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        scenario.controller()
    }
}

/// Whether `obstacle` cuts the straight line from the base to the centre of `disk` (the target
/// or a waypoint): the covered segment of a whole arm pointed at it and reaching it, whose
/// clearance the model gives.
fn blocks_sight(disk: &Target, obstacle: &Obstacle<f64>) -> bool {
    let sight = Pose::new(disk.b.atan2(disk.a), disk.a.hypot(disk.b), &[]);
    lbcs_model::obstacle_clearance(&sight, obstacle, Coverage::WholeArm) <= 0.0
}

/// Whether `disk` (the target or a waypoint) overlaps the arm's reach, the open annulus
/// `min < |p| < max` around the base: the end effector can enter it.
fn overlaps_reach(disk: &Target, min: f64, max: f64) -> bool {
    let distance = disk.a.hypot(disk.b);
    distance + disk.radius > min && distance - disk.radius < max
}

/// Whether the centre of `disk` (the target or a waypoint) lies inside `obstacle`.
fn inside(disk: &Target, obstacle: &Obstacle<f64>) -> bool {
    (disk.a - obstacle.ox).hypot(disk.b - obstacle.oy) <= obstacle.ro
}

/// Names the gain (or the start next to a barrier) that makes `L`, its gradient or the control
/// law overflow `S` at the initial state of `scenario` (whose numbers are valid and whose start is
/// inside the domain).
///
/// `L = H·(α + Σ γ_k/Q_k + Σ Υ_k/S_k + Σ β_i/W_i)`: if `L` itself overflows, the culprit is the
/// largest term of the bracket; if only the gradient or `μ (∂L/∂θ)²`, `φ_k (∂L/∂r_k)²` do, it is
/// the larger of the bracket's largest gain and the largest velocity gain.
fn diagnose_overflow<S: Precision>(
    scenario: &Scenario,
    target_field: &str,
    target: &Target,
) -> ScenarioError {
    let gains = &scenario.gains;
    let pose = Pose::new(
        scenario.initial.theta,
        scenario.arm.base,
        &scenario.initial.r,
    );
    let mut terms = vec![Term::gain("gains.alpha".into(), gains.alpha, gains.alpha)];
    terms.extend(link_terms(scenario));
    for (i, o) in scenario.obstacles.iter().enumerate() {
        let w = lbcs_model::obstacle_clearance(&pose, o, scenario.coverage);
        if !clearance_in::<S>(scenario, i).is_finite() {
            // So far that `W` (half a difference of squares) overflows, and its gradient with it.
            return obstacle_overflow(scenario, i, S::NAME);
        }
        terms.push(obstacle_term(scenario, i, w));
    }
    let bracket: f64 = terms.iter().map(|t| t.size).sum();
    let h = distance_energy(&pose, target);
    let term = (terms.into_iter())
        .max_by(|a, b| a.size.abs().total_cmp(&b.size.abs()))
        .unwrap_or_else(|| Term::gain(String::new(), 0.0, 0.0));
    // `L = H·bracket`: the larger factor is the cause, a far target as much as a large gain.
    if !S::from_f64(h * bracket).is_finite() {
        if !(h <= term.size.abs()) {
            return target_overflow(scenario, target_field, &pose, target, L_FORM, S::NAME);
        }
        return term.overflows(L_FORM, S::NAME);
    }
    let velocity = std::iter::once(("gains.mu".to_string(), gains.mu))
        .chain((gains.phi.iter().enumerate()).map(|(k, &p)| (format!("gains.phi[{k}]"), p)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or_default();
    let quantity = "the gradient of L or the control law (ω, v, L̇)";
    if h > velocity.1.max(term.size) {
        return target_overflow(scenario, target_field, &pose, target, quantity, S::NAME);
    }
    if velocity.1 >= term.size {
        return Term::gain(velocity.0, velocity.1, velocity.1).overflows(quantity, S::NAME);
    }
    term.overflows(quantity, S::NAME)
}

/// One term of `L`'s bracket at the start, with the field an overflow of it names.
struct Term {
    field: String,
    value: f64,
    /// The term itself.
    size: f64,
    /// What an overflow through the term blames.
    cause: Cause,
}

/// What an overflow through a [`Term`] blames: its gain, or the start next to its barrier.
enum Cause {
    Gain,
    /// An initial extension next to its limit, 0 or `r_max`.
    Limit(f64),
    /// The start next to an obstacle, at clearance `W`.
    Obstacle {
        obstacle: usize,
        w: f64,
    },
}

impl Term {
    /// A term whose cause is its gain (or an obstacle's barrier gain) `field = value`.
    fn gain(field: String, value: f64, size: f64) -> Term {
        Term {
            field,
            value,
            size,
            cause: Cause::Gain,
        }
    }

    /// The error of `quantity` overflowing `precision` through this term.
    fn overflows(self, quantity: &'static str, precision: &'static str) -> ScenarioError {
        match self.cause {
            Cause::Gain => ScenarioError::Overflow {
                field: self.field,
                value: self.value,
                quantity,
                precision,
            },
            Cause::Limit(limit) => ScenarioError::OverflowAtLimit {
                field: self.field,
                value: self.value,
                limit,
                quantity,
                precision,
            },
            Cause::Obstacle { obstacle, w } => ScenarioError::OverflowNearObstacle {
                obstacle,
                w,
                quantity,
                precision,
            },
        }
    }
}

/// The links' barrier terms `γ_k/Q_k` and `Υ_k/S_k` at the start. Each names its gain, or the
/// extension when the start is the nearer to its limit, in orders of magnitude, than the gain is
/// large (`r = 1e-300` blamed `Υ = 4e-4`).
fn link_terms(scenario: &Scenario) -> impl Iterator<Item = Term> + '_ {
    let (gains, r_max) = (&scenario.gains, &scenario.arm.r_max);
    let links = scenario.initial.r.iter().zip(r_max).enumerate();
    links.flat_map(move |(k, (&r, &r_max))| {
        let named = move |gain_field: String, gain: f64, slack: f64, limit: f64| {
            let size = gain / slack;
            if start_is_to_blame(gain, slack, r_max.log10()) {
                let field = format!("initial.r[{k}]");
                Term {
                    field,
                    value: r,
                    size,
                    cause: Cause::Limit(limit),
                }
            } else {
                Term::gain(gain_field, gain, size)
            }
        };
        [
            named(
                format!("gains.gamma[{k}]"),
                gains.gamma[k],
                r_max - r,
                r_max,
            ),
            named(format!("gains.upsilon[{k}]"), gains.upsilon[k], r, 0.0),
        ]
    })
}

/// Obstacle `i`'s barrier term `β_i/W_i` at the start, `W_i = w`: it names `β_i`, or the start
/// next to the obstacle (a start 1e-150 from an obstacle blamed `β = 0.01`). Both `β_i` and `W_i`
/// are areas: the scale is the arm's length squared.
fn obstacle_term(scenario: &Scenario, i: usize, w: f64) -> Term {
    let beta = scenario.obstacles[i].beta;
    let mut term = Term::gain(format!("obstacles[{i}].beta"), beta, beta / w);
    if start_is_to_blame(beta, w, 2.0 * scenario.arm.length().log10()) {
        term.cause = Cause::Obstacle { obstacle: i, w };
    }
    term
}

/// Whether a barrier term `gain/slack` that overflows is the start's doing rather than its
/// gain's: the slack is the smaller against the scale the two are measured in (`10^scale`), in
/// orders of magnitude, than the gain is large against it. In logarithms, so that a scale
/// beyond f64 (an arm of 1e200, squared) still compares.
fn start_is_to_blame(gain: f64, slack: f64, scale: f64) -> bool {
    let largeness = (gain.log10() - scale).max(0.0);
    let nearness = scale - slack.log10();
    nearness > largeness
}

/// Obstacle `i`'s barrier `W`, half a difference of squares of lengths, overflows f64: names the
/// largest of those lengths, the obstacle's coordinates and radius or the arm's (a base link of
/// 1e300 blamed an obstacle at x = 5.2).
fn obstacle_overflow(scenario: &Scenario, i: usize, precision: &'static str) -> ScenarioError {
    let o = &scenario.obstacles[i];
    let own = [("ox", o.ox), ("oy", o.oy), ("ro", o.ro)];
    let own = own.map(|(axis, value)| (format!("obstacles[{i}].{axis}"), value));
    let arm = largest_of_arm(scenario);
    let (field, value) = own.into_iter().chain([arm]).fold(no_field(), larger);
    ScenarioError::Overflow {
        field,
        value,
        quantity: "an obstacle's barrier W",
        precision,
    }
}

/// Obstacle `i`'s `W` at the start, computed in `S`.
fn clearance_in<S: Precision>(scenario: &Scenario, i: usize) -> S {
    let r: Vec<S> = scenario.initial.r.iter().map(|&r| S::from_f64(r)).collect();
    let (theta, base) = (
        S::from_f64(scenario.initial.theta),
        S::from_f64(scenario.arm.base),
    );
    let obstacle = scenario.obstacles[i].map(S::from_f64);
    lbcs_model::obstacle_clearance(&Pose::new(theta, base, &r), &obstacle, scenario.coverage)
}

/// The arm's largest length at the start: `arm.base` or one of `initial.r`.
fn largest_of_arm(scenario: &Scenario) -> (String, f64) {
    let links = scenario.initial.r.iter().enumerate();
    let links = links.map(|(k, &r)| (format!("initial.r[{k}]"), r));
    std::iter::once(("arm.base".to_string(), scenario.arm.base))
        .chain(links)
        .fold(no_field(), larger)
}

/// No field yet, for [`larger`] to fold from.
fn no_field() -> (String, f64) {
    (String::new(), 0.0)
}

/// The field of larger magnitude.
fn larger(a: (String, f64), b: (String, f64)) -> (String, f64) {
    if b.1.abs() > a.1.abs() { b } else { a }
}

/// The form of `L` that an overflow names.
const L_FORM: &str = "L = H·(α + Σ γ/Q + Σ Υ/S + Σ β/W)";

/// `H = ½|p − target|²` at the end effector of `pose`.
fn distance_energy(pose: &Pose<f64>, target: &Target) -> f64 {
    let (x, y) = pose.end_effector();
    0.5 * ((x - target.a).powi(2) + (y - target.b).powi(2))
}

/// `quantity` overflows because `target` (at `field`) and the end effector are too far apart:
/// names the target's coordinate farther from the end effector, or the arm's largest length when
/// the end effector is the farther from the base.
fn target_overflow(
    scenario: &Scenario,
    field: &str,
    pose: &Pose<f64>,
    target: &Target,
    quantity: &'static str,
    precision: &'static str,
) -> ScenarioError {
    let (x, y) = pose.end_effector();
    let (field, value) = if x.hypot(y) > target.a.hypot(target.b) {
        largest_of_arm(scenario)
    } else if (target.a - x).abs() >= (target.b - y).abs() {
        (format!("{field}.a"), target.a)
    } else {
        (format!("{field}.b"), target.b)
    };
    ScenarioError::Overflow {
        field,
        value,
        quantity,
        precision,
    }
}
