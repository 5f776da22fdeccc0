//! # lbcs: Lyapunov-based velocity control of an RPⁿ robot arm
//!
//! A planar arm with a revolute base joint and `n` prismatic links must bring its end effector
//! `(x, y) = (cos θ, sin θ)(l + Σ r_k)` into a target disk, avoid disk obstacles and keep every
//! link inside `0 < r_k < r_k,max`. The Lyapunov function
//! `L = H·(α + Σ γ_k/Q_k + Σ Υ_k/S_k + Σ β_i/W_i)` (defined in the `lbcs-model` crate,
//! re-exported as [`lbcs_model`]) gives the controllers `ω = −μ ∂L/∂θ` and `v_k = −φ_k ∂L/∂r_k`.
//!
//! ```
//! use lbcs::{builtin, Controller, DomainError};
//!
//! fn main() -> Result<(), Box<dyn std::error::Error>> {
//!     // A scenario: the paper's RP³ arm.
//!     let scenario = builtin("paper-rp3").expect("a built-in scenario");
//!
//!     // A controller for n = 3 links, fixed at compile time: no allocation, static dispatch to
//!     // the generated kernel for n = 3.
//!     let controller = Controller::<3>::new(&scenario)?;
//!
//!     let control = controller.control(0.0, &[0.7, 0.6, 0.5])?;
//!     assert!(control.scalars.l_dot <= 0.0);
//!
//!     // Outside the domain the controller says which barrier was crossed.
//!     let error = controller.control(0.0, &[0.7, 0.6, 2.5]).unwrap_err();
//!     assert!(matches!(error, DomainError::Extension { link: 2, .. }));
//!     Ok(())
//! }
//! ```
//!
//! * The model is defined once, in [`lbcs_model`], generically.
//! * `build.rs` traces it with `lbcs-codegen` and emits closed-form, unrolled `∂L/∂θ, ∂L/∂r_k`
//!   kernels for each `n ≤ N_MAX` ([`kernels`], generic over `f64`, `f32` and batch lanes); above
//!   that, generated kernels for any `n` (one per link, one per pose: O(n + q), no allocation).
//!   The num-dual [`reference`](mod@reference) is the property tests' oracle.
//! * [`Controller<N>`] (compile-time `n`, for real-time loops) and [`DynController`] (runtime `n`)
//!   evaluate the control law without allocating, and report a state outside the domain as a
//!   [`DomainError`], never as a NaN.
//! * `Controller<N, f32>` computes in single precision on the same kernels ([`Precision`]), and
//!   `Controller<N, S, [Obstacle<S>; Q]>` keeps its obstacles inline ([`ObstacleStorage`]). Without
//!   the default `std` feature the crate is `#![no_std]` and needs no allocator: the kernels,
//!   [`Controller`] (built by [`Controller::from_parameters`]), [`DomainError`] and [`trig`].
//! * With `std`, nalgebra vectors in and out: `Controller::control_vector`,
//!   [`Control::gradient`], `JointState` ↔ `DVector`.
//! * [`Controller::control_batch`] evaluates many states in lanes of [`batch::LANES`] (2 on the
//!   x86-64 baseline, 4 with AVX), vectorised across states ([`batch`]).
//! * Both detect AVX2 and FMA once, when the controller is built, and then run an instance of the
//!   same code compiled for them ([`Isa`], [`Controller::with_isa`]): the same bits, faster.
//! * [`Controller::hessian`] and [`DynController::hessian`] add the Hessian of `L` (generated
//!   kernels, and their structure in `R = Σ r_k` above [`kernels::HESSIAN_N_MAX`]), as nalgebra
//!   matrices; [`analysis`] finds
//!   the critical points of `L` from them and tells minima from saddles.
//! * [`Scenario`] holds a whole problem and validates it ([`ScenarioError`]);
//!   [`simulation::simulate`] integrates the closed loop and audits the physical arm.
//! * With the `serde` and `toml` features, `lbcs::file` reads and writes scenario files
//!   (`Scenario::from_toml_str`, `Scenario::from_json_str`, `Scenario::from_path`).
//! * [`sweep`] runs a scenario over a grid or random sample of its parameters, in parallel.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(unsafe_code)]
#![warn(missing_docs)]
#![warn(clippy::too_many_lines)]
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > 0.0)` is the domain test that also rejects NaN"
)]

#[cfg(feature = "std")]
pub mod analysis;
#[cfg(feature = "std")]
pub mod batch;
#[cfg(feature = "std")]
mod builtin;
mod controller;
mod domain;
mod error;
#[cfg(feature = "serde")]
pub mod file;
#[cfg(feature = "std")]
pub mod geometry;
#[cfg(feature = "std")]
mod hessian;
#[cfg(feature = "std")]
mod interop;
// The one module with `unsafe`: running the AVX2+FMA instance of the kernels after detection.
#[allow(unsafe_code)]
mod isa;
pub mod kernels;
mod parameters;
#[cfg(feature = "std")]
pub mod reference;
#[cfg(feature = "std")]
mod scenario;
#[cfg(feature = "std")]
pub mod simulation;
#[cfg(feature = "std")]
pub mod sweep;
pub mod trig;
#[cfg(feature = "std")]
mod validation;

#[cfg(feature = "std")]
pub use builtin::{BUILTINS, DEFAULT_BUILTIN, builtin};
pub use controller::{Control, ControlScalars, Controller};
#[cfg(feature = "std")]
pub use controller::{DynControl, DynController};
pub use domain::Model;
pub use error::DomainError;
#[cfg(feature = "std")]
pub use error::ScenarioError;
#[cfg(feature = "std")]
pub use hessian::{DYN_HESSIAN_N_MAX, DynSecondOrder, FIXED_HESSIAN_N_MAX, SecondOrder};
pub use isa::Isa;
pub use kernels::N_MAX;
pub use lbcs_model::{self, Coverage, Globals, Link, Obstacle, Pose, QuarterTurn};
pub use parameters::{DefaultObstacles, Field, ObstacleStorage, ParameterError, Precision};
#[cfg(feature = "std")]
pub use scenario::{Arm, Gains, JointState, Report, Scenario, ScenarioWarning, Target};

/// The README's examples, compiled and run as doctests so that they stay true.
#[cfg(all(doctest, feature = "std"))]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
