//! A `#![no_std]` crate that runs the lbcs controller in `f32` without allocating: CI builds it
//! (`cargo build -p lbcs-no-std-check`, where `lbcs` and `lbcs-model` are built with
//! `default-features = false`), so that both stay usable on embedded targets.
//!
//! What it covers: `lbcs::Controller::<3, f32, [Obstacle<f32>; 1]>` (the generated kernels at
//! f32, `sin_cos_f32`, the domain checks, `DomainError`, `ParameterError`) and `lbcs-model`'s `L`
//! with `libm`. Nothing here allocates, and there is no allocator to call.
#![no_std]
#![forbid(unsafe_code)]

use lbcs::{Control, Controller, Coverage, DomainError, Globals, Link, Model, Obstacle};
use lbcs_model::lyapunov;

const LINKS: [Link<f64>; 3] = [Link {
    r_max: 1.0,
    gamma: 0.01,
    upsilon: 0.01,
}; 3];
const GLOBALS: Globals<f64> = Globals {
    base: 0.5,
    alpha: 0.5,
    a: 1.2,
    b: 1.2,
};
const OBSTACLES: [Obstacle<f64>; 1] = [Obstacle {
    ox: 1.9,
    oy: 0.7,
    ro: 0.2,
    beta: 0.01,
}];

/// The arm's controller in `f32`, its one obstacle stored inline: a fixed-size value.
pub type ArmController = Controller<3, f32, [Obstacle<f32>; 1]>;

/// The controller for the check's model, with `μ = 1` and `φ_k = 1`.
pub fn controller() -> Result<ArmController, lbcs::ParameterError> {
    let model = Model {
        links: &LINKS,
        globals: &GLOBALS,
        obstacles: &OBSTACLES,
        coverage: Coverage::WholeArm,
    };
    Controller::<3, f32, _>::from_parameters(&model, 1.0, &[1.0; 3])
}

/// One step of a joint loop: the velocities `(ω, v)` at `(θ, r)`, or the barrier crossed.
pub fn velocities(
    controller: &ArmController,
    theta: f32,
    r: &[f32; 3],
) -> Result<(f32, [f32; 3]), DomainError> {
    let Control { scalars, v, .. } = controller.control(theta, r)?;
    Ok((scalars.omega, v))
}

/// `L` of the same arm from `lbcs-model` directly, in `f32`, on the stack only.
pub fn value(theta: f32, r: &[f32; 3]) -> f32 {
    let link = LINKS[0].map(|x| x as f32);
    let globals = GLOBALS.map(|x| x as f32);
    let obstacles = [OBSTACLES[0].map(|x| x as f32)];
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
    use super::*;

    /// `L` in f64 from the model, the reference of both checks below.
    fn value64(theta: f64, r: &[f64; 3]) -> f64 {
        lbcs_model::lyapunov(theta, r, &LINKS, &GLOBALS, &OBSTACLES, Coverage::WholeArm)
    }

    /// The f32 model agrees with itself in f64 to single precision at a well-conditioned state.
    #[test]
    fn f32_value_is_close_to_f64() {
        let wide = value64(0.1, &[0.4, 0.5, 0.6]);
        let narrow = f64::from(value(0.1, &[0.4, 0.5, 0.6]));
        assert!((narrow - wide).abs() <= 1e-5 * wide, "{narrow} vs {wide}");
    }

    /// The no_std f32 controller gives the model's `L`, decreases it, and names a crossed
    /// barrier.
    #[test]
    fn f32_controller_controls_and_rejects() {
        let controller = controller().unwrap();
        let control = controller.control(0.1, &[0.4, 0.5, 0.6]).unwrap();
        let wide = value64(0.1, &[0.4, 0.5, 0.6]);
        let value = f64::from(control.scalars.value);
        assert!((value - wide).abs() <= 1e-5 * wide, "{value} vs {wide}");
        assert!(control.scalars.l_dot < 0.0);
        let (omega, v) = velocities(&controller, 0.1, &[0.4, 0.5, 0.6]).unwrap();
        assert_eq!((omega, v), (control.scalars.omega, control.v));
        assert_eq!(
            controller.control(0.1, &[0.4, 1.0, 0.6]),
            Err(DomainError::Extension {
                link: 1,
                r: 1.0,
                r_max: 1.0
            })
        );
    }
}
