//! The sweep's definition: a sweep file (TOML) or the command line's `--base` and `--axis`, and
//! from either the library's [`lbcs::sweep::Sweep`].

use std::path::{Path, PathBuf};

use lbcs::file::SimulationFile;
use lbcs::sweep::{Axis, DEFAULT_SEED, Sampling, Sweep, SweepError, Values};
use serde::{Deserialize, Serialize};

use super::SweepArgs;
use crate::error::{CliError, Result};
use crate::simulate::{checked, layer, overridden, own_integrator, picked_integrator};
use crate::source::{self, Loaded};
use crate::stdout::errln;

/// A sweep file. The command-line form is turned into one too, so that `summary.json` records
/// every sweep in the same shape (and a resumed sweep is compared with it).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// A built-in scenario as the base.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<String>,
    /// A scenario file as the base (relative to the sweep file's folder).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_file: Option<PathBuf>,
    /// Random points instead of the grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// The seed of the random points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The axes, `[[axis]]`.
    #[serde(rename = "axis")]
    pub axes: Vec<AxisFile>,
    /// Overrides of the base's `[simulation]`.
    #[serde(default, skip_serializing_if = "SimulationFile::is_empty")]
    pub simulation: SimulationFile,
}

/// `[[axis]]`: a field path, and `values` or `range`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AxisFile {
    /// A field of the scenario schema, such as `target.a` or `gains.phi[1]`.
    pub path: String,
    /// Explicit values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
    /// A range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<RangeFile>,
}

/// `range = {start, stop, steps, log}`.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RangeFile {
    /// The first value.
    pub start: f64,
    /// The last value.
    pub stop: f64,
    /// How many values.
    pub steps: usize,
    /// Evenly spaced in log x.
    #[serde(default)]
    pub log: bool,
}

/// A sweep ready to run, and what it was made from.
#[derive(Debug)]
pub struct Resolved {
    /// The definition, with every `[simulation]` layer (base file, sweep file, command line)
    /// folded into its `simulation`.
    pub file: SweepFile,
    /// The base scenario.
    pub base: Loaded,
    /// The library's sweep.
    pub sweep: Sweep,
}

/// The definition from the sweep file or the command line, and the sweep built from it.
pub fn resolve(args: &SweepArgs) -> Result<Resolved> {
    if args.overrides.record_every.is_some() {
        return Err(CliError::usage(
            "--record-every has no meaning in a sweep: it records no trajectories",
        ));
    }
    let (mut file, folder) = match &args.file {
        Some(path) => (read(path)?, path.parent().map(Path::to_path_buf)),
        None => (from_flags(args)?, None),
    };
    let base = match (&file.base, &file.base_file) {
        (Some(name), None) => source::load(None, Some(name), false)
            .map_err(|e| if args.file.is_some() { e.in_file() } else { e })?,
        (None, Some(path)) => {
            let path = folder.map_or(path.clone(), |folder| folder.join(path));
            source::load(Some(&path), None, false)?
        }
        _ => {
            return Err(CliError::input(
                "a sweep needs exactly one of `base` (a built-in) and `base_file`",
            ));
        }
    };
    if file.simulation.record_every.is_some() {
        return Err(CliError::input(
            "simulation.record_every has no meaning in a sweep: it records no trajectories",
        ));
    }
    // The base file's table, under the sweep file's, under the command line's (as `simulate`
    // puts it over a scenario file's). No layer records anything, so the runs record nothing.
    let mut under = base.simulation.clone();
    under.record_every = None;
    own_integrator(&under, Some(under.integrator.unwrap_or_default()))?;
    own_integrator(&file.simulation, picked_integrator(&file.simulation))?;
    let layered = layer(
        (&file.simulation, "the sweep file"),
        (&under, "the base scenario"),
    );
    let name = "the sweep file and base scenario";
    file.simulation = overridden(&layered.table, &args.overrides, name)?;
    if let Some(note) = layered.note {
        errln!("lbcs: note: {note}");
    }
    let settings = checked(&file.simulation)?;
    let axes = file
        .axes
        .iter()
        .enumerate()
        .map(|(i, axis)| axis_of(i, axis))
        .collect::<Result<Vec<_>>>()?;
    let sampling = match file.samples {
        Some(count) => Sampling::Random {
            count,
            seed: file.seed.unwrap_or(DEFAULT_SEED),
        },
        None if file.seed.is_some() => {
            return Err(CliError::input("`seed` applies only with `samples`"));
        }
        None => Sampling::Grid,
    };
    let sweep = Sweep::new(
        base.scenario.clone(),
        settings,
        axes,
        sampling,
        args.max_points,
    )
    .map_err(|e| CliError::input(format!("{}: {}", base.shown_name(), sweep_error(e))))?;
    // The path is a label in the record (the base scenario's contents are what a resumed sweep
    // is compared on), and JSON holds only UTF-8: a path that is not is recorded lossily.
    file.base_file = (file.base_file.take()).map(|p| PathBuf::from(p.to_string_lossy().as_ref()));
    Ok(Resolved { file, base, sweep })
}

/// The library's reason for refusing a sweep, with its `max_points` named as the flag that sets
/// it here (a sweep file has no such field); the other errors name the file's own fields.
fn sweep_error(error: SweepError) -> String {
    match error {
        SweepError::TooManyPoints { points, cap } => format!(
            "--max-points {cap}: the sweep has {} points, more than --max-points allows; \
             raise --max-points to run it",
            lbcs::sweep::PointCount(points)
        ),
        other => other.to_string(),
    }
}

