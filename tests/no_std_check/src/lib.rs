//! A `#![no_std]` crate that evaluates the lbcs model in `f32` without allocating: CI builds it
//! (`cargo build -p lbcs-no-std-check`), so that the model stays usable on embedded targets.
//!
//! What it covers today: `lbcs-model` (the one definition of `L`) with `default-features = false`
//! and `libm`. The generated kernels and `lbcs::Controller` are not yet `no_std` (the `lbcs` crate
//! needs `std` for its controllers' parameter storage and the num-dual fallback).
#![no_std]
#![forbid(unsafe_code)]

use lbcs_model::{Coverage, Globals, Link, Obstacle, lyapunov};

/// `L` of a three-link arm with one obstacle, in `f32`, on the stack only.
pub fn value(theta: f32, r: &[f32; 3]) -> f32 {
    let link = Link {
        r_max: 1.0,
        gamma: 0.01,
        upsilon: 0.01,
    };
    let globals = Globals {
        base: 0.5,
        alpha: 0.5,
        a: 1.2,
        b: 1.2,
    };
    let obstacles = [Obstacle {
        ox: 1.9,
        oy: 0.7,
        ro: 0.2,
        beta: 0.01,
    }];
    lyapunov(
        theta,
        r,
        &[link; 3],
        &globals,
        &obstacles,
        Coverage::WholeArm,
    )
}

#[cfg(test)]
mod tests {
    /// The f32 model agrees with itself in f64 to single precision at a well-conditioned state.
    #[test]
    fn f32_value_is_close_to_f64() {
        let link = lbcs_model::Link {
            r_max: 1.0,
            gamma: 0.01,
            upsilon: 0.01,
        };
        let globals = lbcs_model::Globals {
            base: 0.5,
            alpha: 0.5,
            a: 1.2,
            b: 1.2,
        };
        let obstacles = [lbcs_model::Obstacle {
            ox: 1.9,
            oy: 0.7,
            ro: 0.2,
            beta: 0.01,
        }];
        let wide: f64 = lbcs_model::lyapunov(
            0.1,
            &[0.4, 0.5, 0.6],
            &[link; 3],
            &globals,
            &obstacles,
            lbcs_model::Coverage::WholeArm,
        );
        let narrow = f64::from(super::value(0.1, &[0.4, 0.5, 0.6]));
        assert!((narrow - wide).abs() <= 1e-5 * wide, "{narrow} vs {wide}");
    }
}
