//! Parameter sweeps: one base [`Scenario`], one or more [axes](Axis) over fields of its schema,
//! every point simulated in parallel and reported as a [`PointResult`] with its [`PointClass`].
//!
//! Points are evaluated on a rayon pool of [`RunOptions::jobs`] threads (at most [`MAX_JOBS`],
//! and never more than the points) and streamed back as they finish (in completion order; each result carries its point index). A point that is not a valid
//! scenario is a result with its error, never a failure of the sweep. Setting
//! [`RunOptions::cancel`] stops the sweep after the runs in progress; what finished is kept.
//!
//! ```
//! use lbcs::simulation::Settings;
//! use lbcs::sweep::{Axis, PointClass, RunOptions, Sampling, Sweep, Values, MAX_POINTS};
//!
//! let base = lbcs::builtin("paper-rp3").unwrap();
//! let axes = vec![
//!     Axis::new("target.radius", Values::List(vec![0.1, 0.0]))?,
//!     Axis::new("target.b", Values::Range { start: 3.5, stop: 4.5, steps: 2, log: false })?,
//! ];
//! let sweep = Sweep::new(base, Settings::default(), axes, Sampling::Grid, MAX_POINTS)?;
//! assert_eq!(sweep.len(), 4);
//! assert_eq!(sweep.point(1), Some(vec![0.1, 4.5]));
//!
//! let mut results: Vec<_> = sweep.run(RunOptions::default())?.collect();
//! results.sort_by_key(|r| r.index);
//! assert_eq!(results[0].class(), PointClass::Arrived);
//! // A target disk of radius 0 is not a valid scenario, but still a result.
//! assert_eq!(results[2].class(), PointClass::Invalid);
//! assert!(results[2].result.as_ref().unwrap_err().to_string().contains("target.radius"));
//! # Ok::<(), lbcs::sweep::SweepError>(())
//! ```

mod axis;
mod outcome;
mod path;

use std::num::NonZeroUsize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::simulation::{Settings, simulate};
use crate::{Scenario, ScenarioError};

pub use axis::{Axis, DEFAULT_SEED, PointCount, Sampling, SweepError, Values};
pub use outcome::{Measured, PointClass, UnknownClass};
pub use path::{FieldPath, KNOWN_PATHS, PathError, set};

/// The most points a sweep may have unless the caller raises the cap: a million runs are hours
/// of work even at the paper's quick scenarios, and the index space stays far from overflow.
pub const MAX_POINTS: usize = 1_000_000;

/// The most worker threads a sweep may run, whether asked for in [`RunOptions::jobs`] or by
/// `RAYON_NUM_THREADS`. A point is a CPU-bound simulation, so threads beyond the cores only add
/// stacks and scheduling; 1024 is above the core count of any machine a sweep is likely to meet,
/// and far below the tens of thousands of threads that exhaust memory before a point runs.
pub const MAX_JOBS: usize = 1024;

/// A base scenario, its settings, and the axes to sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    base: Scenario,
    settings: Settings,
    axes: Vec<Axis>,
    sampling: Sampling,
    len: usize,
}

/// Why a point could not be simulated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PointError {
    /// The point is not a valid scenario.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// An axis's field is not in this scenario.
    #[error(transparent)]
    Path(#[from] PathError),
}

/// One evaluated point.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct PointResult {
    /// The point's index, `0..sweep.len()`.
    pub index: usize,
    /// The axis values, in the order of the axes.
    pub values: Vec<f64>,
    /// The run's figures, or why the point is not a valid scenario.
    pub result: Result<Measured, PointError>,
    /// The time the point took (building the scenario, validating, simulating).
    pub wall_time: Duration,
}

impl PointResult {
    /// The outcome class; [`PointClass::Invalid`] for a point with an error.
    pub fn class(&self) -> PointClass {
        match &self.result {
            Ok(measured) => measured.class,
            Err(_) => PointClass::Invalid,
        }
    }
}

