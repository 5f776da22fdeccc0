//! `sweep.csv` (one row per finished point, appended and flushed as points finish, read back to
//! resume) and `summary.json`.

use std::collections::BTreeMap;

use lbcs::sweep::{PointClass, PointResult, Sweep};
use serde_json::json;

use crate::error::{CliError, Result};
use crate::output::CsvNumber;
use crate::output_dir::Journal;

/// The columns after `point` and the axis values.
const COLUMNS: [&str; 8] = [
    "outcome",
    "arrival_time",
    "final_distance",
    "min_clearance",
    "final_L",
    "gradient_evaluations",
    "wall_time_s",
    "error",
];

/// One finished point, as `sweep.csv` holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The point's index in the sweep.
    pub index: usize,
    /// The axis values.
    pub values: Vec<f64>,
    /// The outcome class.
    pub class: PointClass,
    /// The arrival time, if it arrived.
    pub arrival_time: Option<f64>,
    /// The final distance to the target centre (none for an invalid point).
    pub final_distance: Option<f64>,
    /// The smallest obstacle clearance over the run.
    pub min_clearance: Option<f64>,
    /// `L` at the end.
    pub final_value: Option<f64>,
    /// Controller evaluations.
    pub gradient_evaluations: Option<u64>,
    /// Seconds the point took.
    pub wall_time: f64,
    /// Why the point is invalid (empty otherwise).
    pub error: String,
}

/// An upper bound on the bytes the sweep keeps per point until it ends: its [`Row`] with the
/// axis values and an invalid point's message (a few hundred), its map cell as text (about
/// 200), and its index in the list of points still to run.
pub fn row_bytes(sweep: &Sweep) -> f64 {
    1024.0 + 16.0 * sweep.axes().len() as f64
}

impl Row {
    /// The row of a point just evaluated.
    pub fn of(result: &PointResult) -> Row {
        let measured = result.result.as_ref().ok();
        Row {
            index: result.index,
            values: result.values.clone(),
            class: result.class(),
            arrival_time: measured.and_then(|m| m.arrival_time),
            final_distance: measured.map(|m| m.final_distance),
            min_clearance: measured.and_then(|m| m.min_clearance),
            final_value: measured.map(|m| m.final_value),
            gradient_evaluations: measured.map(|m| m.gradient_evaluations),
            wall_time: result.wall_time.as_secs_f64(),
            error: result
                .result
                .as_ref()
                .err()
                .map_or(String::new(), ToString::to_string),
        }
    }

    fn record(&self) -> Vec<String> {
        let number = |x: Option<f64>| x.map_or(String::new(), |x| CsvNumber(x).to_string());
        let mut record = vec![self.index.to_string()];
        record.extend(self.values.iter().map(|&x| CsvNumber(x).to_string()));
        record.extend([
            self.class.name().to_string(),
            number(self.arrival_time),
            number(self.final_distance),
            number(self.min_clearance),
            number(self.final_value),
            self.gradient_evaluations
                .map_or(String::new(), |n| n.to_string()),
            CsvNumber(self.wall_time).to_string(),
            self.error.clone(),
        ]);
        record
    }
}

/// `point`, the axis paths, then [`COLUMNS`].
pub fn header(sweep: &Sweep) -> Vec<String> {
    let mut header = vec!["point".to_string()];
    header.extend(sweep.axes().iter().map(|a| a.path().to_string()));
    header.extend(COLUMNS.map(String::from));
    header
}

/// The header as a CSV line.
pub fn header_line(sweep: &Sweep) -> Result<String> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(header(sweep)).map_err(csv_error)?;
    let bytes = writer.into_inner().map_err(|e| csv_error(e.into_error()))?;
    String::from_utf8(bytes).map_err(|e| CliError::internal(e.to_string()))
}

fn csv_error(e: impl std::fmt::Display) -> CliError {
    CliError::input(format!("cannot write sweep.csv: {e}"))
}

