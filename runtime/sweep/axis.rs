//! The axes of a sweep (a field path and its values) and how points are drawn from them.

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::path::{FieldPath, PathError};
use crate::error::Bytes;

/// The values an axis takes.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// These values, in this order.
    List(Vec<f64>),
    /// `steps` values from `start` to `stop`, both included and distinct: evenly spaced, or with
    /// `log` evenly spaced in `log x` (a geometric progression; `start` and `stop` must then be
    /// positive).
    /// Random samples are uniform (log-uniform) over `[start, stop]`.
    Range {
        /// The first value.
        start: f64,
        /// The last value.
        stop: f64,
        /// How many values, at least 2.
        steps: usize,
        /// Spaced evenly in `log x` rather than in `x`.
        log: bool,
    },
}

/// One axis of a sweep: a field of the scenario and the values it takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    path: FieldPath,
    values: Values,
}

/// Why an axis, or the sweep as a whole, cannot be run. Every variant names the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A field path is not one of the scenario schema's, or its index is out of range.
    #[error(transparent)]
    Path(#[from] PathError),
    /// An axis's values are empty, not finite, or a range is malformed.
    #[error("axis `{path}`: {reason}")]
    Values {
        /// The axis's path.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The sweep has no axis.
    #[error("a sweep needs at least one axis")]
    NoAxes,
    /// Two axes set the same number: the same field, or a list and one of its entries.
    #[error("axis `{path}` sets what axis `{earlier}` sets: give each number one axis")]
    DuplicateAxis {
        /// The path.
        path: String,
        /// The earlier axis's path.
        earlier: String,
    },
    /// More points than the cap, the `max_points` of [`Sweep::new`](super::Sweep::new) (usually
    /// [`MAX_POINTS`](super::MAX_POINTS)).
    #[error(
        "the sweep has {} points, more than max_points = {cap} (the cap of Sweep::new); \
         raise max_points to run it",
        PointCount(*.points)
    )]
    TooManyPoints {
        /// The points asked for (a grid's product of axis lengths, `u128::MAX` where that
        /// overflows).
        points: u128,
        /// The cap.
        cap: usize,
    },
    /// `samples = 0`.
    #[error("samples must be at least 1")]
    NoSamples,
    /// The simulation settings are invalid (for every point alike).
    #[error("invalid simulation settings: {0}")]
    Settings(crate::ScenarioError),
    /// A point index passed to [`Sweep::run_points`](super::Sweep::run_points) is past the end.
    #[error("point {index} is out of range: the sweep has {len} points")]
    PointOutOfRange {
        /// The index.
        index: usize,
        /// The number of points.
        len: usize,
    },
    /// More worker threads asked for than [`MAX_JOBS`](super::MAX_JOBS).
    #[error(
        "{field} = {jobs}: more than the {max} worker threads a sweep may run (MAX_JOBS); a \
         point is CPU-bound, so threads beyond the cores only cost memory and switching: ask for at most {max}, \
         or leave it unset for one per core"
    )]
    TooManyJobs {
        /// Where the number came from: `RunOptions::jobs` or `RAYON_NUM_THREADS`.
        field: &'static str,
        /// The threads asked for.
        jobs: usize,
        /// The most allowed.
        max: usize,
    },
    /// The points that would run at once could hold more than `simulation.memory_limit`
    /// leaves beside what the caller keeps for the sweep.
    #[error(
        "{threads} points at once could hold about {} ({} each: a run's scenario, working memory \
         and recording), above simulation.memory_limit = {limit} bytes{}; {}",
        Bytes(*.threads as f64 * *.point_bytes),
        Bytes(*.point_bytes),
        beside_table(*.kept),
        memory_advice(*.fit)
    )]
    MemoryLimit {
        /// The points that would run at once: the worker threads.
        threads: usize,
        /// An upper bound on the bytes one point holds while it runs.
        point_bytes: f64,
        /// The limit, in bytes.
        limit: u64,
        /// The bytes the caller keeps for the whole sweep, counted first
        /// ([`RunOptions::kept_per_point`](crate::sweep::RunOptions::kept_per_point)).
        kept: f64,
        /// The most points that fit at once (0: not even one).
        fit: usize,
    },
    /// What the caller keeps for every point of the sweep
    /// ([`RunOptions::kept_per_point`](crate::sweep::RunOptions::kept_per_point): a table of
    /// results, a map) could alone hold more than `simulation.memory_limit`.
    #[error(
        "the sweep's {points} points could hold about {} in its table alone ({} each: the row \
         kept for the summary and the map, and the point's place in the list still to run), \
         above simulation.memory_limit = {limit} bytes; make the sweep smaller (fewer steps or \
         samples), or raise simulation.memory_limit",
        Bytes(*.points as f64 * *.row_bytes),
        Bytes(*.row_bytes)
    )]
    TableTooLarge {
        /// The sweep's points.
        points: usize,
        /// The bytes kept per point.
        row_bytes: f64,
        /// The limit, in bytes.
        limit: u64,
    },
    /// The worker threads could not be started.
    #[error("cannot start the sweep's worker threads: {0}")]
    Threads(String),
}

