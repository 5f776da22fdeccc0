//! Everything that controls a run besides the scenario, and its validation.

use crate::error::Number;
use crate::simulation::Sample;
use crate::{ScenarioError, ScenarioWarning};

/// How to integrate the closed loop.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Integrator {
    /// The paper's classical RK4 with a fixed step `h` (the last step is cut to end at `t_final`).
    Rk4 {
        /// The step `h`.
        step: f64,
    },
    /// Adaptive Dormand–Prince 5(4) with the domain and `L`-decrease guards.
    DormandPrince {
        /// Relative tolerance of the local error.
        rtol: f64,
        /// Absolute tolerance of the local error.
        atol: f64,
        /// The first step tried.
        initial_step: f64,
        /// The largest step allowed.
        max_step: f64,
    },
}

impl Integrator {
    /// The default Dormand–Prince settings: rtol 1e-8, atol 1e-10, first step 0.1, largest 100.
    /// Arrival times agree with RK4 at h = 0.5 to about 1e-7.
    pub const DORMAND_PRINCE: Integrator = Integrator::DormandPrince {
        rtol: 1e-8,
        atol: 1e-10,
        initial_step: 0.1,
        max_step: 100.0,
    };

    /// The file name of the method: `rk4` or `dormand_prince`.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Rk4 { .. } => "rk4",
            Integrator::DormandPrince { .. } => "dormand_prince",
        }
    }
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator::DORMAND_PRINCE
    }
}

/// Which states to keep in [`Run::trajectory`](crate::simulation::Run::trajectory).
///
/// ```
/// use lbcs::simulation::{simulate, Recording, Settings};
///
/// let settings = Settings { recording: Recording::Every(10.0), ..Settings::default() };
/// let run = simulate(&lbcs::builtin("paper-rp3").unwrap(), &settings)?;
/// assert!(run.trajectory.windows(2).all(|w| w[0].t < w[1].t));
/// # Ok::<(), lbcs::ScenarioError>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Recording {
    /// None: only the outcome, the statistics and the summary (for sweeps).
    #[default]
    Nothing,
    /// A sample at every multiple of `Δt`, plus the final state. The state is interpolated inside
    /// the accepted step (DP's dense output, or cubic Hermite for RK4) and the controller is
    /// evaluated there for `L` and `L̇` (counted in
    /// [`Stats::sample_evaluations`](crate::simulation::Stats::sample_evaluations)). Where the
    /// interpolant leaves the domain (a loose tolerance, a long RK4 step), the sample keeps the
    /// interpolated state, without `L` ([`Sample::value`](crate::simulation::Sample::value)).
    Every(f64),
    /// Every accepted state, including the initial one.
    EveryStep,
}

