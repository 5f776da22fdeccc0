//! The explicit Runge–Kutta engine that both integrators share: steps, step control, arrival,
//! recording, the physical audit and the end conditions.

use crate::simulation::audit::Audit;
use crate::simulation::interpolant::Interpolant;
use crate::simulation::tableau::{DP, DP_DENSE, DP_ERROR, RK4};
use crate::simulation::{
    Integrator, Outcome, Recording, Run, Sample, Settings, StallReason, Stats, Summary,
};
use crate::{
    DomainError, DynControl, DynController, JointState, Pose, Scenario, ScenarioWarning, Target,
};

/// Accepted steps between two calls of the progress callback.
const PROGRESS_INTERVAL: u64 = 1000;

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

/// The interpolant of the step `y0 → y1` of size `h`, whose last stage is `k[last]`.
fn interpolant<'b>(
    y0: &'b [f64],
    y1: &'b [f64],
    k: &'b [Vec<f64>],
    dense: &'b [f64],
    h: f64,
    last: usize,
) -> Interpolant<'b> {
    Interpolant {
        y0,
        y1,
        f0: &k[0],
        f1: &k[last],
        dense,
        h,
    }
}

/// What became of one attempted step.
enum Attempt {
    /// The candidate `y1` is accepted; the next step to try.
    Accepted(f64),
    /// Rejected: try again with this step.
    Retry(f64),
    /// The run ends here.
    Stop(Outcome),
}

/// The integration state and every buffer, allocated once.
pub(super) struct Engine<'a> {
    scenario: &'a Scenario,
    /// One controller per leg of the route (the waypoints, then the target).
    legs: &'a [DynController],
    /// The current leg, and its controller.
    leg: usize,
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
    /// The located arrival state, where a run that stops on arrival ends, and its derivative.
    end_y: Vec<f64>,
    end_dy: Vec<f64>,
    t: f64,
    stats: Stats,
    summary: Summary,
    audit: Audit<'a>,
    trajectory: Vec<Sample>,
    next_sample: f64,
    /// The size of the last accepted step.
    last_step: f64,
    /// A bound on rounding in `L` per unit `√L`, from the size of the workspace.
    rounding: f64,
    /// DP's PI controller memory (Hairer): the previous accepted error, and whether the last try
    /// was rejected (then the step may not grow).
    previous_error: f64,
    rejected_last: bool,
    /// The time and `L` at the last stall checkpoint.
    checkpoint: (f64, f64),
    /// A local minimum the Hessian verified at the last checkpoint, awaiting confirmation at the
    /// next: the outcome it would be, and `L − L*` then.
    candidate: Option<(Outcome, f64)>,
}

impl<'a> Engine<'a> {
    pub fn new(scenario: &'a Scenario, legs: &'a [DynController], settings: &'a Settings) -> Self {
        let controller = &legs[0];
        let m = scenario.links() + 1;
        let mut y0 = Vec::with_capacity(m);
        y0.push(scenario.initial.theta);
        y0.extend_from_slice(&scenario.initial.r);
        let scale = scenario.arm.base
            + scenario.arm.r_max.iter().sum::<f64>()
            + scenario.target.a.abs()
            + scenario.target.b.abs();
        // `Settings::check_memory` bounded the samples; reserve at most a million up front.
        let reserve = settings.max_samples().min((1 << 20) as f64) as usize;
        Engine {
            scenario,
            legs,
            leg: 0,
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
            end_y: vec![0.0; m],
            end_dy: vec![0.0; m],
            t: 0.0,
            stats: Stats::default(),
            summary: Summary {
                arrival_time: None,
                waypoint_times: Vec::with_capacity(scenario.waypoints.len()),
                final_time: 0.0,
                final_state: scenario.initial.clone(),
                final_value: f64::NAN,
                final_distance: f64::NAN,
                min_clearance: Vec::new(),
                collisions: Vec::new(),
                collisions_dropped: 0,
                min_retraction: f64::INFINITY,
                min_extension: f64::INFINITY,
            },
            audit: Audit::new(scenario, &y0),
            trajectory: Vec::with_capacity(reserve),
            next_sample: 0.0,
            last_step: 0.0,
            rounding: 64.0 * f64::EPSILON * scale,
            previous_error: 1e-4,
            rejected_last: false,
            checkpoint: (0.0, f64::NAN),
            candidate: None,
            y0,
        }
    }

