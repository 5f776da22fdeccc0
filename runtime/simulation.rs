//! The closed loop `θ' = ω`, `r_k' = v_k`, integrated in time, with stated outcomes.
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
//! per step. Between accepted states the solution is interpolated: DP's own 4th-order dense output,
//! or the cubic Hermite interpolant for RK4. Arrival (the first entry into the target disk, found
//! by regula falsi on `distance² − r_τ²` along the interpolant) and the recorded samples use it.
//!
//! After each accepted step the run ends, in this order, on: arrival (unless
//! `continue_after_arrival`); `L ≤ converged_value`, or `|∇L| ≤ converged_gradient` (converged
//! inside the disk, a local minimum outside it); a stall (outside the disk, `L` fell by less than
//! `stall_tolerance`, relatively, over a window: checked at checkpoints one window apart, so a
//! stall is reported within two windows of its start); `t_final`; `max_steps`. A trapped arm
//! therefore ends in [`Outcome::LocalMinimum`] in bounded time even though the gradient only
//! decays exponentially.

use std::fmt;

use crate::{
    Coverage, DomainError, DynControl, DynController, JointState, Obstacle, Pose, Scenario,
    ScenarioError,
};

/// How to integrate the closed loop.
#[derive(Clone, Copy, Debug, PartialEq)]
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

impl Default for Integrator {
    /// DP 5(4) with rtol 1e-8, atol 1e-10: arrival times agree with RK4 at h = 0.5 to about 1e-7.
    fn default() -> Self {
        Integrator::DormandPrince {
            rtol: 1e-8,
            atol: 1e-10,
            initial_step: 0.1,
            max_step: 100.0,
        }
    }
}

/// Which states to keep in [`Run::trajectory`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Recording {
    /// None: only the outcome, the statistics and the summary (for sweeps).
    #[default]
    Nothing,
    /// A sample at every multiple of `Δt`, plus the final state. The state is interpolated inside
    /// the accepted step (DP's dense output, or cubic Hermite for RK4) and the controller is
    /// evaluated there for `L` and `L̇` (counted in [`Stats::sample_evaluations`]); should the
    /// interpolant ever leave the domain, the nearer accepted state is recorded instead.
    Every(f64),
    /// Every accepted state, including the initial one.
    EveryStep,
}

/// Everything that controls a run besides the scenario. [`Settings::default`] suits the paper's
/// scenarios, whose final approach takes thousands of time units.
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
    /// `L` at or below this counts as converged.
    pub converged_value: f64,
    /// `|∇L|` at or below this counts as converged inside the target disk, and as a local minimum
    /// outside it.
    pub converged_gradient: f64,
    /// The window (time) over which progress is judged; `f64::INFINITY` disables stall detection.
    pub stall_window: f64,
    /// Outside the target disk, a relative decrease of `L` below this over `stall_window` is a
    /// stall: the run ends in [`Outcome::LocalMinimum`].
    pub stall_tolerance: f64,
    /// A step "raises `L`" when `L` grows by more than this relative amount (plus a rounding floor
    /// of a few ulps of the end-effector position). DP rejects such steps; RK4 counts them.
    pub value_rise_tolerance: f64,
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
            value_rise_tolerance: 1e-10,
        }
    }
}

impl Settings {
    /// Checks every number; the error names the field as `simulation.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let positive = |field: &str, value: f64| -> Result<(), ScenarioError> {
            let field = format!("simulation.{field}");
            if value.is_nan() || value == f64::INFINITY {
                Err(ScenarioError::NotFinite { field, value })
            } else if value <= 0.0 {
                Err(ScenarioError::NotPositive { field, value })
            } else {
                Ok(())
            }
        };
        match self.integrator {
            Integrator::Rk4 { step } => positive("integrator.step", step)?,
            Integrator::DormandPrince {
                rtol,
                atol,
                initial_step,
                max_step,
            } => {
                positive("integrator.rtol", rtol)?;
                positive("integrator.atol", atol)?;
                positive("integrator.initial_step", initial_step)?;
                positive("integrator.max_step", max_step)?;
            }
        }
        positive("t_final", self.t_final)?;
        positive("max_steps", self.max_steps as f64)?;
        if let Recording::Every(dt) = self.recording {
            positive("recording", dt)?;
        }
        positive("converged_value", self.converged_value)?;
        positive("converged_gradient", self.converged_gradient)?;
        if self.stall_window != f64::INFINITY {
            positive("stall_window", self.stall_window)?;
        }
        positive("stall_tolerance", self.stall_tolerance)?;
        positive("value_rise_tolerance", self.value_rise_tolerance)
    }
}

