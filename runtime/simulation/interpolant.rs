//! The solution inside one accepted step.

/// The state between two accepted states `y0 → y1` of a step of size `h`: Hairer's 4th-order
/// dense output for DP, or the cubic Hermite interpolant for RK4 (whose `dense` term is zero).
/// `f0`, `f1` are the derivatives at both ends.
pub(super) struct Interpolant<'a> {
    pub y0: &'a [f64],
    pub y1: &'a [f64],
    pub f0: &'a [f64],
    pub f1: &'a [f64],
    pub dense: &'a [f64],
    pub h: f64,
}

impl Interpolant<'_> {
    /// The state at fraction `s ∈ [0, 1]` of the step, into `out`.
    pub fn at(&self, s: f64, out: &mut [f64]) {
        for (i, out) in out.iter_mut().enumerate() {
            *out = self.coordinate_at(i, s);
        }
    }

    /// Coordinate `i` at fraction `s` of the step.
    fn coordinate_at(&self, i: usize, s: f64) -> f64 {
        self.track(i).at(s)
    }

    /// Coordinate `i` over the step, on its own.
    #[inline(always)]
    pub fn track(&self, i: usize) -> Track {
        let (y0, y1) = (self.y0[i], self.y1[i]);
        let diff = y1 - y0;
        let c3 = self.h * self.f0[i] - diff;
        let c4 = diff - self.h * self.f1[i] - c3;
        Track {
            y0,
            diff,
            c3,
            c4,
            dense: self.dense[i],
        }
    }

    /// The least and the greatest value of coordinate `i` over `s ∈ [0, s_end]`, each as
    /// `(s, y)`: at an end, or at a root of `y'` inside. Between the roots of `y''` the rate `y'`
    /// is monotone, so each piece holds at most one root, located by bisection to 2⁻⁶⁴ of the
    /// piece (`y` is flat there: its error is of the order of that width squared).
    pub fn range(&self, i: usize, s_end: f64) -> [(f64, f64); 2] {
        let p = self.powers(i);
        let [first, second] = inflections(p);
        let mut cuts = [0.0, first, second, s_end];
        cuts[1..3].sort_by(f64::total_cmp);
        let inside = cuts.into_iter().filter(|s| (0.0..=s_end).contains(s));
        let (mut low, mut high) = ((0.0, self.y0[i]), (0.0, self.y0[i]));
        let mut fold = |s: f64| {
            let y = self.coordinate_at(i, s);
            if y < low.1 {
                low = (s, y);
            }
            if y > high.1 {
                high = (s, y);
            }
        };
        fold(s_end);
        let mut a = 0.0;
        for b in inside.skip(1) {
            if let Some(s) = monotone_root(|s| rate(p, s), a, b) {
                fold(s);
            }
            fold(b);
            a = b;
        }
        [low, high]
    }

    /// Bounds on coordinate `i` over the whole step, `y0 ∓ (|p₁| + |p₂| + |p₃| + |p₄|)` in the
    /// powers of [`speed_bounds`](Self::speed_bounds): a few operations, so that
    /// [`range`](Self::range) runs only where its answer can matter.
    pub fn loose_range(&self, i: usize) -> (f64, f64) {
        let reach: f64 = self.powers(i).iter().map(|p| p.abs()).sum();
        (self.y0[i] - reach, self.y0[i] + reach)
    }

    /// Whether coordinate `i` is monotone over the whole step, by a sufficient test: `y'(0) = p₁`
    /// outweighs the rest of `y'` anywhere in `[0, 1]`. Its extremes are then the step's ends.
    pub fn monotone(&self, i: usize) -> bool {
        let [p1, p2, p3, p4] = self.powers(i);
        p1.abs() > 2.0 * p2.abs() + 3.0 * p3.abs() + 4.0 * p4.abs()
    }

    /// For each coordinate, a bound on `|dy/ds|` over the whole step, `s ∈ [0, 1]`.
    ///
    /// In powers of `s` the interpolant is `y0 + p₁s + p₂s² + p₃s³ + p₄s⁴` with `p₁ = Δ + c₃`,
    /// `p₂ = c₄ − c₃ + d`, `p₃ = −(c₄ + 2d)`, `p₄ = d`. The speed `y'` is a cubic, largest in
    /// magnitude at an end or where `y'' = 0`: its maximum is found exactly, and kept a relative
    /// 10⁻⁶ above against rounding. (The sum `|p₁| + 2|p₂| + 3|p₃| + 4|p₄|`, also a bound, can be
    /// far above it where the terms cancel: 291 against 8.7 on a loose Dormand–Prince step whose
    /// θ swings out and back; the audit then spent its whole budget.) Never above that sum.
    pub fn speed_bounds(&self, out: &mut [f64]) {
        for (i, out) in out.iter_mut().enumerate() {
            let p = self.powers(i);
            let sum = p[0].abs() + 2.0 * p[1].abs() + 3.0 * p[2].abs() + 4.0 * p[3].abs();
            *out = (largest_speed(p) * (1.0 + 1e-6)).min(sum);
        }
    }

    /// Coordinate `i` in powers of `s`: `p₁ … p₄` of [`speed_bounds`](Self::speed_bounds).
    /// (Inlined: called per coordinate and step from several places, it was left a call, which
    /// cost the audit's speed bounds 5 % of a run's instructions.)
    #[inline(always)]
    fn powers(&self, i: usize) -> [f64; 4] {
        self.track(i).powers()
    }
}

