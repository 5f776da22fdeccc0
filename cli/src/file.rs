//! Scenario files: the TOML/JSON schema, parsing with located errors, and conversion to and from
//! [`lbcs::Scenario`].
//!
//! The schema mirrors the library's field names (`arm.r_max`, `gains.gamma`, `obstacles[0].ro`,
//! …) so that the library's validation messages point at the same names the user wrote.

use std::fmt;
use std::path::Path;

use lbcs::{Arm, Coverage, Gains, JointState, Obstacle, Scenario, Target};
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

use crate::error::CliError;

/// A whole scenario file.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// A short name, shown in summaries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Which part of the arm the obstacle terms protect.
    #[serde(default)]
    pub coverage: CoverageName,
    /// The arm.
    #[serde(deserialize_with = "table")]
    pub arm: ArmFile,
    /// The initial joint state.
    #[serde(deserialize_with = "table")]
    pub initial: InitialFile,
    /// The target disk.
    #[serde(deserialize_with = "table")]
    pub target: TargetFile,
    /// Intermediate targets, visited in order before `target` (`[[waypoints]]`).
    #[serde(
        default,
        deserialize_with = "tables",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub waypoints: Vec<TargetFile>,
    /// The gains.
    #[serde(deserialize_with = "table")]
    pub gains: GainsFile,
    /// The obstacles.
    #[serde(default, deserialize_with = "tables")]
    pub obstacles: Vec<ObstacleFile>,
    /// How to simulate; every field has a default.
    #[serde(
        default,
        deserialize_with = "table",
        skip_serializing_if = "SimulationFile::is_empty"
    )]
    pub simulation: SimulationFile,
}

/// A table (a TOML table, a JSON object), never a positional list: serde's derive would accept
/// `target = [1.2, 1.2, 0.05]` as the fields in order, which hides a mistake.
struct Table<T>(T);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Table<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct TableVisitor<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for TableVisitor<T> {
            type Value = Table<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table of named fields (not a list)")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Table<T>, A::Error> {
                T::deserialize(de::value::MapAccessDeserializer::new(map)).map(Table)
            }
        }
        deserializer.deserialize_map(TableVisitor(std::marker::PhantomData))
    }
}

fn table<'de, D: Deserializer<'de>, T: Deserialize<'de>>(deserializer: D) -> Result<T, D::Error> {
    Table::deserialize(deserializer).map(|Table(value)| value)
}

fn tables<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<Vec<T>, D::Error> {
    let tables = Vec::<Table<T>>::deserialize(deserializer)?;
    Ok(tables.into_iter().map(|Table(value)| value).collect())
}

/// `coverage = "prismatic" | "whole_arm"`.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CoverageName {
    /// The paper's form: only the prismatic part of the arm is protected.
    Prismatic,
    /// The whole arm, base link included (the default: safe).
    #[default]
    WholeArm,
}

/// `[arm]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ArmFile {
    /// `l`, the revolute base link.
    pub base: f64,
    /// `r_k,max` for each prismatic link; its length is `n`.
    pub r_max: Vec<f64>,
}

/// `[initial]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialFile {
    /// θ at t = 0, in radians.
    pub theta: f64,
    /// `r_k` at t = 0.
    pub r: Vec<f64>,
}

/// `[target]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetFile {
    /// x of the centre.
    pub a: f64,
    /// y of the centre.
    pub b: f64,
    /// Radius of the arrival disk.
    pub radius: f64,
}

/// `[gains]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GainsFile {
    /// `α`.
    pub alpha: f64,
    /// `μ`.
    pub mu: f64,
    /// `γ_k`.
    pub gamma: PerLink,
    /// `Υ_k`.
    pub upsilon: PerLink,
    /// `φ_k`.
    pub phi: PerLink,
}

impl TargetFile {
    fn target(&self) -> Target {
        Target {
            a: self.a,
            b: self.b,
            radius: self.radius,
        }
    }

    fn of(target: &Target) -> Self {
        TargetFile {
            a: target.a,
            b: target.b,
            radius: target.radius,
        }
    }
}

