//! Errors: a state outside the model's domain, and a scenario that is not valid.

use core::fmt;

#[cfg(feature = "std")]
use crate::ParameterError;

/// A number as a message shows it: Rust's shortest form (`-1`, `0.25`), but in exponent form
/// from `1e16` up and below `1e-5`, where that form runs to hundreds of digits (`1e-300`, not
/// `0.000…1`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Number(pub(crate) f64);

impl fmt::Display for Number {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let magnitude = self.0.abs();
        if magnitude == 0.0 || !magnitude.is_finite() || (1e-5..1e16).contains(&magnitude) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// A size in bytes as people read it: `2528 bytes`, `5.2 MiB`, `1.0 GiB`.
#[cfg(feature = "std")]
pub(crate) struct Bytes(pub(crate) f64);

#[cfg(feature = "std")]
impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let units = [
            ("KiB", 1024.0),
            ("MiB", 1024.0 * 1024.0),
            ("GiB", 1024.0 * 1024.0 * 1024.0),
        ];
        match units.iter().rev().find(|(_, size)| self.0 >= *size) {
            Some((unit, size)) => write!(f, "{:.1} {unit}", self.0 / size),
            None => write!(f, "{} bytes", self.0.ceil()),
        }
    }
}

/// A whole number of an estimate: all its digits up to a million, then three (`2.29e301`).
#[cfg(feature = "std")]
pub(crate) struct Estimate(pub(crate) f64);

#[cfg(feature = "std")]
impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let whole = self.0.ceil();
        if whole < 1e6 {
            write!(f, "{whole}")
        } else {
            write!(f, "{whole:.2e}")
        }
    }
}

