//! Many states at once: [`Controller::control_batch`] evaluates the control law [`LANES`] states
//! at a time, in struct-of-arrays lanes ([`Lanes`]), so that LLVM vectorises the generated
//! kernels across states.
//!
//! The lanes run the same generated kernels as one state does (they are generic over
//! [`Real`]), with the same operations in the same order, so a batch gives
//! the same numbers as [`Controller::control`], bit for bit. A state outside
//! the domain is passed to [`Controller::control`] again, which names the barrier it crosses.

use core::convert::Infallible;
use core::ops::{Add, Div, Mul, Neg, Sub};

use crate::Pose;
use crate::controller::velocities;
use crate::kernels::{self, ObstacleSum, Real};
use crate::trig::{self, POLYNOMIAL_RANGE};
use crate::{Control, ControlScalars, Controller, Coverage, DomainError, Globals, Link, Obstacle};
use lbcs_model::Scalar;

/// States per [`Lanes`]: as many `f64` as one vector register holds, 4 with AVX, else 2 (SSE2, the
/// x86-64 baseline). Wider lanes than registers spill: measured 4 lanes on SSE2 at n = 16 made
/// the batch slower than one state at a time.
pub const LANES: usize = if cfg!(target_feature = "avx") { 4 } else { 2 };

/// [`LANES`] `f64`, one per state: the scalar type of the batch kernels. Every operation acts
/// lane by lane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(align(32))]
pub struct Lanes(pub [f64; LANES]);

impl Lanes {
    /// Every lane `value`.
    #[inline(always)]
    #[must_use]
    pub fn splat(value: f64) -> Self {
        Lanes([value; LANES])
    }

    /// Lane by lane `f(self)`. (Plain loops over the lanes: LLVM unrolls and vectorises them,
    /// where `array::map` was measured to stay an out-of-line call.)
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = [0.0; LANES];
        for (out, x) in out.iter_mut().zip(self.0) {
            *out = f(x);
        }
        Lanes(out)
    }

    /// Lane by lane `f(self, other)`.
    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = [0.0; LANES];
        for ((out, a), b) in out.iter_mut().zip(self.0).zip(other.0) {
            *out = f(a, b);
        }
        Lanes(out)
    }

    /// Lane by lane `f(self)`, for a function with two results.
    #[inline(always)]
    fn map_pair(self, f: impl Fn(f64) -> (f64, f64)) -> (Self, Self) {
        let (mut first, mut second) = ([0.0; LANES], [0.0; LANES]);
        for ((first, second), x) in first.iter_mut().zip(&mut second).zip(self.0) {
            (*first, *second) = f(x);
        }
        (Lanes(first), Lanes(second))
    }

    /// Which lanes are `> 0` (false for NaN).
    #[inline(always)]
    fn positive(self) -> [bool; LANES] {
        let mut out = [false; LANES];
        for (out, x) in out.iter_mut().zip(self.0) {
            *out = x > 0.0;
        }
        out
    }
}

macro_rules! lanewise {
    ($($Trait:ident $method:ident $op:tt),*) => {$(
        impl $Trait for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $method(self, other: Lanes) -> Lanes {
                self.zip(other, |a, b| a $op b)
            }
        }
    )*};
}

lanewise!(Add add +, Sub sub -, Mul mul *, Div div /);

impl Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        self.map(|x| -x)
    }
}

impl Scalar for Lanes {
    #[inline(always)]
    fn constant(value: f64) -> Self {
        Lanes::splat(value)
    }
    /// The C library's `sin_cos` in each lane (the generator's `Trig::Library`): one call each.
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        self.map_pair(f64::sin_cos)
    }
    #[inline(always)]
    fn clamp_between(self, lower: Self, upper: Self) -> Self {
        let mut out = [0.0; LANES];
        for (l, out) in out.iter_mut().enumerate() {
            *out = self.0[l].clamp_between(lower.0[l], upper.0[l]);
        }
        Lanes(out)
    }
}

impl Real for Lanes {
    #[inline(always)]
    fn le_indicator(self, other: Self) -> Self {
        self.zip(other, f64::le_indicator)
    }
    /// [`trig::sin_cos`] in each lane; when every lane is in the polynomial range (always, in
    /// practice) it is branch-free and vectorises.
    #[inline(always)]
    fn polynomial_sin_cos(self) -> (Self, Self) {
        let mut in_range = true;
        for x in self.0 {
            in_range &= x.abs() <= POLYNOMIAL_RANGE;
        }
        if in_range {
            trig::polynomial_sin_cos(self)
        } else {
            self.map_pair(trig::sin_cos)
        }
    }
}

