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
use crate::domain;
use crate::isa::{AVX2_LANES, Isa, Target, Work};
use crate::kernels::{self, ObstacleSum, Real};
use crate::trig::{self, POLYNOMIAL_RANGE};
use crate::{Control, ControlScalars, Controller, Coverage, DomainError, Globals, Link, Obstacle};
use lbcs_model::{QuarterTurn, Scalar};

/// States per [`Lanes`]: as many `f64` as one vector register holds, 4 with AVX, else 2 (SSE2, the
/// x86-64 baseline). Wider lanes than registers spill: measured 4 lanes on SSE2 at n = 16 made
/// the batch slower than one state at a time.
pub const LANES: usize = if cfg!(target_feature = "avx") { 4 } else { 2 };

/// The most links for which a batch on [`Isa::Avx2Fma`](crate::Isa::Avx2Fma) uses 4 lanes: every
/// generated kernel (measured side by side at n = 16, batch/SymPy-C, 2 → 4 lanes: q = 1 0.90 →
/// 0.83, q = 4 0.75 → 0.67 on a Sapphire Rapids; 0.68 → 0.59 and 0.58 → 0.48 on a Zen 3). Above,
/// the kernels for any `n` keep [`LANES`] (not measured with 4).
const WIDE_N_MAX: usize = kernels::N_MAX;

/// The most lanes any instruction set uses.
const MAX_LANES: usize = if LANES > AVX2_LANES {
    LANES
} else {
    AVX2_LANES
};

/// `W` `f64` (by default [`LANES`]), one per state: the scalar type of the batch kernels. Every
/// operation acts lane by lane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(align(32))]
pub struct Lanes<const W: usize = LANES>(pub [f64; W]);

impl<const W: usize> Default for Lanes<W> {
    fn default() -> Self {
        Lanes([0.0; W])
    }
}

impl<const W: usize> Lanes<W> {
    /// Every lane `value`.
    #[inline(always)]
    #[must_use]
    pub fn splat(value: f64) -> Self {
        Lanes([value; W])
    }

    /// Lane by lane `f(self)`. (Plain loops over the lanes: LLVM unrolls and vectorises them,
    /// where `array::map` was measured to stay an out-of-line call.)
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = [0.0; W];
        for (out, x) in out.iter_mut().zip(self.0) {
            *out = f(x);
        }
        Lanes(out)
    }

    /// Lane by lane `f(self, other)`.
    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = [0.0; W];
        for ((out, a), b) in out.iter_mut().zip(self.0).zip(other.0) {
            *out = f(a, b);
        }
        Lanes(out)
    }

    /// Lane by lane `f(self)`, for a function with two results.
    #[inline(always)]
    fn map_pair(self, f: impl Fn(f64) -> (f64, f64)) -> (Self, Self) {
        let (mut first, mut second) = ([0.0; W], [0.0; W]);
        for ((first, second), x) in first.iter_mut().zip(&mut second).zip(self.0) {
            (*first, *second) = f(x);
        }
        (Lanes(first), Lanes(second))
    }

    /// Which lanes are `> 0` (false for NaN).
    #[inline(always)]
    fn positive(self) -> [bool; W] {
        let mut out = [false; W];
        for (out, x) in out.iter_mut().zip(self.0) {
            *out = x > 0.0;
        }
        out
    }
}

macro_rules! lanewise {
    ($($Trait:ident $method:ident $op:tt),*) => {$(
        impl<const W: usize> $Trait for Lanes<W> {
            type Output = Lanes<W>;
            #[inline(always)]
            fn $method(self, other: Lanes<W>) -> Lanes<W> {
                self.zip(other, |a, b| a $op b)
            }
        }
    )*};
}

lanewise!(Add add +, Sub sub -, Mul mul *, Div div /);

impl<const W: usize> Neg for Lanes<W> {
    type Output = Lanes<W>;
    #[inline(always)]
    fn neg(self) -> Lanes<W> {
        self.map(|x| -x)
    }
}

impl<const W: usize> Scalar for Lanes<W> {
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
        let mut out = [0.0; W];
        for (l, out) in out.iter_mut().enumerate() {
            *out = self.0[l].clamp_between(lower.0[l], upper.0[l]);
        }
        Lanes(out)
    }
}