/// A number of points as [`SweepError::TooManyPoints`] says it: a grid's product that
/// overflowed (`u128::MAX`) is "more than 3.4e38", not that number.
#[derive(Clone, Copy, Debug)]
pub struct PointCount(pub u128);

impl core::fmt::Display for PointCount {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.0 {
            u128::MAX => write!(f, "more than {:.1e}", u128::MAX as f64),
            points => write!(f, "{points}"),
        }
    }
}

/// What a [`SweepError::MemoryLimit`] says of the bytes kept for the sweep, if any.
fn beside_table(kept: f64) -> String {
    if kept > 0.0 {
        format!(" less the {} kept for the sweep's table", Bytes(kept))
    } else {
        String::new()
    }
}

/// What a [`SweepError::MemoryLimit`] offers: fewer jobs, where some fit.
fn memory_advice(fit: usize) -> String {
    match fit {
        0 => "one point alone does not fit: raise simulation.memory_limit".to_owned(),
        fit => format!("run at most {fit} at a time (jobs), or raise simulation.memory_limit"),
    }
}

impl Axis {
    /// An axis over the field at `path`. Its values must be finite; a range needs `steps ≥ 2`,
    /// `start ≠ stop` (else every step is the same point) and `start, stop > 0` when `log`.
    pub fn new(path: &str, values: Values) -> Result<Axis, SweepError> {
        let path = FieldPath::parse(path)?;
        let invalid = |reason: String| SweepError::Values {
            path: path.to_string(),
            reason,
        };
        match &values {
            Values::List(list) if list.is_empty() => return Err(invalid("no values".into())),
            Values::List(list) => {
                if let Some(bad) = list.iter().find(|v| !v.is_finite()) {
                    return Err(invalid(format!("the value {bad} is not a finite number")));
                }
            }
            &Values::Range {
                start,
                stop,
                steps,
                log,
            } => {
                if !(start.is_finite() && stop.is_finite()) {
                    return Err(invalid(format!(
                        "range start = {start}, stop = {stop} must be finite"
                    )));
                }
                if steps < 2 {
                    return Err(invalid(format!(
                        "range steps = {steps}: a range needs at least 2 steps (for one value \
                         give a list of one)"
                    )));
                }
                // Every value of such a range is `start`: `steps` runs of one point.
                if start == stop {
                    return Err(invalid(format!(
                        "range start = stop = {start}: all {steps} steps would be the same \
                         point (for one value give a list of one)"
                    )));
                }
                if log && !(start > 0.0 && stop > 0.0) {
                    return Err(invalid(format!(
                        "a log range needs start and stop above 0, not {start} and {stop}"
                    )));
                }
            }
        }
        Ok(Axis { path, values })
    }

    /// The field this axis sets.
    pub fn path(&self) -> &FieldPath {
        &self.path
    }

    /// Its values.
    pub fn values(&self) -> &Values {
        &self.values
    }

    /// The number of values on a grid.
    pub fn len(&self) -> usize {
        match &self.values {
            Values::List(list) => list.len(),
            Values::Range { steps, .. } => *steps,
        }
    }