/// One coordinate of an interpolant, `y(s) = y0 + s(Δ + (1 − s)(c₃ + s(c₄ + (1 − s)d)))`, or a
/// sum of coordinates: the interpolant is linear in its data, so the sum of tracks is the track of
/// the sum. The audit follows each link's ends, `l + Σ_{j<k} r_j`, as such prefix sums, in O(1)
/// per state instead of O(n).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Track {
    y0: f64,
    diff: f64,
    c3: f64,
    c4: f64,
    dense: f64,
}

impl Track {
    /// A coordinate that stays at `y` throughout.
    pub fn constant(y: f64) -> Track {
        Track {
            y0: y,
            ..Track::default()
        }
    }

    /// The coordinate at fraction `s` of the step.
    #[inline(always)]
    pub fn at(&self, s: f64) -> f64 {
        let Track {
            y0,
            diff,
            c3,
            c4,
            dense,
        } = *self;
        y0 + s * (diff + (1.0 - s) * (c3 + s * (c4 + (1.0 - s) * dense)))
    }

    /// Its rate `dy/ds` at fraction `s`.
    pub fn rate(&self, s: f64) -> f64 {
        rate(self.powers(), s)
    }

    /// In powers of `s`: `p₁ … p₄` of [`Interpolant::speed_bounds`].
    #[inline(always)]
    fn powers(&self) -> [f64; 4] {
        let Track {
            diff,
            c3,
            c4,
            dense: d,
            ..
        } = *self;
        [diff + c3, c4 - c3 + d, -(c4 + 2.0 * d), d]
    }
}

impl core::ops::Add for Track {
    type Output = Track;

    fn add(self, other: Track) -> Track {
        Track {
            y0: self.y0 + other.y0,
            diff: self.diff + other.diff,
            c3: self.c3 + other.c3,
            c4: self.c4 + other.c4,
            dense: self.dense + other.dense,
        }
    }
}

/// `y'(s) = p₁ + 2p₂s + 3p₃s² + 4p₄s³` for `y = y0 + p₁s + p₂s² + p₃s³ + p₄s⁴`.
fn rate([p1, p2, p3, p4]: [f64; 4], s: f64) -> f64 {
    p1 + s * (2.0 * p2 + s * (3.0 * p3 + s * 4.0 * p4))
}