impl<const W: usize> Real for Lanes<W> {
    #[inline(always)]
    fn le_indicator(self, other: Self) -> Self {
        self.zip(other, f64::le_indicator)
    }
    /// [`trig::quarter_turn`] in each lane; when every lane is in the polynomial range (always, in
    /// practice) it is branch-free and vectorises. Otherwise each lane's [`trig::sin_cos`], with no
    /// quarter turn: the obstacle terms have the same bits in either frame.
    #[inline(always)]
    fn polynomial_quarter_turn(self) -> QuarterTurn<Self> {
        let mut in_range = true;
        for x in self.0 {
            in_range &= x.abs() <= POLYNOMIAL_RANGE;
        }
        if in_range {
            trig::polynomial_quarter_turn(self)
        } else {
            let (sin, cos) = self.map_pair(trig::sin_cos);
            QuarterTurn::none(cos, sin)
        }
    }
}

impl<const W: usize> trig::Quadrant for Lanes<W> {
    #[inline(always)]
    fn quarter(shifted: Self) -> trig::Quarter<Self> {
        let (mut cos_k, mut sin_k) = ([0.0; W], [0.0; W]);
        for lane in 0..W {
            trig::Quarter(cos_k[lane], sin_k[lane]) = f64::quarter(shifted.0[lane]);
        }
        trig::Quarter(Lanes(cos_k), Lanes(sin_k))
    }
}

/// The iterator of [`Controller::control_batch`]: one result per state, in order.
#[derive(Clone, Debug)]
pub struct ControlBatch<'a, const N: usize> {
    controller: &'a Controller<N>,
    /// The model in [`LANES`] lanes.
    narrow: Splat<N, LANES>,
    /// The model in 4 lanes, for a controller that runs AVX2 (and n ≤ `WIDE_N_MAX`).
    wide: Option<Splat<N, AVX2_LANES>>,
    chunks: Chunks<'a, N>,
    /// The next state of `chunks.current` to return.
    next: usize,
}

/// The model's links and globals in `W` lanes, splatted once per batch: the kernels read them
/// in place (a copy per chunk, even of the first lanes of wider ones, cost 200 instructions per
/// state at n = 16).
#[derive(Clone, Debug)]
struct Splat<const N: usize, const W: usize> {
    links: [Link<Lanes<W>>; N],
    globals: Globals<Lanes<W>>,
}

impl<const N: usize, const W: usize> Splat<N, W> {
    fn new(controller: &Controller<N>) -> Self {
        let model = controller.model();
        Splat {
            links: core::array::from_fn(|k| model.links[k].map(Lanes::splat)),
            globals: model.globals.map(Lanes::splat),
        }
    }
}

/// The states of a batch, and the results of the chunk being returned.
#[derive(Clone, Debug)]
struct Chunks<'a, const N: usize> {
    /// States not evaluated yet.
    pending: &'a [(f64, [f64; N])],
    /// The states evaluated into `results`.
    current: &'a [(f64, [f64; N])],
    /// The results for `current`, lane by lane, valid where `inside`. Kept in lanes and unpacked
    /// one state at a time by `next`: writing them out as `Control`s and copying those again
    /// stalled on store forwarding (the batch was slower than `control` at n = 16).
    results: LaneControl<N, MAX_LANES>,
    /// Which states of `current` are inside the domain (the others go to `Controller::control`).
    inside: [bool; MAX_LANES],
}