/// How a run ended. Every run ends with one of these, never with a hang or a panic.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The end effector entered the target disk at `time` (located inside the step). Also the
    /// outcome of a run that continued after arrival and then hit its time or step limit.
    Arrived {
        /// The first entry into the disk.
        time: f64,
    },
    /// `L` or (inside the target disk) `|∇L|` fell below its tolerance.
    Converged {
        /// When.
        time: f64,
    },
    /// Outside the target disk, the gradient vanished or `L` stopped decreasing over the stall
    /// window: the arm is stuck at (or creeping towards) a local minimum of `L`.
    LocalMinimum {
        /// When it was detected.
        time: f64,
        /// θ there.
        theta: f64,
        /// `r_k` there.
        r: Vec<f64>,
        /// `L` there.
        value: f64,
        /// The Euclidean norm of `(∂L/∂θ, ∂L/∂r_k)` there.
        gradient_norm: f64,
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
    /// A stage of a fixed step left the domain or was not finite; the run stops at the last state
    /// inside it. The adaptive integrator reports it only when no step, however small, stays in.
    LeftDomain {
        /// The time of the last state inside the domain.
        time: f64,
        /// The barrier that the step crossed.
        error: DomainError,
    },
}

impl Outcome {
    /// A short name: `arrived`, `converged`, `local-minimum`, `step-limit`, `time-limit`,
    /// `left-domain`.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Arrived { .. } => "arrived",
            Outcome::Converged { .. } => "converged",
            Outcome::LocalMinimum { .. } => "local-minimum",
            Outcome::StepLimit { .. } => "step-limit",
            Outcome::TimeLimit { .. } => "time-limit",
            Outcome::LeftDomain { .. } => "left-domain",
        }
    }

    /// The time at which the outcome was decided.
    pub fn time(&self) -> f64 {
        match *self {
            Outcome::Arrived { time }
            | Outcome::Converged { time }
            | Outcome::LocalMinimum { time, .. }
            | Outcome::StepLimit { time, .. }
            | Outcome::TimeLimit { time }
            | Outcome::LeftDomain { time, .. } => time,
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Arrived { time } => write!(f, "arrived at t = {time:.6}"),
            Outcome::Converged { time } => write!(f, "converged at t = {time:.6}"),
            Outcome::LocalMinimum {
                time,
                theta,
                r,
                value,
                gradient_norm,
            } => write!(
                f,
                "stuck in a local minimum at t = {time:.6}: θ = {theta:.6}, r = {r:.6?}, \
                 L = {value:.6e}, |∇L| = {gradient_norm:.3e}"
            ),
            Outcome::StepLimit { steps, time } => {
                write!(f, "step limit: {steps} steps, stopped at t = {time:.6}")
            }
            Outcome::TimeLimit { time } => {
                write!(f, "time limit t = {time} reached before arrival")
            }
            Outcome::LeftDomain { time, error } => {
                write!(f, "left the domain after t = {time:.6}: {error}")
            }
        }
    }
}

/// The cost and the health of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Controller (gradient) evaluations by the integrator, rejected steps included.
    pub gradient_evaluations: u64,
    /// Extra controller evaluations made only to record interpolated samples.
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

/// Figures of the whole run, taken over every accepted state (not only the recorded samples).
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The first entry into the target disk, if any.
    pub arrival_time: Option<f64>,
    /// The time of the last accepted state. A run that stops on arrival stops at the end of the
    /// step in which it arrived.
    pub final_time: f64,
    /// The last accepted state.
    pub final_state: JointState,
    /// `L` there.
    pub final_value: f64,
    /// The end effector's distance to the target centre there.
    pub final_distance: f64,
    /// Per obstacle, the minimum signed distance from the covered segment to its edge.
    pub min_clearance: Vec<f64>,
    /// The minimum `S_k = r_k` over links and states.
    pub min_retraction: f64,
    /// The minimum `Q_k = r_k,max − r_k` over links and states.
    pub min_extension: f64,
}

