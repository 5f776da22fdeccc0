//! The end conditions checked after each accepted step: convergence, a verified local minimum, a
//! stall, the time and step limits.

use super::Engine;
use crate::analysis::AnalysisError;
use crate::simulation::tableau::RK4_STABILITY;
use crate::simulation::{Integrator, Outcome, StallReason};
use crate::{DomainError, JointState};

impl Engine<'_> {
    /// `Converged` when `L` or `|∇L|` is small inside the target's disk; `Stalled` when `|∇L|`
    /// is small outside it, both measured in the scenario's own scale (see
    /// [`Settings::converged_value`](crate::simulation::Settings::converged_value)). A small `L`
    /// outside the disk ends nothing.
    pub(super) fn converged(&mut self) -> Option<Outcome> {
        let length = self.length;
        let at_target = self.at_target(&self.y0);
        if at_target && self.p0.value <= self.settings.converged_value * length * length {
            return Some(Outcome::Converged { time: self.t });
        }
        (self.p0.relative_gradient(length) <= self.settings.converged_gradient)
            .then(|| self.stationary(StallReason::GradientVanished))
    }

    /// Outside the disk, progress is judged at checkpoints one window apart: slow progress asks
    /// the Hessian for a verified local minimum (which ends the run at once), and `L` that hardly
    /// moved over the window is a stall, reported within two windows of its start, unless the
    /// Hessian verifies a local minimum there; or, if accepted steps in the window raised `L`,
    /// the integration's failure to follow the flow ([`Outcome::ValueRose`]), whatever the
    /// window's ends show of a cycle of the steps.
    pub(super) fn stalled(&mut self) -> Option<Outcome> {
        if self.t - self.checkpoint.0 < self.settings.stall_window {
            return None;
        }
        let (since, before) = self.checkpoint;
        let outside = !self.inside_leg(&self.y0);
        let decrease = before - self.p0.value;
        let still = outside && decrease <= self.settings.stall_tolerance * before;
        let slow = outside && decrease <= self.settings.verify_below * before;
        let verify = self.settings.verify_below > 0.0 && (slow || still);
        if verify && let Some(minimum) = self.verified_minimum(still) {
            return Some(minimum);
        }
        let rises = self.stats.value_rises - self.checkpoint_rises;
        if still && rises > 0 {
            return Some(Outcome::ValueRose {
                time: self.t,
                since,
                from: before,
                to: self.p0.value,
                rises,
            });
        }
        if still {
            let reason = self.saddle.unwrap_or(StallReason::NoProgress);
            return Some(self.stationary(reason));
        }
        self.start_window();
        None
    }

    /// [`Outcome::LocalMinimum`] once the Hessian has verified the same local minimum of the
    /// current leg's `L` at two checkpoints in a row, with the state passing the basin test at both and
    /// `L − L*` positive and shrinking between them (the flow approaching it, not passing by);
    /// or at one, when `L` stood still over the window before it (`still`): the flow has
    /// stopped in the basin. A quick approach (a time constant of 200 against a window of
    /// 2000) settles within one window, and read as a stall before.
    pub(super) fn verified_minimum(&mut self, still: bool) -> Option<Outcome> {
        let previous = self.candidate.take();
        let found = self.minimum_here()?;
        let Outcome::LocalMinimum {
            value,
            point,
            time_constant,
            ..
        } = &found
        else {
            return None;
        };
        if !self.approaches(*value, *time_constant) {
            return None;
        }
        let gap = self.p0.value - value;
        let confirmed = previous.filter(|(before, gap_before)| {
            let Outcome::LocalMinimum { point: p, .. } = before else {
                return false;
            };
            same_point(p, point, self.length) && gap >= 0.0 && gap <= *gap_before
        });
        if confirmed.is_some() || still {
            return Some(found);
        }
        (gap >= 0.0).then(|| self.candidate = Some((found, gap)));
        None
    }

    /// Whether `L` approached the minimum `value` over the last window as the flow does: the
    /// linearised flow closes at least `1 − e^{−2W/τ}` of the gap `L − L*` in a window `W`, so the
    /// run must have closed half of that, or be within the stall tolerance of `L*`. (A fixed
    /// point of a too-large RK4 step stands still 18 times above a minimum it never reaches,
    /// with the flow's time constant 22 against a window of 2000.)
    fn approaches(&self, value: f64, time_constant: f64) -> bool {
        let (start, before) = self.checkpoint;
        let closes = 1.0 - (-2.0 * (self.t - start) / time_constant).exp();
        self.settled_at(value) || before - self.p0.value >= 0.5 * closes * (before - value)
    }

    /// Whether `L` is within the stall tolerance of a minimum's `value`.
    fn settled_at(&self, value: f64) -> bool {
        self.p0.value - value <= self.settings.stall_tolerance * value.abs()
    }

    /// The local minimum the Hessian verifies from the current state, if any, and that the
    /// integrator can approach: an RK4 step past the stability limit of the minimum's fastest
    /// rate cycles around it instead (period two, `L` rising every other step, 6–10 % above the
    /// minimum's, with steps of 7.3 on the trapped paper-rp3 whose fastest rate is 0.478).
    pub(super) fn minimum_here(&mut self) -> Option<Outcome> {
        let tolerances = crate::analysis::Tolerances::default();
        self.saddle = None;
        let verdict = match crate::analysis::verdict(&self.controller, &self.y0, &tolerances) {
            Ok(verdict) => verdict,
            Err(
                AnalysisError::Domain(DomainError::HessianNotFinite)
                | AnalysisError::Underflow { .. },
            ) => {
                self.unverified_at.get_or_insert(self.t);
                return None;
            }
            Err(_) => return None,
        };
        self.stats.verifications += 1;
        if let crate::analysis::Class::Saddle {
            unstable_directions,
        } = verdict.class
        {
            let escape_time = 1.0 / -verdict.rates[0];
            let slow = escape_time.is_finite() && escape_time > self.settings.stall_window;
            self.saddle = slow.then_some(StallReason::BesideSaddle {
                unstable_directions,
                escape_time,
            });
        }
        let fastest = verdict.rates.iter().copied().fold(0.0, f64::max);
        let resolved = match self.settings.integrator {
            Integrator::Rk4 { step } => step * fastest <= RK4_STABILITY,
            Integrator::DormandPrince { .. } => true,
        };
        let minimum = verdict.class == crate::analysis::Class::LocalMinimum
            && verdict.passes_basin_test
            && resolved;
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

    /// The time or step limit, if reached (after an arrival, the run's outcome is the arrival:
    /// [`arrived_or`](Self::arrived_or)).
    pub(super) fn limit(&self) -> Option<Outcome> {
        if self.t >= self.settings.t_final {
            return Some(Outcome::TimeLimit { time: self.t });
        }
        if self.stats.accepted_steps >= self.settings.max_steps {
            return Some(Outcome::StepLimit {
                steps: self.stats.accepted_steps,
                time: self.t,
            });
        }
        None
    }

    /// The outcome for a state where `L` no longer decreases: a stall, unless the state is at the
    /// target, or at a local minimum that the Hessian verifies (where the gradient vanished, or
    /// no step lowers `L`; after no progress, [`stalled`](Self::stalled) has asked already).
    pub(super) fn stationary(&mut self, reason: StallReason) -> Outcome {
        if self.at_target(&self.y0) {
            return Outcome::Converged { time: self.t };
        }
        let asked = matches!(
            reason,
            StallReason::NoProgress | StallReason::BesideSaddle { .. }
        );
        if !asked && self.settings.verify_below > 0.0 {
            let minimum = self.minimum_here();
            if let Some(found @ Outcome::LocalMinimum { value, .. }) = minimum
                && self.settled_at(value)
            {
                return found;
            }
        }
        Outcome::Stalled {
            time: self.t,
            state: JointState {
                theta: self.y0[0],
                r: self.y0[1..].to_vec(),
            },
            value: self.p0.value,
            gradient_norm: self.p0.gradient_norm(),
            reason,
        }
    }
}

/// Whether two minima found at consecutive checkpoints are one: `θ` within a relative `1e-6`,
/// and each `r_k` within `1e-6` of the arm's `length`, the scale its links are measured in.
fn same_point(a: &JointState, b: &JointState, length: f64) -> bool {
    const SAME: f64 = 1e-6;
    (a.theta - b.theta).abs() <= SAME * (1.0 + b.theta.abs())
        && (a.r.iter().zip(&b.r)).all(|(x, y)| (x - y).abs() <= SAME * length)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same pair of points, at lengths scaled by 1e-3, 1 and 1e3, is one point or two alike:
    /// the tolerance on `r` follows the arm's length, not an absolute `1e-6`.
    #[test]
    fn same_point_is_judged_in_the_arms_scale() {
        let point = |r: f64| JointState {
            theta: 0.5,
            r: vec![r],
        };
        for scale in [1e-3, 1.0, 1e3] {
            let length = 6.5 * scale;
            let (near, far) = (1.0 + 1e-7, 1.0 + 1e-4);
            let at = |r: f64| point(r * scale);
            assert!(same_point(&at(near), &at(1.0), length), "scale {scale}");
            assert!(!same_point(&at(far), &at(1.0), length), "scale {scale}");
        }
    }
}
