//! Errors: a state outside the model's domain, and a scenario that is not valid.

/// A joint state at which `L` has no meaning: a barrier is crossed, or a number is not finite.
///
/// The controller returns this instead of a NaN or a meaningless number.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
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
    #[error("obstacle {obstacle}: the arm touches or crosses it (clearance W = {clearance} ≤ 0)")]
    Obstacle {
        /// Index of the obstacle, from 0.
        obstacle: usize,
        /// `W_i`.
        clearance: f64,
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
    /// `L` or its gradient overflowed, which happens only a hair's breadth from a barrier.
    #[error("L or its gradient is not finite (the state is too close to a barrier)")]
    NotFinite,
}

/// Why a scenario is not valid. Each variant names the field (as a path such as
/// `links[2].r_max` or `obstacles[0].ro`) and the reason.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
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
    #[error("the arm has no prismatic links (n = 0); it needs at least one")]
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
    /// A controller for a fixed number of links was built from a scenario with another number.
    #[error("the scenario has n = {got} links, but this controller is built for {expected}")]
    WrongLinkCount {
        /// Links of the scenario.
        got: usize,
        /// Links of the controller.
        expected: usize,
    },
    /// An initial extension is outside `(0, r_max)`.
    #[error("{field} = {value} is outside the link's travel (0, {r_max})")]
    LinkOutOfRange {
        /// The field.
        field: String,
        /// Its value.
        value: f64,
        /// The link's limit.
        r_max: f64,
    },
    /// The arm's start pose touches or crosses an obstacle.
    #[error(
        "obstacles[{obstacle}]: the start pose touches or crosses it (clearance W = {clearance} ≤ 0)"
    )]
    StartInsideObstacle {
        /// The obstacle.
        obstacle: usize,
        /// `W_i` at the start.
        clearance: f64,
    },
    /// An obstacle covers the base of the arm, which can then never move clear of it.
    #[error("obstacles[{obstacle}] covers the arm's base at the origin")]
    ObstacleOverBase {
        /// The obstacle.
        obstacle: usize,
    },
    /// The target centre is outside the arm's reach `(l, l + Σ r_k,max)`.
    #[error(
        "target: its centre is at distance {distance} from the base, outside the arm's reach ({min}, {max})"
    )]
    TargetUnreachable {
        /// `|(a, b)|`.
        distance: f64,
        /// `l`.
        min: f64,
        /// `l + Σ r_k,max`.
        max: f64,
    },
    /// The target centre lies inside an obstacle.
    #[error("target: its centre lies inside obstacles[{obstacle}]")]
    TargetInsideObstacle {
        /// The obstacle.
        obstacle: usize,
    },
}