/// The real roots of `y'' = 2p₂ + 6p₃s + 12p₄s²` for `y = y0 + p₁s + p₂s² + p₃s³ + p₄s⁴`, NaN
/// (or infinite) where there are fewer than two.
fn inflections([_, p2, p3, p4]: [f64; 4]) -> [f64; 2] {
    let (a, b, c) = (12.0 * p4, 6.0 * p3, 2.0 * p2);
    if a == 0.0 {
        return [-c / b, f64::NAN];
    }
    let discriminant = b * b - 4.0 * a * c;
    if discriminant < 0.0 {
        return [f64::NAN; 2];
    }
    // The root of larger magnitude first, then the other from their product (no cancellation).
    let q = -0.5 * (b + b.signum() * discriminant.sqrt());
    [q / a, c / q]
}

/// `max |y'(s)|` over `s ∈ [0, 1]` for `y = y0 + p₁s + p₂s² + p₃s³ + p₄s⁴`: at the ends, or at
/// a root of `y''` inside.
fn largest_speed(p: [f64; 4]) -> f64 {
    let speed = |s: f64| rate(p, s).abs();
    let inside = inflections(p)
        .into_iter()
        .filter(|s| (0.0..=1.0).contains(s));
    inside.fold(speed(0.0).max(speed(1.0)), |m, s| m.max(speed(s)))
}

