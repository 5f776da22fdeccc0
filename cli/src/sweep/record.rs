//! The record of what a sweep's rows were produced from, and the check that a resumed sweep is
//! that same sweep.
//!
//! A row of `sweep.csv` is a function of its point's axis values, the base scenario and the
//! settings; `summary.json` records all of them (`definition` and `base_scenario`) before the
//! first row of a run is appended. Resuming compares the resolved sweep with that record: the
//! base scenario's contents rather than the path it was read from (the same path may name another
//! file from another folder, or after an edit), the folded `[simulation]` table with its defaults
//! filled in, the axes and the sampling. Labels that do not change a run (the base's name, `base` or `base_file`) are left
//! out, so the same scenario read from a copy still resumes.

use std::path::Path;

use lbcs::file::SimulationFile;
use lbcs::sweep::DEFAULT_SEED;
use serde_json::Value;

use super::definition::Resolved;
use crate::error::{CliError, Result};
use crate::output_dir::OutputDir;

/// The file that holds the record.
pub const SUMMARY: &str = "summary.json";

/// What every refusal to resume offers instead.
const START_OVER: &str = "use --fresh to start over, or another --out";

/// How many differences an error lists before it says how many more there are.
const SHOWN: usize = 4;

/// The definition as `summary.json` records it (`definition`). A number of the `[simulation]`
/// table that JSON cannot hold is recorded as its TOML spelling, a string (`"inf"`, `"-inf"`,
/// `"nan"`; `lbcs::file::SimulationFile`'s serde): a sweep with `stall_window = inf` and one
/// without must not look alike to [`check`].
pub fn definition(resolved: &Resolved) -> Value {
    // It serializes: its one path is UTF-8 (`definition::resolve`).
    serde_json::to_value(&resolved.file).unwrap_or_default()
}

/// The base scenario as `summary.json` records it (`base_scenario`), named.
pub fn base_scenario(resolved: &Resolved) -> Value {
    serde_json::to_value(resolved.base.file(resolved.sweep.base())).unwrap_or_default()
}

/// What the rows depend on, from a definition and a base scenario: the labels removed, and the
/// default seed filled in for random points.
fn provenance(definition: Option<&Value>, base_scenario: Option<&Value>) -> Value {
    let without = |value: Option<&Value>, labels: &[&str]| match value {
        Some(Value::Object(map)) => {
            let mut map = map.clone();
            for label in labels {
                map.remove(*label);
            }
            Value::Object(map)
        }
        Some(other) => other.clone(),
        None => Value::Null,
    };
    let mut record = match without(definition, &["base", "base_file"]) {
        Value::Object(map) => map,
        _ => serde_json::Map::new(),
    };
    // Random points with the seed left unset are those of the default seed.
    if record.get("samples").is_some_and(|s| !s.is_null())
        && record.get("seed").is_none_or(Value::is_null)
    {
        record.insert("seed".into(), DEFAULT_SEED.into());
    }
    let table = (record.remove("simulation")).unwrap_or_else(|| Value::Object(Default::default()));
    record.insert("simulation".into(), with_defaults(&table));
    record.insert(
        "base".into(),
        without(base_scenario, &["name", "description"]),
    );
    Value::Object(record)
}

/// The folded `[simulation]` table with every unset field at its default, as the runs see it:
/// `rtol = 1e-8` given is the sweep that left it unset. (A table that does not read as settings
/// is compared as written.)
fn with_defaults(table: &Value) -> Value {
    let settings = serde_json::from_value::<SimulationFile>(table.clone())
        .ok()
        .and_then(|file| file.settings().ok());
    settings
        .and_then(|settings| serde_json::to_value(SimulationFile::from(settings)).ok())
        .unwrap_or_else(|| table.clone())
}

/// Refuses to resume into `dir` unless its `summary.json` records the sweep `resolved` is: the
/// rows of `sweep.csv` are reused only if they were produced from the same base scenario,
/// settings, axes and sampling. A missing record is refused too: nothing then shows where the
/// rows came from; so is one that is not as lbcs wrote it (`out` knows), which `--force` may
/// replace but which shows nothing either.
pub fn check(dir: &Path, out: &OutputDir, resolved: &Resolved) -> Result<()> {
    let path = dir.join(SUMMARY);
    if path.exists() && !out.holds_ours(SUMMARY) {
        return Err(CliError::input(format!(
            "{} has rows, but {} (the record of the sweep they came from) is not as lbcs wrote \
             it (it changed since, or lbcs did not write it; --force lets lbcs replace it, not \
             trust it): lbcs cannot tell whether they belong to this sweep; {START_OVER}",
            dir.join("sweep.csv").display(),
            path.display()
        )));
    }
    let text = std::fs::read_to_string(&path).map_err(|e| {
        CliError::input(format!(
            "{} has rows, but {} (the record of the sweep they came from) cannot be read ({e}): \
             lbcs cannot tell whether they belong to this sweep; {START_OVER}",
            dir.join("sweep.csv").display(),
            path.display()
        ))
    })?;
    let previous: Value = serde_json::from_str(&text)
        .map_err(|e| CliError::input(format!("{}: {e}; {START_OVER}", path.display())))?;
    let now = provenance(Some(&definition(resolved)), Some(&base_scenario(resolved)));
    compare(dir, &previous, &now)
}

