//! The closed loop `θ' = ω`, `r_k' = v_k`, integrated in time, with stated outcomes and a
//! physical audit of the arm.
//!
//! Two integrators share one explicit Runge–Kutta engine:
//!
//! * [`Integrator::Rk4`], the paper's fixed-step RK4. A stage outside the domain ends the run with
//!   [`Outcome::LeftDomain`]; steps on which `L` rose are counted, which makes a too-large step
//!   visible.
//! * [`Integrator::DormandPrince`], the default: Dormand–Prince 5(4) with FSAL, an rtol/atol error
//!   norm and Hairer's PI step controller. It is *barrier-safe*: a stage outside the domain rejects
//!   the step (and shrinks it fourfold), and so does an accepted state whose `L` is above the
//!   previous one (beyond rounding), because the barriers are one-sided and a large step can jump
//!   across one.
//!
//! Every buffer is allocated before the loop; with [`Recording::Nothing`] a run allocates nothing
//! per step (a collision allocates its record). Between accepted states the solution is
//! interpolated: DP's own 4th-order dense output, or the cubic Hermite interpolant for RK4.
//! Arrival (the first entry into the target disk along the interpolant, also inside a step
//! whose end is outside it: found and located by bisection under the end effector's speed
//! bound), the recorded samples and the audit use it. A run that stops on arrival ends *at* the
//! located arrival state.
//!
//! **The physical audit** checks every part of the real arm (the base link and each prismatic
//! link) against every obstacle at every accepted state and, by a displacement bound on the
//! interpolant, between them, whatever the [`Coverage`](crate::Coverage) of the controller: see
//! [`Summary::min_clearance`] and [`Summary::collisions`]; the links' travel on the same path,
//! [`Summary::beyond_travel`]. A collision outranks every outcome in [`Run::class`], and a path
//! beyond a link's travel every outcome but a collision.
//!
//! **Waypoints** ([`Scenario::waypoints`](crate::Scenario::waypoints)) make the controller
//! *switched*: it drives to each waypoint in turn with the same `L` but that waypoint's `H`, and
//! switches to the next target at the located instant the end effector enters the waypoint's disk
//! (`L` jumps there; the barriers, and so the domain, are the same on every leg). The switch
//! times are in [`Summary::waypoint_times`], the leg of every sample in [`Sample::leg`].
//!
//! After each accepted step the run ends, in this order, on: arrival (unless
//! `continue_after_arrival`); `L ≤ converged_value·ℓ²`, or `|∇L| ≤ converged_gradient·L` by
//! `(θ, r/ℓ)`, `ℓ` the arm's length (converged inside the disk, stalled outside it); a stall (outside the disk, `L` fell by less than
//! `stall_tolerance`, relatively, over a window; `L` that rose over a window is
//! [`Outcome::ValueRose`]); `t_final`; `max_steps`. A run that continued after arriving ends as
//! [`Outcome::Arrived`] on any of them (as [`Outcome::Converged`] inside the disk; a failure,
//! such as a collision, still outranks it), with
//! [`ScenarioWarning::LeftTargetAfterArrival`] if the end effector ended outside the disk.

mod audit;
mod engine;
mod escape;
mod interpolant;
mod outcome;
mod polish;
mod settings;
mod tableau;

pub use audit::MAX_COLLISIONS;
pub use escape::{
    Attempt, Escape, EscapeEnd, LENGTHS_PER_MARGIN, MARGIN_DOUBLINGS, MAX_ESCAPE_ATTEMPTS, escape,
    escape_waypoint,
};
pub use outcome::{
    BeyondTravel, ClosestApproach, Collision, Outcome, OutcomeClass, Run, Sample, StallReason,
    Stats, Summary, Time,
};
pub use settings::{Integrator, MIN_RTOL, Recording, Settings};

/// A recording every `Δt` with fewer samples than this, of a run of more steps, comes with a
/// [`ScenarioWarning::SparseRecording`]: a figure of ten points shows a path's shape at best.
pub const MIN_RECORDED_SAMPLES: usize = 10;

use crate::{Scenario, ScenarioError, ScenarioWarning};

/// Simulates the closed loop of `scenario`. Errors only for an invalid scenario or settings (and a
/// recording that would exceed [`Settings::memory_limit`]); everything that happens during the
/// run is in the [`Run`], with the scenario's and the settings' warnings.
///
/// ```
/// use lbcs::builtin;
/// use lbcs::simulation::{simulate, Outcome, OutcomeClass, Settings};
///
/// let run = simulate(&builtin("paper-rp3").unwrap(), &Settings::default())?;
/// assert!(matches!(run.outcome, Outcome::Arrived { .. }));
/// assert_eq!(run.class(), OutcomeClass::Arrived);
/// # Ok::<(), lbcs::ScenarioError>(())
/// ```
pub fn simulate(scenario: &Scenario, settings: &Settings) -> Result<Run, ScenarioError> {
    simulate_with(scenario, settings, |_| {})
}

/// What [`simulate`] checks before it starts: the settings, the scenario, and the memory its
/// recording may take. A scenario and settings that pass start; the warnings of both are returned.
pub fn check(
    scenario: &Scenario,
    settings: &Settings,
) -> Result<Vec<ScenarioWarning>, ScenarioError> {
    settings.validate()?;
    let mut warnings = scenario.validate()?;
    warnings.extend(settings.warnings());
    settings.check_memory(scenario.links(), scenario.obstacles.len())?;
    Ok(warnings)
}

/// [`simulate`], calling `progress(t)` every thousand accepted steps (for a progress bar).
pub fn simulate_with(
    scenario: &Scenario,
    settings: &Settings,
    progress: impl FnMut(f64),
) -> Result<Run, ScenarioError> {
    let warnings = check(scenario, settings)?;
    // The first leg's controller; each switch makes the next from it (one at a time, so that
    // memory stays O(n) however many waypoints).
    let first = scenario
        .route()
        .next()
        .expect("the route ends at the target");
    let controller = scenario.leg(*first).controller()?;
    Ok(engine::Engine::new(scenario, controller, settings).run(warnings, progress))
}
