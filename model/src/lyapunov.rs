//! `L` and its attraction and link-barrier terms.

use crate::{Coverage, Globals, Link, Obstacle, Pose, Scalar, obstacle_barriers};

/// `Σ xs`, or zero for no terms.
///
/// The sum is a balanced tree of additions rather than a left-to-right chain: in the generated
/// kernels its depth, and so its latency, is `log₂ n` instead of `n` (and it rounds no worse).
/// The halves split at `len/2`; up to four terms are written out as that split adds them, so that
/// a long sum at run time (the kernels for any `n`) makes a quarter of the calls.
#[inline(always)]
pub fn sum<S: Scalar>(xs: &[S]) -> S {
    match *xs {
        [] => S::constant(0.0),
        [a] => a,
        [a, b] => a + b,
        [a, b, c] => a + (b + c),
        [a, b, c, d] => (a + b) + (c + d),
        _ => {
            let (left, right) = xs.split_at(xs.len() / 2);
            sum(left) + sum(right)
        }
    }
}

/// `Σ_k (γ_k/Q_k + Υ_k/S_k)`, every link's barrier terms, as a balanced tree like [`sum`].
#[inline(always)]
pub fn link_barriers<S: Scalar>(r: &[S], links: &[Link<S>]) -> S {
    link_barriers_from(0, r, links)
}

/// [`link_barriers`] of the links from index `first` on (the index names their slacks).
#[inline(always)]
fn link_barriers_from<S: Scalar>(first: usize, r: &[S], links: &[Link<S>]) -> S {
    match (r, links) {
        ([], _) | (_, []) => S::constant(0.0),
        ([r], [link, ..]) | ([r, ..], [link]) => link_barrier_at(first, *r, link),
        _ => {
            let half = r.len().min(links.len()) / 2;
            let (r_left, r_right) = r.split_at(half);
            let (links_left, links_right) = links.split_at(half);
            link_barriers_from(first, r_left, links_left)
                + link_barriers_from(first + half, r_right, links_right)
        }
    }
}

/// `H = ½((x − a)² + (y − b)²)`: attraction to the target centre.
#[inline(always)]
pub fn attraction<S: Scalar>(pose: &Pose<S>, globals: &Globals<S>) -> S {
    let (x, y) = pose.end_effector();
    let dx = (x - globals.a).named("dx", None);
    let dy = (y - globals.b).named("dy", None);
    (S::constant(0.5) * (dx * dx + dy * dy)).named("h", None)
}

/// `(S_k, Q_k) = (r_k, r_k,max − r_k)`: the link's distance to full retraction and to full
/// extension. The domain is `S_k > 0` and `Q_k > 0`.
#[inline(always)]
pub fn link_slack<S: Scalar>(r: S, r_max: S) -> (S, S) {
    (r, r_max - r)
}

/// `γ_k/Q_k + Υ_k/S_k`: the link's two barrier terms.
#[inline(always)]
pub fn link_barrier<S: Scalar>(r: S, link: &Link<S>) -> S {
    let (retraction, extension) = link_slack(r, link.r_max);
    link.gamma / extension + link.upsilon / retraction
}

/// [`link_barrier`] of link `k`, with `Q_k` named.
#[inline(always)]
fn link_barrier_at<S: Scalar>(k: usize, r: S, link: &Link<S>) -> S {
    let (retraction, extension) = link_slack(r, link.r_max);
    let extension = extension.named("q", Some(k));
    link.gamma / extension + link.upsilon / retraction
}

/// `L = H·(α + Σ γ_k/Q_k + Σ Υ_k/S_k + Σ β_i/W_i)`, given the obstacle sum `Σ β_i/W_i`.
///
/// The obstacle sum is an argument so that the generator can treat it as a call to the per-obstacle
/// kernel; [`lyapunov`] supplies it from [`obstacle_barriers`].
#[inline(always)]
pub fn lyapunov_with_obstacles<S: Scalar>(
    pose: &Pose<S>,
    r: &[S],
    links: &[Link<S>],
    globals: &Globals<S>,
    obstacle_sum: S,
) -> S {
    let barriers = link_barriers(r, links).named("link_barriers", None);
    lyapunov_with_sums(pose, globals, barriers, obstacle_sum)
}

/// `L = H·(α + Σ_k ℓ_k + Σ_i β_i/W_i)`, given the link sum `Σ_k ℓ_k` (every
/// [`link_barrier`]) and the obstacle sum `Σ_i β_i/W_i`.
///
/// `L` depends on the extensions `r_k` only through `R = Σ r_k` (in the pose) and the link sum,
/// so `∂L/∂r_k = ∂L/∂R + H·ℓ_k'(r_k)`: the generator's kernels for any `n` are built on this form.
#[inline(always)]
pub fn lyapunov_with_sums<S: Scalar>(
    pose: &Pose<S>,
    globals: &Globals<S>,
    link_sum: S,
    obstacle_sum: S,
) -> S {
    let bracket = (globals.alpha + link_sum + obstacle_sum).named("bracket", None);
    (attraction(pose, globals) * bracket).named("lyapunov", None)
}

/// The Lyapunov function `L(θ, r)`, with every term.
///
/// It assumes the state is in the domain (`S_k, Q_k, W_i > 0`); outside it the value has no meaning,
/// and callers check the domain first.
#[inline(always)]
pub fn lyapunov<S: Scalar>(
    theta: S,
    r: &[S],
    links: &[Link<S>],
    globals: &Globals<S>,
    obstacles: &[Obstacle<S>],
    coverage: Coverage,
) -> S {
    let pose = Pose::new(theta, globals.base, r);
    let obstacle_sum = obstacle_barriers(&pose, obstacles.iter().copied(), coverage);
    lyapunov_with_obstacles(&pose, r, links, globals, obstacle_sum)
}