/// One recorded state.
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
    /// `L`.
    pub value: f64,
    /// `L̇`.
    pub l_dot: f64,
    /// Per obstacle, the signed distance from the covered segment to its edge.
    pub clearance: Vec<f64>,
    /// The accepted step that contains (or ends at) this sample.
    pub step: f64,
}

/// The result of [`simulate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// How the run ended.
    pub outcome: Outcome,
    /// Its cost.
    pub stats: Stats,
    /// Its figures.
    pub summary: Summary,
    /// The recorded samples; empty with [`Recording::Nothing`].
    pub trajectory: Vec<Sample>,
}

/// Simulates the closed loop of `scenario`. Errors only for an invalid scenario or settings;
/// everything that happens during the run is an [`Outcome`].
///
/// ```
/// use lbcs::builtin;
/// use lbcs::simulation::{simulate, Outcome, Settings};
///
/// let run = simulate(&builtin("paper-rp3").unwrap(), &Settings::default())?;
/// assert!(matches!(run.outcome, Outcome::Arrived { .. }));
/// # Ok::<(), lbcs::ScenarioError>(())
/// ```
pub fn simulate(scenario: &Scenario, settings: &Settings) -> Result<Run, ScenarioError> {
    simulate_with(scenario, settings, |_| {})
}

/// Accepted steps between two calls of the progress callback.
const PROGRESS_INTERVAL: u64 = 1000;

/// [`simulate`], calling `progress(t)` every thousand accepted steps (for a progress bar).
pub fn simulate_with(
    scenario: &Scenario,
    settings: &Settings,
    progress: impl FnMut(f64),
) -> Result<Run, ScenarioError> {
    settings.validate()?;
    let controller = DynController::new(scenario)?;
    Ok(Engine::new(scenario, &controller, settings).run(progress))
}

// Butcher tableaux, as the stages after the first: row `s` gives the weights of `k_0..k_s` for the
// argument of stage `s + 1`. Both are used FSAL: the last row is the solution, and its stage is
// `f(y_1)`, the next step's first stage.

/// Classical RK4, with `f(y_1)` as a fifth (FSAL) stage.
const RK4: &[&[f64]] = &[
    &[0.5],
    &[0.0, 0.5],
    &[0.0, 0.0, 1.0],
    &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
];

/// Dormand–Prince 5(4).
const DP: &[&[f64]] = &[
    &[1.0 / 5.0],
    &[3.0 / 40.0, 9.0 / 40.0],
    &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
    &[
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
    ],
    &[
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
    &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];

/// DP: 5th- minus 4th-order weights, for the error estimate.
const DP_ERROR: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// DP: the weights of Hairer's 4th-order dense output (`contd5`).
const DP_DENSE: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// What the integrator keeps of a state besides its coordinates.
#[derive(Clone, Copy, Debug, Default)]
struct Point {
    value: f64,
    l_dot: f64,
    gradient_norm: f64,
}

/// Evaluates the closed loop at `y = (θ, r)` into `dy = (ω, v)`.
fn derivative(
    controller: &DynController,
    y: &[f64],
    out: &mut DynControl,
    dy: &mut [f64],
) -> Result<Point, DomainError> {
    controller.control_into(y[0], &y[1..], out)?;
    dy[0] = out.scalars.omega;
    dy[1..].copy_from_slice(&out.v);
    let squares = out
        .d_r
        .iter()
        .fold(out.scalars.d_theta.powi(2), |s, g| s + g * g);
    Ok(Point {
        value: out.scalars.value,
        l_dot: out.scalars.l_dot,
        gradient_norm: squares.sqrt(),
    })
}

/// The integration state and every buffer, allocated once.
struct Engine<'a> {
    scenario: &'a Scenario,
    controller: &'a DynController,
    settings: &'a Settings,
    out: DynControl,
    /// The accepted state and its point, at `t`.
    y0: Vec<f64>,
    p0: Point,
    /// The candidate state and its point.
    y1: Vec<f64>,
    p1: Point,
    /// Stage derivatives; `k[0] = f(y0)`, and the last used stage is `f(y1)`.
    k: Vec<Vec<f64>>,
    /// Stage arguments and interpolated states.
    scratch: Vec<f64>,
    /// DP's dense-output term (zero for RK4, which makes the interpolant cubic Hermite).
    dense: Vec<f64>,
    /// The (unused) derivative at an interpolated sample.
    sample_dy: Vec<f64>,
    t: f64,
    stats: Stats,
    summary: Summary,
    trajectory: Vec<Sample>,
    next_sample: f64,
    /// The size of the last accepted step.
    last_step: f64,
    /// A bound on rounding in `L` per unit `√L`, from the size of the workspace.
    rounding: f64,
}