impl trig::Quadrant for Lanes {
    #[inline(always)]
    fn in_quadrant(shifted: Self, sin_r: Self, cos_r: Self) -> (Self, Self) {
        let (mut sin, mut cos) = ([0.0; LANES], [0.0; LANES]);
        for lane in 0..LANES {
            (sin[lane], cos[lane]) =
                f64::in_quadrant(shifted.0[lane], sin_r.0[lane], cos_r.0[lane]);
        }
        (Lanes(sin), Lanes(cos))
    }
}

/// The iterator of [`Controller::control_batch`]: one result per state, in order.
#[derive(Clone, Debug)]
pub struct ControlBatch<'a, const N: usize> {
    controller: &'a Controller<N>,
    links: [Link<Lanes>; N],
    globals: Globals<Lanes>,
    /// States not evaluated yet.
    pending: &'a [(f64, [f64; N])],
    /// The states evaluated into `results`.
    current: &'a [(f64, [f64; N])],
    /// The results for `current`, lane by lane, valid where `inside`. Kept in lanes and unpacked
    /// one state at a time by `next`: writing them out as `Control`s and copying those again
    /// stalled on store forwarding (the batch was slower than `control` at n = 16).
    results: LaneControl<N>,
    /// Which states of `current` are inside the domain (the others go to `Controller::control`).
    inside: [bool; LANES],
    next: usize,
}

impl<const N: usize> Controller<N> {
    /// [`control`](Self::control) at each `(θ, r)` of `states`, [`LANES`] at a time: the same results,
    /// bit for bit, in 0.55–0.8 of the time per state at n ≤ 12 (`BENCHMARKS.md`; at n = 16 the
    /// gain depends on the loop, measure yours). Does not allocate. A state outside the domain
    /// costs a second, scalar evaluation, for its error.
    ///
    /// ```
    /// use lbcs::{builtin, Controller};
    ///
    /// let controller = Controller::<3>::new(&builtin("paper-rp3").unwrap())?;
    /// let states: Vec<(f64, [f64; 3])> = (0..10).map(|i| (0.1 * i as f64, [0.7, 0.6, 0.5])).collect();
    /// for (control, &(theta, r)) in controller.control_batch(&states).zip(&states) {
    ///     // Inside the domain or not (some of these states touch an obstacle): the same result.
    ///     assert_eq!(control, controller.control(theta, &r));
    /// }
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[must_use = "the iterator is lazy: it evaluates the states as it is consumed"]
    pub fn control_batch<'a>(&'a self, states: &'a [(f64, [f64; N])]) -> ControlBatch<'a, N> {
        let model = self.model();
        let splat = Lanes::splat;
        ControlBatch {
            controller: self,
            links: core::array::from_fn(|k| model.links[k].map(splat)),
            globals: model.globals.map(splat),
            pending: states,
            current: &[],
            results: LaneControl {
                scalars: [Lanes::default(); 4],
                d_r: [Lanes::default(); N],
                v: [Lanes::default(); N],
            },
            inside: [false; LANES],
            next: 0,
        }
    }
}

