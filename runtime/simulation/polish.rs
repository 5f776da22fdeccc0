//! Brent's one-dimensional minimization: the audit's final approach to a closest state.
//!
//! The audit's branch and bound only brackets a minimum of a clearance (to the tolerance of its
//! Lipschitz bound, which converges slowly); near the minimum the clearance is smooth, or has one
//! kink (a part passing through an obstacle's centre), and Brent's parabolic steps, with golden
//! sections as the fallback, locate it in a few more states.

/// The golden section's smaller fraction, `(3 − √5)/2`.
const GOLDEN: f64 = 0.381_966_011_250_105_1;

/// The points of a Brent search inside its bracket `[a, b]`: the lowest seen `x`, the second
/// lowest `w`, the previous `w` (`v`), each with its value.
struct Points {
    a: f64,
    b: f64,
    x: (f64, f64),
    w: (f64, f64),
    v: (f64, f64),
}

impl Points {
    /// Folds in the value `fu` at `u`, narrowing the bracket.
    fn fold(&mut self, (u, fu): (f64, f64)) {
        if fu <= self.x.1 {
            if u >= self.x.0 {
                self.a = self.x.0;
            } else {
                self.b = self.x.0;
            }
            (self.v, self.w, self.x) = (self.w, self.x, (u, fu));
            return;
        }
        if u < self.x.0 {
            self.a = u;
        } else {
            self.b = u;
        }
        if fu <= self.w.1 || self.w.0 == self.x.0 {
            (self.v, self.w) = (self.w, (u, fu));
        } else if fu <= self.v.1 || self.v.0 == self.x.0 || self.v.0 == self.w.0 {
            self.v = (u, fu);
        }
    }

    /// The step of the parabola through `x`, `w`, `v` to its vertex, if that lands inside the
    /// bracket and is shorter than half the step before last (`previous`): else `None`.
    fn parabolic(&self, previous: f64) -> Option<f64> {
        let ((x, fx), (w, fw), (v, fv)) = (self.x, self.w, self.v);
        let r = (x - w) * (fx - fv);
        let q = (x - v) * (fx - fw);
        let mut p = (x - v) * q - (x - w) * r;
        let mut q = 2.0 * (q - r);
        if q > 0.0 {
            p = -p;
        }
        q = q.abs();
        let inside = p > q * (self.a - x) && p < q * (self.b - x);
        (inside && p.abs() < (0.5 * q * previous).abs()).then(|| p / q)
    }
}

/// The lowest value of `f` Brent's method finds in `[a, b]` from `x0` (with `f(x0) = f0`), and
/// where: `x` is located to `tolerance`, evaluating `f` at most `budget` times.
pub(super) fn minimize(
    mut f: impl FnMut(f64) -> f64,
    (a, b): (f64, f64),
    (x0, f0): (f64, f64),
    tolerance: f64,
    budget: u32,
) -> (f64, f64) {
    let mut points = Points {
        a,
        b,
        x: (x0, f0),
        w: (x0, f0),
        v: (x0, f0),
    };
    // The step taken last (`d`), and the one before it (`e`).
    let (mut d, mut e) = (0.0_f64, 0.0_f64);
    for _ in 0..budget {
        let x = points.x.0;
        let middle = 0.5 * (points.a + points.b);
        let tol = tolerance + f64::EPSILON * x.abs();
        if (x - middle).abs() <= 2.0 * tol - 0.5 * (points.b - points.a) {
            break;
        }
        let parabolic = (e.abs() > tol).then(|| points.parabolic(e)).flatten();
        match parabolic {
            Some(step) => {
                e = d;
                d = step;
                let u = x + d;
                if u - points.a < 2.0 * tol || points.b - u < 2.0 * tol {
                    d = tol.copysign(middle - x);
                }
            }
            None => {
                e = if x >= middle {
                    points.a - x
                } else {
                    points.b - x
                };
                d = GOLDEN * e;
            }
        }
        let u = if d.abs() >= tol {
            x + d
        } else {
            x + tol.copysign(d)
        };
        points.fold((u, f(u)));
    }
    points.x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs [`minimize`] on `f` over `[0, 1]` from `x0`; the minimum and the evaluations.
    fn run(f: impl Fn(f64) -> f64, x0: f64, tolerance: f64) -> ((f64, f64), u32) {
        let mut evaluations = 0;
        let counted = |s: f64| {
            evaluations += 1;
            f(s)
        };
        let found = minimize(counted, (0.0, 1.0), (x0, f(x0)), tolerance, 200);
        (found, evaluations)
    }

    #[test]
    fn a_smooth_minimum_takes_a_few_parabolic_steps() {
        let f = |s: f64| (s - 0.3141).powi(2) + 0.1 * (s - 0.3141).powi(3) + 2.0;
        let ((x, fx), evaluations) = run(f, 0.5, 1e-10);
        assert!((x - 0.3141).abs() < 1e-8, "{x}");
        assert!((fx - 2.0).abs() < 1e-15, "{fx}");
        assert!(evaluations < 20, "{evaluations}");
    }

    #[test]
    fn a_kink_is_located_to_the_tolerance() {
        let f = |s: f64| (s - 0.6180).abs() * 3.0 - 0.5;
        let ((x, fx), evaluations) = run(f, 0.25, 1e-12);
        assert!((x - 0.6180).abs() < 1e-11, "{x}");
        assert!(fx - (-0.5) < 3e-11, "{fx}");
        assert!(evaluations < 80, "{evaluations}");
    }

    #[test]
    fn a_minimum_at_an_end_of_the_bracket_is_approached() {
        let ((x, fx), _) = run(|s| 1.0 - s, 0.99, 1e-12);
        assert!(1.0 - x < 1e-11 && fx < 1e-11, "{x} {fx}");
    }
}