    /// Whether `L` rose from `before` to `after` beyond rounding.
    fn rose(&self, before: f64, after: f64) -> bool {
        after > before + self.settings.value_rise_tolerance * before + self.rounding * before.sqrt()
    }

    pub fn run(mut self, warnings: Vec<ScenarioWarning>, mut progress: impl FnMut(f64)) -> Run {
        let outcome = self.integrate(&mut progress);
        let (theta, r) = (self.y0[0], self.y0[1..].to_vec());
        self.audit.finish(self.t);
        let summary = &mut self.summary;
        summary.final_time = self.t;
        summary.final_value = self.p0.value;
        summary.final_distance = crate::geometry::distance_to_target(self.scenario, theta, &r);
        summary.final_state = JointState { theta, r };
        summary.min_clearance = std::mem::take(&mut self.audit.min);
        summary.collisions = std::mem::take(&mut self.audit.collisions);
        summary.collisions_dropped = self.audit.dropped;
        self.stats.audit_samples = self.audit.samples;
        // The final state is always recorded, unless it was the last sample.
        if self.settings.recording != Recording::Nothing
            && self.trajectory.last().is_none_or(|s| s.t < self.t)
        {
            let sample = self.sample(self.t, &self.y0, self.p0, self.last_step);
            self.trajectory.push(sample);
        }
        Run {
            outcome,
            stats: self.stats,
            summary: self.summary,
            warnings,
            trajectory: self.trajectory,
        }
    }

    fn integrate(&mut self, progress: &mut impl FnMut(f64)) -> Outcome {
        if let Some(outcome) = self.begin() {
            return outcome;
        }
        let settings = *self.settings;
        let (mut h, max_step) = match settings.integrator {
            Integrator::Rk4 { step } => (step, step),
            Integrator::DormandPrince {
                initial_step,
                max_step,
                ..
            } => (initial_step.min(max_step), max_step),
        };
        self.checkpoint = (self.t, self.p0.value);
        loop {
            let h_try = h.min(settings.t_final - self.t).min(max_step);
            let attempt = match settings.integrator {
                Integrator::Rk4 { .. } => self.rk4_step(h_try),
                Integrator::DormandPrince { rtol, atol, .. } => self.dp_step(h_try, rtol, atol),
            };
            match attempt {
                Attempt::Accepted(next) => h = next,
                Attempt::Retry(next) => {
                    h = next;
                    continue;
                }
                Attempt::Stop(outcome) => return outcome,
            }
            if let Some(outcome) = self.accept(h_try) {
                return outcome;
            }
            if self.stats.accepted_steps.is_multiple_of(PROGRESS_INTERVAL) {
                progress(self.t);
            }
            if let Some(outcome) = self.converged().or_else(|| self.stalled()) {
                return outcome;
            }
            if let Some(outcome) = self.limit() {
                return outcome;
            }
        }
    }

