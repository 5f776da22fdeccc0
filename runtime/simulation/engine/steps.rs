//! One step of either integrator, its guards and DP's step-size control.

use super::{Attempt, Engine, derivative};
use crate::DomainError;
use crate::simulation::tableau::{DP, DP_DENSE, DP_ERROR, RK4};
use crate::simulation::{Integrator, Outcome, StallReason};

impl Engine<'_> {
    /// One RK4 step; a stage outside the domain ends the run.
    pub(super) fn rk4_step(&mut self, h: f64) -> Attempt {
        if let Err(error) = self.try_step(RK4, h) {
            return Attempt::Stop(Outcome::LeftDomain {
                time: self.t,
                error,
            });
        }
        Attempt::Accepted(h)
    }

    /// One DP attempt with its three guards: the domain, the error norm and the decrease of `L`.
    pub(super) fn dp_step(&mut self, h: f64, rtol: f64, atol: f64) -> Attempt {
        // The resolution of the time, in the scenario's own unit: at t = 0 a step may be as
        // short as the dynamics ask (a start 1e-9 from a barrier needs steps near 1e-22); |t| is
        // taken as at least the smallest normal, so that the step never reaches 0.
        let h_min = 16.0 * f64::EPSILON * self.t.abs().max(f64::MIN_POSITIVE);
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

    pub(super) fn reject(&mut self) {
        self.stats.rejected_steps += 1;
        self.rejected_last = true;
    }

    /// Hairer's PI step control after an accepted DP step of size `h` with error norm `error`:
    /// the next step.
    pub(super) fn next_step_size(&mut self, h: f64, error: f64) -> f64 {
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
    pub(super) fn try_step(&mut self, tableau: &[&[f64]], h: f64) -> Result<(), DomainError> {
        for (s, row) in tableau.iter().enumerate() {
            let (done, rest) = self.k.split_at_mut(s + 1);
            for (i, arg) in self.scratch.iter_mut().enumerate() {
                *arg = self.y0[i] + h * row.iter().zip(&*done).map(|(a, k)| a * k[i]).sum::<f64>();
            }
            self.stats.gradient_evaluations += 1;
            let point = derivative(&self.controller, &self.scratch, &mut self.out, &mut rest[0])?;
            if s + 1 == tableau.len() {
                self.p1 = point;
                self.y1.copy_from_slice(&self.scratch);
            }
        }
        Ok(())
    }

    /// DP's error norm: the RMS of the local error scaled by `atol + rtol·|y|`.
    pub(super) fn error_norm(&self, h: f64, rtol: f64, atol: f64) -> f64 {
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

    pub(super) fn dense_output(&mut self, h: f64) {
        for (i, d) in self.dense.iter_mut().enumerate() {
            *d = h * DP_DENSE
                .iter()
                .zip(&self.k)
                .map(|(w, k)| w * k[i])
                .sum::<f64>();
        }
    }

    /// The index of the stage that holds `f(y1)`.
    pub(super) fn last_stage(&self) -> usize {
        match self.settings.integrator {
            Integrator::Rk4 { .. } => RK4.len(),
            Integrator::DormandPrince { .. } => DP.len(),
        }
    }
}