/// `[[obstacles]]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObstacleFile {
    /// x of the centre.
    pub ox: f64,
    /// y of the centre.
    pub oy: f64,
    /// Radius.
    pub ro: f64,
    /// `β_i`.
    pub beta: f64,
}

/// A per-link gain: one number for every link, or a list with one entry per link.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(untagged)]
pub enum PerLink {
    /// The same value for every link.
    All(f64),
    /// One value per link.
    Each(Vec<f64>),
}

impl PerLink {
    /// The per-link list for an arm of `n` links (a list keeps its length: validation reports a
    /// mismatch by name).
    fn expand(&self, n: usize) -> Vec<f64> {
        match self {
            PerLink::All(value) => vec![*value; n],
            PerLink::Each(values) => values.clone(),
        }
    }

    /// The compact form: one number when every link has the same value.
    fn compact(values: &[f64]) -> PerLink {
        match values.split_first() {
            Some((first, rest)) if rest.iter().all(|v| v.to_bits() == first.to_bits()) => {
                PerLink::All(*first)
            }
            _ => PerLink::Each(values.to_vec()),
        }
    }
}

/// A hand-written visitor, rather than `#[serde(untagged)]`, so that a wrong type is reported
/// with the file's line and column instead of "did not match any variant".
impl<'de> Deserialize<'de> for PerLink {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct PerLinkVisitor;
        impl<'de> Visitor<'de> for PerLinkVisitor {
            type Value = PerLink;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number (for every link) or a list of numbers (one per link)")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<PerLink, E> {
                Ok(PerLink::All(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<PerLink, E> {
                Ok(PerLink::All(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<PerLink, E> {
                Ok(PerLink::All(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PerLink, A::Error> {
                let mut values = Vec::new();
                while let Some(value) = seq.next_element::<f64>()? {
                    values.push(value);
                }
                Ok(PerLink::Each(values))
            }
        }
        deserializer.deserialize_any(PerLinkVisitor)
    }
}

/// `integrator = "dormand_prince" | "rk4"`.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorName {
    /// Adaptive Dormand–Prince 5(4), with `rtol`, `atol`, `initial_step`, `max_step`.
    #[default]
    #[value(name = "dormand_prince", alias = "dp")]
    DormandPrince,
    /// Classical fixed-step Runge–Kutta 4, with `step`.
    #[value(name = "rk4")]
    Rk4,
}

/// `[simulation]`: every field is optional and falls back to the library's default.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulationFile {
    /// The integrator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<IntegratorName>,
    /// Dormand–Prince: relative tolerance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// Dormand–Prince: absolute tolerance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    /// Dormand–Prince: the first step tried.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_step: Option<f64>,
    /// Dormand–Prince: the largest step allowed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// RK4: the fixed step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// The model time at which the run stops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_final: Option<f64>,
    /// The most integrator steps (accepted and rejected) before the run gives up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
    /// Model time between recorded samples; `0` records every step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record_every: Option<f64>,
    /// Keep integrating after the end effector enters the target disk.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continue_after_arrival: Option<bool>,
    /// `L` at or below this counts as converged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub converged_value: Option<f64>,
    /// `|∇L|` at or below this counts as converged (inside the disk) or stuck (outside it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub converged_gradient: Option<f64>,
    /// The model-time window over which progress is judged (`inf` turns stall detection off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stall_window: Option<f64>,
    /// A relative decrease of `L` below this over the window, outside the disk, is a stall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stall_tolerance: Option<f64>,
    /// The relative rise of `L` on one step that counts as a rise (DP rejects, RK4 counts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value_rise_tolerance: Option<f64>,
    /// A relative decrease of `L` over the stall window below which the Hessian verifies a
    /// suspected local minimum (`0`: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verify_below: Option<f64>,
    /// The most bytes the recorded trajectory may take (estimated before the run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub memory_limit: Option<u64>,
}

impl SimulationFile {
    /// No field set: the library's defaults throughout.
    pub fn is_empty(&self) -> bool {
        *self == SimulationFile::default()
    }
}

/// File formats, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.toml`
    Toml,
    /// `.json`
    Json,
}

impl Format {
    /// The format of `path`, from its extension; `.toml` or `.json`.
    pub fn of(path: &Path) -> Result<Format, CliError> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("toml") => Ok(Format::Toml),
            Some(e) if e.eq_ignore_ascii_case("json") => Ok(Format::Json),
            _ => Err(CliError::input(format!(
                "{}: a scenario file must end in .toml or .json",
                path.display()
            ))),
        }
    }
}

/// The largest scenario file lbcs reads (a scenario with 10⁴ links is well under 1 MiB).
const MAX_FILE_BYTES: u64 = 16 << 20;

/// Reads and parses a scenario file (no validation yet).
pub fn read(path: &Path) -> Result<ScenarioFile, CliError> {
    use std::io::Read as _;
    let format = Format::of(path)?;
    let origin = path.display().to_string();
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|file| file.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| CliError::input(format!("cannot read {origin}: {e}")))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(CliError::input(format!(
            "{origin} is larger than {} MiB, far beyond any scenario (a few kilobytes); is it \
             the right file?",
            MAX_FILE_BYTES >> 20
        )));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let text = String::from_utf8_lossy(&e.as_bytes()[..valid]);
        let (line, column) = line_column(&text, valid);
        CliError::input(format!(
            "{origin}:{line}:{column}: not UTF-8 text (a scenario file must be UTF-8)"
        ))
    })?;
    parse(&text, format, &origin)
}