fn read(path: &Path) -> Result<SweepFile> {
    let format = lbcs::file::Format::of(path).map_err(|e| CliError::input(e.to_string()))?;
    if format != lbcs::file::Format::Toml {
        return Err(CliError::usage(format!(
            "{}: a sweep file is TOML (.toml)",
            path.display()
        )));
    }
    let text = lbcs::file::read_text(path).map_err(|e| CliError::input(e.to_string()))?;
    lbcs::file::parse_toml(&text, &path.display().to_string())
        .map_err(|e| CliError::input(e.to_string()))
}

fn from_flags(args: &SweepArgs) -> Result<SweepFile> {
    if args.axes.is_empty() {
        return Err(CliError::usage(
            "give a sweep FILE, or --axis PATH=SPEC (at least one) with --base or --base-file",
        ));
    }
    let axes = args
        .axes
        .iter()
        .map(|spec| parse_axis(spec))
        .collect::<Result<_>>()?;
    let base = match (&args.base, &args.base_file) {
        (None, None) => Some(lbcs::DEFAULT_BUILTIN.to_string()),
        (base, _) => base.clone(),
    };
    Ok(SweepFile {
        base,
        base_file: args.base_file.clone(),
        samples: args.samples,
        seed: args.seed,
        axes,
        simulation: SimulationFile::default(),
    })
}

/// `PATH=START:STOP:STEPS`, `PATH=START:STOP:STEPS:log` or `PATH=V1,V2,…`.
pub fn parse_axis(spec: &str) -> Result<AxisFile> {
    let usage = |why: &str| {
        CliError::usage(format!(
            "--axis {spec}: {why}; expected PATH=START:STOP:STEPS[:log] or PATH=V1,V2,… \
             (for example target.a=2:8:61)"
        ))
    };
    let (path, values) = spec.split_once('=').ok_or_else(|| usage("no `=`"))?;
    let number = |text: &str| {
        text.trim()
            .parse::<f64>()
            .map_err(|_| usage(&format!("`{text}` is not a number")))
    };
    let path = path.trim().to_string();
    if !values.contains(':') {
        let values = values.split(',').map(number).collect::<Result<_>>()?;
        return Ok(AxisFile {
            path,
            values: Some(values),
            range: None,
        });
    }
    let parts: Vec<&str> = values.split(':').collect();
    let log = match parts.get(3).map(|s| s.trim()) {
        None => false,
        Some("log") if parts.len() == 4 => true,
        Some(_) => return Err(usage("a range has three parts, and optionally `log`")),
    };
    let [start, stop, steps] = [0, 1, 2].map(|i| {
        parts
            .get(i)
            .copied()
            .ok_or_else(|| usage("a range has three parts"))
    });
    let steps = steps?;
    let steps = steps
        .trim()
        .parse()
        .map_err(|_| usage(&format!("`{steps}` is not a whole number of steps")))?;
    Ok(AxisFile {
        path,
        values: None,
        range: Some(RangeFile {
            start: number(start?)?,
            stop: number(stop?)?,
            steps,
            log,
        }),
    })
}

fn axis_of(i: usize, axis: &AxisFile) -> Result<Axis> {
    let values = match (&axis.values, axis.range) {
        (Some(values), None) => Values::List(values.clone()),
        (None, Some(r)) => Values::Range {
            start: r.start,
            stop: r.stop,
            steps: r.steps,
            log: r.log,
        },
        _ => {
            return Err(CliError::input(format!(
                "axis[{i}] (`{}`): give exactly one of `values` and `range`",
                axis.path
            )));
        }
    };
    Axis::new(&axis.path, values).map_err(|e| CliError::input(format!("axis[{i}]: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_specs_parse_into_ranges_and_lists() {
        let axis = parse_axis("target.a=2:8:61").unwrap();
        assert_eq!(axis.path, "target.a");
        assert_eq!(
            axis.range,
            Some(RangeFile {
                start: 2.0,
                stop: 8.0,
                steps: 61,
                log: false
            })
        );
        assert!(
            parse_axis("gains.mu=1e-4:1e-2:5:log")
                .unwrap()
                .range
                .unwrap()
                .log
        );
        let axis = parse_axis("initial.theta=-0.5,0,0.5").unwrap();
        assert_eq!(axis.values, Some(vec![-0.5, 0.0, 0.5]));
        for bad in [
            "target.a",
            "target.a=2:8",
            "target.a=2:x:3",
            "target.a=1:2:3:lin",
        ] {
            let error = parse_axis(bad).unwrap_err().to_string();
            assert!(error.contains(bad) && error.contains("expected"), "{error}");
        }
    }

    #[test]
    fn later_layers_win_field_by_field() {
        let under = SimulationFile {
            t_final: Some(10.0),
            rtol: Some(1e-6),
            ..SimulationFile::default()
        };
        let over = SimulationFile {
            t_final: Some(20.0),
            ..SimulationFile::default()
        };
        let merged = layer((&over, "over"), (&under, "under")).table;
        assert_eq!((merged.t_final, merged.rtol), (Some(20.0), Some(1e-6)));
    }

    #[test]
    fn layers_keep_numbers_that_json_cannot_hold() {
        let under = SimulationFile {
            stall_window: Some(f64::INFINITY),
            verify_below: Some(f64::NAN),
            ..SimulationFile::default()
        };
        let merged = layer((&SimulationFile::default(), "over"), (&under, "under")).table;
        assert_eq!(merged.stall_window, Some(f64::INFINITY));
        assert!(merged.verify_below.is_some_and(f64::is_nan));
        let over = SimulationFile {
            t_final: Some(f64::NEG_INFINITY),
            ..SimulationFile::default()
        };
        assert_eq!(
            layer((&over, "over"), (&under, "under")).table.t_final,
            Some(f64::NEG_INFINITY)
        );
    }
}
