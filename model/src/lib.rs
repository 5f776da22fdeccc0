//! The one definition of the lbcs Lyapunov function.
//!
//! Every formula of the model is written here once, as generic Rust over the small [`Scalar`]
//! trait, and used in three roles:
//!
//! * with `f64` (or `f32`), it is the reference value of `L`;
//! * with num-dual's `Dual64` and `HyperDual64` (feature `num-dual`), it is differentiated by
//!   forward-mode autodiff, to first and second order;
//! * with `lbcs-codegen`'s symbolic scalar, it is traced into an expression graph, differentiated
//!   symbolically, and emitted as closed-form Rust kernels at build time.
//!
//! Because all three run this code, they cannot drift apart.
//!
//! The model is split where the generated code is split: the obstacle terms `β_i/W_i` depend on the
//! joint state only through the [`Pose`] (cos θ, sin θ, the prismatic length `R`), so the generator
//! emits one kernel per obstacle and a per-`n` kernel that takes their sum as an input.
//!
//! # The model
//!
//! A planar arm with a revolute base joint (angle θ, base link of length `l`) and `n` prismatic
//! links (extensions `r_k`). The joint state is `q = (θ, r_1, …, r_n)`; write `R = Σ r_k` and
//! `ρ = l + R`. The end effector is at `x = ρ cos θ`, `y = ρ sin θ`.
//!
//! ```text
//! H   = ½((x − a)² + (y − b)²)                      attraction to the target centre (a, b)
//! S_k = r_k,   Q_k = r_k,max − r_k                  link barriers
//! Ω_i = (cos θ (x − ox_i) + sin θ (y − oy_i)) / R
//! λ_i = min(max(0, Ω_i), 1)
//! X_i = x − λ_i R cos θ,   Y_i = y − λ_i R sin θ    closest point of the prismatic segment
//! W_i = ½((X_i − ox_i)² + (Y_i − oy_i)² − ro_i²)    obstacle i: centre (ox_i, oy_i), radius ro_i
//! L   = H · (α + Σ_k γ_k/Q_k + Σ_k Υ_k/S_k + Σ_i β_i/W_i)
//! ```
//!
//! Every gain (`r_k,max`, `γ_k`, `Υ_k`, `φ_k`, `β_i`) is its own number per link or obstacle. The
//! domain is `S_k > 0, Q_k > 0, W_i > 0`; outside it `L` has no meaning, and the runtime reports
//! such a state as an error, never as a number.
//!
//! **Coverage.** The paper's obstacle terms protect only the prismatic segment, from distance `l`
//! to `ρ` ([`Coverage::Prismatic`]); an obstacle near the base can cut the revolute link. The
//! whole-arm form ([`Coverage::WholeArm`], the default) protects the segment from the base: it
//! divides by `ρ > 0` instead of `R`, with `X_i = x − λ_i ρ cos θ`, `Y_i = y − λ_i ρ sin θ`.
//!
//! **Controllers.** `ω = −μ ∂L/∂θ`, `v_k = −φ_k ∂L/∂r_k`, `θ' = ω`, `r_k' = v_k`, so that along
//! the closed loop `L' = −(μ (∂L/∂θ)² + Σ φ_k (∂L/∂r_k)²) ≤ 0`: a gradient flow of `L` in joint
//! space with the gain matrix `diag(μ, φ_1, …, φ_n)`. `L = 0` on the whole (n−1)-dimensional set
//! of states that put the end effector at `(a, b)`, and obstacles can create genuine local minima
//! with `H > 0`: the controller is a local method.
//!
//! **Differentiating through the clamp.** `λ_i` is a clamp, but `W_i` is continuously
//! differentiable: in the interior `λ_i = Ω_i` minimises the distance, so `∂W_i/∂λ_i = 0` there
//! (the envelope theorem), and at either clamp `λ_i` is constant. Holding `λ_i` fixed and running
//! the chain rule through the clamp give the same gradient; the second derivative jumps at the two
//! kinks, so a derivative check covers the three regimes (λ interior, clamped at 0, clamped at 1).
//! In the interior, `W_i = ½(|o_i|² − (u·o_i)² − ro_i²)` with `u = (cos θ, sin θ)`, independent
//! of `R`.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]

#[cfg(not(any(feature = "std", feature = "libm")))]
compile_error!("lbcs-model needs `sin_cos`: enable the `std` feature (the default) or `libm`");

mod lyapunov;
mod obstacle;
mod params;
mod pose;
mod scalar;
#[cfg(test)]
mod tests;

pub use lyapunov::{
    attraction, link_barrier, link_barriers, link_slack, lyapunov, lyapunov_with_obstacles,
    lyapunov_with_sums, sum,
};
pub use obstacle::{
    closest_point, closest_point_distance, closest_point_parameter, covered_length,
    covered_segment, obstacle_barrier, obstacle_barriers, obstacle_clearance,
    obstacle_in_arm_frame,
};
pub use params::{Coverage, Globals, Link, Obstacle};
pub use pose::{Pose, QuarterTurn};
pub use scalar::Scalar;