impl<'a> Engine<'a> {
    fn new(scenario: &'a Scenario, controller: &'a DynController, settings: &'a Settings) -> Self {
        let m = scenario.links() + 1;
        let mut y0 = Vec::with_capacity(m);
        y0.push(scenario.initial.theta);
        y0.extend_from_slice(&scenario.initial.r);
        let scale = scenario.arm.base
            + scenario.arm.r_max.iter().sum::<f64>()
            + scenario.target.a.abs()
            + scenario.target.b.abs();
        let trajectory = match settings.recording {
            Recording::Every(dt) => {
                Vec::with_capacity(((settings.t_final / dt) as usize + 2).min(1 << 20))
            }
            Recording::Nothing | Recording::EveryStep => Vec::new(),
        };
        Engine {
            scenario,
            controller,
            settings,
            out: controller.output(),
            y1: y0.clone(),
            p0: Point::default(),
            p1: Point::default(),
            k: vec![vec![0.0; m]; 7],
            scratch: vec![0.0; m],
            dense: vec![0.0; m],
            sample_dy: vec![0.0; m],
            t: 0.0,
            stats: Stats::default(),
            summary: Summary {
                arrival_time: None,
                final_time: 0.0,
                final_state: scenario.initial.clone(),
                final_value: f64::NAN,
                final_distance: f64::NAN,
                min_clearance: vec![f64::INFINITY; scenario.obstacles.len()],
                min_retraction: f64::INFINITY,
                min_extension: f64::INFINITY,
            },
            trajectory,
            next_sample: 0.0,
            last_step: 0.0,
            rounding: 64.0 * f64::EPSILON * scale,
            y0,
        }
    }

    /// Whether `L` rose from `before` to `after` beyond rounding.
    fn rose(&self, before: f64, after: f64) -> bool {
        after > before + self.settings.value_rise_tolerance * before + self.rounding * before.sqrt()
    }

    fn run(mut self, mut progress: impl FnMut(f64)) -> Run {
        let outcome = self.integrate(&mut progress);
        let (theta, r) = (self.y0[0], self.y0[1..].to_vec());
        self.summary.final_time = self.t;
        self.summary.final_value = self.p0.value;
        self.summary.final_distance = distance_to_target(self.scenario, &self.y0);
        self.summary.final_state = JointState { theta, r };
        // The final state is always recorded, unless it was the last sample.
        if self.settings.recording != Recording::Nothing
            && self.trajectory.last().is_none_or(|s| s.t < self.t)
        {
            let sample = sample(self.scenario, self.t, &self.y0, self.p0, self.last_step);
            self.trajectory.push(sample);
        }
        Run {
            outcome,
            stats: self.stats,
            summary: self.summary,
            trajectory: self.trajectory,
        }
    }