/// Appends `row` to the journal `sweep.csv`, in one write, so that the file is complete at any
/// moment but for a last line cut off by a crash (which [`read`] drops).
pub fn append(journal: &mut Journal, row: &Row) -> Result<()> {
    let mut writer = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    writer.write_record(row.record()).map_err(csv_error)?;
    let bytes = writer.into_inner().map_err(|e| csv_error(e.into_error()))?;
    journal.append(&bytes)
}

/// The rows of an existing `sweep.csv` (`text`), checked against `sweep`: the same columns, each
/// row's values those of its point, no point twice. A last line without its newline (a write cut
/// off) is dropped; `complete` says whether that happened.
pub fn read(text: &str, sweep: &Sweep, origin: &str) -> Result<(Vec<Row>, bool)> {
    let (text, complete) = match text.rfind('\n') {
        Some(end) if end + 1 == text.len() => (text, true),
        Some(end) => (&text[..=end], false),
        None => ("", text.is_empty()),
    };
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let mismatch = |why: String| {
        CliError::input(format!(
            "{origin} is not from this sweep ({why}); use --fresh to start over, or another --out"
        ))
    };
    let found: Vec<String> = reader
        .headers()
        .map_err(|e| mismatch(e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    if found != header(sweep) && !(found.is_empty() && text.is_empty()) {
        return Err(mismatch(format!("its columns are {}", found.join(","))));
    }
    // Sized by the rows read, not by the sweep (whose points may not fit in memory as a table).
    let mut seen = std::collections::HashSet::new();
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let line = i + 2;
        let record = record.map_err(|e| mismatch(format!("line {line}: {e}")))?;
        let row =
            parse_row(&record, sweep).map_err(|why| mismatch(format!("line {line}: {why}")))?;
        if !seen.insert(row.index) {
            return Err(mismatch(format!("line {line}: point {} again", row.index)));
        }
        rows.push(row);
    }
    Ok((rows, complete))
}

fn parse_row(record: &csv::StringRecord, sweep: &Sweep) -> std::result::Result<Row, String> {
    let field = |i: usize| record.get(i).unwrap_or("");
    let number = |i: usize| -> std::result::Result<Option<f64>, String> {
        match field(i) {
            "" => Ok(None),
            text => text
                .parse()
                .map(Some)
                .map_err(|_| format!("`{text}` is not a number")),
        }
    };
    let index: usize = field(0)
        .parse()
        .map_err(|_| format!("`{}` is not a point index", field(0)))?;
    let expected = sweep
        .point(index)
        .ok_or_else(|| format!("point {index} is past the sweep's {} points", sweep.len()))?;
    let m = expected.len();
    let values: Vec<f64> = (1..=m)
        .map(|i| number(i)?.ok_or_else(|| "an axis value is missing".to_string()))
        .collect::<std::result::Result<_, _>>()?;
    if values != expected {
        return Err(format!(
            "point {index} has values {values:?}, but this sweep's are {expected:?}"
        ));
    }
    let c = m + 1;
    let gradient_evaluations = match field(c + 5) {
        "" => None,
        text => Some(
            text.parse()
                .map_err(|_| format!("`{text}` is not a count"))?,
        ),
    };
    let row = Row {
        index,
        values,
        class: field(c).parse().map_err(|e| format!("{e}"))?,
        arrival_time: number(c + 1)?,
        final_distance: number(c + 2)?,
        min_clearance: number(c + 3)?,
        final_value: number(c + 4)?,
        gradient_evaluations,
        wall_time: number(c + 6)?.ok_or("its wall_time_s is missing")?,
        error: field(c + 7).to_string(),
    };
    row.has_its_class_form()?;
    Ok(row)
}

impl Row {
    /// Whether the row has the columns [`Row::of`] gives its class: an invalid point its error
    /// and no figures; a run its figures (an arrival its time) and no error; no NaN anywhere
    /// (lbcs writes none), and no negative time, distance, `L` or duration. Rows appended after
    /// the journal's record (by a run that crashed) are read only if they pass, as are the
    /// recorded ones.
    fn has_its_class_form(&self) -> std::result::Result<(), String> {
        let figures = [
            ("arrival_time", self.arrival_time),
            ("final_distance", self.final_distance),
            ("min_clearance", self.min_clearance),
            ("final_L", self.final_value),
            ("wall_time_s", Some(self.wall_time)),
        ];
        if let Some((name, _)) = figures.iter().find(|(_, x)| x.is_some_and(f64::is_nan)) {
            return Err(format!("its {name} is NaN"));
        }
        let signed = |name: &str| name == "min_clearance";
        let negative = figures
            .iter()
            .find(|(name, x)| !signed(name) && x.is_some_and(|x| x < 0.0));
        if let Some((name, Some(x))) = negative {
            return Err(format!("its {name} {x} is negative"));
        }
        let class = self.class;
        let ran = self.final_distance.is_some()
            && self.final_value.is_some()
            && self.gradient_evaluations.is_some();
        let none =
            figures[..4].iter().all(|(_, x)| x.is_none()) && self.gradient_evaluations.is_none();
        let formed = match class {
            PointClass::Invalid => none && !self.error.is_empty(),
            PointClass::Arrived => ran && self.error.is_empty() && self.arrival_time.is_some(),
            _ => ran && self.error.is_empty(),
        };
        if !formed {
            return Err(format!(
                "its columns are not those of an `{class}` point (an invalid point has its error \
                 and no figures; a run its final_distance, final_L and gradient_evaluations, an \
                 arrival its time, and no error)"
            ));
        }
        if !self.wall_time.is_finite() {
            return Err(format!(
                "its wall_time_s {} is not a duration",
                self.wall_time
            ));
        }
        Ok(())
    }
}

/// How many of the slowest points `summary.json` lists.
const SLOWEST: usize = 10;

/// What `summary.json` records besides the rows.
pub struct Context<'a> {
    /// The definition, as a sweep file.
    pub definition: serde_json::Value,
    /// The base scenario's name and the scenario itself.
    pub base_name: &'a str,
    /// The base scenario as a scenario file.
    pub base_scenario: serde_json::Value,
    /// Whether every point has finished.
    pub complete: bool,
    /// Points run by this invocation, and the seconds it took.
    pub ran: usize,
    /// Seconds this invocation took.
    pub wall_time: f64,
}