/// [`check`]'s verdict on the record `previous` (the whole `summary.json`), against `now`, the
/// [`provenance`] of the sweep as resolved. A record without `definition` or `base_scenario`
/// (an older lbcs wrote none) is no record of the sweep, rather than a record of another one.
fn compare(dir: &Path, previous: &Value, now: &Value) -> Result<()> {
    let path = dir.join(SUMMARY);
    if let Some(key) = ["definition", "base_scenario"]
        .into_iter()
        .find(|key| previous.get(key).is_none())
    {
        return Err(CliError::input(format!(
            "{} has rows, but {} has no record of the sweep they came from (no `{key}`: it is \
             no sweep's summary, such as one that `lbcs simulate` or an older lbcs wrote): lbcs \
             cannot tell whether they belong to this sweep; {START_OVER}",
            dir.join("sweep.csv").display(),
            path.display()
        )));
    }
    let before = provenance(previous.get("definition"), previous.get("base_scenario"));
    let mut found = Vec::new();
    differences("", &before, now, &mut found);
    if found.is_empty() {
        return Ok(());
    }
    let more = match found.len().saturating_sub(SHOWN) {
        0 => String::new(),
        n => format!(", and {n} more"),
    };
    found.truncate(SHOWN);
    Err(CliError::input(format!(
        "{} holds another sweep: its rows were produced from a different definition ({}{more}, \
         as recorded in {}); {START_OVER}",
        dir.display(),
        found.join("; "),
        path.display()
    )))
}

/// Appends to `found` every leaf at which `before` and `now` differ, as `path was X, now Y`.
fn differences(path: &str, before: &Value, now: &Value, found: &mut Vec<String>) {
    let child = |key: &str| match path {
        "" => key.to_string(),
        _ => format!("{path}.{key}"),
    };
    match (before, now) {
        (Value::Object(a), Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            for key in keys {
                let (x, y) = (a.get(key), b.get(key));
                differences(
                    &child(key),
                    x.unwrap_or(&Value::Null),
                    y.unwrap_or(&Value::Null),
                    found,
                );
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                differences(&format!("{path}[{i}]"), x, y, found);
            }
        }
        _ if before == now => {}
        _ => found.push(format!("{path} was {}, now {}", shown(before), shown(now))),
    }
}

fn shown(value: &Value) -> String {
    match value {
        Value::Null => "unset".to_string(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::super::definition::SweepFile;
    use super::*;
    use serde_json::json;

    #[test]
    fn differences_name_each_changed_leaf() {
        let before = json!({"base": {"obstacles": [{"ro": 0.5, "ox": 5.2}]}, "axis": [1, 2]});
        let now = json!({"base": {"obstacles": [{"ro": 0.9, "ox": 5.2}]}, "axis": [1, 2, 3],
                         "seed": 3});
        let mut found = Vec::new();
        differences("", &before, &now, &mut found);
        assert_eq!(
            found,
            [
                "axis was [1,2], now [1,2,3]",
                "base.obstacles[0].ro was 0.5, now 0.9",
                "seed was unset, now 3"
            ]
        );
    }

    /// A sweep file of paper-rp3 with `simulation` as its table.
    fn file_with(simulation: SimulationFile) -> SweepFile {
        SweepFile {
            base: Some("paper-rp3".into()),
            base_file: None,
            samples: None,
            seed: None,
            axes: Vec::new(),
            simulation,
        }
    }

    #[test]
    fn a_setting_given_at_its_default_is_the_sweep_that_left_it_unset() {
        let recorded = |file| serde_json::to_value(file_with(file)).unwrap();
        let unset = recorded(SimulationFile::default());
        let given = recorded(SimulationFile {
            rtol: Some(1e-8), // `Integrator::DORMAND_PRINCE`'s
            ..SimulationFile::default()
        });
        let other = recorded(SimulationFile {
            rtol: Some(1e-9),
            ..SimulationFile::default()
        });
        assert_eq!(
            provenance(Some(&unset), None),
            provenance(Some(&given), None)
        );
        assert_ne!(
            provenance(Some(&unset), None),
            provenance(Some(&other), None)
        );
    }

    #[test]
    fn an_infinite_stall_window_is_recorded_by_name() {
        let recorded = |file| serde_json::to_value(file_with(file)).unwrap();
        let unset = recorded(SimulationFile::default());
        let infinite = recorded(SimulationFile {
            stall_window: Some(f64::INFINITY),
            ..SimulationFile::default()
        });
        assert_ne!(
            provenance(Some(&unset), None),
            provenance(Some(&infinite), None)
        );
        assert_eq!(infinite["simulation"], json!({"stall_window": "inf"}));
    }

    #[test]
    fn a_summary_without_a_definition_is_no_record_of_the_sweep() {
        let now = provenance(Some(&json!({"axis": []})), Some(&json!({"target": {}})));
        let whole = json!({"definition": {"axis": []}, "base_scenario": {"target": {}}});
        assert!(compare(Path::new("out"), &whole, &now).is_ok());
        for missing in ["definition", "base_scenario"] {
            let mut older = whole.clone();
            older.as_object_mut().unwrap().remove(missing);
            let error = compare(Path::new("out"), &older, &now)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("has no record of the sweep")
                    && error.contains(&format!("no `{missing}`"))
                    && error.contains("--fresh"),
                "{error}"
            );
        }
    }

    #[test]
    fn labels_do_not_count() {
        let scenario = |name: &str| json!({"name": name, "target": {"a": 1.0}});
        let by_name = provenance(
            Some(&json!({"base": "paper-rp3", "axis": []})),
            Some(&scenario("paper-rp3")),
        );
        let by_file = provenance(
            Some(&json!({"base_file": "copy.toml", "axis": []})),
            Some(&scenario("copy")),
        );
        assert_eq!(by_name, by_file);
    }
}