/// Everything that controls a run besides the scenario. [`Settings::default`] suits the paper's
/// scenarios, whose final approach takes thousands of time units.
///
/// ```
/// use lbcs::simulation::{simulate, Integrator, Outcome, Settings};
///
/// // The paper's fixed-step RK4, stopping at t = 50 (long before arrival).
/// let settings = Settings {
///     integrator: Integrator::Rk4 { step: 0.5 },
///     t_final: 50.0,
///     ..Settings::default()
/// };
/// settings.validate()?;
/// let run = simulate(&lbcs::builtin("paper-rp3").unwrap(), &settings)?;
/// assert_eq!(run.outcome, Outcome::TimeLimit { time: 50.0 });
/// # Ok::<(), lbcs::ScenarioError>(())
/// ```
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(
        try_from = "crate::file::SimulationFile",
        into = "crate::file::SimulationFile"
    )
)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The integrator and its step control.
    pub integrator: Integrator,
    /// The run stops here at the latest.
    pub t_final: f64,
    /// The run stops after this many accepted steps at the latest.
    pub max_steps: u64,
    /// Which states to record.
    pub recording: Recording,
    /// Keep going after arrival, to `t_final` (or convergence) instead of stopping.
    pub continue_after_arrival: bool,
    /// `L` at or below this times `ℓ²`, `ℓ` the arm's length ([`Arm::length`](crate::Arm::length);
    /// `L` scales as a length squared), counts as converged inside the target disk. Outside it,
    /// a small `L` ends nothing.
    pub converged_value: f64,
    /// The gradient by `(θ, r_1/ℓ, …, r_n/ℓ)` at or below this times `L`, so in the same units
    /// whatever the unit of length or the size of the gains, counts as converged inside the
    /// target disk, and as a stall (the gradient vanished) outside it. Below 1: far from the
    /// target `|∇L|/L` is about `2ℓ/d` at a distance `d`, so a larger one calls a moving arm
    /// stalled.
    pub converged_gradient: f64,
    /// The window (time) over which progress is judged; `f64::INFINITY` disables stall detection.
    pub stall_window: f64,
    /// Outside the target disk, a relative decrease of `L` below this over `stall_window` is a
    /// stall: the run ends in [`Outcome::Stalled`](crate::simulation::Outcome::Stalled).
    pub stall_tolerance: f64,
    /// At a stall checkpoint, a relative decrease of `L` below this over the window (outside the
    /// target disk) asks the Hessian whether the arm is at a local minimum, in what passes its basin test; a
    /// verified one ends the run in [`Outcome::LocalMinimum`](crate::simulation::Outcome) at once.
    /// `0` turns the verification off.
    pub verify_below: f64,
    /// A step "raises `L`" when `L` grows by more than this relative amount (plus a rounding floor
    /// of a few ulps of the end-effector position). DP rejects such steps; RK4 counts them (a
    /// warning), and ends as [`Outcome::ValueRose`](crate::simulation::Outcome::ValueRose) if they
    /// leave `L` no lower over a stall window.
    pub value_rise_tolerance: f64,
    /// The most memory, in bytes, that a run may hold: its recorded trajectory and its working
    /// memory (estimated before the run: a run that could exceed it is refused, not started; a
    /// sweep counts its table too).
    pub memory_limit: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            integrator: Integrator::default(),
            t_final: 1e5,
            max_steps: 10_000_000,
            recording: Recording::Nothing,
            continue_after_arrival: false,
            converged_value: 1e-12,
            converged_gradient: 1e-12,
            stall_window: 2000.0,
            stall_tolerance: 1e-6,
            verify_below: 1e-2,
            value_rise_tolerance: 1e-10,
            memory_limit: Settings::DEFAULT_MEMORY_LIMIT,
        }
    }
}

/// An upper bound on the bytes the allocator adds to a block of `bytes` bytes of `f64`s: glibc
/// rounds a block and its 8-byte header up to 16 bytes and makes none under 32 (24 more at most),
/// and may map one of 128 KiB or more as whole pages (4 KiB more at most).
fn block_overhead(bytes: f64) -> f64 {
    if bytes < 131072.0 { 24.0 } else { 4112.0 }
}

/// The vectors of `n + 1` numbers a run holds, rounded up: the integrator's 7 stages and 7 other
/// states, the controller's 6, the audit's 12 (its link ends, followed over a step, are 5 numbers
/// each) and the final state (33).
const WORKING_VECTORS: f64 = 36.0;

/// The numbers per link and obstacle that the audit holds (5 measured: a clearance, a contact and
/// the time it closed), rounded up.
const AUDIT_PAIR_NUMBERS: f64 = 6.0;

/// The `(n + 1)²` matrices a local minimum's verification holds at once (6 measured at 1024 links:
/// the Hessians at the state and the critical point, an eigen-decomposition's), rounded up.
const HESSIANS: f64 = 8.0;

/// The smallest relative tolerance that f64 arithmetic can meet: below it the step controller
/// shrinks the step until it underflows the time's resolution.
pub const MIN_RTOL: f64 = 1e-14;

impl Settings {
    /// The default [`memory_limit`](Self::memory_limit): 4 GiB, above the bound of a run recorded
    /// every 0.01 for the default `t_final` (10⁷ samples of a small arm).
    pub const DEFAULT_MEMORY_LIMIT: u64 = 4 << 30;

