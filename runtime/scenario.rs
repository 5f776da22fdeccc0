//! A scenario: the arm, its gains, the target, the obstacles and the initial state, with validation.

use crate::{Coverage, Obstacle, ScenarioError};

/// The arm: a revolute base link of length `l` and `n` prismatic links.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm {
    /// `l`, the revolute base link.
    pub base: f64,
    /// `r_k,max` for each prismatic link.
    pub r_max: Vec<f64>,
}

/// Every gain of the controller. Per-link gains are per-link numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    /// `α`, the constant of the bracket.
    pub alpha: f64,
    /// `μ`, the angular gain: `ω = −μ ∂L/∂θ`.
    pub mu: f64,
    /// `γ_k`, the extension-barrier gains.
    pub gamma: Vec<f64>,
    /// `Υ_k`, the retraction-barrier gains.
    pub upsilon: Vec<f64>,
    /// `φ_k`, the link gains: `v_k = −φ_k ∂L/∂r_k`.
    pub phi: Vec<f64>,
}

/// The target disk: centre `(a, b)` and radius `r_τ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// x of the centre.
    pub a: f64,
    /// y of the centre.
    pub b: f64,
    /// `r_τ`: the end effector has arrived once it is inside this disk.
    pub radius: f64,
}

/// A joint state `q = (θ, r_1, …, r_n)` with `n` known at run time.
#[derive(Clone, Debug, PartialEq)]
pub struct JointState {
    /// θ, the base angle.
    pub theta: f64,
    /// `r_k`, the extensions of the prismatic links.
    pub r: Vec<f64>,
}

/// Everything that defines a control problem: the model's parameters and the initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The arm.
    pub arm: Arm,
    /// The gains.
    pub gains: Gains,
    /// The target disk.
    pub target: Target,
    /// The obstacles, each with its own `β_i`.
    pub obstacles: Vec<Obstacle<f64>>,
    /// Which part of the arm the obstacle terms protect.
    pub coverage: Coverage,
    /// The initial joint state.
    pub initial: JointState,
}

/// A problem that does not make a scenario invalid, but that a user should know about.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScenarioWarning {
    /// The straight line from the base to the target centre crosses an obstacle: the arm cannot
    /// point at the target, so the controller can converge only to the edge of the target disk,
    /// if at all.
    #[error("obstacles[{obstacle}] blocks the line of sight from the base to the target centre")]
    LineOfSight {
        /// The obstacle.
        obstacle: usize,
    },
    /// With the paper's coverage, the revolute base link is not protected, and it crosses the
    /// obstacle at the start pose or would at the target pose.
    #[error(
        "obstacles[{obstacle}] reaches inside radius l = {base}: the paper's coverage does not protect the base link there (consider coverage = \"whole_arm\")"
    )]
    UnprotectedBaseLink {
        /// The obstacle.
        obstacle: usize,
        /// `l`.
        base: f64,
    },
    /// Part of the target disk lies outside the arm's reach; only the rest can be reached.
    #[error("target: part of the disk lies outside the arm's reach ({min}, {max})")]
    TargetDiskPartlyUnreachable {
        /// `l`.
        min: f64,
        /// `l + Σ r_k,max`.
        max: f64,
    },
}

/// The outcome of [`Scenario::check`]: every error and every warning.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Problems that make the scenario invalid.
    pub errors: Vec<ScenarioError>,
    /// Problems worth knowing.
    pub warnings: Vec<ScenarioWarning>,
}

impl Scenario {
    /// The number of prismatic links, `n`.
    pub fn links(&self) -> usize {
        self.arm.r_max.len()
    }

    /// Checks the scenario and returns its warnings, or the first error.
    pub fn validate(&self) -> Result<Vec<ScenarioWarning>, ScenarioError> {
        let report = self.check();
        match report.errors.into_iter().next() {
            Some(error) => Err(error),
            None => Ok(report.warnings),
        }
    }

    /// Checks the scenario and reports every error and warning.
    ///
    /// Geometric checks run only once the numbers are sound, so that one bad number yields one
    /// error rather than a cascade.
    pub fn check(&self) -> Report {
        let mut errors = Vec::new();
        self.check_numbers(&mut errors);
        if !errors.is_empty() {
            return Report {
                errors,
                warnings: Vec::new(),
            };
        }
        let mut warnings = Vec::new();
        self.check_geometry(&mut errors, &mut warnings);
        Report { errors, warnings }
    }

