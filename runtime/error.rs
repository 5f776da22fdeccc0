//! Errors: a state outside the model's domain, and a scenario that is not valid.

#[cfg(feature = "std")]
use crate::ParameterError;

/// A joint state at which `L` has no meaning: a barrier is crossed, or a number is not finite.
///
/// The controller returns this instead of a NaN or a meaningless number.
///
/// ```
/// use lbcs::{builtin, DomainError, DynController};
///
/// let controller = DynController::new(&builtin("paper-rp3").unwrap())?;
/// let error = controller.control(0.0, &[0.7, 0.6, 0.0]).unwrap_err();
/// assert_eq!(error, DomainError::Retraction { link: 2, r: 0.0 });
/// assert_eq!(error.to_string(), "link 2: r = 0 is not above 0 (retraction barrier S = r ≤ 0)");
/// # Ok::<(), lbcs::ScenarioError>(())
/// ```
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DomainError {
    /// `S_k = r_k ≤ 0`: link `k` is fully retracted (or `r_k` is NaN).
    #[error("link {link}: r = {r} is not above 0 (retraction barrier S = r ≤ 0)")]
    Retraction {
        /// Index of the link, from 0.
        link: usize,
        /// Its extension.
        r: f64,
    },
    /// `Q_k = r_k,max − r_k ≤ 0`: link `k` is at or past full extension.
    #[error(
        "link {link}: r = {r} is not below r_max = {r_max} (extension barrier Q = r_max − r ≤ 0)"
    )]
    Extension {
        /// Index of the link, from 0.
        link: usize,
        /// Its extension.
        r: f64,
        /// Its limit.
        r_max: f64,
    },
    /// `W_i ≤ 0`: the covered part of the arm touches or crosses obstacle `i`.
    #[error("obstacle {obstacle}: the covered arm touches or crosses it (barrier W = {w} ≤ 0)")]
    Obstacle {
        /// Index of the obstacle, from 0.
        obstacle: usize,
        /// `W_i`, half the squared clearance of the covered segment.
        w: f64,
    },
    /// θ is NaN or infinite.
    #[error("θ = {theta} is not finite")]
    Angle {
        /// The angle.
        theta: f64,
    },
    /// The state's number of links differs from the arm's.
    #[error("the state has {got} link extensions, but the arm has {expected} links")]
    LinkCount {
        /// Links in the state.
        got: usize,
        /// Links of the arm.
        expected: usize,
    },
    /// `L`, its gradient or the control law overflowed f64: a hair's breadth from a barrier, or
    /// with gains too large for f64 (validation names those at the initial state).
    #[error(
        "L, its gradient or the control law overflowed f64 (the state is a hair's breadth from a barrier, or the gains are too large)"
    )]
    NotFinite,
}

