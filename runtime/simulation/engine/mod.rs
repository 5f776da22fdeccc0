//! The explicit Runge–Kutta engine that both integrators share: steps, step control, arrival,
//! recording, the physical audit and the end conditions. The step control is in [`steps`], the
//! end conditions in [`ends`], the entry into a leg's disk in [`entry`].

mod ends;
mod entry;
mod steps;

use crate::simulation::audit::Audit;
use crate::simulation::interpolant::Interpolant;
use crate::simulation::{
    BeyondTravel, Integrator, MIN_RECORDED_SAMPLES, Outcome, Recording, Run, Sample, Settings,
    StallReason, Stats, Summary,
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
    /// `|∂L/∂θ|` and `|(∂L/∂r_k)_k|`, apart: they scale differently with the unit of length.
    theta_partial: f64,
    link_partials: f64,
}

impl Point {
    /// `|∇L|`, by `(θ, r)`.
    fn gradient_norm(&self) -> f64 {
        self.theta_partial.hypot(self.link_partials)
    }

    /// `|∇L|` by `(θ, r/ℓ)` over `L`: both partials in the units of `L`, so that it is the same
    /// number for an arm and its copy in another unit of length, or with every gain scaled.
    fn relative_gradient(&self, length: f64) -> f64 {
        self.theta_partial.hypot(length * self.link_partials) / self.value
    }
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
    Ok(Point {
        value: out.scalars.value,
        l_dot: out.scalars.l_dot,
        theta_partial: out.scalars.d_theta.abs(),
        link_partials: crate::analysis::stable_norm(&out.d_r),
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
    /// The current leg of the route (the waypoints, then the target), and its controller.
    leg: usize,
    controller: DynController,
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
    /// The arm's length `l + Σ r_k,max`, the scale of the convergence tests.
    length: f64,
    /// DP's PI controller memory (Hairer): the previous accepted error, and whether the last try
    /// was rejected (then the step may not grow).
    previous_error: f64,
    rejected_last: bool,
    /// The time and `L` at the last stall checkpoint, and the accepted steps that had raised `L`
    /// by then.
    checkpoint: (f64, f64),
    checkpoint_rises: u64,
    /// A slow saddle the Hessian found at the last verification, as the reason a stall there
    /// would give.
    saddle: Option<StallReason>,
    /// A local minimum the Hessian verified at the last checkpoint, awaiting confirmation at the
    /// next: the outcome it would be, and `L − L*` then.
    candidate: Option<(Outcome, f64)>,
    /// The first time the Hessian overflowed where a local minimum was to be verified: the run
    /// cannot end as a verified one, and says so in a warning.
    unverified_at: Option<f64>,
}

impl<'a> Engine<'a> {
    pub fn new(scenario: &'a Scenario, controller: DynController, settings: &'a Settings) -> Self {
        let m = scenario.links() + 1;
        let mut y0 = Vec::with_capacity(m);
        y0.push(scenario.initial.theta);
        y0.extend_from_slice(&scenario.initial.r);
        let length = scenario.arm.length();
        let scale = length + scenario.target.a.abs() + scenario.target.b.abs();
        // `Settings::check_memory` bounded the samples; reserve at most a million up front.
        let reserve = settings.max_samples().min((1 << 20) as f64) as usize;
        Engine {
            scenario,
            leg: 0,
            out: controller.output(),
            controller,
            settings,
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
                beyond_travel: None,
            },
            audit: Audit::new(scenario, &y0),
            trajectory: Vec::with_capacity(reserve),
            next_sample: 0.0,
            last_step: 0.0,
            rounding: 64.0 * f64::EPSILON * scale,
            length,
            previous_error: 1e-4,
            rejected_last: false,
            checkpoint: (0.0, f64::NAN),
            checkpoint_rises: 0,
            saddle: None,
            candidate: None,
            unverified_at: None,
            y0,
        }
    }

    /// A warning if the recording every `Δt` holds fewer than [`MIN_RECORDED_SAMPLES`] samples
    /// of a run that took more steps than that: its path is not in the recording.
    fn sparse_recording(&self) -> Option<ScenarioWarning> {
        let (samples, steps) = (self.trajectory.len(), self.stats.accepted_steps);
        match self.settings.recording {
            Recording::Every(record_every)
                if samples < MIN_RECORDED_SAMPLES && steps > samples as u64 =>
            {
                Some(ScenarioWarning::SparseRecording {
                    record_every,
                    duration: self.t,
                    samples,
                    steps,
                })
            }
            _ => None,
        }
    }

    /// Starts a stall window at the current state.
    fn start_window(&mut self) {
        self.checkpoint = (self.t, self.p0.value);
        self.checkpoint_rises = self.stats.value_rises;
    }

    /// A run that continued after its arrival has arrived, whatever ended it later short of a
    /// failure: a stall or a local minimum outside the disk, a time or step limit. That it left
    /// the disk is a warning ([`left_target`](Self::left_target)).
    fn arrived_or(&self, outcome: Outcome) -> Outcome {
        match (self.summary.arrival_time, &outcome) {
            (
                Some(time),
                Outcome::Stalled { .. }
                | Outcome::LocalMinimum { .. }
                | Outcome::TimeLimit { .. }
                | Outcome::StepLimit { .. },
            ) => Outcome::Arrived { time },
            _ => outcome,
        }
    }

    /// A warning if the end effector, having arrived, ended the run outside the target's disk.
    fn left_target(&self) -> Option<ScenarioWarning> {
        let arrival = self
            .summary
            .arrival_time
            .filter(|_| self.settings.continue_after_arrival)?;
        let (distance, radius) = (self.summary.final_distance, self.scenario.target.radius);
        (distance > radius).then_some(ScenarioWarning::LeftTargetAfterArrival {
            arrival,
            time: self.summary.final_time,
            distance,
            radius,
        })
    }

    /// A warning if `L` rose on accepted steps (RK4's: Dormand–Prince rejects such steps).
    fn rising_steps(&self) -> Option<ScenarioWarning> {
        let (rises, steps) = (self.stats.value_rises, self.stats.accepted_steps);
        match self.settings.integrator {
            Integrator::Rk4 { step } if rises > 0 => {
                Some(ScenarioWarning::RisingSteps { step, rises, steps })
            }
            _ => None,
        }
    }

    /// Counts an accepted RK4 step that raised `L`, up to its cut at an entry: the rest of the
    /// step was never the path. (Dormand–Prince rejects such steps.)
    fn count_rise(&mut self) {
        if matches!(self.settings.integrator, Integrator::Rk4 { .. })
            && self.rose(self.p0.value, self.p1.value)
        {
            self.stats.value_rises += 1;
        }
    }

    /// Whether `L` rose from `before` to `after` beyond rounding.
    fn rose(&self, before: f64, after: f64) -> bool {
        after > before + self.settings.value_rise_tolerance * before + self.rounding * before.sqrt()
    }

    pub fn run(mut self, mut warnings: Vec<ScenarioWarning>, mut progress: impl FnMut(f64)) -> Run {
        let outcome = self.integrate(&mut progress);
        let outcome = self.arrived_or(outcome);
        let (theta, r) = (self.y0[0], self.y0[1..].to_vec());
        self.audit.finish(self.t);
        // The final state is always recorded, unless it was the last sample.
        if self.settings.recording != Recording::Nothing
            && self.trajectory.last().is_none_or(|s| s.t < self.t)
        {
            let sample = self.sample(self.t, &self.y0, Some(self.p0), self.last_step);
            self.record(sample);
        }
        let summary = &mut self.summary;
        summary.final_time = self.t;
        summary.final_value = self.p0.value;
        summary.final_distance = crate::geometry::distance_to_target(self.scenario, theta, &r);
        summary.final_state = JointState { theta, r };
        summary.min_clearance = std::mem::take(&mut self.audit.min);
        summary.collisions = std::mem::take(&mut self.audit.collisions);
        summary.collisions_dropped = self.audit.dropped;
        self.stats.audit_samples = self.audit.samples;
        warnings.extend(self.sparse_recording());
        warnings.extend(
            (self.unverified_at).map(|time| ScenarioWarning::MinimumNotVerifiable { time }),
        );
        warnings.extend(self.left_target());
        warnings.extend(self.rising_steps());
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
        self.start_window();
        loop {
            let h_try = self.step_towards_final(h.min(max_step));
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

    /// The next step, of at most `h`, up to `t_final`. A remainder beyond `h` by no more than
    /// the rounding the clock has gathered (`2·steps·ε` relative: a sum of `k` steps of 0.1
    /// falls short of `k/10`) is taken in this step, not left for a sliver that the step limit
    /// may not allow: `max_steps = t_final/step` reaches `t_final`, as
    /// [`Settings::warnings`](crate::simulation::Settings::warnings) counts. The step grows by
    /// at most `h/64`, so that a huge `t_final` cannot turn this into a long step.
    fn step_towards_final(&self, h: f64) -> f64 {
        let remaining = self.settings.t_final - self.t;
        let steps = (self.stats.accepted_steps + 1) as f64;
        let rounding = 2.0 * steps * f64::EPSILON * self.settings.t_final;
        if remaining - h <= rounding.min(h / 64.0) {
            remaining
        } else {
            h
        }
    }

    /// Evaluates the initial state; the outcome if the run ends there.
    fn begin(&mut self) -> Option<Outcome> {
        let (k0, _) = self.k.split_first_mut().expect("seven stages");
        self.stats.gradient_evaluations += 1;
        self.p0 = match derivative(&self.controller, &self.y0, &mut self.out, k0) {
            Ok(point) => point,
            Err(error) => return Some(Outcome::LeftDomain { time: 0.0, error }),
        };
        self.observe_state();
        if self.settings.recording == Recording::EveryStep {
            let sample = self.sample(0.0, &self.y0, Some(self.p0), 0.0);
            self.record(sample);
        }
        // A start inside waypoints' disks switches past them at once.
        if let Err(error) = self.switch_past_reached() {
            return Some(Outcome::LeftDomain { time: 0.0, error });
        }
        if let Some(arrived) = self.arrival_here() {
            return Some(arrived);
        }
        self.converged()
    }

    /// The arrival at the accepted state, if it is in the target's disk with every waypoint
    /// reached and the run has not arrived yet (a start there, or a switch to the last leg
    /// inside it): recorded, and the outcome unless the run continues after arrival.
    fn arrival_here(&mut self) -> Option<Outcome> {
        if self.summary.arrival_time.is_some() || !self.at_target(&self.y0) {
            return None;
        }
        self.summary.arrival_time = Some(self.t);
        (!self.settings.continue_after_arrival).then_some(Outcome::Arrived { time: self.t })
    }

    /// Accepts the step `y0 → y1` of size `h`: arrival or a waypoint's entry, audit, recording,
    /// summary. A step in which the end effector enters a waypoint's disk, or the target's when
    /// the run stops on arrival, ends at the located entry. Returns the outcome if the run ends
    /// with this step.
    fn accept(&mut self, h: f64) -> Option<Outcome> {
        let last = self.last_stage();
        let t0 = self.t;
        self.audit.begin_step(&interpolant(
            &self.y0,
            &self.y1,
            &self.k,
            &self.dense,
            h,
            last,
        ));
        let entry::StepEnd { entry, end } = self.step_end(h, last);
        let waypoint = self.on_waypoint();
        let stop = entry.filter(|_| !waypoint && !self.settings.continue_after_arrival);
        let s_end = end.map_or(1.0, |(s, _)| s);
        let path = interpolant(&self.y0, &self.y1, &self.k, &self.dense, h, last);
        let y_end = if end.is_some() { &self.end_y } else { &self.y1 };
        self.audit.step(&path, t0, s_end, y_end);
        fold_link_ranges(
            &mut self.summary,
            &path,
            s_end,
            &self.scenario.arm.r_max,
            (t0, h),
        );
        self.record_samples(h, last, t0 + s_end * h);
        if let Some((_, point)) = end {
            self.y1.copy_from_slice(&self.end_y);
            self.k[last].copy_from_slice(&self.end_dy);
            self.p1 = point;
        }
        self.count_rise();
        std::mem::swap(&mut self.y0, &mut self.y1);
        let (first, rest) = self.k.split_first_mut().expect("seven stages");
        std::mem::swap(first, &mut rest[last - 1]);
        self.p0 = self.p1;
        self.t = t0 + s_end * h;
        self.last_step = h;
        self.stats.accepted_steps += 1;
        self.observe_state();
        if self.settings.recording == Recording::EveryStep {
            let sample = self.sample(self.t, &self.y0, Some(self.p0), h);
            self.record(sample);
        }
        if waypoint && entry.is_some() {
            if let Err(error) = self.switch().and_then(|()| self.switch_past_reached()) {
                return Some(Outcome::LeftDomain {
                    time: self.t,
                    error,
                });
            }
            return self.arrival_here();
        }
        stop.map(|_| Outcome::Arrived {
            time: self.summary.arrival_time.unwrap_or(self.t),
        })
    }

    /// Whether the current leg drives to a waypoint (not the target).
    fn on_waypoint(&self) -> bool {
        self.leg < self.scenario.waypoints.len()
    }

    /// Whether the end effector at `y` is inside the current leg's disk (a waypoint's while one
    /// is ahead, else the target's).
    fn inside_leg(&self, y: &[f64]) -> bool {
        self.target().holds(self.scenario.arm.base, y[0], &y[1..])
    }

    /// Whether the end effector at `y` is in the target's disk, every waypoint reached.
    fn at_target(&self, y: &[f64]) -> bool {
        !self.on_waypoint() && self.inside_leg(y)
    }

    /// The current leg's target.
    fn target(&self) -> &Target {
        self.scenario
            .waypoints
            .get(self.leg)
            .unwrap_or(&self.scenario.target)
    }

    /// Switches past every waypoint ahead whose disk already holds the accepted state (overlapping
    /// disks, or a start inside them), as [`Scenario::starting_leg`] counts them: each such leg
    /// would otherwise take one step under its controller before its entry at the step's start.
    fn switch_past_reached(&mut self) -> Result<(), DomainError> {
        while self.on_waypoint() && self.inside_leg(&self.y0) {
            self.switch()?;
        }
        Ok(())
    }

    /// Switches to the next leg at the accepted state `y0`: records the time, and evaluates the
    /// next controller there (`L` jumps; the barriers, and so the domain, are the same).
    fn switch(&mut self) -> Result<(), DomainError> {
        self.summary.waypoint_times.push(self.t);
        self.leg += 1;
        self.controller = self.controller.with_target(self.target());
        self.stats.gradient_evaluations += 1;
        let (k0, _) = self.k.split_first_mut().expect("seven stages");
        self.p0 = derivative(&self.controller, &self.y0, &mut self.out, k0)?;
        self.start_window();
        self.candidate = None;
        // The step controller's memory belongs to the old vector field.
        self.previous_error = 1e-4;
        Ok(())
    }

    /// Records the samples due in the step from `t` up to `t_end`, from the interpolant: each
    /// at its own time, the state the interpolant gives, with `L` where that state is inside the
    /// model's domain.
    fn record_samples(&mut self, h: f64, last: usize, t_end: f64) {
        let Recording::Every(dt) = self.settings.recording else {
            return;
        };
        let t0 = self.t;
        while self.next_sample <= t_end {
            let s = ((self.next_sample - t0) / h).clamp(0.0, 1.0);
            interpolant(&self.y0, &self.y1, &self.k, &self.dense, h, last).at(s, &mut self.scratch);
            self.stats.sample_evaluations += 1;
            let point = derivative(
                &self.controller,
                &self.scratch,
                &mut self.out,
                &mut self.sample_dy,
            );
            let sample = self.sample(self.next_sample, &self.scratch, point.ok(), h);
            self.record(sample);
            self.next_sample = dt * ((self.next_sample / dt).round() + 1.0);
        }
    }

    /// Keeps `sample` in the trajectory, and folds it into the summary's minima, which so hold
    /// for every sample the trajectory shows.
    fn record(&mut self, sample: Sample) {
        fold_link_slack(
            &mut self.summary,
            &sample.r,
            &self.scenario.arm.r_max,
            sample.t,
        );
        self.audit.observe(sample.t, sample.theta, &sample.r);
        self.trajectory.push(sample);
    }

    /// Folds the accepted state `y0` into the summary's link minima.
    fn observe_state(&mut self) {
        fold_link_slack(
            &mut self.summary,
            &self.y0[1..],
            &self.scenario.arm.r_max,
            self.t,
        );
    }

    /// The end effector's distance to the current target's centre at `y = (θ, r)`.
    fn distance(&self, y: &[f64]) -> f64 {
        crate::geometry::distance_to(self.target(), self.scenario.arm.base, y[0], &y[1..])
    }

    /// The sample of state `y` at time `t`, with `point`'s `L` and `L̇` if `y` is inside the
    /// model's domain.
    fn sample(&self, t: f64, y: &[f64], point: Option<Point>, step: f64) -> Sample {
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
            value: point.map(|p| p.value),
            l_dot: point.map(|p| p.l_dot),
            clearance: (scenario.obstacles.iter())
                .map(|o| crate::geometry::arm_clearance(&pose, o, r).0)
                .collect(),
            step,
            leg: self.leg,
        }
    }
}

/// Folds extensions `r` at time `t` (an accepted state, or a sample on the path) into the
/// summary's link minima. A sample at or past a limit that its step's range missed by rounding
/// is the path beyond the travel all the same.
fn fold_link_slack(summary: &mut Summary, r: &[f64], r_max: &[f64], t: f64) {
    let mut beyond = None;
    for (link, (&r, &r_max)) in r.iter().zip(r_max).enumerate() {
        fold_extension(summary, &mut beyond, link, (t, r), r_max);
    }
    summary.beyond_travel = summary.beyond_travel.or(beyond.map(|(_, b)| b));
}

/// Folds each link's least and greatest extension over the step `path` from `t0` of size `h`, up
/// to `s_end`, into the summary's minima; and records the step's furthest point beyond a limit
/// if it is the first such step. A link that is monotone over the step (its extremes are the
/// accepted states at its ends, folded as they are accepted), or whose
/// [`Interpolant::loose_range`] can change neither minimum, is passed over.
fn fold_link_ranges(
    summary: &mut Summary,
    path: &Interpolant<'_>,
    s_end: f64,
    r_max: &[f64],
    (t0, h): (f64, f64),
) {
    let mut beyond = None;
    for (link, &r_max) in r_max.iter().enumerate() {
        // The state is (θ, r_0, r_1, …).
        let (within_low, within_high) = path.loose_range(link + 1);
        let unchanged =
            within_low > summary.min_retraction && r_max - within_high > summary.min_extension;
        if unchanged || path.monotone(link + 1) {
            continue;
        }
        for (s, r) in path.range(link + 1, s_end) {
            fold_extension(summary, &mut beyond, link, (t0 + s * h, r), r_max);
        }
    }
    summary.beyond_travel = summary.beyond_travel.or(beyond.map(|(_, b)| b));
}

/// Folds link `link`'s extension `r` at `time` into the summary's minima, and into `beyond`, with
/// how far past, if it is at or past a limit and further than `beyond` holds.
fn fold_extension(
    summary: &mut Summary,
    beyond: &mut Option<(f64, BeyondTravel)>,
    link: usize,
    (time, r): (f64, f64),
    r_max: f64,
) {
    summary.min_retraction = summary.min_retraction.min(r);
    summary.min_extension = summary.min_extension.min(r_max - r);
    let past = (-r).max(r - r_max);
    let inside = r > 0.0 && r < r_max;
    if !inside && beyond.is_none_or(|(furthest, _)| past > furthest) {
        *beyond = Some((
            past,
            BeyondTravel {
                link,
                time,
                r,
                r_max,
            },
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tolerance that no step the clock resolves can meet ends the run as an underflow, at
    /// the time and step it reached, instead of retrying ever shorter steps. Far along the
    /// clock (t = 1e300, where the shortest step is 16·ε·t ≈ 3.6e285), a unit step at a
    /// tolerance of 1e-14 fails, and the shorter step it asks for is below that.
    #[test]
    fn a_failed_step_below_the_clocks_resolution_is_an_underflow() {
        let scenario = crate::builtin("paper-rp3").expect("a built-in");
        let (rtol, atol) = (1e-14, 1e-300);
        let settings = Settings {
            integrator: Integrator::DormandPrince {
                rtol,
                atol,
                initial_step: 1.0,
                max_step: 1.0,
            },
            ..Settings::default()
        };
        let controller = scenario.controller().expect("a valid scenario");
        let mut engine = Engine::new(&scenario, controller, &settings);
        assert!(engine.begin().is_none(), "the run goes on from its start");
        engine.t = 1e300;
        let attempt = engine.dp_step(1.0, rtol, atol);
        assert!(
            matches!(
                attempt,
                Attempt::Stop(Outcome::StepSizeUnderflow {
                    time: 1e300,
                    step: 1.0
                })
            ),
            "{:?}",
            match attempt {
                Attempt::Stop(outcome) => format!("{outcome:?}"),
                Attempt::Accepted(h) => format!("accepted, next {h}"),
                Attempt::Retry(h) => format!("retry with {h}"),
            }
        );
        assert_eq!(engine.stats.rejected_steps, 1);
    }
}