impl<const N: usize> Controller<N> {
    /// [`control`](Self::control) at each `(θ, r)` of `states`, a few at a time ([`LANES`] on the
    /// baseline, 4 with [`Isa::Avx2Fma`](crate::Isa::Avx2Fma) up to [`N_MAX`](crate::N_MAX)): the
    /// same results, bit for bit, in less time per state (`BENCHMARKS.md`, a Zen 5 EPYC: 0.4–0.8×
    /// the time of `control` up to 16 links; measured earlier on a Zen 1 EPYC, whose 256-bit
    /// operations are split in two, 1.05–1.17× at 16 links). Does not allocate. A
    /// state outside the domain costs a second, scalar evaluation, for its error.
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
        let wide = self.isa() == Isa::Avx2Fma && LANES < AVX2_LANES && N <= WIDE_N_MAX;
        ControlBatch {
            controller: self,
            narrow: Splat::new(self),
            wide: wide.then(|| Splat::new(self)),
            chunks: Chunks {
                pending: states,
                current: &[],
                results: LaneControl {
                    scalars: [Lanes::default(); 4],
                    d_r: [Lanes::default(); N],
                    v: [Lanes::default(); N],
                },
                inside: [false; MAX_LANES],
            },
            next: 0,
        }
    }
}

/// The next chunk of a batch, as work for one instruction set ([`crate::isa`]).
struct NextChunk<'b, 'a, const N: usize>(&'b mut ControlBatch<'a, N>);

impl<const N: usize> Work for NextChunk<'_, '_, N> {
    type Output = ();
    type Argument = ();
    #[inline(always)]
    fn run<T: Target, const W: usize>(self, (): (), _: T) {
        let batch = self.0;
        let controller = batch.controller;
        match &batch.wide {
            Some(wide) if W > LANES => batch
                .chunks
                .evaluate_next::<T, AVX2_LANES>(controller, wide),
            _ => batch
                .chunks
                .evaluate_next::<T, LANES>(controller, &batch.narrow),
        }
    }
}

impl<const N: usize> ControlBatch<'_, N> {
    /// Evaluates the next chunk of states on the controller's instruction set. Out of line: a
    /// call per chunk is cheap, and `next` stays small enough to inline into the caller's loop
    /// (measured: inlining it instead cost 239 → 262 instructions per state at n = 1).
    #[inline(never)]
    fn evaluate_chunk(&mut self) {
        self.controller.detected().run(NextChunk(self), ());
    }

    /// [`Controller::control`] for a state that a chunk found outside the domain (rare), for its
    /// error: out of line, so that `next` stays small enough to inline.
    #[inline(never)]
    fn control_outside(&self, theta: f64, r: &[f64; N]) -> Result<Control<N>, DomainError> {
        self.controller.control(theta, r)
    }
}

impl<const N: usize> Chunks<'_, N> {
    /// Evaluates the next (up to) `W` states into `results`. (`T` only keeps each instruction
    /// set's instance apart, closures included.)
    #[inline(always)]
    fn evaluate_next<T: Target, const W: usize>(
        &mut self,
        controller: &Controller<N>,
        splat: &Splat<N, W>,
    ) {
        let take = self.pending.len().min(W);
        (self.current, self.pending) = self.pending.split_at(take);
        let Some(last) = take.checked_sub(1) else {
            return;
        };
        // Short chunks repeat their last state in the spare lanes.
        let state = |lane: usize| &self.current[lane.min(last)];
        let mut theta = Lanes::<W>::default();
        let mut r = [Lanes::<W>::default(); N];
        for lane in 0..W {
            let (theta_lane, r_lane) = state(lane);
            theta.0[lane] = *theta_lane;
            for (r, &r_lane) in r.iter_mut().zip(r_lane) {
                r.0[lane] = r_lane;
            }
        }
        let model = controller.model();
        let (links, globals) = (&splat.links, &splat.globals);
        // Each state's links, as `control` checks them, against the controller's `r_k,max`
        // column. (In lanes, against the splatted links, LLVM tuned for a recent Intel CPU
        // vectorised the test across the links and gathered the `r_k,max`, one field in three, at
        // about 22 cycles a gather on an Ice Lake Xeon: measured side by side, native build,
        // batch/SymPy-C 16:1 0.692 → 0.482, 8:2 0.618 → 0.506; the default build's AVX2 instance
        // 16:1 0.491 → 0.382.)
        let r_max = controller.r_max_column().iter().copied();
        let mut inside: [bool; W] =
            core::array::from_fn(|lane| domain::links_inside(&state(lane).1, r_max.clone()));

        let mut d_r = [Lanes::<W>::default(); N];
        let obstacles = |pose: &Pose<Lanes<W>>| {
            Ok::<_, Infallible>(kernels::with_coverage(model.coverage, |coverage| {
                obstacle_sum::<T, W>(pose, model.obstacles, coverage, &mut inside)
            }))
        };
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
            self.inside = [false; MAX_LANES];
            return;
        };
        let mut v = [Lanes::<W>::default(); N];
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
        self.results
            .store(&[value, d_theta, omega, -rate], &d_r, &v);
        self.inside[..W].copy_from_slice(&inside);
    }
}

