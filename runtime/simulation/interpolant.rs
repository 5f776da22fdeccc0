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
}