/// The root of `f` in `[a, b]` if its signs at the ends differ, for `f` monotone there: by 64
/// bisections, or fewer where the midpoint is no longer between the ends.
fn monotone_root(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> Option<f64> {
    let rising = f(a) < 0.0;
    if rising == (f(b) < 0.0) {
        return None;
    }
    for _ in 0..64 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if (f(m) < 0.0) == rising {
            a = m;
        } else {
            b = m;
        }
    }
    Some(0.5 * (a + b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The step of a loose Dormand–Prince run (θ over a step of 9.4 time units), whose speed the
    /// coefficient sum overstated 34-fold.
    #[test]
    fn the_speed_bound_is_the_largest_speed_and_above_every_sampled_one() {
        let (y0, y1, f0, f1, dense) = (
            [2.5951571305975194],
            [-0.12602726806142428],
            [0.10169106988337415],
            [-0.14227495241988633],
            [26.886627251761677],
        );
        let path = Interpolant {
            y0: &y0,
            y1: &y1,
            f0: &f0,
            f1: &f1,
            dense: &dense,
            h: 9.426126137317558,
        };
        let mut bound = [0.0];
        path.speed_bounds(&mut bound);
        let (mut sampled, mut at, mut previous) = (0.0_f64, [0.0], y0[0]);
        let steps = 100_000;
        for k in 1..=steps {
            path.at(k as f64 / steps as f64, &mut at);
            sampled = sampled.max((at[0] - previous).abs() * steps as f64);
            previous = at[0];
        }
        assert!(
            bound[0] >= sampled,
            "{} below a sampled speed {sampled}",
            bound[0]
        );
        assert!(
            bound[0] <= 1.001 * sampled,
            "{} far above the largest speed {sampled}",
            bound[0]
        );
    }

    #[test]
    fn the_rate_is_the_derivative_of_the_state() {
        let (y0, y1, f0, f1, dense) = ([0.3], [-0.2], [0.7], [-1.1], [0.9]);
        let path = Interpolant {
            y0: &y0,
            y1: &y1,
            f0: &f0,
            f1: &f1,
            dense: &dense,
            h: 2.0,
        };
        let (mut below, mut above) = ([0.0], [0.0]);
        for s in [0.0, 0.37, 1.0] {
            let rate = path.track(0).rate(s);
            path.at(s - 1e-6, &mut below);
            path.at(s + 1e-6, &mut above);
            let difference = (above[0] - below[0]) / 2e-6;
            assert!((rate - difference).abs() < 1e-8, "{s}: {rate} {difference}");
        }
        // At the ends, the step times the derivatives there.
        let rate = path.track(0).rate(1.0);
        assert!((rate - 2.0 * f1[0]).abs() < 1e-14, "{rate}");
    }

    /// The track of a sum of coordinates is the sum of their tracks, at every fraction of the
    /// step and in its rate: the audit's link ends, followed as prefix sums.
    #[test]
    fn the_track_of_a_sum_is_the_sum_of_the_tracks() {
        let (y0, y1, f0, f1, dense) = (
            [0.3, 1.7],
            [-0.2, 2.5],
            [0.7, 0.1],
            [-1.1, 3.0],
            [0.9, -4.0],
        );
        let path = Interpolant {
            y0: &y0,
            y1: &y1,
            f0: &f0,
            f1: &f1,
            dense: &dense,
            h: 2.0,
        };
        let sum = Track::constant(0.5) + path.track(0) + path.track(1);
        let mut y = [0.0; 2];
        for s in [0.0, 0.25, 0.61, 1.0] {
            path.at(s, &mut y);
            let rates = path.track(0).rate(s) + path.track(1).rate(s);
            assert!((sum.at(s) - (0.5 + y[0] + y[1])).abs() < 1e-14, "{s}");
            assert!((sum.rate(s) - rates).abs() < 1e-13, "{s}");
        }
    }

    proptest::proptest! {
        /// The range holds every sampled value over the step's first `s_end`, and is attained:
        /// the sampled extremes come within the sampling's resolution of its ends.
        #[test]
        fn the_range_holds_the_path_and_is_attained(
            ends in proptest::array::uniform2(-2.0..2.0_f64),
            rates in proptest::array::uniform2(-3.0..3.0_f64),
            dense in -30.0..30.0_f64,
            rk4 in proptest::bool::ANY,
            s_end in 0.01..=1.0_f64,
        ) {
            let dense = [if rk4 { 0.0 } else { dense }];
            let path = Interpolant {
                y0: &ends[..1],
                y1: &ends[1..],
                f0: &rates[..1],
                f1: &rates[1..],
                dense: &dense,
                h: 1.5,
            };
            let [(s_low, low), (s_high, high)] = path.range(0, s_end);
            proptest::prop_assert!((0.0..=s_end).contains(&s_low) && (0.0..=s_end).contains(&s_high));
            let (within_low, within_high) = path.loose_range(0);
            proptest::prop_assert!(within_low <= low && high <= within_high);
            if path.monotone(0) {
                let ends = [path.coordinate_at(0, 0.0), path.coordinate_at(0, s_end)];
                proptest::prop_assert!(ends.contains(&low) && ends.contains(&high));
            }
            let (mut sampled_low, mut sampled_high) = (f64::INFINITY, f64::NEG_INFINITY);
            let samples = 20_000;
            for k in 0..=samples {
                let y = path.coordinate_at(0, s_end * k as f64 / samples as f64);
                (sampled_low, sampled_high) = (sampled_low.min(y), sampled_high.max(y));
            }
            let slack = 1e-12 * (1.0 + low.abs().max(high.abs()));
            proptest::prop_assert!(low <= sampled_low + slack && sampled_high <= high + slack);
            // Sampled every 5e-5 of the step near a smooth extremum: within ~(5e-5)²·|y''|.
            let flat = 1e-7 * (1.0 + dense[0].abs());
            proptest::prop_assert!(sampled_low - low <= flat, "{} {}", low, sampled_low);
            proptest::prop_assert!(high - sampled_high <= flat, "{} {}", high, sampled_high);
        }
    }

    #[test]
    fn the_largest_speed_of_simple_paths() {
        // y = s: speed 1; y = s² − s: speed 1 at both ends; y = s⁴: 4 at s = 1.
        assert_eq!(largest_speed([1.0, 0.0, 0.0, 0.0]), 1.0);
        assert_eq!(largest_speed([-1.0, 1.0, 0.0, 0.0]), 1.0);
        assert_eq!(largest_speed([0.0, 0.0, 0.0, 1.0]), 4.0);
        // y' = 1 − 12s + 12s² (y = s − 6s² + 4s³): its minimum −2 at s = 1/2.
        assert!((largest_speed([1.0, -6.0, 4.0, 0.0]) - 2.0).abs() < 1e-15);
    }
}