    /// Evaluates the initial state; the outcome if the run ends there.
    fn begin(&mut self) -> Option<Outcome> {
        let (k0, _) = self.k.split_first_mut().expect("seven stages");
        self.stats.gradient_evaluations += 1;
        self.p0 = match derivative(self.controller, &self.y0, &mut self.out, k0) {
            Ok(point) => point,
            Err(error) => return Some(Outcome::LeftDomain { time: 0.0, error }),
        };
        self.observe_state();
        if self.settings.recording == Recording::EveryStep {
            let sample = self.sample(0.0, &self.y0, self.p0, 0.0);
            self.trajectory.push(sample);
        }
        // A start inside waypoints' disks switches past them at once.
        while self.on_waypoint() && self.distance(&self.y0) <= self.target().radius {
            if let Err(error) = self.switch() {
                return Some(Outcome::LeftDomain { time: 0.0, error });
            }
        }
        if self.distance(&self.y0) <= self.scenario.target.radius {
            self.summary.arrival_time = Some(0.0);
            if !self.settings.continue_after_arrival {
                return Some(Outcome::Arrived { time: 0.0 });
            }
        }
        self.converged()
    }

    /// One RK4 step; a stage outside the domain ends the run.
    fn rk4_step(&mut self, h: f64) -> Attempt {
        if let Err(error) = self.try_step(RK4, h) {
            return Attempt::Stop(Outcome::LeftDomain {
                time: self.t,
                error,
            });
        }
        if self.rose(self.p0.value, self.p1.value) {
            self.stats.value_rises += 1;
        }
        Attempt::Accepted(h)
    }

    /// One DP attempt with its three guards: the domain, the error norm and the decrease of `L`.
    fn dp_step(&mut self, h: f64, rtol: f64, atol: f64) -> Attempt {
        let h_min = 16.0 * f64::EPSILON * self.t.abs().max(1.0);
        if let Err(error) = self.try_step(DP, h) {
            self.reject();
            self.stats.domain_rejections += 1;
            if h * 0.25 < h_min {
                return Attempt::Stop(Outcome::LeftDomain {
                    time: self.t,
                    error,
                });
            }
            return Attempt::Retry(h * 0.25);
        }
        let error = self.error_norm(h, rtol, atol);
        if !(error <= 1.0) {
            self.reject();
            let next = h / (error.powf(0.17) / 0.9).min(5.0);
            if !(next >= h_min) {
                return Attempt::Stop(Outcome::StepSizeUnderflow {
                    time: self.t,
                    step: h,
                });
            }
            return Attempt::Retry(next);
        }
        if self.rose(self.p0.value, self.p1.value) {
            self.reject();
            self.stats.rise_rejections += 1;
            if h * 0.5 < h_min {
                // No step, however small, lowers L measurably: L is stationary.
                return Attempt::Stop(self.stationary(StallReason::Stationary));
            }
            return Attempt::Retry(h * 0.5);
        }
        self.dense_output(h);
        Attempt::Accepted(self.next_step_size(h, error))
    }

    fn reject(&mut self) {
        self.stats.rejected_steps += 1;
        self.rejected_last = true;
    }