    /// Never: an axis has at least one value.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The `i`-th value on a grid (`i < len`).
    pub fn value(&self, i: usize) -> f64 {
        match self.values {
            Values::List(ref list) => list[i.min(list.len() - 1)],
            Values::Range {
                start,
                stop,
                steps,
                log,
            } => {
                let m = (steps - 1) as f64;
                let i = i.min(steps - 1) as f64;
                // Both ends exact: neither exp∘ln nor x·m/m is the identity in floating point.
                if i == 0.0 {
                    return start;
                }
                if i == m {
                    return stop;
                }
                let x = if log {
                    // In decades, with one rounding of the exponent's numerator: 1e-4 to 1e-2
                    // passes 1e-3 itself (by `ln` and `exp`, 0.0010000000000000002).
                    let (from, to) = (start.log10(), stop.log10());
                    let exponent = (from * (m - i) + to * i) / m;
                    10f64.powf(if exponent.is_finite() {
                        exponent
                    } else {
                        from * ((m - i) / m) + to * (i / m)
                    })
                } else {
                    // Round values such as 2.1 correctly rounded: one rounding of an exact-ish
                    // numerator. Near the f64 limit the products overflow; then the weights
                    // come first, each term bounded by its endpoint.
                    let exact = (start * (m - i) + stop * i) / m;
                    if exact.is_finite() {
                        exact
                    } else {
                        start * ((m - i) / m) + stop * (i / m)
                    }
                };
                within(x, start, stop)
            }
        }
    }

    /// A random value: uniform (log-uniform) over a range, a uniform choice from a list.
    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        match self.values {
            Values::List(ref list) => list[rng.random_range(0..list.len())],
            Values::Range {
                start, stop, log, ..
            } => {
                let u: f64 = rng.random();
                let x = if log {
                    (start.ln() + u * (stop.ln() - start.ln())).exp()
                } else if (stop - start).is_finite() {
                    start + u * (stop - start)
                } else {
                    // stop − start overflows when the ends are far apart near the f64 limit.
                    start * (1.0 - u) + stop * u
                };
                within(x, start, stop)
            }
        }
    }
}

/// `x` clamped to the range between `start` and `stop`: each of the interpolations above is
/// exact in real arithmetic, but its roundings may step one ulp past an end (and past `f64::MAX`,
/// to infinity, when an end is near it). For finite ends the result is finite and in the range.
fn within(x: f64, start: f64, stop: f64) -> f64 {
    x.clamp(start.min(stop), start.max(stop))
}

/// Which points of the axes a sweep evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// Every combination of the axes' values. Point `i` is read in mixed radix with the **last**
    /// axis fastest: for axes `a` (3 values) and `b` (2), the points are `(a0,b0), (a0,b1),
    /// (a1,b0), …`.
    Grid,
    /// `count` random points. Point `i` is drawn from ChaCha8 seeded with `seed` on stream `i`, so
    /// that each point depends only on `(seed, i)`: the same in every run, in any order, on any
    /// number of threads.
    Random {
        /// The number of points.
        count: usize,
        /// The seed ([`DEFAULT_SEED`] unless chosen).
        seed: u64,
    },
}

/// The seed of [`Sampling::Random`] when the user gives none.
pub const DEFAULT_SEED: u64 = 0x5EED;

impl Sampling {
    /// The number of points over `axes`, or an error above `cap`.
    pub(super) fn count(&self, axes: &[Axis], cap: usize) -> Result<usize, SweepError> {
        let points = match *self {
            Sampling::Grid => axes
                .iter()
                .fold(1u128, |n, axis| n.saturating_mul(axis.len() as u128)),
            Sampling::Random { count: 0, .. } => return Err(SweepError::NoSamples),
            Sampling::Random { count, .. } => count as u128,
        };
        match usize::try_from(points) {
            Ok(points) if points <= cap => Ok(points),
            _ => Err(SweepError::TooManyPoints { points, cap }),
        }
    }

    /// The axis values of point `index` (which the caller has checked is in range).
    pub(super) fn point(&self, axes: &[Axis], index: usize) -> Vec<f64> {
        match *self {
            Sampling::Grid => {
                let mut values = vec![0.0; axes.len()];
                let mut rest = index;
                for (value, axis) in values.iter_mut().zip(axes).rev() {
                    *value = axis.value(rest % axis.len());
                    rest /= axis.len();
                }
                values
            }
            Sampling::Random { seed, .. } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(index as u64);
                axes.iter().map(|axis| axis.sample(&mut rng)).collect()
            }
        }
    }
}