    fn integrate(&mut self, progress: &mut impl FnMut(f64)) -> Outcome {
        let settings = *self.settings;
        let (k0, _) = self.k.split_first_mut().expect("seven stages");
        self.stats.gradient_evaluations += 1;
        self.p0 = match derivative(self.controller, &self.y0, &mut self.out, k0) {
            Ok(point) => point,
            Err(error) => return Outcome::LeftDomain { time: 0.0, error },
        };
        self.observe_state();
        if settings.recording == Recording::EveryStep {
            self.trajectory
                .push(sample(self.scenario, 0.0, &self.y0, self.p0, 0.0));
        }
        if distance_to_target(self.scenario, &self.y0) <= self.scenario.target.radius {
            self.summary.arrival_time = Some(0.0);
            if !settings.continue_after_arrival {
                return Outcome::Arrived { time: 0.0 };
            }
        }
        if let Some(outcome) = self.converged() {
            return outcome;
        }
        let (mut h, max_step) = match settings.integrator {
            Integrator::Rk4 { step } => (step, step),
            Integrator::DormandPrince {
                initial_step,
                max_step,
                ..
            } => (initial_step.min(max_step), max_step),
        };
        // PI controller memory (Hairer): the previous accepted error, and whether the last try
        // was rejected (then the step may not grow).
        let mut previous_error = 1e-4_f64;
        let mut rejected_last = false;
        let mut checkpoint = (0.0, self.p0.value);
        loop {
            let h_try = h.min(settings.t_final - self.t).min(max_step);
            match settings.integrator {
                Integrator::Rk4 { .. } => {
                    if let Err(error) = self.try_step(RK4, h_try) {
                        return Outcome::LeftDomain {
                            time: self.t,
                            error,
                        };
                    }
                    if self.rose(self.p0.value, self.p1.value) {
                        self.stats.value_rises += 1;
                    }
                }
                Integrator::DormandPrince { rtol, atol, .. } => {
                    let h_min = 16.0 * f64::EPSILON * self.t.abs().max(1.0);
                    let error = match self.try_step(DP, h_try) {
                        Err(error) => {
                            self.stats.rejected_steps += 1;
                            self.stats.domain_rejections += 1;
                            if h_try * 0.25 < h_min {
                                return Outcome::LeftDomain {
                                    time: self.t,
                                    error,
                                };
                            }
                            h = h_try * 0.25;
                            rejected_last = true;
                            continue;
                        }
                        Ok(()) => self.error_norm(h_try, rtol, atol),
                    };
                    let factor_error = error.powf(0.17);
                    if !(error <= 1.0) {
                        self.stats.rejected_steps += 1;
                        h = h_try / (factor_error / 0.9).min(5.0);
                        rejected_last = true;
                        if h < h_min {
                            return Outcome::LeftDomain {
                                time: self.t,
                                error: DomainError::NotFinite,
                            };
                        }
                        continue;
                    }
                    if self.rose(self.p0.value, self.p1.value) {
                        self.stats.rejected_steps += 1;
                        self.stats.rise_rejections += 1;
                        if h_try * 0.5 < h_min {
                            // No step, however small, lowers L measurably: L is stationary.
                            return self.stationary();
                        }
                        h = h_try * 0.5;
                        rejected_last = true;
                        continue;
                    }
                    let factor = (factor_error / previous_error.powf(0.04) / 0.9).clamp(0.1, 5.0);
                    h = h_try / factor;
                    if rejected_last {
                        h = h.min(h_try);
                    }
                    rejected_last = false;
                    previous_error = error.max(1e-4);
                    self.dense_output(h_try);
                }
            }
            let t0 = self.t;
            if let Some(outcome) = self.accept(h_try) {
                return outcome;
            }
            if self.stats.accepted_steps.is_multiple_of(PROGRESS_INTERVAL) {
                progress(self.t);
            }
            if let Some(outcome) = self.converged() {
                return outcome;
            }
            // Stall: outside the disk, L hardly moved over a whole window.
            if self.t - checkpoint.0 >= settings.stall_window {
                let (_, before) = checkpoint;
                let outside =
                    distance_to_target(self.scenario, &self.y0) > self.scenario.target.radius;
                if outside && before - self.p0.value <= settings.stall_tolerance * before {
                    return self.stationary();
                }
                checkpoint = (self.t, self.p0.value);
            }
            let arrived = self.summary.arrival_time;
            if self.t >= settings.t_final {
                return match arrived {
                    Some(time) => Outcome::Arrived { time },
                    None => Outcome::TimeLimit { time: self.t },
                };
            }
            if self.stats.accepted_steps >= settings.max_steps {
                return match arrived {
                    Some(time) => Outcome::Arrived { time },
                    None => Outcome::StepLimit {
                        steps: self.stats.accepted_steps,
                        time: self.t,
                    },
                };
            }
            debug_assert!(self.t > t0);
        }
    }

