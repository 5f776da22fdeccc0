//! Random arms and obstacles in each regime of the clamp, for the kernel tests.

use lbcs_model::{Coverage, Globals, Link, Obstacle, Pose, QuarterTurn};

use crate::graph::{Graph, NodeId};

/// A graph with the inputs `x` and `y`.
pub(super) fn graph_xy() -> (Graph, NodeId, NodeId) {
    let mut graph = Graph::new();
    let x = graph.input("x");
    let y = graph.input("y");
    (graph, x, y)
}

/// A tiny deterministic generator (xorshift), so tests need no extra dependency.
pub(super) struct Rng(pub(super) u64);

impl Rng {
    pub(super) fn uniform(&mut self, low: f64, high: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        low + (high - low) * ((self.0 >> 11) as f64 / (1_u64 << 53) as f64)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Regime {
    Interior,
    ClampedAtZero,
    ClampedAtOne,
}

pub(super) const REGIMES: [Regime; 3] = [
    Regime::Interior,
    Regime::ClampedAtZero,
    Regime::ClampedAtOne,
];

/// An obstacle next to the arm at pose `(theta, base, prismatic)` whose closest point is in
/// `regime`, with a clearance well inside the domain and away from the clamp's kinks.
pub(super) fn obstacle_in(
    rng: &mut Rng,
    theta: f64,
    base: f64,
    prismatic: f64,
    coverage: Coverage,
    regime: Regime,
) -> Obstacle<f64> {
    let reach = base + prismatic;
    let start = match coverage {
        Coverage::Prismatic => base,
        Coverage::WholeArm => 0.0,
    };
    let length = reach - start;
    // Distance along the arm from the base: λ = (reach − along)/length.
    let along = match regime {
        Regime::Interior => start + length * rng.uniform(0.2, 0.8),
        Regime::ClampedAtZero => reach + rng.uniform(0.3, 1.0),
        Regime::ClampedAtOne => start - rng.uniform(0.3, 1.0),
    };
    let side = rng.uniform(0.8, 1.5)
        * if rng.uniform(0.0, 1.0) < 0.5 {
            -1.0
        } else {
            1.0
        };
    let (s, c) = theta.sin_cos();
    Obstacle {
        ox: along * c - side * s,
        oy: along * s + side * c,
        ro: rng.uniform(0.1, 0.5),
        beta: rng.uniform(0.5, 2.0),
    }
}

pub(super) fn obstacle_inputs(
    graph: &Graph,
    pose: &Pose<f64>,
    obstacle: &Obstacle<f64>,
) -> Vec<f64> {
    let by_name = |name: &str| match name {
        "cos" => pose.cos,
        "sin" => pose.sin,
        "base" => pose.base,
        "prismatic" => pose.prismatic,
        "ox" => obstacle.ox,
        "oy" => obstacle.oy,
        "ro" => obstacle.ro,
        "beta" => obstacle.beta,
        other => panic!("unknown input {other}"),
    };
    graph
        .input_names()
        .iter()
        .map(|name| by_name(name))
        .collect()
}

/// `[W, β/W, ∂/∂θ, ∂/∂R]` from the traced obstacle graph.
pub(super) fn obstacle_outputs(
    traced: &crate::Traced,
    pose: &Pose<f64>,
    obstacle: &Obstacle<f64>,
) -> Vec<f64> {
    let inputs = obstacle_inputs(&traced.graph, pose, obstacle);
    let values = traced.graph.eval_all(&inputs, &mut |_, _| unreachable!());
    traced.outputs.iter().map(|o| values[o.index()]).collect()
}

pub(super) fn relative_error(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + b.abs())
}

/// A random arm of `n` links in the domain, with obstacles in the given regimes.
pub(super) struct Scene {
    pub(super) theta: f64,
    pub(super) r: Vec<f64>,
    pub(super) links: Vec<Link<f64>>,
    pub(super) globals: Globals<f64>,
    pub(super) obstacles: Vec<Obstacle<f64>>,
    pub(super) coverage: Coverage,
}

pub(super) fn scene(rng: &mut Rng, n: usize, coverage: Coverage, regimes: &[Regime]) -> Scene {
    let links: Vec<Link<f64>> = (0..n)
        .map(|_| Link {
            r_max: rng.uniform(1.0, 2.0),
            gamma: rng.uniform(0.01, 0.5),
            upsilon: rng.uniform(0.01, 0.5),
        })
        .collect();
    let r: Vec<f64> = links
        .iter()
        .map(|l| l.r_max * rng.uniform(0.2, 0.8))
        .collect();
    let globals = Globals {
        base: rng.uniform(1.0, 3.0),
        alpha: rng.uniform(0.1, 1.0),
        a: rng.uniform(-3.0, 3.0),
        b: rng.uniform(-3.0, 3.0),
    };
    let theta = rng.uniform(-3.0, 3.0);
    let prismatic: f64 = r.iter().sum();
    let obstacles = regimes
        .iter()
        .map(|regime| obstacle_in(rng, theta, globals.base, prismatic, coverage, *regime))
        .collect();
    Scene {
        theta,
        r,
        links,
        globals,
        obstacles,
        coverage,
    }
}

impl Scene {
    pub(super) fn lyapunov(&self, theta: f64, r: &[f64]) -> f64 {
        lbcs_model::lyapunov(
            theta,
            r,
            &self.links,
            &self.globals,
            &self.obstacles,
            self.coverage,
        )
    }

    pub(super) fn inputs(&self, graph: &Graph) -> Vec<f64> {
        graph
            .input_names()
            .iter()
            .map(|name| self.input(name))
            .collect()
    }

    pub(super) fn input(&self, name: &str) -> f64 {
        match name {
            "theta" => self.theta,
            "base" => self.globals.base,
            "alpha" => self.globals.alpha,
            "a" => self.globals.a,
            "b" => self.globals.b,
            _ => {
                let (field, k) = name.rsplit_once('_').expect("indexed input");
                let k: usize = k.parse().unwrap();
                match field {
                    "r" => self.r[k],
                    "r_max" => self.links[k].r_max,
                    "gamma" => self.links[k].gamma,
                    "upsilon" => self.links[k].upsilon,
                    other => panic!("unknown input {other}"),
                }
            }
        }
    }

    /// The obstacle sum and its partials at `pose` from the traced obstacle kernel.
    pub(super) fn obstacle_sum(&self, kernel: &crate::Traced, pose: &[f64]) -> Vec<f64> {
        let pose = Pose {
            cos: pose[0],
            sin: pose[1],
            base: pose[2],
            prismatic: pose[3],
            quarter: QuarterTurn::none(pose[0], pose[1]),
        };
        self.obstacles.iter().fold(vec![0.0; 3], |sum, obstacle| {
            let term = obstacle_outputs(kernel, &pose, obstacle);
            vec![sum[0] + term[1], sum[1] + term[2], sum[2] + term[3]]
        })
    }
}
