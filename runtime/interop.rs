//! nalgebra vectors in and out, for code that keeps its state as nalgebra vectors: the joint
//! state `q = (θ, r_1, …, r_n)` as one `DVector`, the link extensions and the controller's outputs
//! per link as `SVector<S, N>`.
//!
//! `SVector<f64, N + 1>` cannot be named for a generic `N` on stable Rust, so a fixed-size state
//! is `θ` beside an `SVector<S, N>` of extensions, and the whole `q` is a `DVector` (as in
//! [`DynSecondOrder`](crate::DynSecondOrder)).

use nalgebra::{DVector, SVector};

use crate::{Control, Controller, DomainError, DynControl, JointState, ObstacleStorage, Precision};

impl<const N: usize, S: Precision, O: ObstacleStorage<S>> Controller<N, S, O> {
    /// [`control`](Self::control) at `θ` and the extensions as a nalgebra vector.
    ///
    /// ```
    /// use lbcs::{builtin, Controller};
    /// use nalgebra::SVector;
    ///
    /// let controller = Controller::<3>::new(&builtin("paper-rp3").unwrap())?;
    /// let r = SVector::<f64, 3>::new(0.7, 0.6, 0.5);
    /// let control = controller.control_vector(0.0, &r)?;
    /// // A step of the closed loop, in nalgebra arithmetic: r' = r + dt·v.
    /// let next = r + 0.01 * control.v_vector();
    /// assert!(controller.value(0.0, &next.into())? < control.scalars.value);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn control_vector(
        &self,
        theta: S,
        r: &SVector<S, N>,
    ) -> Result<Control<N, S>, DomainError> {
        self.control(theta, &(*r).into())
    }
}

impl<const N: usize, S: Precision> Control<N, S> {
    /// `∂L/∂r_k` as a nalgebra vector.
    pub fn d_r_vector(&self) -> SVector<S, N> {
        SVector::from(self.d_r)
    }

    /// `v_k = −φ_k ∂L/∂r_k` as a nalgebra vector.
    pub fn v_vector(&self) -> SVector<S, N> {
        SVector::from(self.v)
    }

    /// The whole gradient `(∂L/∂θ, ∂L/∂r_1, …, ∂L/∂r_n)` (allocates).
    ///
    /// ```
    /// use lbcs::{builtin, Controller};
    ///
    /// let control = Controller::<3>::new(&builtin("paper-rp3").unwrap())?.control(0.0, &[0.7, 0.6, 0.5])?;
    /// let gradient = control.gradient();
    /// assert_eq!(gradient.len(), 4);
    /// assert_eq!(gradient[0], control.scalars.d_theta);
    /// assert_eq!(gradient.rows(1, 3), control.d_r_vector());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn gradient(&self) -> DVector<S> {
        DVector::from_iterator(
            N + 1,
            core::iter::once(self.scalars.d_theta).chain(self.d_r),
        )
    }

    /// The joint velocities `(ω, v_1, …, v_n)` (allocates).
    pub fn velocity(&self) -> DVector<S> {
        DVector::from_iterator(N + 1, core::iter::once(self.scalars.omega).chain(self.v))
    }
}

impl DynControl {
    /// The whole gradient `(∂L/∂θ, ∂L/∂r_1, …, ∂L/∂r_n)` (allocates).
    pub fn gradient(&self) -> DVector<f64> {
        let d_r = self.d_r.iter().copied();
        DVector::from_iterator(
            d_r.len() + 1,
            core::iter::once(self.scalars.d_theta).chain(d_r),
        )
    }

    /// The joint velocities `(ω, v_1, …, v_n)` (allocates).
    pub fn velocity(&self) -> DVector<f64> {
        let v = self.v.iter().copied();
        DVector::from_iterator(v.len() + 1, core::iter::once(self.scalars.omega).chain(v))
    }
}

/// `q = (θ, r_1, …, r_n)`.
///
/// ```
/// use lbcs::JointState;
/// use nalgebra::DVector;
///
/// let state = JointState { theta: 0.1, r: vec![0.7, 0.6, 0.5] };
/// let q = DVector::from(&state);
/// assert_eq!(q, DVector::from_vec(vec![0.1, 0.7, 0.6, 0.5]));
/// assert_eq!(JointState::from_vector(&q), Some(state));
/// ```
impl From<&JointState> for DVector<f64> {
    fn from(state: &JointState) -> Self {
        DVector::from_iterator(
            state.r.len() + 1,
            core::iter::once(state.theta).chain(state.r.iter().copied()),
        )
    }
}

impl JointState {
    /// The joint state `(θ, r_1, …, r_n)` of a nalgebra vector, or `None` if it is empty (it has
    /// no θ).
    pub fn from_vector(q: &DVector<f64>) -> Option<Self> {
        let (&theta, r) = q.as_slice().split_first()?;
        Some(JointState {
            theta,
            r: r.to_vec(),
        })
    }
}
