//! Test only: lbcs kernels with a deliberate error in their derivative (lbcs-codegen's
//! `mutants` feature), one module per mutation. The property tests of lbcs (tests/properties.rs,
//! tests/hessian.rs) prove that they catch each one. Never use them for control.
#![forbid(unsafe_code)]

/// One module per mutant: the generated file, against the runtime's kernel types.
macro_rules! mutants {
    ($($(#[$doc:meta])* $name:ident),* $(,)?) => {$(
        $(#[$doc])*
        #[allow(clippy::all, missing_docs)]
        pub mod $name {
            use lbcs::kernels::*;
            #[allow(unused_imports)]
            use lbcs::{Coverage, Globals, Link, Obstacle, Pose};
            include!(concat!(env!("OUT_DIR"), "/", stringify!($name), ".rs"));
        }
    )*};
}

mutants! {
    /// `value_gradient_3` without `R̄ += Ō·∂(obstacle sum)/∂R`.
    obstacle_sum_prismatic,
    /// `value_gradient_3` without `θ̄ += Ō·∂(obstacle sum)/∂θ`.
    obstacle_sum_theta,
    /// `value_gradient_3` without the adjoint of link 0's extension barrier `γ_0/Q_0`.
    first_link_barrier,
    /// The obstacle kernels without the first term of `∂/∂θ`, `along·∂/∂across`.
    obstacle_theta_first_term,
    /// `value_gradient_hessian_3` without `∂(∂(obstacle sum)/∂θ)/∂R`.
    hessian_obstacle_cross,
}