    /// Computes the stages of one step of `tableau` from `y0` into `k`, and `y1`, `p1`.
    fn try_step(&mut self, tableau: &[&[f64]], h: f64) -> Result<(), DomainError> {
        for (s, row) in tableau.iter().enumerate() {
            let (done, rest) = self.k.split_at_mut(s + 1);
            for (i, arg) in self.scratch.iter_mut().enumerate() {
                *arg = self.y0[i] + h * row.iter().zip(&*done).map(|(a, k)| a * k[i]).sum::<f64>();
            }
            self.stats.gradient_evaluations += 1;
            let point = derivative(self.controller, &self.scratch, &mut self.out, &mut rest[0])?;
            if s + 1 == tableau.len() {
                self.p1 = point;
                self.y1.copy_from_slice(&self.scratch);
            }
        }
        Ok(())
    }

    /// DP's error norm: the RMS of the local error scaled by `atol + rtol·|y|`.
    fn error_norm(&self, h: f64, rtol: f64, atol: f64) -> f64 {
        let m = self.y0.len();
        let sum: f64 = (0..m)
            .map(|i| {
                let e = h * DP_ERROR
                    .iter()
                    .zip(&self.k)
                    .map(|(w, k)| w * k[i])
                    .sum::<f64>();
                let scale = atol + rtol * self.y0[i].abs().max(self.y1[i].abs());
                (e / scale).powi(2)
            })
            .sum();
        (sum / m as f64).sqrt()
    }

    fn dense_output(&mut self, h: f64) {
        for (i, d) in self.dense.iter_mut().enumerate() {
            *d = h * DP_DENSE
                .iter()
                .zip(&self.k)
                .map(|(w, k)| w * k[i])
                .sum::<f64>();
        }
    }

    /// The interpolated state at fraction `s` of the step `h` from `y0`, into `scratch`.
    fn interpolate(&mut self, s: f64, h: f64, last: usize) {
        let (f0, f1) = (&self.k[0], &self.k[last]);
        for i in 0..self.y0.len() {
            let diff = self.y1[i] - self.y0[i];
            let c3 = h * f0[i] - diff;
            let c4 = diff - h * f1[i] - c3;
            self.scratch[i] =
                self.y0[i] + s * (diff + (1.0 - s) * (c3 + s * (c4 + (1.0 - s) * self.dense[i])));
        }
    }

    /// Accepts the step `y0 → y1` of size `h`: arrival, recording, summary. Returns the outcome
    /// if the run ends with this step.
    fn accept(&mut self, h: f64) -> Option<Outcome> {
        let last = match self.settings.integrator {
            Integrator::Rk4 { .. } => RK4.len(),
            Integrator::DormandPrince { .. } => DP.len(),
        };
        let (t0, t1) = (self.t, self.t + h);
        let radius = self.scenario.target.radius;
        let mut arrived_now = None;
        if self.summary.arrival_time.is_none()
            && distance_to_target(self.scenario, &self.y1) <= radius
        {
            let s = self.locate_arrival(h, last);
            arrived_now = Some(t0 + s * h);
            self.summary.arrival_time = arrived_now;
        }
        if let Recording::Every(dt) = self.settings.recording {
            while self.next_sample <= t1 {
                let s = ((self.next_sample - t0) / h).clamp(0.0, 1.0);
                self.interpolate(s, h, last);
                self.stats.sample_evaluations += 1;
                let (t, y, point) = match derivative(
                    self.controller,
                    &self.scratch,
                    &mut self.out,
                    &mut self.sample_dy,
                ) {
                    Ok(point) => (self.next_sample, &self.scratch, point),
                    // Interpolation never reports a state outside the domain: fall back to the
                    // nearer accepted state.
                    Err(_) if s < 0.5 => (t0, &self.y0, self.p0),
                    Err(_) => (t1, &self.y1, self.p1),
                };
                self.trajectory.push(sample(self.scenario, t, y, point, h));
                self.next_sample = dt * ((self.next_sample / dt).round() + 1.0);
            }
        }
        std::mem::swap(&mut self.y0, &mut self.y1);
        let (first, rest) = self.k.split_first_mut().expect("seven stages");
        std::mem::swap(first, &mut rest[last - 1]);
        self.p0 = self.p1;
        self.t = t1;
        self.last_step = h;
        self.stats.accepted_steps += 1;
        self.observe_state();
        if self.settings.recording == Recording::EveryStep {
            self.trajectory
                .push(sample(self.scenario, t1, &self.y0, self.p0, h));
        }
        match arrived_now {
            Some(time) if !self.settings.continue_after_arrival => Some(Outcome::Arrived { time }),
            _ => None,
        }
    }

