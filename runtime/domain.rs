//! The domain of `L`: its parameters ([`Model`]) and the checks that a state lies inside
//! `S_k > 0, Q_k > 0, W_i > 0`, which every evaluation runs before it computes anything.
//!
//! The controllers' hot path runs `check_links` (or `check_links_on`, on the `r_k,max` where the
//! kernel reads them) before the generated kernel and `check_clearance` on each obstacle
//! kernel's `W_i`; the reference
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
    check_links_on(theta, r, r_max_of(links), links)
}

/// Every link's `r_k,max`, in order: what [`check_links_on`] reads where the kernel reads the
/// links by row.
#[inline(always)]
pub(crate) fn r_max_of<S: Copy>(links: &[Link<S>]) -> impl Iterator<Item = S> + '_ {
    links.iter().map(|link| link.r_max)
}

/// [`check_links`] with the `r_k,max` read from `r_max`: where the kernel reads them, so that
/// LLVM computes each `Q_k·S_k` once for both (a controller's columns). `links` are read only to
/// diagnose a failure.
#[inline(always)]
pub(crate) fn check_links_on<S: Precision>(
    theta: S,
    r: &[S],
    r_max: impl IntoIterator<Item = S>,
    links: &[Link<S>],
) -> Result<(), DomainError> {
    if theta.is_finite() & links_inside(r, r_max) {
        Ok(())
    } else {
        Err(diagnose_links(theta, r, links))
    }
}

/// Whether every link is inside `0 < r_k < r_k,max` (with `r_k,max > 0`): the test of
/// [`check_links_on`] without its diagnosis. `S_k·Q_k > 0` for every link, as the `&` of the
/// comparisons; the products are the kernel's own (`pair_reciprocals`), which LLVM computes once
/// for both.
///
/// With AVX-512 enabled at compile time and 8 links or more, LLVM vectorises the `&` into 512-bit
/// compares. On a Sapphire Rapids Xeon that slowed the whole evaluation by up to 1.5× (at an
/// earlier state of the code), and four running minima and sums of the products, which LLVM keeps
/// at most 256 bits wide, took their place there. On an Ice Lake Xeon and on a Zen 5 EPYC the
/// compares are the faster form: native build, `control`/SymPy-C, the reductions → the compares,
/// 8:2 0.734 → 0.678 and 16:2 0.600 → 0.540 (Ice Lake); 8:1 0.611 → 0.533, 8:4 0.552 → 0.498,
/// 16:1 0.470 → 0.399, 16:4 0.433 → 0.401 (Zen 5, where the reductions had made the native
/// build slower than the default build's AVX2 instance).
#[inline(always)]
pub(crate) fn links_inside<S: Precision>(r: &[S], r_max: impl IntoIterator<Item = S>) -> bool {
    r.iter().zip(r_max).fold(true, |inside, (&r, r_max)| {
        let (retraction, extension) = lbcs_model::link_slack(r, r_max);
        inside & (extension * retraction > S::ZERO)
    })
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
        let (retraction, extension) = lbcs_model::link_slack(r, l.r_max);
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

/// Checks `W_i > 0` for obstacle `obstacle`: the one obstacle test, on the model's `W_i`
/// ([`check_obstacles`]) or on a generated obstacle kernel's (the kernels' obstacle sums). A NaN
/// `W_i` is a difference of two squares that overflowed (an obstacle too far for the precision),
/// not a contact: [`DomainError::NotFinite`]. The squares are rounded, so within a few ulp of
/// `d²` of the edge the sign tested is the rounding's, not the exact geometry's.
#[inline(always)]
pub(crate) fn check_clearance<S: Precision>(obstacle: usize, w: S) -> Result<(), DomainError> {
    if w > S::ZERO {
        Ok(())
    } else if w <= S::ZERO {
        Err(DomainError::Obstacle {
            obstacle,
            w: w.into(),
        })
    } else {
        Err(DomainError::NotFinite)
    }
}

#[cfg(feature = "std")]
impl Model<'_> {
    /// `l + Σ r_k,max`, the arm fully extended ([`Arm::length`](crate::Arm::length)): its scale.
    pub fn length(&self) -> f64 {
        self.globals.base + self.links.iter().map(|link| link.r_max).sum::<f64>()
    }

    /// The power of two nearest [`length`](Self::length), within the normal range (`2^1024`
    /// overflows, and a subnormal scale loses digits): a unit of length that the model's lengths
    /// divide by exactly.
    pub fn unit_length(&self) -> f64 {
        let exponent = self.length().log2().round().clamp(-1022.0, 1023.0);
        2.0_f64.powi(exponent as i32)
    }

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

#[cfg(test)]
mod tests {
    use super::{links_inside, r_max_of};
    use crate::Link;

    /// The one link test `S_k·Q_k > 0` is `0 < r_k < r_k,max`, on every combination of special
    /// and ordinary values of `r_k` and `r_k,max > 0` (NaN, ±∞, ±0, the bounds, inside and
    /// outside), at every place among up to 6 links, except where `S_k·Q_k` underflows to 0: it
    /// rejects that state (the barriers overflow there).
    #[test]
    fn link_test_is_the_domain() {
        let values = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            0.3,
            1.0,
            2.5,
            -1.0,
            f64::MAX,
        ];
        let link = |r_max| Link {
            r_max,
            gamma: 1.0,
            upsilon: 1.0,
        };
        let underflows = |r: &[f64], links: &[Link<f64>]| {
            r.iter()
                .zip(links)
                .any(|(&r, l)| r > 0.0 && l.r_max - r > 0.0 && (l.r_max - r) * r == 0.0)
        };
        let (mut checked, mut underflowed) = (0, 0);
        for &r_max in values.iter().filter(|&&r_max| r_max > 0.0) {
            for &r_under_test in &values {
                for &(r_other, r_max_other) in &[(0.5, 1.0), (f64::NAN, 1.0), (2.0, 1.0)] {
                    // The link under test at every place of up to 6 links, or no links at all.
                    let places = (1..=6).flat_map(|n| (0..n).map(move |at| Some((n, at))));
                    for place in places.chain([None]) {
                        let (n, at) = place.unwrap_or((0, 0));
                        let mut r = vec![r_other; n];
                        let mut links = vec![link(r_max_other); n];
                        if place.is_some() {
                            (r[at], links[at]) = (r_under_test, link(r_max));
                        }
                        let (r, links) = (r.as_slice(), links.as_slice());
                        let inside = r.iter().zip(links).all(|(&r, l)| 0.0 < r && r < l.r_max);
                        let underflow = underflows(r, links);
                        assert_eq!(
                            links_inside(r, r_max_of(links)),
                            inside && !underflow,
                            "r = {r:?}, links = {links:?}"
                        );
                        underflowed += usize::from(inside && underflow);
                        checked += 1;
                    }
                }
            }
        }
        let positive = values.iter().filter(|&&r_max| r_max > 0.0).count();
        assert_eq!(checked, positive * values.len() * 3 * 22);
        assert!(underflowed > 0, "the values reach an underflowing product");
    }
}
