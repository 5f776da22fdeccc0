//! The classes of outcome that a sweep maps, and the figures it keeps of each run.

use std::fmt;
use std::str::FromStr;

use crate::DomainError;
use crate::simulation::{Outcome, Run, Settings};

/// How a point of a sweep ended, in the coarse classes of a basin map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum OutcomeClass {
    /// The end effector entered the target disk (or `L` converged).
    Arrived,
    /// Outside the target disk, `|∇L|` fell to `converged_gradient`: a local minimum of `L`.
    LocalMinimum,
    /// Outside the target disk, `L` stopped decreasing over the stall window while `|∇L|` was
    /// still above `converged_gradient`: trapped, or creeping too slowly to tell.
    Stalled,
    /// The integration could not avoid an obstacle barrier (`W_i ≤ 0`).
    Collided,
    /// The integration left the domain at another barrier (a link limit, or a non-finite `L`).
    LeftDomain,
    /// `t_final` or `max_steps` came before any of the above.
    TimeLimit,
    /// The point is not a valid scenario (a target out of reach or inside an obstacle, a start
    /// pose inside an obstacle, a non-positive gain, …).
    Invalid,
}

impl OutcomeClass {
    /// Every class, in the order of maps and summaries.
    pub const ALL: [OutcomeClass; 7] = [
        OutcomeClass::Arrived,
        OutcomeClass::LocalMinimum,
        OutcomeClass::Stalled,
        OutcomeClass::Collided,
        OutcomeClass::LeftDomain,
        OutcomeClass::TimeLimit,
        OutcomeClass::Invalid,
    ];

    /// The class of a finished run. This is the one place that maps the simulation's outcomes to
    /// classes; `settings` tells a vanished gradient from a stall.
    pub fn of(run: &Run, settings: &Settings) -> OutcomeClass {
        match &run.outcome {
            Outcome::Arrived { .. } | Outcome::Converged { .. } => OutcomeClass::Arrived,
            Outcome::LocalMinimum { gradient_norm, .. }
                if *gradient_norm <= settings.converged_gradient =>
            {
                OutcomeClass::LocalMinimum
            }
            Outcome::LocalMinimum { .. } => OutcomeClass::Stalled,
            Outcome::LeftDomain {
                error: DomainError::Obstacle { .. },
                ..
            } => OutcomeClass::Collided,
            Outcome::LeftDomain { .. } => OutcomeClass::LeftDomain,
            Outcome::StepLimit { .. } | Outcome::TimeLimit { .. } => OutcomeClass::TimeLimit,
        }
    }

    /// `arrived`, `local_minimum`, `stalled`, `collided`, `left_domain`, `time_limit`, `invalid`.
    pub fn name(self) -> &'static str {
        match self {
            OutcomeClass::Arrived => "arrived",
            OutcomeClass::LocalMinimum => "local_minimum",
            OutcomeClass::Stalled => "stalled",
            OutcomeClass::Collided => "collided",
            OutcomeClass::LeftDomain => "left_domain",
            OutcomeClass::TimeLimit => "time_limit",
            OutcomeClass::Invalid => "invalid",
        }
    }
}

impl fmt::Display for OutcomeClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not one of [`OutcomeClass::name`]'s.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{0}` is not an outcome class (arrived, local_minimum, stalled, collided, left_domain, time_limit, invalid)"
)]
pub struct UnknownClass(pub String);

impl FromStr for OutcomeClass {
    type Err = UnknownClass;
    fn from_str(name: &str) -> Result<Self, Self::Err> {
        OutcomeClass::ALL
            .into_iter()
            .find(|class| class.name() == name)
            .ok_or_else(|| UnknownClass(name.to_string()))
    }
}

/// What a sweep keeps of one run: its class and the figures of a results table.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// The class.
    pub class: OutcomeClass,
    /// The simulation's own outcome, with its details.
    pub outcome: Outcome,
    /// The first entry into the target disk, if any.
    pub arrival_time: Option<f64>,
    /// The end effector's final distance to the target centre.
    pub final_distance: f64,
    /// The smallest clearance to any obstacle over the run (`None` without obstacles).
    pub min_clearance: Option<f64>,
    /// `L` at the end.
    pub final_value: f64,
    /// Controller evaluations by the integrator.
    pub gradient_evaluations: u64,
}

impl Measured {
    /// The figures of `run`, simulated with `settings`.
    pub fn of(run: Run, settings: &Settings) -> Measured {
        let summary = &run.summary;
        Measured {
            class: OutcomeClass::of(&run, settings),
            arrival_time: summary.arrival_time,
            final_distance: summary.final_distance,
            min_clearance: summary.min_clearance.iter().copied().reduce(f64::min),
            final_value: summary.final_value,
            gradient_evaluations: run.stats.gradient_evaluations,
            outcome: run.outcome,
        }
    }
}