/// Parses `text` in `format`; `origin` names the file in errors. A leading UTF-8 byte order mark
/// is ignored in both formats (editors on Windows write one).
pub fn parse(text: &str, format: Format, origin: &str) -> Result<ScenarioFile, CliError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    match format {
        Format::Toml => parse_toml::<Table<ScenarioFile>>(text, origin).map(|Table(file)| file),
        Format::Json => {
            let mut deserializer = serde_json::Deserializer::from_str(text);
            let Table(file): Table<ScenarioFile> =
                serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
                    let path = e.path().to_string();
                    let inner = e.into_inner();
                    json_error(origin, &inner, Some(path))
                })?;
            deserializer
                .end()
                .map_err(|e| json_error(origin, &e, None))?;
            Ok(file)
        }
    }
}

/// Parses TOML `text` into any schema; errors read `origin:line:col: message (field `path`)`.
pub fn parse_toml<T: de::DeserializeOwned>(text: &str, origin: &str) -> Result<T, CliError> {
    let deserializer =
        toml::Deserializer::parse(text).map_err(|e| toml_error(origin, text, &e, None))?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        toml_error(origin, text, e.inner(), Some(path))
    })
}

/// `origin:line:col: message (field path)` from a TOML error's byte span.
fn toml_error(origin: &str, text: &str, error: &toml::de::Error, path: Option<String>) -> CliError {
    let location = match error.span() {
        Some(span) => {
            let (line, column) = line_column(text, span.start);
            format!("{origin}:{line}:{column}")
        }
        None => origin.to_string(),
    };
    let mut message = error.message().trim_end().to_string();
    if let Some(key) = error
        .span()
        .and_then(|span| duplicate(text, &message, span))
    {
        message = format!("{message} {key}");
    }
    CliError::input(format!("{location}: {message}{}", field_suffix(path)))
}

/// The name (and table) of a duplicate key or table, which the TOML parser's message leaves out:
/// the text its span covers, and the `[header]` above it.
fn duplicate(text: &str, message: &str, span: std::ops::Range<usize>) -> Option<String> {
    if !message.starts_with("duplicate") {
        return None;
    }
    let key = text.get(span.clone())?.trim();
    if key.is_empty() || key.contains('\n') || key.len() > 200 {
        return None;
    }
    let before = &text[..span.start];
    if before.rsplit('\n').next()?.trim_start().starts_with('[') {
        return Some(format!("`{key}` (the table `[{key}]` is defined twice)"));
    }
    let header = before
        .lines()
        .rev()
        .map(str::trim)
        .find(|line| line.starts_with('['));
    Some(match header {
        Some(header) => format!("`{key}` in `{header}`"),
        None => format!("`{key}`"),
    })
}