    fn check_numbers(&self, errors: &mut Vec<ScenarioError>) {
        let n = self.links();
        if n == 0 {
            errors.push(ScenarioError::NoLinks);
        }
        let mut positive = |field: String, value: f64| {
            errors.extend(require_positive(|| field, value).err());
        };
        positive("arm.base".into(), self.arm.base);
        for (k, &r_max) in self.arm.r_max.iter().enumerate() {
            positive(format!("arm.r_max[{k}]"), r_max);
        }
        positive("gains.alpha".into(), self.gains.alpha);
        positive("gains.mu".into(), self.gains.mu);
        for (name, list) in self.per_link_gains() {
            for (k, &gain) in list.iter().enumerate() {
                positive(format!("gains.{name}[{k}]"), gain);
            }
        }
        positive("target.radius".into(), self.target.radius);
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            positive(format!("obstacles[{i}].ro"), obstacle.ro);
            positive(format!("obstacles[{i}].beta"), obstacle.beta);
        }

        let mut finite = |field: String, value: f64| {
            errors.extend(require_finite(|| field, value).err());
        };
        finite("target.a".into(), self.target.a);
        finite("target.b".into(), self.target.b);
        finite("initial.theta".into(), self.initial.theta);
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            finite(format!("obstacles[{i}].ox"), obstacle.ox);
            finite(format!("obstacles[{i}].oy"), obstacle.oy);
        }

        let lengths = self
            .per_link_gains()
            .map(|(name, list)| (format!("gains.{name}"), list.len()))
            .into_iter()
            .chain([("initial.r".to_string(), self.initial.r.len())]);
        for (field, len) in lengths {
            if len != n {
                errors.push(ScenarioError::LengthMismatch {
                    field,
                    len,
                    expected: n,
                });
            }
        }

        for (k, (&r, &r_max)) in self.initial.r.iter().zip(&self.arm.r_max).enumerate() {
            let field = format!("initial.r[{k}]");
            if !r.is_finite() {
                errors.push(ScenarioError::NotFinite { field, value: r });
            } else if !(r > 0.0 && r < r_max) {
                errors.push(ScenarioError::LinkOutOfRange {
                    field,
                    value: r,
                    r_max,
                });
            }
        }
    }

    fn check_geometry(&self, errors: &mut Vec<ScenarioError>, warnings: &mut Vec<ScenarioWarning>) {
        let base = self.arm.base;
        let max = base + self.arm.r_max.iter().sum::<f64>();
        let target = &self.target;
        let distance = target.a.hypot(target.b);
        if !(distance > base && distance < max) {
            errors.push(ScenarioError::TargetUnreachable {
                distance,
                min: base,
                max,
            });
        } else if distance - target.radius <= base || distance + target.radius >= max {
            warnings.push(ScenarioWarning::TargetDiskPartlyUnreachable { min: base, max });
        }

        let pose = crate::Pose::new(self.initial.theta, base, &self.initial.r);
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            let centre_distance = obstacle.ox.hypot(obstacle.oy);
            if centre_distance <= obstacle.ro {
                errors.push(ScenarioError::ObstacleOverBase { obstacle: i });
                continue;
            }
            if (target.a - obstacle.ox).hypot(target.b - obstacle.oy) <= obstacle.ro {
                errors.push(ScenarioError::TargetInsideObstacle { obstacle: i });
            }
            let clearance = lbcs_model::obstacle_clearance(&pose, obstacle, self.coverage);
            if !(clearance > 0.0) {
                errors.push(ScenarioError::StartInsideObstacle {
                    obstacle: i,
                    clearance,
                });
            }
            if segment_distance((0.0, 0.0), (target.a, target.b), (obstacle.ox, obstacle.oy))
                <= obstacle.ro
            {
                warnings.push(ScenarioWarning::LineOfSight { obstacle: i });
            }
            if self.coverage == Coverage::Prismatic && centre_distance - obstacle.ro < base {
                warnings.push(ScenarioWarning::UnprotectedBaseLink { obstacle: i, base });
            }
        }
    }

    fn per_link_gains(&self) -> [(&'static str, &Vec<f64>); 3] {
        [
            ("gamma", &self.gains.gamma),
            ("upsilon", &self.gains.upsilon),
            ("phi", &self.gains.phi),
        ]
    }
}

/// `value` must be finite; `field` names it in the error.
pub(crate) fn require_finite(
    field: impl FnOnce() -> String,
    value: f64,
) -> Result<(), ScenarioError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ScenarioError::NotFinite {
            field: field(),
            value,
        })
    }
}

/// `value` must be finite and positive; `field` names it in the error.
pub(crate) fn require_positive(
    field: impl FnOnce() -> String,
    value: f64,
) -> Result<(), ScenarioError> {
    if !value.is_finite() {
        Err(ScenarioError::NotFinite {
            field: field(),
            value,
        })
    } else if value <= 0.0 {
        Err(ScenarioError::NotPositive {
            field: field(),
            value,
        })
    } else {
        Ok(())
    }
}

/// Distance from point `p` to the segment from `a` to `b`.
fn segment_distance(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let length_squared = dx * dx + dy * dy;
    let t = if length_squared > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / length_squared).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a.0 + t * dx - p.0).hypot(a.1 + t * dy - p.1)
}
