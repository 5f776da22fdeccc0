//! TEMPORARY stub until lbcs-codegen lands: no generated kernels, N_MAX = 0.
use std::{env, fs, path::PathBuf};
fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap());
    fs::write(out.join("kernels.rs"), r#"
/// Largest `n` with a generated kernel.
pub const N_MAX: usize = 0;
/// Runs the generated value+gradient kernel for `r.len()` links, writing `∂L/∂r_k` into `d_r`;
/// returns `(L, ∂L/∂θ)`, or `None` when no kernel exists for that `n` (or the slices disagree).
pub fn dispatch_value_gradient<E>(
    _theta: f64, _r: &[f64], _links: &[Link<f64>], _globals: &Globals<f64>,
    _obstacles: impl FnOnce(&Pose<f64>) -> Result<ObstacleSum, E>, _d_r: &mut [f64],
) -> Option<Result<(f64, f64), E>> { None }
/// Runs the generated value-only kernel for `r.len()` links; `None` when none exists.
pub fn dispatch_value<E>(
    _theta: f64, _r: &[f64], _links: &[Link<f64>], _globals: &Globals<f64>,
    _obstacles: impl FnOnce(&Pose<f64>) -> Result<f64, E>,
) -> Option<Result<f64, E>> { None }
/// The obstacle kernel for a coverage mode.
pub fn obstacle_term(_coverage: Coverage, _pose: &Pose<f64>, _obstacle: &Obstacle<f64>) -> ObstacleTerm { ObstacleTerm::default() }
/// stub
pub fn obstacle_prismatic(_pose: &Pose<f64>, _obstacle: &Obstacle<f64>) -> ObstacleTerm { ObstacleTerm::default() }
/// stub
pub fn obstacle_whole_arm(_pose: &Pose<f64>, _obstacle: &Obstacle<f64>) -> ObstacleTerm { ObstacleTerm::default() }
/// The value-only obstacle kernel for a coverage mode.
pub fn obstacle_value(_coverage: Coverage, _pose: &Pose<f64>, _obstacle: &Obstacle<f64>) -> ObstacleValue { ObstacleValue::default() }
"#).unwrap();
}