/// Why a scenario or its settings are not valid: the model or the control law would be undefined
/// or meaningless. Each variant names the field as a path of the scenario file (`arm.r_max[2]`,
/// `obstacles[0].ro`, `simulation.rtol`) and the reason. Problems of the task's *feasibility* (an
/// unreachable target, a blocked line of sight) are [`ScenarioWarning`](crate::ScenarioWarning)s.
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// A number is NaN or infinite.
    #[error("{field} = {value} is not a finite number")]
    NotFinite {
        /// The field.
        field: String,
        /// Its value.
        value: f64,
    },
    /// A length, radius or gain is zero or negative.
    #[error("{field} = {value} must be positive")]
    NotPositive {
        /// The field.
        field: String,
        /// Its value.
        value: f64,
    },
    /// The arm has no prismatic links.
    #[error("arm.r_max is empty: the arm has no prismatic links (n = 0); it needs at least one")]
    NoLinks,
    /// A per-link list has the wrong length.
    #[error("{field} has {len} entries, but the arm has n = {expected} links")]
    LengthMismatch {
        /// The list.
        field: String,
        /// Its length.
        len: usize,
        /// The number of links.
        expected: usize,
    },
    /// A valid f64 number that an `f32` controller cannot hold: it overflows, or a positive
    /// number rounds to 0.
    #[error("{field} = {value:e} is not representable in {precision}: it rounds to {rounded:e}")]
    NotRepresentable {
        /// The field.
        field: String,
        /// Its f64 value.
        value: f64,
        /// The controller's precision.
        precision: &'static str,
        /// What it rounds to.
        rounded: f64,
    },
    /// A fixed-size controller's obstacle storage cannot hold the scenario's obstacles.
    #[error("obstacles: {got} obstacles do not fit the controller's storage `{storage}`")]
    ObstacleCount {
        /// The scenario's obstacles.
        got: usize,
        /// The storage type.
        storage: &'static str,
    },
    /// A controller for a fixed number of links was built from a scenario with another number.
    #[error(
        "arm.r_max: the scenario has n = {got} links, but this controller is built for {expected}"
    )]
    WrongLinkCount {
        /// Links of the scenario.
        got: usize,
        /// Links of the controller.
        expected: usize,
    },
    /// An initial extension is outside `(0, r_max)`: the start is outside the domain.
    #[error("{field} = {value} is outside the link's travel (0, {r_max})")]
    LinkOutOfRange {
        /// The field.
        field: String,
        /// Its value.
        value: f64,
        /// The link's limit.
        r_max: f64,
    },
    /// The covered part of the arm touches or crosses an obstacle at the start: `W_i ≤ 0`, the
    /// start is outside the domain.
    #[error("obstacles[{obstacle}]: the start pose touches or crosses it (barrier W = {w} ≤ 0)")]
    StartInsideObstacle {
        /// The obstacle.
        obstacle: usize,
        /// `W_i` at the start.
        w: f64,
    },
    /// A gain so large that `L`, its gradient or the control law overflows f64 at the start.
    #[error("{field} = {value:e} is too large: {quantity} overflows f64 at the initial state")]
    Overflow {
        /// The gain.
        field: String,
        /// Its value.
        value: f64,
        /// What overflows.
        quantity: &'static str,
    },
    /// A setting that the integrator cannot meet in f64 arithmetic.
    #[error("{field} = {value} cannot be met: {reason}")]
    Unattainable {
        /// The setting.
        field: String,
        /// Its value.
        value: f64,
        /// Why.
        reason: String,
    },
    /// A setting that does not belong with the others: a Dormand–Prince tolerance with RK4, RK4's
    /// step with Dormand–Prince, or RK4 without its step.
    #[error("{field} {reason}")]
    Conflict {
        /// The setting.
        field: String,
        /// Why.
        reason: String,
    },
    /// The recorded trajectory could exceed `simulation.memory_limit`.
    #[error(
        "the run could record {samples:.3e} samples, about {} MiB, above simulation.memory_limit = {limit} bytes; raise simulation.record_every, lower simulation.t_final or simulation.max_steps, or raise simulation.memory_limit",
        (estimate / 1048576.0).ceil()
    )]
    MemoryLimit {
        /// The most samples the run could record.
        samples: f64,
        /// Their size, in bytes.
        estimate: f64,
        /// The limit, in bytes.
        limit: u64,
    },
}

#[cfg(feature = "std")]
/// The allocation-free constructor's diagnosis, with the field as a path string.
impl From<ParameterError> for ScenarioError {
    fn from(error: ParameterError) -> Self {
        match error {
            ParameterError::NotFinite { field, value } => ScenarioError::NotFinite {
                field: field.to_string(),
                value,
            },
            ParameterError::NotPositive { field, value } => ScenarioError::NotPositive {
                field: field.to_string(),
                value,
            },
            ParameterError::NotRepresentable {
                field,
                value,
                precision,
                rounded,
            } => ScenarioError::NotRepresentable {
                field: field.to_string(),
                value,
                precision,
                rounded,
            },
            ParameterError::NoLinks => ScenarioError::NoLinks,
            ParameterError::LinkCount {
                field: "gains.phi",
                got,
                expected,
            } => ScenarioError::LengthMismatch {
                field: "gains.phi".into(),
                len: got,
                expected,
            },
            ParameterError::LinkCount { got, expected, .. } => {
                ScenarioError::WrongLinkCount { got, expected }
            }
            ParameterError::ObstacleCount { got, storage } => {
                ScenarioError::ObstacleCount { got, storage }
            }
        }
    }
}