impl<const N: usize> ControlBatch<'_, N> {
    /// Evaluates the next (up to) [`LANES`] states into `results`.
    fn evaluate_next(&mut self) {
        let take = self.pending.len().min(LANES);
        (self.current, self.pending) = self.pending.split_at(take);
        let Some(last) = take.checked_sub(1) else {
            return;
        };
        // Short chunks repeat their last state in the spare lanes.
        let state = |lane: usize| &self.current[lane.min(last)];
        let mut theta = Lanes::default();
        let mut r = [Lanes::default(); N];
        for lane in 0..LANES {
            let (theta_lane, r_lane) = state(lane);
            theta.0[lane] = *theta_lane;
            for (r, &r_lane) in r.iter_mut().zip(r_lane) {
                r.0[lane] = r_lane;
            }
        }

        let controller = self.controller;
        let model = controller.model();
        let mut inside = [true; LANES];
        for (&r, link) in r.iter().zip(&self.links) {
            let (retraction, extension) = lbcs_model::link_slack(r, link);
            let (retracted, extended) = (retraction.positive(), extension.positive());
            for lane in 0..LANES {
                inside[lane] &= retracted[lane] & extended[lane];
            }
        }

        let mut d_r = [Lanes::default(); N];
        let obstacles = |pose: &Pose<Lanes>| {
            Ok::<_, Infallible>(kernels::with_coverage(model.coverage, |coverage| {
                obstacle_sum(pose, model.obstacles, coverage, &mut inside)
            }))
        };
        let (links, globals) = (&self.links, &self.globals);
        let gradient = if N > kernels::N_MAX {
            Some(kernels::value_gradient_any_n(
                theta, &r, links, globals, obstacles, &mut d_r,
            ))
        } else {
            kernels::dispatch_value_gradient(theta, &r, links, globals, obstacles, &mut d_r)
        };
        let Some(Ok((value, d_theta))) = gradient else {
            // The slices disagree (they cannot: every array has `N` entries): every state takes
            // the scalar path.
            self.inside = [false; LANES];
            return;
        };

        let mut v = [Lanes::default(); N];
        let (omega, rate) = velocities(
            controller.mu(),
            controller.phi(),
            Lanes::splat,
            d_theta,
            &d_r,
            &mut v,
        );
        for (lane, inside) in inside.iter_mut().enumerate() {
            *inside &= (value.0[lane] + rate.0[lane]).is_finite();
        }
        self.results = LaneControl {
            scalars: [value, d_theta, omega, -rate],
            d_r,
            v,
        };
        self.inside = inside;
    }
}

/// A [`Control`] for each lane, in lanes.
#[derive(Clone, Copy, Debug)]
struct LaneControl<const N: usize> {
    /// `L`, `∂L/∂θ`, `ω`, `L̇`.
    scalars: [Lanes; 4],
    d_r: [Lanes; N],
    v: [Lanes; N],
}

impl<const N: usize> LaneControl<N> {
    /// The `Control` of one lane.
    #[inline(always)]
    fn lane(&self, lane: usize) -> Control<N> {
        let [value, d_theta, omega, l_dot] = self.scalars;
        let [value, d_theta, omega, l_dot] =
            [value.0[lane], d_theta.0[lane], omega.0[lane], l_dot.0[lane]];
        let mut control = Control {
            scalars: ControlScalars {
                value,
                d_theta,
                omega,
                l_dot,
            },
            d_r: [0.0; N],
            v: [0.0; N],
        };
        for k in 0..N {
            control.d_r[k] = self.d_r[k].0[lane];
            control.v[k] = self.v[k].0[lane];
        }
        control
    }
}

/// `Σ β_i/W_i` and its partials over the lanes, clearing `inside` for a lane that touches an
/// obstacle: the lane form of [`kernels::obstacle_sum`] (which stops at the first such obstacle
/// instead), adding the same terms in the same order by [`ObstacleSum::plus`].
#[inline(always)]
fn obstacle_sum(
    pose: &Pose<Lanes>,
    obstacles: &[Obstacle<f64>],
    coverage: Coverage,
    inside: &mut [bool; LANES],
) -> ObstacleSum<Lanes> {
    let mut sum = ObstacleSum::<Lanes>::default();
    for obstacle in obstacles {
        let term = kernels::obstacle_term(coverage, pose, &obstacle.map(Lanes::splat));
        for (inside, clear) in inside.iter_mut().zip(term.clearance.positive()) {
            *inside &= clear;
        }
        sum = sum.plus(&term);
    }
    sum
}

impl<const N: usize> Iterator for ControlBatch<'_, N> {
    type Item = Result<Control<N>, DomainError>;

    #[inline]
    fn next(&mut self) -> Option<Self::Item> {
        if self.next == self.current.len() {
            self.evaluate_next();
            self.next = 0;
        }
        let lane = self.next;
        let (theta, r) = self.current.get(lane)?;
        self.next += 1;
        Some(if self.inside[lane] {
            Ok(self.results.lane(lane))
        } else {
            self.controller.control(*theta, r)
        })
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let len = self.pending.len() + self.current.len() - self.next;
        (len, Some(len))
    }
}

impl<const N: usize> ExactSizeIterator for ControlBatch<'_, N> {}
