//! Test support shared by the integration tests: the oracle cases of `tests/data/vectors.json`,
//! and a scenario's copy in another unit of length.
#![allow(dead_code)]

use lbcs::{Coverage, DynController, Globals, Link, Model, Obstacle};
use serde::Deserialize;

/// One oracle case: parameters, a state, and exact expected values (as decimal strings).
#[derive(Debug, Deserialize)]
pub struct Case {
    pub id: String,
    pub n: usize,
    pub q: usize,
    pub params: Params,
    pub state: State,
    pub expected: Expected,
    pub float64_noise: Noise,
}

#[derive(Debug, Deserialize)]
pub struct Params {
    pub l: f64,
    pub a: f64,
    pub b: f64,
    pub r_tau: f64,
    pub alpha: f64,
    pub mu: f64,
    pub rmax: Vec<f64>,
    pub gamma: Vec<f64>,
    pub upsilon: Vec<f64>,
    pub phi: Vec<f64>,
    pub obstacles: Vec<ObstacleParams>,
}

#[derive(Debug, Deserialize)]
pub struct ObstacleParams {
    pub ox: f64,
    pub oy: f64,
    pub ro: f64,
    pub beta: f64,
}

#[derive(Debug, Deserialize)]
pub struct State {
    pub theta: f64,
    pub r: Vec<f64>,
}

#[derive(Debug, Deserialize)]
pub struct Expected {
    #[serde(rename = "L")]
    pub l: String,
    #[serde(rename = "dL_dtheta")]
    pub dl_dtheta: String,
    #[serde(rename = "dL_dr")]
    pub dl_dr: Vec<String>,
    #[serde(rename = "Ldot")]
    pub ldot: String,
    pub omega: String,
    pub v: Vec<String>,
    #[serde(rename = "W")]
    pub w: Vec<String>,
    pub lambda_regime: Vec<String>,
    pub x: String,
    pub y: String,
}

#[derive(Debug, Deserialize)]
pub struct Noise {
    #[serde(rename = "L")]
    pub l: f64,
    #[serde(rename = "dL_dtheta")]
    pub dl_dtheta: f64,
    #[serde(rename = "dL_dr")]
    pub dl_dr: Vec<f64>,
    #[serde(rename = "Ldot")]
    pub ldot: f64,
}

#[derive(Debug, Deserialize)]
struct File {
    cases: Vec<Case>,
}

/// Every oracle case (400: n = 1..4, q = 0..4, all three λ regimes).
pub fn cases() -> Vec<Case> {
    let text = include_str!("../data/vectors.json");
    serde_json::from_str::<File>(text)
        .expect("tests/data/vectors.json parses")
        .cases
}

/// Parses one of the oracle's 30-digit decimal strings.
pub fn num(s: &str) -> f64 {
    s.parse()
        .unwrap_or_else(|_| panic!("oracle value {s:?} is a number"))
}

/// The oracle's tolerance: a small multiple of the case's f64 noise, or 1e-12 relative.
pub fn tolerance(expected: f64, noise: f64) -> f64 {
    (16.0 * noise).max(1e-12 * expected.abs())
}

/// Asserts `got` agrees with the oracle's `expected` within `tolerance`.
pub fn assert_oracle(case: &str, what: &str, got: f64, expected: f64, noise: f64) {
    let tol = tolerance(expected, noise);
    assert!(
        (got - expected).abs() <= tol,
        "{case}: {what} = {got:e}, oracle {expected:e}, |diff| = {:e} > tol {tol:e}",
        (got - expected).abs()
    );
}

impl Case {
    pub fn links(&self) -> Vec<Link<f64>> {
        let p = &self.params;
        (0..self.n)
            .map(|k| Link {
                r_max: p.rmax[k],
                gamma: p.gamma[k],
                upsilon: p.upsilon[k],
            })
            .collect()
    }

    pub fn globals(&self) -> Globals<f64> {
        let p = &self.params;
        Globals {
            base: p.l,
            alpha: p.alpha,
            a: p.a,
            b: p.b,
        }
    }

    pub fn obstacles(&self) -> Vec<Obstacle<f64>> {
        self.params
            .obstacles
            .iter()
            .map(|o| Obstacle {
                ox: o.ox,
                oy: o.oy,
                ro: o.ro,
                beta: o.beta,
            })
            .collect()
    }

    /// The case's controller (the oracle uses the paper's coverage).
    pub fn controller(&self) -> DynController {
        let (links, globals, obstacles) = (self.links(), self.globals(), self.obstacles());
        let model = Model {
            links: &links,
            globals: &globals,
            obstacles: &obstacles,
            coverage: Coverage::Prismatic,
        };
        DynController::from_model(&model, self.params.mu, &self.params.phi)
            .unwrap_or_else(|e| panic!("{}: {e}", self.id))
    }
}

/// `scenario` with every length times `s` and the gains scaled to match: `γ_k`, `Υ_k` by `s` and
/// `β_i` by `s²`, so that the bracket of `L` is unchanged and `L` scales by `s²`; `μ` by `s⁻²`,
/// so that `θ` moves as before, and the `r_k` move `s` times as fast with `φ_k` unchanged. The
/// closed loop is the same, in other units.
pub fn in_units(scenario: &lbcs::Scenario, s: f64) -> lbcs::Scenario {
    let mut scaled = scenario.clone();
    let lengths = |v: &mut Vec<f64>, s: f64| v.iter_mut().for_each(|x| *x *= s);
    scaled.arm.base *= s;
    lengths(&mut scaled.arm.r_max, s);
    lengths(&mut scaled.initial.r, s);
    lengths(&mut scaled.gains.gamma, s);
    lengths(&mut scaled.gains.upsilon, s);
    scaled.gains.mu /= s * s;
    for target in scaled.waypoints.iter_mut().chain([&mut scaled.target]) {
        (target.a, target.b, target.radius) = (s * target.a, s * target.b, s * target.radius);
    }
    for o in &mut scaled.obstacles {
        (o.ox, o.oy, o.ro, o.beta) = (s * o.ox, s * o.oy, s * o.ro, s * s * o.beta);
    }
    scaled
}
