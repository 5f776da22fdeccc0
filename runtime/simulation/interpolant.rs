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
            let (y0, y1) = (self.y0[i], self.y1[i]);
            let diff = y1 - y0;
            let c3 = self.h * self.f0[i] - diff;
            let c4 = diff - self.h * self.f1[i] - c3;
            *out = y0 + s * (diff + (1.0 - s) * (c3 + s * (c4 + (1.0 - s) * self.dense[i])));
        }
    }

    /// For each coordinate, a bound on `|dy/ds|` over the whole step, `s ∈ [0, 1]`.
    ///
    /// In powers of `s` the interpolant is `y0 + (Δ + c₃)s + (c₄ − c₃ + d)s² − (c₄ + 2d)s³ + d s⁴`,
    /// so `|y'(s)| ≤ |Δ + c₃| + 2|c₄ − c₃ + d| + 3|c₄ + 2d| + 4|d|` on `[0, 1]`.
    pub fn speed_bounds(&self, out: &mut [f64]) {
        for (i, out) in out.iter_mut().enumerate() {
            let diff = self.y1[i] - self.y0[i];
            let c3 = self.h * self.f0[i] - diff;
            let c4 = diff - self.h * self.f1[i] - c3;
            let d = self.dense[i];
            *out = (diff + c3).abs()
                + 2.0 * (c4 - c3 + d).abs()
                + 3.0 * (c4 + 2.0 * d).abs()
                + 4.0 * d.abs();
        }
    }
}