/// How to run a sweep.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Worker threads, at most [`MAX_JOBS`]; `None` for `RAYON_NUM_THREADS` if it is set to a
    /// positive number, else one per core. A run uses no more threads than it has points
    /// ([`RunOptions::threads`]).
    pub jobs: Option<NonZeroUsize>,
    /// Set it to stop: no point starts after it is set, and the runs in progress finish. At most
    /// `2 × threads` results arrive after it is set: those queued (the queue holds one per
    /// thread) and those in progress.
    pub cancel: Arc<AtomicBool>,
    /// Bytes the caller keeps per point of the whole sweep beside the runs (a table of its
    /// results, a map): counted against `simulation.memory_limit` before the points that run at
    /// once ([`Sweep::threads`]). 0 for a caller that keeps nothing.
    pub kept_per_point: f64,
}

impl RunOptions {
    /// The threads a run of `points` points gets: those asked for, capped by the points (a thread
    /// beyond them would only wait) and at least one. More than [`MAX_JOBS`] asked for is an
    /// error naming where the number came from, checked before any thread starts.
    pub fn threads(&self, points: usize) -> Result<usize, SweepError> {
        let asked = match self.jobs {
            Some(jobs) => Some(("RunOptions::jobs", jobs.get())),
            None => environment_threads().map(|jobs| ("RAYON_NUM_THREADS", jobs)),
        };
        let threads = match asked {
            Some((field, jobs)) if jobs > MAX_JOBS => {
                return Err(SweepError::TooManyJobs {
                    field,
                    jobs,
                    max: MAX_JOBS,
                });
            }
            Some((_, jobs)) => jobs,
            // One per core; a machine of more cores than `MAX_JOBS` runs `MAX_JOBS`.
            None => std::thread::available_parallelism()
                .map_or(1, NonZeroUsize::get)
                .min(MAX_JOBS),
        };
        Ok(threads.min(points).max(1))
    }
}

/// `RAYON_NUM_THREADS` as rayon reads it: a positive number, or `None` (unset, 0 or not a
/// number: rayon's default of one per core).
fn environment_threads() -> Option<usize> {
    let text = std::env::var("RAYON_NUM_THREADS").ok()?;
    text.parse().ok().filter(|&n| n > 0)
}

