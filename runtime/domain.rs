//! The domain of `L`: its parameters ([`Model`]) and the checks that a state lies inside
//! `S_k > 0, Q_k > 0, W_i > 0`, which every evaluation runs before it computes anything.
//!
//! The controllers' hot path runs `check_links` before the generated kernel and
//! `check_clearance` on each obstacle kernel's `W_i`; the reference
//! checks a whole state straight from the model ([`Model::check_domain`]). A state outside the
//! domain is a [`DomainError`] that names the barrier it crosses, never a NaN.

use crate::{Coverage, DomainError, Globals, Link, Obstacle, Pose};

/// The parameters of `L`, borrowed: what every evaluation of the model needs besides the state.
#[derive(Clone, Copy, Debug)]
pub struct Model<'a> {
    /// Per-link limits and barrier gains.
    pub links: &'a [Link<f64>],
    /// Base link, `α` and the target centre.
    pub globals: &'a Globals<f64>,
    /// The obstacles.
    pub obstacles: &'a [Obstacle<f64>],
    /// Which part of the arm the obstacle terms protect.
    pub coverage: Coverage,
}

/// Checks `0 < r_k < r_k,max` for every link and that θ is finite.
///
/// The happy path is one branch; the diagnosis runs only on failure.
#[inline(always)]
pub(crate) fn check_links(theta: f64, r: &[f64], links: &[Link<f64>]) -> Result<(), DomainError> {
    let inside = r
        .iter()
        .zip(links)
        .fold(theta.is_finite(), |inside, (&r, link)| {
            let (retraction, extension) = lbcs_model::link_slack(r, link);
            inside & (retraction > 0.0) & (extension > 0.0)
        });
    if inside {
        Ok(())
    } else {
        Err(diagnose_links(theta, r, links))
    }
}

#[cold]
#[inline(never)]
fn diagnose_links(theta: f64, r: &[f64], links: &[Link<f64>]) -> DomainError {
    if !theta.is_finite() {
        return DomainError::Angle { theta };
    }
    for (link, (&r, l)) in r.iter().zip(links).enumerate() {
        let (retraction, extension) = lbcs_model::link_slack(r, l);
        if !(retraction > 0.0) {
            return DomainError::Retraction { link, r };
        }
        if !(extension > 0.0) {
            return DomainError::Extension {
                link,
                r,
                r_max: l.r_max,
            };
        }
    }
    DomainError::NotFinite
}

/// Checks `W_i > 0` for every obstacle, straight from the model.
pub(crate) fn check_obstacles(
    pose: &Pose<f64>,
    obstacles: &[Obstacle<f64>],
    coverage: Coverage,
) -> Result<(), DomainError> {
    for (obstacle, o) in obstacles.iter().enumerate() {
        check_clearance(obstacle, lbcs_model::obstacle_clearance(pose, o, coverage))?;
    }
    Ok(())
}

/// Checks `W_i > 0` for obstacle `obstacle` (NaN fails): the one obstacle test, on the model's
/// `W_i` ([`check_obstacles`]) or on a generated obstacle kernel's (the kernels' obstacle sums).
#[inline(always)]
pub(crate) fn check_clearance(obstacle: usize, w: f64) -> Result<(), DomainError> {
    if w > 0.0 {
        Ok(())
    } else {
        Err(DomainError::Obstacle { obstacle, w })
    }
}

impl Model<'_> {
    /// Checks that `(θ, r)` is in the domain of `L`, straight from the model: one `r_k` per link,
    /// θ finite, `0 < r_k < r_k,max` and `W_i > 0`.
    pub fn check_domain(&self, theta: f64, r: &[f64]) -> Result<(), DomainError> {
        if r.len() != self.links.len() {
            return Err(DomainError::LinkCount {
                got: r.len(),
                expected: self.links.len(),
            });
        }
        check_links(theta, r, self.links)?;
        let pose = Pose::new(theta, self.globals.base, r);
        check_obstacles(&pose, self.obstacles, self.coverage)
    }
}