    /// Checks every number: the first of [`errors`](Self::errors), if any. Errors name the field
    /// as in a scenario file's `[simulation]` table (`simulation.rtol`, `simulation.record_every`,
    /// …).
    ///
    /// ```
    /// use lbcs::simulation::{Integrator, Settings};
    ///
    /// let settings = Settings { integrator: Integrator::Rk4 { step: -1.0 }, ..Settings::default() };
    /// let error = settings.validate().unwrap_err();
    /// assert_eq!(error.to_string(), "simulation.step = -1 must be positive");
    /// ```
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.errors().into_iter().next().map_or(Ok(()), Err)
    }

    /// Every invalid number, in the order of [`Settings`]' fields (for a report such as
    /// `lbcs check`'s, which lists them all).
    ///
    /// ```
    /// use lbcs::simulation::{Integrator, Settings};
    ///
    /// let settings = Settings { integrator: Integrator::Rk4 { step: -1.0 }, t_final: 0.0, ..Settings::default() };
    /// let errors: Vec<String> = settings.errors().iter().map(ToString::to_string).collect();
    /// assert_eq!(errors, ["simulation.step = -1 must be positive", "simulation.t_final = 0 must be positive"]);
    /// assert!(Settings::default().errors().is_empty());
    /// // A t_final that is not a number is its own error, not the step's.
    /// let rk4 = Integrator::Rk4 { step: 0.01 };
    /// for t_final in [f64::NAN, f64::INFINITY] {
    ///     let errors = Settings { integrator: rk4, t_final, ..Settings::default() }.errors();
    ///     assert_eq!(errors.len(), 1, "{errors:?}");
    ///     assert!(errors[0].to_string().starts_with("simulation.t_final"));
    /// }
    /// let no_window = Settings { stall_window: f64::NEG_INFINITY, ..Settings::default() };
    /// assert_eq!(
    ///     no_window.errors()[0].to_string(),
    ///     "simulation.stall_window = -inf must be positive, or inf to turn the stall check off"
    /// );
    /// ```
    #[must_use]
    pub fn errors(&self) -> Vec<ScenarioError> {
        let mut errors = Vec::new();
        self.integrator_errors(&mut errors);
        let mut check = |result: Result<(), ScenarioError>| errors.extend(result.err());
        check(positive("t_final", self.t_final));
        if self.max_steps == 0 {
            check(Err(ScenarioError::NotPositive {
                field: "simulation.max_steps".into(),
                value: 0.0,
            }));
        }
        if let Recording::Every(dt) = self.recording {
            check(positive("record_every", dt));
        }
        check(positive("converged_value", self.converged_value));
        check(below_one(
            "converged_gradient",
            self.converged_gradient,
            "must be below 1: a gradient as large as L per arm length has not vanished (far from \
             the target |∇L|/L is about 2ℓ/d), so a run would stop as stalled while still moving",
        ));
        if self.stall_window != f64::INFINITY {
            let reason = "must be positive, or inf to turn the stall check off";
            check(
                positive("stall_window", self.stall_window)
                    .map_err(|_| out_of_range("stall_window", self.stall_window, reason)),
            );
        }
        check(below_one(
            "stall_tolerance",
            self.stall_tolerance,
            "must be below 1: L cannot decrease by 100 % or more, so every window would stall",
        ));
        let verify_below = crate::validation::require_finite(
            || "simulation.verify_below".into(),
            self.verify_below,
        );
        check(verify_below.and_then(|()| {
            if self.verify_below >= 0.0 {
                return Ok(());
            }
            let reason = "must be at least 0 (0 turns the verification off)";
            Err(out_of_range("verify_below", self.verify_below, reason))
        }));
        check(positive("value_rise_tolerance", self.value_rise_tolerance));
        errors
    }

    /// The feasibility problems of valid settings, which travel with a run's result: a step
    /// limit that a run reaches before `t_final` unless it ends sooner
    /// ([`ScenarioWarning::StepLimitBeforeTFinal`]). Only where that is certain: `max_steps`
    /// steps of the longest step fall short of `t_final` by more than the rounding that the
    /// run's clock can gather over them (`2·max_steps·ε` relative), so that a limit set to
    /// `t_final/step` exactly is not warned about.
    ///
    /// ```
    /// use lbcs::simulation::{Integrator, Settings};
    ///
    /// let settings = Settings { integrator: Integrator::Rk4 { step: 1e-4 }, ..Settings::default() };
    /// let warnings = settings.warnings();
    /// assert_eq!(
    ///     warnings[0].to_string(),
    ///     "simulation.max_steps = 10000000: that many steps of at most step = 0.0001 end by \
    ///      t = 1000, before t_final = 100000: a run that does not end sooner stops at the step limit"
    /// );
    /// assert!(Settings::default().warnings().is_empty());
    /// // 6 steps of 0.3 reach 1.8 (the product rounds to 1.7999999999999998).
    /// let six = Settings { integrator: Integrator::Rk4 { step: 0.3 }, t_final: 1.8, max_steps: 6, ..settings };
    /// assert!(six.warnings().is_empty());
    /// ```
    #[must_use]
    pub fn warnings(&self) -> Vec<ScenarioWarning> {
        let (step_field, step) = self.longest_step();
        let reachable = self.reachable_time();
        let clock_rounding = 2.0 * self.max_steps as f64 * f64::EPSILON;
        if reachable * (1.0 + clock_rounding) < self.t_final {
            vec![ScenarioWarning::StepLimitBeforeTFinal {
                step_field: step_field.into(),
                step,
                max_steps: self.max_steps,
                reachable,
                t_final: self.t_final,
            }]
        } else {
            Vec::new()
        }
    }

    /// [`errors`](Self::errors)' part for the integrator's own settings.
    fn integrator_errors(&self, errors: &mut Vec<ScenarioError>) {
        let unattainable = |field: &str, value: f64, reason: String| ScenarioError::Unattainable {
            field: format!("simulation.{field}"),
            value,
            reason,
        };
        match self.integrator {
            Integrator::Rk4 { step } => errors.extend(
                positive("step", step)
                    .and_then(|()| {
                        // Only against a valid t_final, whose own error comes next otherwise.
                        let t_final = self.t_final;
                        if !(t_final.is_finite() && step < t_final * f64::EPSILON) {
                            return Ok(());
                        }
                        let near = Number(t_final);
                        let reason =
                            format!("it is below the resolution of the time near t_final = {near}");
                        Err(unattainable("step", step, reason))
                    })
                    .err(),
            ),
            Integrator::DormandPrince {
                rtol,
                atol,
                initial_step,
                max_step,
            } => {
                let rtol = positive("rtol", rtol).and_then(|()| {
                    if rtol < MIN_RTOL {
                        let reason = format!(
                            "f64 arithmetic cannot meet a relative tolerance below {MIN_RTOL:e}"
                        );
                        return Err(unattainable("rtol", rtol, reason));
                    }
                    if rtol >= 1.0 {
                        let reason = "must be below 1: a relative error of 100 % accepts any step";
                        return Err(out_of_range("rtol", rtol, reason));
                    }
                    Ok(())
                });
                let others = [
                    positive("atol", atol),
                    positive("initial_step", initial_step),
                    positive("max_step", max_step),
                ];
                errors.extend(std::iter::once(rtol).chain(others).filter_map(Result::err));
            }
        }
    }

    /// The most samples a run can record: `t/Δt + 2` for [`Recording::Every`], where `t` is the
    /// latest time the run can reach, and one per accepted step and the initial state for
    /// [`Recording::EveryStep`] (bounded by `max_steps`). As `f64`, so that no input overflows it.
    pub fn max_samples(&self) -> f64 {
        match self.recording {
            Recording::Nothing => 0.0,
            Recording::Every(dt) => (self.reachable_time() / dt).floor() + 2.0,
            Recording::EveryStep => self.max_steps as f64 + 2.0,
        }
    }

    /// The latest time a run can reach: `t_final`, or sooner the end of `max_steps` accepted
    /// steps, none longer than RK4's step or Dormand–Prince's `max_step`.
    fn reachable_time(&self) -> f64 {
        self.t_final
            .min(self.max_steps as f64 * self.longest_step().1)
    }

    /// The field that bounds a step, and its value: RK4's `step` or Dormand–Prince's `max_step`.
    fn longest_step(&self) -> (&'static str, f64) {
        match self.integrator {
            Integrator::Rk4 { step } => ("step", step),
            Integrator::DormandPrince { max_step, .. } => ("max_step", max_step),
        }
    }

    /// An upper bound on the bytes the recorded trajectory of an arm with `n` links and `q`
    /// obstacles can take: per sample, the [`Sample`] and its two vectors, each with the
    /// allocator's overhead.
    pub fn recording_bytes(&self, n: usize, q: usize) -> f64 {
        let (r, clearance) = (8.0 * n as f64, 8.0 * q as f64);
        let blocks = r + block_overhead(r) + clearance + block_overhead(clearance);
        self.max_samples() * (std::mem::size_of::<Sample>() as f64 + blocks)
    }

    /// An upper bound on the bytes a run of an arm with `n` links and `q` obstacles holds
    /// besides its recording and its scenario: 36 vectors of `n + 1` numbers (the integrator's,
    /// the controller's and the audit's), 6 numbers per link and obstacle (the audit's), and, with
    /// [`verify_below`](Self::verify_below) above 0 and `n` up to
    /// [`DYN_HESSIAN_N_MAX`](crate::DYN_HESSIAN_N_MAX), 8 matrices of `(n + 1)²` numbers (a
    /// local minimum's verification).
    pub fn working_bytes(&self, n: usize, q: usize) -> f64 {
        let m = (n + 1) as f64;
        let vectors = 8.0 * m * (WORKING_VECTORS + AUDIT_PAIR_NUMBERS * q as f64);
        let verifies = self.verify_below > 0.0 && n <= crate::DYN_HESSIAN_N_MAX;
        let hessians = if verifies {
            HESSIANS * 8.0 * m * m
        } else {
            0.0
        };
        vectors + hessians
    }

    /// Refuses a run whose recording and [working memory](Self::working_bytes) could exceed
    /// [`memory_limit`](Self::memory_limit): before anything is allocated.
    pub fn check_memory(&self, n: usize, q: usize) -> Result<(), ScenarioError> {
        self.check_memory_beside(n, q, self.working_bytes(n, q))
    }

    /// Refuses a run whose recording, with `beside` more bytes that the caller keeps per run
    /// (such as the run's [`working_bytes`](Self::working_bytes) and a report built from the
    /// samples), could exceed [`memory_limit`](Self::memory_limit).
    pub fn check_memory_beside(
        &self,
        n: usize,
        q: usize,
        beside: f64,
    ) -> Result<(), ScenarioError> {
        let estimate = self.recording_bytes(n, q) + beside;
        if estimate <= self.memory_limit as f64 {
            return Ok(());
        }
        Err(ScenarioError::MemoryLimit {
            samples: self.max_samples(),
            estimate,
            limit: self.memory_limit,
        })
    }
}

/// `simulation.{field}` must be finite and positive.
fn positive(field: &str, value: f64) -> Result<(), ScenarioError> {
    crate::validation::require_positive(|| format!("simulation.{field}"), value)
}

/// `simulation.{field}`, a fraction, is positive and below 1 (or outside its range: `reason`).
fn below_one(field: &str, value: f64, reason: &'static str) -> Result<(), ScenarioError> {
    positive(field, value)?;
    if value < 1.0 {
        return Ok(());
    }
    Err(out_of_range(field, value, reason))
}

/// `simulation.{field} = value` is outside its range: `reason`.
fn out_of_range(field: &str, value: f64, reason: &'static str) -> ScenarioError {
    ScenarioError::OutOfRange {
        field: format!("simulation.{field}"),
        value,
        reason,
    }
}