impl Sweep {
    /// A sweep of `base` over `axes`. Every axis must set a field of `base` (an index in range),
    /// and no two axes the same number (a list and one of its entries overlap); a grid may have
    /// at most `max_points` points (usually [`MAX_POINTS`]), and so may a random sampling.
    pub fn new(
        base: Scenario,
        settings: Settings,
        axes: Vec<Axis>,
        sampling: Sampling,
        max_points: usize,
    ) -> Result<Sweep, SweepError> {
        if axes.is_empty() {
            return Err(SweepError::NoAxes);
        }
        settings.validate().map_err(SweepError::Settings)?;
        for (i, axis) in axes.iter().enumerate() {
            if let Some(earlier) = axes[..i].iter().find(|a| a.path().overlaps(axis.path())) {
                return Err(SweepError::DuplicateAxis {
                    path: axis.path().to_string(),
                    earlier: earlier.path().to_string(),
                });
            }
            axis.path().set(&mut base.clone(), axis.value(0))?;
        }
        let len = sampling.count(&axes, max_points)?;
        Ok(Sweep {
            base,
            settings,
            axes,
            sampling,
            len,
        })
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Never: a sweep has at least one point.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The axes.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The base scenario.
    pub fn base(&self) -> &Scenario {
        &self.base
    }

    /// The settings of every run.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// How the points are drawn.
    pub fn sampling(&self) -> Sampling {
        self.sampling
    }

    /// The axis values of point `index`, or `None` past the end.
    pub fn point(&self, index: usize) -> Option<Vec<f64>> {
        (index < self.len).then(|| self.sampling.point(&self.axes, index))
    }

    /// The base scenario with the axes set to `values` (one per axis, as [`Sweep::point`] gives).
    pub fn scenario(&self, values: &[f64]) -> Result<Scenario, PathError> {
        let mut scenario = self.base.clone();
        for (axis, &value) in self.axes.iter().zip(values) {
            axis.path().set(&mut scenario, value)?;
        }
        Ok(scenario)
    }

    /// The first point that is a valid scenario with the settings (what [`simulation::check`]
    /// checks), or `None` for a sweep of no points; if no point is valid, point 0's error. A
    /// sweep with no valid point has nothing to map: its base is invalid in a field that no
    /// axis value mends. The points are checked in order until one passes, which is usually the
    /// first; none is simulated.
    ///
    /// [`simulation::check`]: crate::simulation::check
    pub fn first_valid_point(&self) -> Result<Option<usize>, PointError> {
        let check = |index: usize| -> Result<(), PointError> {
            let scenario = self.scenario(&self.sampling.point(&self.axes, index))?;
            crate::simulation::check(&scenario, &self.settings)?;
            Ok(())
        };
        match (0..self.len).find(|&index| check(index).is_ok()) {
            Some(index) => Ok(Some(index)),
            None if self.len == 0 => Ok(None),
            None => check(0).map(|()| None),
        }
    }

    /// Simulates point `index` on the calling thread, or `None` past the end.
    pub fn evaluate(&self, index: usize) -> Option<PointResult> {
        let started = Instant::now();
        let values = self.point(index)?;
        let result = self
            .scenario(&values)
            .map_err(PointError::from)
            .and_then(|scenario| Ok(simulate(&scenario, &self.settings)?))
            .map(Measured::of);
        Some(PointResult {
            index,
            values,
            result,
            wall_time: started.elapsed(),
        })
    }

    /// Runs every point in parallel; the results arrive as the points finish. (The indices are
    /// a range, never a list: no allocation grows with the number of points.)
    pub fn run(&self, options: RunOptions) -> Result<Results, SweepError> {
        self.run_indices(0..self.len, self.len, options)
    }

    /// Runs the points `indices` (for example those missing from an interrupted sweep).
    pub fn run_points(
        &self,
        indices: Vec<usize>,
        options: RunOptions,
    ) -> Result<Results, SweepError> {
        if let Some(&index) = indices.iter().find(|&&i| i >= self.len) {
            return Err(SweepError::PointOutOfRange {
                index,
                len: self.len,
            });
        }
        let total = indices.len();
        self.run_indices(indices, total, options)
    }

    /// An upper bound on the bytes one point holds while it runs: its scenario (the base's lists,
    /// copied), the run's working memory and its recording ([`Settings::working_bytes`],
    /// [`Settings::recording_bytes`]).
    pub fn point_bytes(&self) -> f64 {
        let (n, q) = (self.base.links(), self.base.obstacles.len());
        let values = 8.0 * self.axes.len() as f64;
        let scenario = self.base.size_bytes() + values;
        scenario + self.settings.working_bytes(n, q) + self.settings.recording_bytes(n, q)
    }

    /// What the caller keeps for the whole sweep beside its runs, in bytes: every point's
    /// [`RunOptions::kept_per_point`].
    pub fn kept_bytes(&self, options: &RunOptions) -> f64 {
        self.len as f64 * options.kept_per_point
    }

    /// The threads a run of `points` of this sweep's points gets: [`RunOptions::threads`], as
    /// many points at once as fit within `simulation.memory_limit` ([`Sweep::point_bytes`]
    /// each) beside what the caller keeps for every point of the sweep
    /// ([`RunOptions::kept_per_point`]). A number of threads not asked for in
    /// [`RunOptions::jobs`] (one per core, or `RAYON_NUM_THREADS`) is lowered to the points that
    /// fit; jobs asked for that do not fit, a point that does not fit alone, or what is kept
    /// that does not fit, are an error. No points need no memory.
    pub fn threads(&self, points: usize, options: &RunOptions) -> Result<usize, SweepError> {
        let threads = options.threads(points)?;
        if points == 0 {
            return Ok(threads);
        }
        let (point_bytes, limit) = (self.point_bytes(), self.settings.memory_limit);
        let table = self.kept_bytes(options);
        if table >= limit as f64 {
            return Err(SweepError::TableTooLarge {
                points: self.len,
                row_bytes: options.kept_per_point,
                limit,
            });
        }
        let room = limit as f64 - table;
        let fit = (room / point_bytes).floor().min(threads as f64) as usize;
        if fit == threads || (fit > 0 && options.jobs.is_none()) {
            return Ok(fit);
        }
        Err(SweepError::MemoryLimit {
            threads,
            point_bytes,
            limit,
            kept: table,
            fit,
        })
    }

    /// Runs the `total` points of `indices` on a pool of [`RunOptions::threads`] threads, which
    /// are given to rayon explicitly, so that neither `jobs` nor the environment can make it
    /// start more.
    fn run_indices(
        &self,
        indices: impl IntoParallelIterator<Item = usize, Iter: Send> + Send + 'static,
        total: usize,
        options: RunOptions,
    ) -> Result<Results, SweepError> {
        let threads = self.threads(total, &options)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| SweepError::Threads(e.to_string()))?;
        // A bounded queue: workers wait for a slow consumer instead of piling up results.
        let (sender, receiver) = mpsc::sync_channel(pool.current_num_threads());
        let stop = Arc::new(AtomicBool::new(false));
        let worker = {
            let sweep = self.clone();
            let stop = stop.clone();
            let cancel = options.cancel;
            std::thread::Builder::new()
                .name("lbcs-sweep".into())
                .spawn(move || {
                    pool.install(|| {
                        // An `Err` ends the iteration: the points not started are skipped
                        // without being visited (there may be 2^40 of them).
                        let _ = indices
                            .into_par_iter()
                            .try_for_each_with(sender, |sender, i| {
                                if cancel.load(Ordering::Relaxed) || stop.load(Ordering::Relaxed) {
                                    return Err(());
                                }
                                if let Some(result) = sweep.evaluate(i) {
                                    // The receiver is gone only once `Results` is dropped, which
                                    // also sets `stop`.
                                    sender.send(result).map_err(|_| ())?;
                                }
                                Ok(())
                            });
                    });
                })
                .map_err(|e| SweepError::Threads(e.to_string()))?
        };
        Ok(Results {
            receiver: Some(receiver),
            worker: Some(worker),
            stop,
            total,
            threads,
        })
    }
}

/// The results of a running sweep, in the order the points finish. The iterator ends when every
/// point has finished, or after a cancellation once the runs in progress have finished.
/// Dropping it stops the sweep and waits for those runs.
#[derive(Debug)]
#[non_exhaustive]
pub struct Results {
    receiver: Option<mpsc::Receiver<PointResult>>,
    worker: Option<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
    total: usize,
    threads: usize,
}

impl Results {
    /// The number of points this run was asked to evaluate.
    pub fn total(&self) -> usize {
        self.total
    }

    /// The worker threads of this run ([`RunOptions::threads`]).
    pub fn threads(&self) -> usize {
        self.threads
    }
}

impl Iterator for Results {
    type Item = PointResult;

    fn next(&mut self) -> Option<PointResult> {
        self.receiver.as_ref()?.recv().ok()
    }
}

impl Drop for Results {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Unblock any worker waiting to send, then wait for the runs in progress.
        drop(self.receiver.take());
        if let Some(worker) = self.worker.take() {
            // A worker panic has already been reported on stderr; nothing is left to clean up.
            let _ = worker.join();
        }
    }
}