fn json_error(origin: &str, error: &serde_json::Error, path: Option<String>) -> CliError {
    // serde_json appends " at line L column C" to its message; drop it, we lead with it.
    let message = error.to_string();
    let message = message
        .rsplit_once(" at line ")
        .map_or(message.as_str(), |(head, _)| head);
    // serde_json counts columns from 1, but says 0 at the start of a line.
    CliError::input(format!(
        "{origin}:{}:{}: {message}{}",
        error.line(),
        error.column().max(1),
        field_suffix(path)
    ))
}

/// The ` (field `…`)` suffix; the path's unknown segments (`?`, where parsing stopped) are dropped.
fn field_suffix(path: Option<String>) -> String {
    let path = path.unwrap_or_default();
    let known: Vec<&str> = path
        .split('.')
        .filter(|s| !s.is_empty() && *s != "?")
        .collect();
    if known.is_empty() {
        String::new()
    } else {
        format!(" (field `{}`)", known.join("."))
    }
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

impl ScenarioFile {
    /// The library's scenario (not yet validated).
    pub fn scenario(&self) -> Scenario {
        let n = self.arm.r_max.len();
        Scenario {
            arm: Arm {
                base: self.arm.base,
                r_max: self.arm.r_max.clone(),
            },
            gains: Gains {
                alpha: self.gains.alpha,
                mu: self.gains.mu,
                gamma: self.gains.gamma.expand(n),
                upsilon: self.gains.upsilon.expand(n),
                phi: self.gains.phi.expand(n),
            },
            target: self.target.target(),
            waypoints: self.waypoints.iter().map(TargetFile::target).collect(),
            obstacles: self
                .obstacles
                .iter()
                .map(|o| Obstacle {
                    ox: o.ox,
                    oy: o.oy,
                    ro: o.ro,
                    beta: o.beta,
                })
                .collect(),
            coverage: match self.coverage {
                CoverageName::Prismatic => Coverage::Prismatic,
                CoverageName::WholeArm => Coverage::WholeArm,
            },
            initial: JointState {
                theta: self.initial.theta,
                r: self.initial.r.clone(),
            },
        }
    }

    /// The file form of a library scenario, with per-link gains compacted to one number where
    /// every link has the same value.
    pub fn from_scenario(
        scenario: &Scenario,
        name: Option<&str>,
        description: Option<&str>,
    ) -> Self {
        ScenarioFile {
            name: name.map(str::to_string),
            description: description.map(str::to_string),
            coverage: match scenario.coverage {
                Coverage::Prismatic => CoverageName::Prismatic,
                Coverage::WholeArm => CoverageName::WholeArm,
            },
            arm: ArmFile {
                base: scenario.arm.base,
                r_max: scenario.arm.r_max.clone(),
            },
            initial: InitialFile {
                theta: scenario.initial.theta,
                r: scenario.initial.r.clone(),
            },
            target: TargetFile::of(&scenario.target),
            waypoints: scenario.waypoints.iter().map(TargetFile::of).collect(),
            gains: GainsFile {
                alpha: scenario.gains.alpha,
                mu: scenario.gains.mu,
                gamma: PerLink::compact(&scenario.gains.gamma),
                upsilon: PerLink::compact(&scenario.gains.upsilon),
                phi: PerLink::compact(&scenario.gains.phi),
            },
            obstacles: scenario
                .obstacles
                .iter()
                .map(|o| ObstacleFile {
                    ox: o.ox,
                    oy: o.oy,
                    ro: o.ro,
                    beta: o.beta,
                })
                .collect(),
            simulation: SimulationFile::default(),
        }
    }

    /// The file as TOML text.
    pub fn to_toml(&self) -> Result<String, CliError> {
        toml::to_string(self).map_err(|e| CliError::internal(format!("cannot write TOML: {e}")))
    }
}

#[cfg(test)]
mod tests;
