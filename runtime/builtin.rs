//! The built-in scenarios: the paper's two examples.
//!
//! The arm, the gains and the initial link lengths are as printed in the paper. The start angle,
//! the target and the obstacles are a **reconstruction** (the paper's figures are lost), chosen so
//! that the obstacles lie in the arm's path and the timeline resembles the paper's. They come from
//! `tests/data/scenarios.json`.

use crate::{Arm, Coverage, Gains, JointState, Obstacle, Scenario, Target};

/// A built-in scenario's name and a one-line description.
pub const BUILTINS: [(&str, &str); 2] = [
    (
        "paper-rp3",
        "the paper's RP³ example: 3 links, 1 obstacle (geometry reconstructed)",
    ),
    (
        "paper-rp4",
        "the paper's RP⁴ example (its Scenario B): 4 links, 2 obstacles (geometry reconstructed)",
    ),
];

/// The default scenario of the command line.
pub const DEFAULT_BUILTIN: &str = "paper-rp3";

/// The built-in scenario called `name`, if there is one.
///
/// ```
/// use lbcs::{builtin, BUILTINS};
///
/// for (name, _description) in BUILTINS {
///     let scenario = builtin(name).unwrap();
///     assert!(scenario.validate().is_ok());
/// }
/// assert_eq!(builtin("paper-rp3").unwrap().arm.r_max.len(), 3);
/// assert!(builtin("no-such-scenario").is_none());
/// ```
pub fn builtin(name: &str) -> Option<Scenario> {
    match name {
        "paper-rp3" => Some(paper(
            &[0.7, 0.6, 0.5],
            Target {
                a: 3.5,
                b: 3.5,
                radius: 0.1,
            },
            &[(5.2, 2.1)],
        )),
        "paper-rp4" => Some(paper(
            &[0.7, 0.6, 0.5, 0.4],
            Target {
                a: 0.0,
                b: 6.5,
                radius: 0.1,
            },
            &[(4.3, 2.5), (2.5, 4.3)],
        )),
        _ => None,
    }
}

/// The paper's arm and gains (l = 4, r_max = 2.5, μ = 0.001, φ = 2e-4, α = 0.5, γ = Υ = 4e-4,
/// obstacles of radius 0.5 with β = 0.01), starting at θ = 0.
fn paper(r0: &[f64], target: Target, obstacles: &[(f64, f64)]) -> Scenario {
    let n = r0.len();
    Scenario {
        arm: Arm {
            base: 4.0,
            r_max: vec![2.5; n],
        },
        gains: Gains {
            alpha: 0.5,
            mu: 0.001,
            gamma: vec![0.0004; n],
            upsilon: vec![0.0004; n],
            phi: vec![0.0002; n],
        },
        target,
        waypoints: Vec::new(),
        obstacles: obstacles
            .iter()
            .map(|&(ox, oy)| Obstacle {
                ox,
                oy,
                ro: 0.5,
                beta: 0.01,
            })
            .collect(),
        coverage: Coverage::Prismatic,
        initial: JointState {
            theta: 0.0,
            r: r0.to_vec(),
        },
    }
}