/// Counts per outcome class (every class, zeros included).
pub fn counts(rows: &[Row]) -> BTreeMap<&'static str, usize> {
    let mut counts: BTreeMap<&'static str, usize> =
        PointClass::ALL.iter().map(|c| (c.name(), 0)).collect();
    for row in rows {
        *counts.entry(row.class.name()).or_default() += 1;
    }
    counts
}

/// `summary.json`: counts per outcome, the slowest points, and the definition.
pub fn summary(sweep: &Sweep, rows: &[Row], context: &Context) -> Result<String> {
    let mut slowest: Vec<&Row> = rows.iter().collect();
    slowest.sort_by(|a, b| b.wall_time.total_cmp(&a.wall_time));
    let point = |row: &Row| {
        let values: serde_json::Map<String, serde_json::Value> = sweep
            .axes()
            .iter()
            .zip(&row.values)
            .map(|(axis, &v)| (axis.path().to_string(), json!(v)))
            .collect();
        json!({
            "point": row.index, "values": values, "outcome": row.class.name(),
            "wall_time_s": row.wall_time, "gradient_evaluations": row.gradient_evaluations,
        })
    };
    let value = json!({
        "generator": format!("lbcs {}", env!("CARGO_PKG_VERSION")),
        "complete": context.complete,
        "points": sweep.len(),
        "done": rows.len(),
        "counts": counts(rows),
        "slowest": slowest.iter().take(SLOWEST).map(|r| point(r)).collect::<Vec<_>>(),
        "this_run": {"points": context.ran, "wall_time_s": context.wall_time},
        "definition": context.definition,
        "base": context.base_name,
        "base_scenario": context.base_scenario,
    });
    serde_json::to_string_pretty(&value)
        .map(|text| text + "\n")
        .map_err(|e| CliError::internal(format!("cannot write JSON: {e}")))
}
