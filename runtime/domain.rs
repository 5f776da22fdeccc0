//! The domain of `L`: its parameters ([`Model`]) and the checks that a state lies inside
//! `S_k > 0, Q_k > 0, W_i > 0`, which every evaluation runs before it computes anything.
//!
//! The controllers' hot path runs `check_links` before the generated kernel and
//! `check_clearance` on each obstacle kernel's `W_i`; the reference
//! checks a whole state straight from the model ([`Model::check_domain`]). A state outside the
//! domain is a [`DomainError`] that names the barrier it crosses, never a NaN.

#[cfg(feature = "std")]
use crate::Pose;
use crate::{Coverage, DomainError, Globals, Link, Obstacle, Precision};

/// The parameters of `L`, borrowed: what every evaluation of the model needs besides the state.
/// A model is given in `f64` (the default `S`); an `f32` controller keeps its own rounded copy.
#[derive(Clone, Copy, Debug)]
pub struct Model<'a, S = f64> {
    /// Per-link limits and barrier gains.
    pub links: &'a [Link<S>],
    /// Base link, `α` and the target centre.
    pub globals: &'a Globals<S>,
    /// The obstacles.
    pub obstacles: &'a [Obstacle<S>],
    /// Which part of the arm the obstacle terms protect.
    pub coverage: Coverage,
}

/// Checks `0 < r_k < r_k,max` for every link and that θ is finite, for links with `r_k,max > 0`
/// (every controller's constructor checks it; [`Model::check_domain`] checks it first).
///
/// With `r_k,max > 0`, `S_k` and `Q_k` cannot both be negative, so
/// `S_k > 0 ∧ Q_k > 0` is `Q_k·S_k > 0`: one test per link, on the very product whose reciprocal
/// the kernels take (`pair_reciprocals`), which LLVM then computes once. (Where the product
/// underflows to 0 the barriers overflow anyway; the diagnosis then says
/// [`DomainError::NotFinite`].) The happy path is one branch; the diagnosis runs only on failure.
#[inline(always)]
pub(crate) fn check_links<S: Precision>(
    theta: S,
    r: &[S],
    links: &[Link<S>],
) -> Result<(), DomainError> {
    let inside = r
        .iter()
        .zip(links)
        .fold(theta.is_finite(), |inside, (&r, link)| {
            let (retraction, extension) = lbcs_model::link_slack(r, link);
            inside & (extension * retraction > S::ZERO)
        });
    if inside {
        Ok(())
    } else {
        Err(diagnose_links(theta, r, links))
    }
}

#[cold]
#[inline(never)]
fn diagnose_links<S: Precision>(theta: S, r: &[S], links: &[Link<S>]) -> DomainError {
    if !theta.is_finite() {
        return DomainError::Angle {
            theta: theta.into(),
        };
    }
    for (link, (&r, l)) in r.iter().zip(links).enumerate() {
        let (retraction, extension) = lbcs_model::link_slack(r, l);
        if !(retraction > S::ZERO) {
            return DomainError::Retraction { link, r: r.into() };
        }
        if !(extension > S::ZERO) {
            return DomainError::Extension {
                link,
                r: r.into(),
                r_max: l.r_max.into(),
            };
        }
    }
    DomainError::NotFinite
}

/// Checks `W_i > 0` for every obstacle, straight from the model.
#[cfg(feature = "std")]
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
pub(crate) fn check_clearance<S: Precision>(obstacle: usize, w: S) -> Result<(), DomainError> {
    if w > S::ZERO {
        Ok(())
    } else {
        Err(DomainError::Obstacle {
            obstacle,
            w: w.into(),
        })
    }
}

#[cfg(feature = "std")]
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
        if let Some((link, l)) = self
            .links
            .iter()
            .enumerate()
            .find(|(_, l)| !(l.r_max > 0.0))
        {
            // `0 < r_k < r_k,max` holds for no `r_k`.
            return Err(DomainError::Extension {
                link,
                r: r[link],
                r_max: l.r_max,
            });
        }
        check_links(theta, r, self.links)?;
        let pose = Pose::new(theta, self.globals.base, r);
        check_obstacles(&pose, self.obstacles, self.coverage)
    }
}