    /// Hairer's PI step control after an accepted DP step of size `h` with error norm `error`:
    /// the next step.
    fn next_step_size(&mut self, h: f64, error: f64) -> f64 {
        let factor = (error.powf(0.17) / self.previous_error.powf(0.04) / 0.9).clamp(0.1, 5.0);
        let mut next = h / factor;
        if self.rejected_last {
            next = next.min(h);
        }
        self.rejected_last = false;
        self.previous_error = error.max(1e-4);
        next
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

    /// The index of the stage that holds `f(y1)`.
    fn last_stage(&self) -> usize {
        match self.settings.integrator {
            Integrator::Rk4 { .. } => RK4.len(),
            Integrator::DormandPrince { .. } => DP.len(),
        }
    }

    /// Accepts the step `y0 → y1` of size `h`: arrival or a waypoint's entry, audit, recording,
    /// summary. A step in which the end effector enters a waypoint's disk, or the target's when
    /// the run stops on arrival, ends at the located entry. Returns the outcome if the run ends
    /// with this step.
    fn accept(&mut self, h: f64) -> Option<Outcome> {
        let last = self.last_stage();
        let t0 = self.t;
        let entry = self.entry_in_step(h, last);
        let waypoint = self.on_waypoint();
        let stop = entry.filter(|_| !waypoint && !self.settings.continue_after_arrival);
        let cut = if waypoint { entry } else { stop };
        let end = cut.and_then(|s| self.evaluate_end(h, last, s));
        let s_end = end.map_or(1.0, |(s, _)| s);
        let path = interpolant(&self.y0, &self.y1, &self.k, &self.dense, h, last);
        let y_end = if end.is_some() { &self.end_y } else { &self.y1 };
        self.audit.step(&path, t0, s_end, y_end);
        self.record_samples(h, last, t0 + s_end * h);
        if let Some((_, point)) = end {
            self.y1.copy_from_slice(&self.end_y);
            self.k[last].copy_from_slice(&self.end_dy);
            self.p1 = point;
        }
        std::mem::swap(&mut self.y0, &mut self.y1);
        let (first, rest) = self.k.split_first_mut().expect("seven stages");
        std::mem::swap(first, &mut rest[last - 1]);
        self.p0 = self.p1;
        self.t = t0 + s_end * h;
        self.last_step = h;
        self.stats.accepted_steps += 1;
        self.observe_state();
        if self.settings.recording == Recording::EveryStep {
            let sample = self.sample(self.t, &self.y0, self.p0, h);
            self.trajectory.push(sample);
        }
        if waypoint && entry.is_some() {
            if let Err(error) = self.switch() {
                return Some(Outcome::LeftDomain {
                    time: self.t,
                    error,
                });
            }
            return None;
        }
        stop.map(|_| Outcome::Arrived {
            time: self.summary.arrival_time.unwrap_or(self.t),
        })
    }

    /// Whether the current leg drives to a waypoint (not the target).
    fn on_waypoint(&self) -> bool {
        self.leg < self.scenario.waypoints.len()
    }

    /// The current leg's target.
    fn target(&self) -> &Target {
        self.scenario
            .waypoints
            .get(self.leg)
            .unwrap_or(&self.scenario.target)
    }

    /// Switches to the next leg at the accepted state `y0`: records the time, and evaluates the
    /// next controller there (`L` jumps; the barriers, and so the domain, are the same).
    fn switch(&mut self) -> Result<(), DomainError> {
        self.summary.waypoint_times.push(self.t);
        self.leg += 1;
        self.controller = &self.legs[self.leg];
        self.stats.gradient_evaluations += 1;
        let (k0, _) = self.k.split_first_mut().expect("seven stages");
        self.p0 = derivative(self.controller, &self.y0, &mut self.out, k0)?;
        self.checkpoint = (self.t, self.p0.value);
        self.candidate = None;
        // The step controller's memory belongs to the old vector field.
        self.previous_error = 1e-4;
        Ok(())
    }

    /// The fraction of the step at which the end effector first enters the current target's
    /// disk, if it does in this step; for the final target, only the first time (recorded as the
    /// arrival time).
    fn entry_in_step(&mut self, h: f64, last: usize) -> Option<f64> {
        let inside = self.distance(&self.y1) <= self.target().radius;
        let arrived = !self.on_waypoint() && self.summary.arrival_time.is_some();
        if arrived || !inside {
            return None;
        }
        let s = self.locate_entry(h, last);
        if !self.on_waypoint() {
            self.summary.arrival_time = Some(self.t + s * h);
        }
        Some(s)
    }

    /// The state at fraction `s` of the step, into `end_y`, with its point; `None` (the step then
    /// ends at `y1`) should the interpolant be outside the domain there.
    fn evaluate_end(&mut self, h: f64, last: usize, s: f64) -> Option<(f64, Point)> {
        interpolant(&self.y0, &self.y1, &self.k, &self.dense, h, last).at(s, &mut self.end_y);
        self.stats.sample_evaluations += 1;
        derivative(
            self.controller,
            &self.end_y,
            &mut self.out,
            &mut self.end_dy,
        )
        .ok()
        .map(|point| (s, point))
    }

    /// Records the samples due in the step from `t` up to `t_end`, from the interpolant.
    fn record_samples(&mut self, h: f64, last: usize, t_end: f64) {
        let Recording::Every(dt) = self.settings.recording else {
            return;
        };
        let t0 = self.t;
        while self.next_sample <= t_end {
            let s = ((self.next_sample - t0) / h).clamp(0.0, 1.0);
            interpolant(&self.y0, &self.y1, &self.k, &self.dense, h, last).at(s, &mut self.scratch);
            self.stats.sample_evaluations += 1;
            let evaluated = derivative(
                self.controller,
                &self.scratch,
                &mut self.out,
                &mut self.sample_dy,
            );
            let (t, y, point) = match evaluated {
                Ok(point) => (self.next_sample, &self.scratch, point),
                // Interpolation never reports a state outside the domain: fall back to the
                // nearer accepted state.
                Err(_) if s < 0.5 => (t0, &self.y0, self.p0),
                Err(_) => (t0 + h, &self.y1, self.p1),
            };
            let sample = self.sample(t, y, point, h);
            self.trajectory.push(sample);
            self.next_sample = dt * ((self.next_sample / dt).round() + 1.0);
        }
    }

    /// The fraction of the step at which the end effector first enters the current target's
    /// disk, by the Illinois variant of regula falsi on `distance² − r_τ²` along the interpolant.
    fn locate_entry(&mut self, h: f64, last: usize) -> f64 {
        let radius = self.target().radius;
        let g = |engine: &mut Self, s: f64| {
            interpolant(&engine.y0, &engine.y1, &engine.k, &engine.dense, h, last)
                .at(s, &mut engine.scratch);
            engine.distance(&engine.scratch).powi(2) - radius * radius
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

    /// Folds the accepted state `y0` into the summary's link minima.
    fn observe_state(&mut self) {
        let r = &self.y0[1..];
        for (&r, &r_max) in r.iter().zip(&self.scenario.arm.r_max) {
            self.summary.min_retraction = self.summary.min_retraction.min(r);
            self.summary.min_extension = self.summary.min_extension.min(r_max - r);
        }
    }

    /// `Converged` when `L` is small, or `|∇L|` is small inside the disk; `Stalled` when `|∇L|`
    /// is small outside it.
    fn converged(&self) -> Option<Outcome> {
        if self.p0.value <= self.settings.converged_value {
            return Some(Outcome::Converged { time: self.t });
        }
        (self.p0.gradient_norm <= self.settings.converged_gradient)
            .then(|| self.stationary(StallReason::GradientVanished))
    }

    /// Outside the disk, progress is judged at checkpoints one window apart: slow progress asks
    /// the Hessian for a verified local minimum (which ends the run at once), and `L` that hardly
    /// moved over the window is a stall, reported within two windows of its start.
    fn stalled(&mut self) -> Option<Outcome> {
        if self.t - self.checkpoint.0 < self.settings.stall_window {
            return None;
        }
        let (_, before) = self.checkpoint;
        let outside = self.distance(&self.y0) > self.target().radius;
        let decrease = before - self.p0.value;
        if outside
            && decrease <= self.settings.verify_below * before
            && let Some(minimum) = self.verified_minimum()
        {
            return Some(minimum);
        }
        if outside && decrease <= self.settings.stall_tolerance * before {
            return Some(self.stationary(StallReason::NoProgress));
        }
        self.checkpoint = (self.t, self.p0.value);
        None
    }

    /// [`Outcome::LocalMinimum`] once the Hessian has verified the same local minimum of the
    /// current leg's `L` at two checkpoints in a row, with the state in its basin at both and
    /// `L − L*` positive and shrinking between them (the flow approaching it, not passing by).
    fn verified_minimum(&mut self) -> Option<Outcome> {
        let previous = self.candidate.take();
        let found = self.minimum_here()?;
        let Outcome::LocalMinimum { value, point, .. } = &found else {
            return None;
        };
        let gap = self.p0.value - value;
        let confirmed = previous.filter(|(before, gap_before)| {
            let Outcome::LocalMinimum { point: p, .. } = before else {
                return false;
            };
            let same = (p.theta - point.theta).abs() <= 1e-6 * (1.0 + point.theta.abs())
                && (p.r.iter().zip(&point.r)).all(|(a, b)| (a - b).abs() <= 1e-6 * (1.0 + b.abs()));
            same && gap >= 0.0 && gap <= *gap_before
        });
        if confirmed.is_some() {
            return Some(found);
        }
        (gap >= 0.0).then(|| self.candidate = Some((found, gap)));
        None
    }

    /// The local minimum the Hessian verifies from the current state, if any.
    fn minimum_here(&mut self) -> Option<Outcome> {
        let tolerances = crate::analysis::Tolerances::default();
        let verdict = crate::analysis::verdict(self.controller, &self.y0, &tolerances).ok()?;
        self.stats.verifications += 1;
        let minimum = verdict.class == crate::analysis::Class::LocalMinimum && verdict.in_basin;
        let point = &verdict.critical.point;
        let mut eigenvalues: Vec<f64> = verdict.critical.eigenvalues.iter().copied().collect();
        eigenvalues.sort_by(f64::total_cmp);
        minimum.then(|| Outcome::LocalMinimum {
            time: self.t,
            point: JointState {
                theta: point[0],
                r: point[1..].to_vec(),
            },
            value: verdict.critical.value,
            eigenvalues,
            time_constant: verdict.time_constant.unwrap_or(f64::INFINITY),
        })
    }

    /// The time or step limit, if reached (an arrival already made is the outcome then).
    fn limit(&self) -> Option<Outcome> {
        let arrived = self
            .summary
            .arrival_time
            .map(|time| Outcome::Arrived { time });
        if self.t >= self.settings.t_final {
            return Some(arrived.unwrap_or(Outcome::TimeLimit { time: self.t }));
        }
        if self.stats.accepted_steps >= self.settings.max_steps {
            return Some(arrived.unwrap_or(Outcome::StepLimit {
                steps: self.stats.accepted_steps,
                time: self.t,
            }));
        }
        None
    }

    /// The outcome for a state where `L` no longer decreases.
    fn stationary(&self, reason: StallReason) -> Outcome {
        if !self.on_waypoint() && self.distance(&self.y0) <= self.scenario.target.radius {
            return Outcome::Converged { time: self.t };
        }
        Outcome::Stalled {
            time: self.t,
            state: JointState {
                theta: self.y0[0],
                r: self.y0[1..].to_vec(),
            },
            value: self.p0.value,
            gradient_norm: self.p0.gradient_norm,
            reason,
        }
    }

    /// The end effector's distance to the current target's centre at `y = (θ, r)`.
    fn distance(&self, y: &[f64]) -> f64 {
        let (x, y_end) = Pose::new(y[0], self.scenario.arm.base, &y[1..]).end_effector();
        let target = self.target();
        (x - target.a).hypot(y_end - target.b)
    }

    fn sample(&self, t: f64, y: &[f64], point: Point, step: f64) -> Sample {
        let scenario = self.scenario;
        let (theta, r) = (y[0], &y[1..]);
        let pose = Pose::new(theta, scenario.arm.base, r);
        let (x, y_end) = pose.end_effector();
        Sample {
            t,
            theta,
            r: r.to_vec(),
            x,
            y: y_end,
            value: point.value,
            l_dot: point.l_dot,
            clearance: (scenario.obstacles.iter())
                .map(|o| crate::geometry::arm_clearance(&pose, o, r).0)
                .collect(),
            step,
            leg: self.leg,
        }
    }
}
