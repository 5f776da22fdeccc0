//! TEMPORARY stand-in for `lbcs::simulation` (planned API) until it lands: fixed-step RK4 only.
#![allow(dead_code)]

use lbcs::{DomainError, DynController, JointState, Pose, Scenario, ScenarioError};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    Rk4 { step: f64 },
    DormandPrince { rtol: f64, atol: f64, initial_step: f64, max_step: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Recording {
    Nothing,
    Every(f64),
    EveryStep,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub integrator: Integrator,
    pub t_final: f64,
    pub max_steps: u64,
    pub recording: Recording,
    pub continue_after_arrival: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            integrator: Integrator::DormandPrince { rtol: 1e-8, atol: 1e-10, initial_step: 1.0, max_step: 50.0 },
            t_final: 30000.0,
            max_steps: 1_000_000,
            recording: Recording::Every(10.0),
            continue_after_arrival: false,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Arrived { time: f64 },
    Converged { time: f64 },
    LocalMinimum { time: f64, theta: f64, r: Vec<f64>, value: f64, gradient_norm: f64 },
    StepLimit { steps: u64, time: f64 },
    TimeLimit { time: f64 },
    LeftDomain { time: f64, error: DomainError },
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub gradient_evaluations: u64,
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub value_rises: u64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub arrival_time: Option<f64>,
    pub final_state: JointState,
    pub final_value: f64,
    pub final_distance: f64,
    pub min_clearance: Vec<f64>,
    pub min_retraction: f64,
    pub min_extension: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub theta: f64,
    pub r: Vec<f64>,
    pub x: f64,
    pub y: f64,
    pub value: f64,
    pub l_dot: f64,
    pub clearance: Vec<f64>,
    pub step: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub outcome: Outcome,
    pub stats: Stats,
    pub summary: Summary,
    pub trajectory: Vec<Sample>,
}

pub fn simulate_with(
    scenario: &Scenario,
    settings: &Settings,
    mut progress: impl FnMut(f64),
) -> Result<Run, ScenarioError> {
    let controller = DynController::new(scenario)?;
    let h = match settings.integrator {
        Integrator::Rk4 { step } => step,
        Integrator::DormandPrince { max_step, .. } => max_step.min(2.0),
    };
    let n = scenario.links();
    let mut q: Vec<f64> = std::iter::once(scenario.initial.theta).chain(scenario.initial.r.iter().copied()).collect();
    let mut stats = Stats::default();
    let mut out = controller.output();
    let mut f = |q: &[f64], stats: &mut Stats| -> Result<(Vec<f64>, f64, f64), DomainError> {
        stats.gradient_evaluations += 1;
        controller.control_into(q[0], &q[1..], &mut out)?;
        Ok((std::iter::once(out.scalars.omega).chain(out.v.iter().copied()).collect(), out.scalars.value, out.scalars.l_dot))
    };
    let sample = |t: f64, q: &[f64], value: f64, l_dot: f64| {
        let pose = Pose::new(q[0], scenario.arm.base, &q[1..]);
        let (x, y) = pose.end_effector();
        Sample {
            t, theta: q[0], r: q[1..].to_vec(), x, y, value, l_dot,
            clearance: scenario.obstacles.iter().map(|o| lbcs::model::obstacle_clearance(&pose, o, scenario.coverage)).collect(),
            step: h,
        }
    };
    let mut t = 0.0;
    let mut trajectory = Vec::new();
    let mut next_record = 0.0;
    let mut arrival = None;
    let mut min_clearance = vec![f64::INFINITY; scenario.obstacles.len()];
    let (mut min_s, mut min_q) = (f64::INFINITY, f64::INFINITY);
    let outcome = loop {
        let (k1, value, l_dot) = match f(&q, &mut stats) { Ok(v) => v, Err(error) => break Outcome::LeftDomain { time: t, error } };
        let s = sample(t, &q, value, l_dot);
        for (m, c) in min_clearance.iter_mut().zip(&s.clearance) { *m = m.min(*c); }
        for (k, &r) in q[1..].iter().enumerate() { min_s = min_s.min(r); min_q = min_q.min(scenario.arm.r_max[k] - r); }
        let d = (s.x - scenario.target.a).hypot(s.y - scenario.target.b);
        let record = match settings.recording { Recording::Nothing => false, Recording::EveryStep => true, Recording::Every(dt) => t >= next_record - 1e-9 };
        if record { trajectory.push(s); if let Recording::Every(dt) = settings.recording { next_record += dt; } }
        if d < scenario.target.radius && arrival.is_none() {
            arrival = Some(t);
            if !settings.continue_after_arrival { if !record { trajectory.push(sample(t, &q, value, l_dot)); } break Outcome::Arrived { time: t }; }
        }
        if t >= settings.t_final { break Outcome::TimeLimit { time: t }; }
        if stats.accepted_steps >= settings.max_steps { break Outcome::StepLimit { steps: stats.accepted_steps, time: t }; }
        progress(t);
        let add = |a: &[f64], k: &[f64], c: f64| -> Vec<f64> { a.iter().zip(k).map(|(a, k)| a + c * k).collect() };
        let step = (|| -> Result<Vec<f64>, DomainError> {
            let k2 = f(&add(&q, &k1, h / 2.0), &mut stats)?.0;
            let k3 = f(&add(&q, &k2, h / 2.0), &mut stats)?.0;
            let k4 = f(&add(&q, &k3, h), &mut stats)?.0;
            Ok((0..=n).map(|i| q[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])).collect())
        })();
        match step { Ok(next) => q = next, Err(error) => break Outcome::LeftDomain { time: t, error } }
        t += h;
        stats.accepted_steps += 1;
    };
    let pose = Pose::new(q[0], scenario.arm.base, &q[1..]);
    let (x, y) = pose.end_effector();
    Ok(Run {
        outcome,
        summary: Summary {
            arrival_time: arrival,
            final_value: controller.value(q[0], &q[1..]).unwrap_or(f64::NAN),
            final_state: JointState { theta: q[0], r: q[1..].to_vec() },
            final_distance: (x - scenario.target.a).hypot(y - scenario.target.b),
            min_clearance,
            min_retraction: min_s,
            min_extension: min_q,
        },
        stats,
        trajectory,
    })
}
