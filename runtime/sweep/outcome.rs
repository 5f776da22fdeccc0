//! The classes of outcome that a sweep maps, and the figures it keeps of each run.

use std::fmt;
use std::str::FromStr;

use crate::simulation::{Outcome, OutcomeClass, Run};

/// How a point of a sweep ended, in the classes of a basin map: a run's
/// [`simulation::OutcomeClass`](crate::simulation::OutcomeClass), or `Invalid` for a point that is
/// not a valid scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PointClass {
    /// The end effector reached the target disk, and the arm touched no obstacle.
    Arrived,
    /// The arm stalled at a local minimum of `L` that the Hessian verified.
    LocalMinimum,
    /// The arm stalled outside the target, at no verified minimum (trapped, or creeping too
    /// slowly to tell).
    Stalled,
    /// A part of the physical arm touched or crossed an obstacle.
    Collided,
    /// A state left the model's domain.
    LeftDomain,
    /// `t_final` or `max_steps` came before any of the above.
    TimeLimit,
    /// The integrator could not continue (the step size underflowed), or stopped following the
    /// closed loop (steps raised `L` over a stall window).
    IntegrationFailed,
    /// The point is not a valid scenario (a start pose inside an obstacle, a non-positive gain, …).
    Invalid,
}

impl PointClass {
    /// Every class, in the order of maps and summaries.
    pub const ALL: [PointClass; 8] = [
        PointClass::Arrived,
        PointClass::LocalMinimum,
        PointClass::Stalled,
        PointClass::Collided,
        PointClass::LeftDomain,
        PointClass::TimeLimit,
        PointClass::IntegrationFailed,
        PointClass::Invalid,
    ];

    /// The class of a finished run: [`Run::class`], with a verified local minimum told apart
    /// from a stall.
    pub fn of(run: &Run) -> PointClass {
        match run.class() {
            OutcomeClass::Arrived => PointClass::Arrived,
            OutcomeClass::LocalMinimum => PointClass::LocalMinimum,
            OutcomeClass::Stalled => PointClass::Stalled,
            OutcomeClass::Collided => PointClass::Collided,
            OutcomeClass::LeftDomain => PointClass::LeftDomain,
            OutcomeClass::Limit => PointClass::TimeLimit,
            _ => PointClass::IntegrationFailed,
        }
    }

    /// `arrived`, `local_minimum`, `stalled`, `collided`, `left_domain`, `time_limit`,
    /// `integration_failed`, `invalid`.
    pub fn name(self) -> &'static str {
        match self {
            PointClass::Arrived => "arrived",
            PointClass::LocalMinimum => "local_minimum",
            PointClass::Stalled => "stalled",
            PointClass::Collided => "collided",
            PointClass::LeftDomain => "left_domain",
            PointClass::TimeLimit => "time_limit",
            PointClass::IntegrationFailed => "integration_failed",
            PointClass::Invalid => "invalid",
        }
    }
}

impl fmt::Display for PointClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not one of [`PointClass::name`]'s.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{0}` is not an outcome class (arrived, local_minimum, stalled, collided, left_domain, time_limit, integration_failed, invalid)"
)]
pub struct UnknownClass(pub String);

impl FromStr for PointClass {
    type Err = UnknownClass;
    fn from_str(name: &str) -> Result<Self, Self::Err> {
        PointClass::ALL
            .into_iter()
            .find(|class| class.name() == name)
            .ok_or_else(|| UnknownClass(name.to_string()))
    }
}

/// What a sweep keeps of one run: its class and the figures of a results table.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// The class.
    pub class: PointClass,
    /// The simulation's own outcome, with its details.
    pub outcome: Outcome,
    /// The first entry into the target disk, if any.
    pub arrival_time: Option<f64>,
    /// The end effector's final distance to the target centre.
    pub final_distance: f64,
    /// The physical arm's smallest clearance to any obstacle over the run (`None` without
    /// obstacles).
    pub min_clearance: Option<f64>,
    /// `L` at the end.
    pub final_value: f64,
    /// Controller evaluations by the integrator.
    pub gradient_evaluations: u64,
}

impl Measured {
    /// The figures of `run`.
    pub fn of(run: Run) -> Measured {
        let summary = &run.summary;
        Measured {
            class: PointClass::of(&run),
            arrival_time: summary.arrival_time,
            final_distance: summary.final_distance,
            min_clearance: (summary.min_clearance.iter())
                .map(|closest| closest.clearance)
                .reduce(f64::min),
            final_value: summary.final_value,
            gradient_evaluations: run.stats.gradient_evaluations,
            outcome: run.outcome,
        }
    }
}