/// A joint state at which `L` has no meaning: a barrier is crossed, or a number is not finite
/// (and, from the Hessian, an arm too long for its dense matrix).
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
    #[error("link {link}: r = {} is not above 0 (retraction barrier S = r ≤ 0)", Number(*.r))]
    Retraction {
        /// Index of the link, from 0.
        link: usize,
        /// Its extension.
        #[cfg_attr(feature = "serde", serde(with = "crate::file::number::plain"))]
        r: f64,
    },
    /// `Q_k = r_k,max − r_k ≤ 0`: link `k` is at or past full extension.
    #[error(
        "link {link}: r = {} is not below r_max = {} (extension barrier Q = r_max − r ≤ 0)",
        Number(*.r),
        Number(*.r_max)
    )]
    Extension {
        /// Index of the link, from 0.
        link: usize,
        /// Its extension.
        #[cfg_attr(feature = "serde", serde(with = "crate::file::number::plain"))]
        r: f64,
        /// Its limit.
        #[cfg_attr(feature = "serde", serde(with = "crate::file::number::plain"))]
        r_max: f64,
    },
    /// `W_i ≤ 0`: the covered part of the arm touches or crosses obstacle `i`.
    #[error(
        "obstacle {obstacle}: the covered arm touches or crosses it (barrier W = {} ≤ 0)",
        Number(*.w)
    )]
    Obstacle {
        /// Index of the obstacle, from 0.
        obstacle: usize,
        /// `W_i`, half the squared clearance of the covered segment.
        #[cfg_attr(feature = "serde", serde(with = "crate::file::number::plain"))]
        w: f64,
    },
    /// θ is NaN or infinite.
    #[error("θ = {theta} is not finite")]
    Angle {
        /// The angle.
        #[cfg_attr(feature = "serde", serde(with = "crate::file::number::plain"))]
        theta: f64,
    },
    /// The arm has more links than [`DynController::hessian`](crate::DynController::hessian)
    /// takes: the Hessian is a dense `(n + 1) × (n + 1)` matrix, and each Newton step of the
    /// analysis decomposes it, `O(n³)` work (4.3 s at 1000 links, 37 s at 2000).
    #[error(
        "the Hessian of an arm with {links} links is not computed: the analysis takes at most {max} (each of its steps decomposes the dense (n + 1)² matrix, O(n³) work)"
    )]
    HessianTooLarge {
        /// Links of the arm.
        links: usize,
        /// The most links the Hessian is computed for.
        max: usize,
    },
    /// `L` and its gradient are finite but the Hessian overflowed `f64`: a hair's breadth from a
    /// barrier, where the second partials grow a power faster than the first, or lengths so far
    /// from the paper's units (beyond about 1e100 times them) that `L`'s second partials pass
    /// `f64`'s range.
    #[error(
        "the Hessian of L overflowed f64, though L and its gradient did not (the state is a hair's breadth from a barrier, or the lengths are too large or too small for f64's range: rescale the units)"
    )]
    HessianNotFinite,
    /// The state's number of links differs from the arm's.
    #[error("the state has {got} link extensions, but the arm has {expected} links")]
    LinkCount {
        /// Links in the state.
        got: usize,
        /// Links of the arm.
        expected: usize,
    },
    /// The output buffer has room for another number of links than the arm's (make it with
    /// `DynController::output`).
    #[error("the output has room for {got} links, but the arm has {expected} links")]
    OutputLength {
        /// Links the output holds.
        got: usize,
        /// Links of the arm.
        expected: usize,
    },
    /// `L`, its gradient or the control law overflowed the controller's precision: a hair's
    /// breadth from a barrier, or with gains too large for it (validation, and `new` from a
    /// scenario, name those at the initial state).
    #[error(
        "L, its gradient or the control law overflowed the controller's precision (the state is a hair's breadth from a barrier, or the gains are too large)"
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
    #[error("{field} = {} must be positive", Number(*.value))]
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
    #[error(
        "{field} = {} is outside the link's travel (0, {})",
        Number(*.value),
        Number(*.r_max)
    )]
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
    #[error(
        "obstacles[{obstacle}]: the start pose touches or crosses it (barrier W = {} ≤ 0)",
        Number(*.w)
    )]
    StartInsideObstacle {
        /// The obstacle.
        obstacle: usize,
        /// `W_i` at the start.
        w: f64,
    },
    /// A gain so large, or a target (or waypoint) so far, that `L`, its gradient or the control
    /// law overflows at the start, in f64 or in the precision of the controller being built.
    #[error(
        "{field} = {value:e} is too large: {quantity} overflows {precision} at the initial state"
    )]
    Overflow {
        /// The gain, or the target's coordinate.
        field: String,
        /// Its value.
        value: f64,
        /// What overflows.
        quantity: &'static str,
        /// `f64`, or `f32` for a single-precision controller.
        precision: &'static str,
    },
    /// An initial extension so close to its limit that a link barrier, `γ/Q` or `Υ/S`, makes
    /// `L`, its gradient or the control law overflow at the start, in f64 or in the precision of
    /// the controller being built.
    #[error(
        "{field} = {} is too close to its limit {}: {quantity} overflows {precision} at the initial state",
        Number(*.value),
        Number(*.limit)
    )]
    OverflowAtLimit {
        /// The extension.
        field: String,
        /// Its value.
        value: f64,
        /// The limit: 0 or `r_max`.
        limit: f64,
        /// What overflows.
        quantity: &'static str,
        /// `f64`, or `f32` for a single-precision controller.
        precision: &'static str,
    },
    /// A start so close to an obstacle (its `W_i` so small) that its barrier `β_i/W_i` makes `L`,
    /// its gradient or the control law overflow at the start.
    #[error(
        "obstacles[{obstacle}]: the start pose is too close to it (barrier W = {}): {quantity} overflows {precision} at the initial state",
        Number(*.w)
    )]
    OverflowNearObstacle {
        /// The obstacle.
        obstacle: usize,
        /// `W_i` at the start.
        w: f64,
        /// What overflows.
        quantity: &'static str,
        /// `f64`, or `f32` for a single-precision controller.
        precision: &'static str,
    },
    /// A start inside the domain in f64 that leaves it in the precision of the controller being
    /// built: rounded to `f32`, an extension reaches 0 or its limit, θ overflows, or the arm
    /// touches an obstacle.
    #[error("{field}: the start is outside the domain in {precision}: {error}")]
    StartOutsideInPrecision {
        /// The initial field (`initial.theta`, `initial.r[k]`) or the obstacle (`obstacles[i]`).
        field: String,
        /// The controller's precision.
        precision: &'static str,
        /// What the controller found at the rounded start.
        error: DomainError,
    },
    /// A setting outside the range where it means what its name says.
    #[error("{field} = {} {reason}", Number(*.value))]
    OutOfRange {
        /// The setting.
        field: String,
        /// Its value.
        value: f64,
        /// The range, and why.
        reason: &'static str,
    },
    /// A setting that the integrator cannot meet in f64 arithmetic.
    #[error("{field} = {} cannot be met: {reason}", Number(*.value))]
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
    /// The recorded trajectory, with the run's working memory, could exceed
    /// `simulation.memory_limit`.
    #[error(
        "the run could record {} samples and hold about {} MiB in all, above simulation.memory_limit = {limit} bytes; raise simulation.record_every, lower simulation.t_final or simulation.max_steps, or raise simulation.memory_limit (the working memory grows with links × obstacles)",
        Estimate(*.samples),
        Estimate(*.estimate / 1_048_576.0)
    )]
    MemoryLimit {
        /// The most samples the run could record.
        samples: f64,
        /// Their size, with what the caller keeps beside them, in bytes.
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

#[cfg(test)]
mod tests {
    use super::{DomainError, Estimate, Number};

    /// Numbers in messages are Rust's shortest form, in exponent form only where that form runs
    /// long.
    #[test]
    fn numbers_in_messages_stay_short() {
        for (x, shown) in [
            (-1.0, "-1"),
            (0.0, "0"),
            (0.25, "0.25"),
            (1e-5, "0.00001"),
            (9.9e-6, "9.9e-6"),
            (123_456.0, "123456"),
            (1e16, "1e16"),
            (-2.5e-8, "-2.5e-8"),
            (1e300, "1e300"),
            (5e-324, "5e-324"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(Number(x).to_string(), shown);
        }
        let error = DomainError::Retraction { link: 0, r: 1e-300 };
        assert!(
            error
                .to_string()
                .starts_with("link 0: r = 1e-300 is not above 0")
        );
    }

    #[test]
    fn estimates_are_written_whole_then_in_three_digits() {
        for (estimate, shown) in [
            (1.0, "1"),
            (3.5, "4"),
            (999_999.0, "999999"),
            (2.4e307 / 1_048_576.0, "2.29e301"),
            (1.844_674_407_370_955_2e21, "1.84e21"),
        ] {
            assert_eq!(Estimate(estimate).to_string(), shown);
        }
    }
}