    /// The fraction of the step at which the end effector first enters the target disk, by the
    /// Illinois variant of regula falsi on `distance² − r_τ²` along the interpolant.
    fn locate_arrival(&mut self, h: f64, last: usize) -> f64 {
        let radius = self.scenario.target.radius;
        let g = |engine: &mut Self, s: f64| {
            engine.interpolate(s, h, last);
            distance_to_target(engine.scenario, &engine.scratch).powi(2) - radius * radius
        };
        let (mut a, mut b) = (0.0, 1.0);
        let (mut ga, mut gb) = (g(self, a), g(self, b));
        if ga <= 0.0 {
            return 0.0;
        }
        let mut side = 0;
        for _ in 0..100 {
            if b - a <= 1e-15 {
                break;
            }
            let c = ((a * gb - b * ga) / (gb - ga)).clamp(a, b);
            let gc = g(self, c);
            if gc > 0.0 {
                (a, ga) = (c, gc);
                if side == -1 {
                    gb *= 0.5;
                }
                side = -1;
            } else {
                (b, gb) = (c, gc);
                if side == 1 {
                    ga *= 0.5;
                }
                side = 1;
            }
            if gc == 0.0 {
                break;
            }
        }
        b
    }

    /// Folds the accepted state `y0` into the summary's minima.
    fn observe_state(&mut self) {
        let scenario = self.scenario;
        let r = &self.y0[1..];
        for (&r, &r_max) in r.iter().zip(&scenario.arm.r_max) {
            self.summary.min_retraction = self.summary.min_retraction.min(r);
            self.summary.min_extension = self.summary.min_extension.min(r_max - r);
        }
        let pose = Pose::new(self.y0[0], scenario.arm.base, r);
        for (min, o) in self
            .summary
            .min_clearance
            .iter_mut()
            .zip(&scenario.obstacles)
        {
            *min = min.min(clearance(&pose, o, scenario.coverage));
        }
    }

    /// `Converged` when `L` is small, or `|∇L|` is small inside the disk; `LocalMinimum` when
    /// `|∇L|` is small outside it.
    fn converged(&self) -> Option<Outcome> {
        if self.p0.value <= self.settings.converged_value {
            return Some(Outcome::Converged { time: self.t });
        }
        (self.p0.gradient_norm <= self.settings.converged_gradient).then(|| self.stationary())
    }

    /// The outcome for a state where `L` no longer decreases.
    fn stationary(&self) -> Outcome {
        if distance_to_target(self.scenario, &self.y0) <= self.scenario.target.radius {
            Outcome::Converged { time: self.t }
        } else {
            Outcome::LocalMinimum {
                time: self.t,
                theta: self.y0[0],
                r: self.y0[1..].to_vec(),
                value: self.p0.value,
                gradient_norm: self.p0.gradient_norm,
            }
        }
    }
}

/// The end effector's distance to the target centre at `y = (θ, r)`.
fn distance_to_target(scenario: &Scenario, y: &[f64]) -> f64 {
    let (x, y) = end_effector(scenario, y);
    (x - scenario.target.a).hypot(y - scenario.target.b)
}

fn end_effector(scenario: &Scenario, y: &[f64]) -> (f64, f64) {
    Pose::new(y[0], scenario.arm.base, &y[1..]).end_effector()
}

/// The signed distance from the segment that `coverage` protects to the obstacle's edge.
pub fn clearance(pose: &Pose<f64>, obstacle: &Obstacle<f64>, coverage: Coverage) -> f64 {
    let (cx, cy) = lbcs_model::closest_point(pose, obstacle, coverage);
    (cx - obstacle.ox).hypot(cy - obstacle.oy) - obstacle.ro
}

fn sample(scenario: &Scenario, t: f64, y: &[f64], point: Point, step: f64) -> Sample {
    let pose = Pose::new(y[0], scenario.arm.base, &y[1..]);
    let (x, y_end) = pose.end_effector();
    Sample {
        t,
        theta: y[0],
        r: y[1..].to_vec(),
        x,
        y: y_end,
        value: point.value,
        l_dot: point.l_dot,
        clearance: scenario
            .obstacles
            .iter()
            .map(|o| clearance(&pose, o, scenario.coverage))
            .collect(),
        step,
    }
}