/// A [`Control`] for each lane, in lanes.
#[derive(Clone, Copy, Debug)]
struct LaneControl<const N: usize, const W: usize> {
    /// `L`, `∂L/∂θ`, `ω`, `L̇`.
    scalars: [Lanes<W>; 4],
    d_r: [Lanes<W>; N],
    v: [Lanes<W>; N],
}

impl<const N: usize, const W: usize> LaneControl<N, W> {
    /// Keeps the results of a chunk of `V ≤ W` lanes in the first `V` lanes.
    #[inline(always)]
    fn store<const V: usize>(
        &mut self,
        scalars: &[Lanes<V>; 4],
        d_r: &[Lanes<V>; N],
        v: &[Lanes<V>; N],
    ) {
        for (out, lanes) in self.scalars.iter_mut().zip(scalars) {
            out.0[..V].copy_from_slice(&lanes.0);
        }
        for (out, lanes) in self.d_r.iter_mut().zip(d_r) {
            out.0[..V].copy_from_slice(&lanes.0);
        }
        for (out, lanes) in self.v.iter_mut().zip(v) {
            out.0[..V].copy_from_slice(&lanes.0);
        }
    }

    /// The `Control` of one lane.
    #[inline(always)]
    fn lane(&self, lane: usize) -> Control<N> {
        // Each value read in place: copying the four lanes out first cost 12–17 instructions
        // per state (baseline path, 1:1 219 → 207, 8:1 508 → 491).
        let [value, d_theta, omega, l_dot] = self.scalars.each_ref().map(|lanes| lanes.0[lane]);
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
/// instead), adding the same terms in the same order by [`ObstacleSum::plus`]. (`T` keeps each
/// instruction set's instance apart.)
#[inline(always)]
fn obstacle_sum<T: Target, const W: usize>(
    pose: &Pose<Lanes<W>>,
    obstacles: &[Obstacle<f64>],
    coverage: Coverage,
    inside: &mut [bool; W],
) -> ObstacleSum<Lanes<W>> {
    let mut sum = ObstacleSum::<Lanes<W>>::default();
    let frame = pose.in_quarter_frame();
    for obstacle in obstacles {
        let obstacle = kernels::in_quarter_frame(pose, &obstacle.map(Lanes::splat));
        let term = kernels::obstacle_term(coverage, &frame, &obstacle);
        for (inside, clear) in inside.iter_mut().zip(term.clearance.positive()) {
            *inside &= clear;
        }
        sum = sum.plus(&term);
    }
    sum
}

impl<const N: usize> Iterator for ControlBatch<'_, N> {
    type Item = Result<Control<N>, DomainError>;

    /// Always inlined, so that the state's `Control` is written where the caller keeps it
    /// (measured against `#[inline]`: 313 → 294 instructions per state at n = 3, 521 → 508 at
    /// n = 8, 965 → 940 at n = 16, q = 4).
    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        if self.next == self.chunks.current.len() {
            self.evaluate_chunk();
            self.next = 0;
        }
        let lane = self.next;
        let (theta, r) = self.chunks.current.get(lane)?;
        self.next += 1;
        // The rare state outside the domain returns early. As one `if … else` expression, the
        // in-domain item was built in memory and copied by wider loads than its stores, which
        // stalled on store forwarding; this way its values reach the caller in registers.
        if !self.chunks.inside[lane] {
            return Some(self.control_outside(*theta, r));
        }
        Some(Ok(self.chunks.results.lane(lane)))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let chunks = &self.chunks;
        let len = chunks.pending.len() + chunks.current.len() - self.next;
        (len, Some(len))
    }
}

impl<const N: usize> ExactSizeIterator for ControlBatch<'_, N> {}
