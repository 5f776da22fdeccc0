//! Scenario files: the TOML/JSON schema, its mapping to [`Scenario`] and [`Settings`], and (with
//! the `toml` feature for TOML) parsing with located errors.
//!
//! The schema mirrors the library's field names (`arm.r_max`, `gains.gamma`, `obstacles[0].ro`,
//! `simulation.rtol`, …) so that validation messages point at the names the user wrote:
//!
//! ```toml
//! name = "two links"
//! coverage = "whole_arm"          # or "prismatic"; the default is "whole_arm"
//!
//! [arm]
//! base = 0.5
//! r_max = [1.0, 1.0]
//!
//! [initial]
//! theta = 0.0
//! r = [0.5, 0.5]
//!
//! [target]
//! a = 1.0
//! b = 1.0
//! radius = 0.05
//!
//! [gains]
//! alpha = 1.0
//! mu = 0.01
//! gamma = 0.01                    # one number: the same for every link
//! upsilon = [0.01, 0.02]          # or one per link
//! phi = 0.01
//!
//! [[waypoints]]                  # optional: intermediate targets, visited in order
//! a = 1.5
//! b = 0.0
//! radius = 0.1
//!
//! [[obstacles]]
//! ox = 1.0
//! oy = -0.5
//! ro = 0.2
//! beta = 0.01
//!
//! [simulation]                    # optional; every field falls back to the library's default
//! integrator = "rk4"
//! step = 0.5
//! ```
//!
//! [`ScenarioFile`] is the whole file: the [`Scenario`], its name and description, and the
//! `[simulation]` table as written ([`SimulationFile`], whose unset fields stay unset so that a
//! caller can layer its own defaults and overrides; [`SimulationFile::settings`] fills them
//! with the library's). [`Scenario`] and [`Settings`] serialize to and from the same schema.

use serde::{Deserialize, Serialize};

use crate::simulation::{Integrator, Recording, Settings};
use crate::{Arm, Coverage, Gains, JointState, Obstacle, Scenario, ScenarioError, Target};

pub(crate) mod number;
mod parse;

pub use parse::{FileError, Format, MAX_FILE_BYTES, read_text};
#[cfg(feature = "toml")]
pub use parse::{parse_toml, to_toml};

/// A whole scenario file: the scenario, its name and description, and its `[simulation]` table.
///
/// ```
/// # #[cfg(feature = "toml")] {
/// use lbcs::file::ScenarioFile;
///
/// let file = ScenarioFile::from_toml_str(&lbcs::file::to_toml(&lbcs::builtin("paper-rp3").unwrap()))?;
/// assert_eq!(file.scenario, lbcs::builtin("paper-rp3").unwrap());
/// assert_eq!(file.settings()?, lbcs::simulation::Settings::default());
/// # }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "FileRepr", into = "FileRepr")]
pub struct ScenarioFile {
    /// A short name, shown in summaries.
    pub name: Option<String>,
    /// Free text.
    pub description: Option<String>,
    /// The scenario (not yet validated).
    pub scenario: Scenario,
    /// The `[simulation]` table as written.
    pub simulation: SimulationFile,
}

impl ScenarioFile {
    /// A file of `scenario` with no name, no description and an empty `[simulation]` table.
    pub fn new(scenario: Scenario) -> Self {
        ScenarioFile {
            name: None,
            description: None,
            scenario,
            simulation: SimulationFile::default(),
        }
    }

    /// The library's settings from the `[simulation]` table ([`SimulationFile::settings`]).
    pub fn settings(&self) -> Result<Settings, ScenarioError> {
        self.simulation.settings()
    }
}

/// A per-link gain as a file writes it: one number for every link, or one number per link.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PerLink {
    /// The same value for every link.
    All(#[serde(with = "number::required")] f64),
    /// One value per link.
    Each(#[serde(with = "number::list")] Vec<f64>),
}

impl PerLink {
    /// The per-link list for an arm of `n` links (a list keeps its length, so that validation
    /// reports a mismatch by name).
    ///
    /// ```
    /// use lbcs::file::PerLink;
    ///
    /// assert_eq!(PerLink::All(0.5).expand(3), vec![0.5; 3]);
    /// assert_eq!(PerLink::Each(vec![1.0]).expand(3), vec![1.0]);
    /// ```
    pub fn expand(&self, n: usize) -> Vec<f64> {
        match self {
            PerLink::All(value) => vec![*value; n],
            PerLink::Each(values) => values.clone(),
        }
    }

    /// The compact form for an arm of `n` links: one number when there is one value per link and
    /// all are the same (bit for bit), so that [`expand`](Self::expand) gives `values` back. A
    /// list of another length stays a list, and stays an error.
    ///
    /// ```
    /// use lbcs::file::PerLink;
    ///
    /// assert_eq!(PerLink::compact(&[0.5; 3], 3), PerLink::All(0.5));
    /// assert_eq!(PerLink::compact(&[0.5], 3), PerLink::Each(vec![0.5]));
    /// ```
    pub fn compact(values: &[f64], n: usize) -> PerLink {
        match values.split_first() {
            Some((first, rest))
                if values.len() == n && rest.iter().all(|v| v.to_bits() == first.to_bits()) =>
            {
                PerLink::All(*first)
            }
            _ => PerLink::Each(values.to_vec()),
        }
    }
}

/// `integrator = "dormand_prince" | "rk4"`.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorName {
    /// Adaptive Dormand–Prince 5(4), with `rtol`, `atol`, `initial_step`, `max_step`.
    #[default]
    DormandPrince,
    /// Classical fixed-step Runge–Kutta 4, with `step`.
    Rk4,
}

/// `[simulation]` as written: every field is optional and falls back to the library's default.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulationFile {
    /// The integrator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<IntegratorName>,
    /// Dormand–Prince: relative tolerance.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub rtol: Option<f64>,
    /// Dormand–Prince: absolute tolerance.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub atol: Option<f64>,
    /// Dormand–Prince: the first step tried.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub initial_step: Option<f64>,
    /// Dormand–Prince: the largest step allowed.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub max_step: Option<f64>,
    /// RK4: the fixed step.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub step: Option<f64>,
    /// The model time at which the run stops.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub t_final: Option<f64>,
    /// The most accepted integrator steps before the run gives up (rejected attempts do not count).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
    /// Model time between recorded samples; `0` records every step; unset records nothing.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub record_every: Option<f64>,
    /// Keep integrating after the end effector enters the target disk.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continue_after_arrival: Option<bool>,
    /// `L` at or below this counts as converged.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub converged_value: Option<f64>,
    /// `|∇L|` at or below this counts as converged (inside the disk) or stuck (outside it).
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub converged_gradient: Option<f64>,
    /// The model-time window over which progress is judged (`inf` turns stall detection off).
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub stall_window: Option<f64>,
    /// A relative decrease of `L` below this over the window, outside the disk, is a stall.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub stall_tolerance: Option<f64>,
    /// The relative rise of `L` on one step that counts as a rise (DP rejects, RK4 counts).
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub value_rise_tolerance: Option<f64>,
    /// A relative decrease of `L` over the stall window below which the Hessian verifies a
    /// suspected local minimum (`0`: off).
    #[serde(default, skip_serializing_if = "Option::is_none", with = "number")]
    pub verify_below: Option<f64>,
    /// The most bytes a run may hold, its recording and working memory (estimated before the run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub memory_limit: Option<u64>,
}

impl SimulationFile {
    /// No field set: the library's defaults throughout.
    pub fn is_empty(&self) -> bool {
        *self == SimulationFile::default()
    }

    /// The library's settings: unset fields take [`Settings::default`]'s values (no recording
    /// unless `record_every` is set). Checks only what is the file's own, which fields belong to
    /// which integrator; [`Settings::validate`] checks the numbers.
    ///
    /// ```
    /// use lbcs::file::{IntegratorName, SimulationFile};
    /// use lbcs::simulation::Integrator;
    ///
    /// let table = SimulationFile { integrator: Some(IntegratorName::Rk4), step: Some(0.5), ..Default::default() };
    /// assert_eq!(table.settings()?.integrator, Integrator::Rk4 { step: 0.5 });
    /// let wrong = SimulationFile { rtol: Some(1e-6), ..table };
    /// assert_eq!(
    ///     wrong.settings().unwrap_err().to_string(),
    ///     "simulation.rtol applies to the dormand_prince integrator, not rk4 (rk4 takes `step`)"
    /// );
    /// # Ok::<(), lbcs::ScenarioError>(())
    /// ```
    pub fn settings(&self) -> Result<Settings, ScenarioError> {
        let defaults = Settings::default();
        Ok(Settings {
            integrator: self.integrator()?,
            t_final: self.t_final.unwrap_or(defaults.t_final),
            max_steps: self.max_steps.unwrap_or(defaults.max_steps),
            recording: match self.record_every {
                None => Recording::Nothing,
                // Not −0, which is as negative a spacing as −1 (an error).
                Some(dt) if dt == 0.0 && dt.is_sign_positive() => Recording::EveryStep,
                Some(dt) if dt <= 0.0 => {
                    return Err(ScenarioError::OutOfRange {
                        field: "simulation.record_every".into(),
                        value: dt,
                        reason: "must be positive, or 0 to record every step",
                    });
                }
                Some(dt) => Recording::Every(dt),
            },
            continue_after_arrival: self
                .continue_after_arrival
                .unwrap_or(defaults.continue_after_arrival),
            converged_value: self.converged_value.unwrap_or(defaults.converged_value),
            converged_gradient: self
                .converged_gradient
                .unwrap_or(defaults.converged_gradient),
            stall_window: self.stall_window.unwrap_or(defaults.stall_window),
            stall_tolerance: self.stall_tolerance.unwrap_or(defaults.stall_tolerance),
            value_rise_tolerance: self
                .value_rise_tolerance
                .unwrap_or(defaults.value_rise_tolerance),
            verify_below: self.verify_below.unwrap_or(defaults.verify_below),
            memory_limit: self.memory_limit.unwrap_or(defaults.memory_limit),
        })
    }

    /// This table with only the fields that `integrator` reads, and the names of those it
    /// dropped (`simulation.rtol`, …) in table order: which settings belong to which integrator,
    /// defined once.
    ///
    /// ```
    /// use lbcs::file::{IntegratorName, SimulationFile};
    ///
    /// let table = SimulationFile { step: Some(0.5), rtol: Some(1e-6), ..Default::default() };
    /// let (rk4, dropped) = table.restricted_to(IntegratorName::Rk4);
    /// assert_eq!((rk4.step, rk4.rtol, dropped), (Some(0.5), None, vec!["simulation.rtol"]));
    /// ```
    pub fn restricted_to(&self, integrator: IntegratorName) -> (SimulationFile, Vec<&'static str>) {
        let mut table = self.clone();
        let fields = match integrator {
            IntegratorName::Rk4 => vec![
                ("simulation.rtol", table.rtol.take()),
                ("simulation.atol", table.atol.take()),
                ("simulation.initial_step", table.initial_step.take()),
                ("simulation.max_step", table.max_step.take()),
            ],
            IntegratorName::DormandPrince => vec![("simulation.step", table.step.take())],
        };
        let dropped = fields
            .into_iter()
            .filter_map(|(name, value)| value.map(|_| name))
            .collect();
        (table, dropped)
    }

    /// The first field of this table that `integrator` does not read, as a
    /// [`ScenarioError::Conflict`].
    pub fn check_fields_of(&self, integrator: IntegratorName) -> Result<(), ScenarioError> {
        let (_, dropped) = self.restricted_to(integrator);
        let Some(field) = dropped.first() else {
            return Ok(());
        };
        let reason = match integrator {
            IntegratorName::Rk4 => {
                "applies to the dormand_prince integrator, not rk4 (rk4 takes `step`)"
            }
            IntegratorName::DormandPrince => {
                "applies to the rk4 integrator; dormand_prince takes initial_step and max_step"
            }
        };
        Err(ScenarioError::Conflict {
            field: (*field).to_owned(),
            reason: reason.into(),
        })
    }

    fn integrator(&self) -> Result<Integrator, ScenarioError> {
        let name = self.integrator.unwrap_or_default();
        self.check_fields_of(name)?;
        Ok(match name {
            IntegratorName::Rk4 => Integrator::Rk4 {
                step: self.step.ok_or_else(|| ScenarioError::Conflict {
                    field: "simulation.step".into(),
                    reason: "is required with integrator = \"rk4\"".into(),
                })?,
            },
            IntegratorName::DormandPrince => {
                let Integrator::DormandPrince {
                    rtol,
                    atol,
                    initial_step,
                    max_step,
                } = Integrator::DORMAND_PRINCE
                else {
                    unreachable!("DORMAND_PRINCE is a Dormand–Prince integrator")
                };
                Integrator::DormandPrince {
                    rtol: self.rtol.unwrap_or(rtol),
                    atol: self.atol.unwrap_or(atol),
                    initial_step: self.initial_step.unwrap_or(initial_step),
                    max_step: self.max_step.unwrap_or(max_step),
                }
            }
        })
    }
}

/// Every field set: the table that gives back these settings ([`SimulationFile::settings`]),
/// what a run ran, reproducible from the file alone whatever the defaults become.
impl From<Settings> for SimulationFile {
    /// ```
    /// use lbcs::file::SimulationFile;
    /// use lbcs::simulation::{Integrator, Recording, Settings};
    ///
    /// for settings in [
    ///     Settings::default(),
    ///     Settings { integrator: Integrator::Rk4 { step: 0.25 }, recording: Recording::EveryStep, ..Settings::default() },
    ///     Settings { recording: Recording::Every(0.5), stall_window: f64::INFINITY, ..Settings::default() },
    /// ] {
    ///     assert_eq!(SimulationFile::from(settings).settings()?, settings);
    /// }
    /// # Ok::<(), lbcs::ScenarioError>(())
    /// ```
    fn from(settings: Settings) -> Self {
        let mut table = SimulationFile {
            t_final: Some(settings.t_final),
            max_steps: Some(settings.max_steps),
            record_every: match settings.recording {
                Recording::Nothing => None,
                Recording::EveryStep => Some(0.0),
                Recording::Every(dt) => Some(dt),
            },
            continue_after_arrival: Some(settings.continue_after_arrival),
            converged_value: Some(settings.converged_value),
            converged_gradient: Some(settings.converged_gradient),
            stall_window: Some(settings.stall_window),
            stall_tolerance: Some(settings.stall_tolerance),
            value_rise_tolerance: Some(settings.value_rise_tolerance),
            verify_below: Some(settings.verify_below),
            memory_limit: Some(settings.memory_limit),
            ..SimulationFile::default()
        };
        match settings.integrator {
            Integrator::Rk4 { step } => {
                table.integrator = Some(IntegratorName::Rk4);
                table.step = Some(step);
            }
            Integrator::DormandPrince {
                rtol,
                atol,
                initial_step,
                max_step,
            } => {
                table.integrator = Some(IntegratorName::DormandPrince);
                table.rtol = Some(rtol);
                table.atol = Some(atol);
                table.initial_step = Some(initial_step);
                table.max_step = Some(max_step);
            }
        }
        table
    }
}

/// [`SimulationFile::settings`], then [`Settings::validate`].
impl TryFrom<SimulationFile> for Settings {
    type Error = ScenarioError;

    fn try_from(table: SimulationFile) -> Result<Self, ScenarioError> {
        let settings = table.settings()?;
        settings.validate()?;
        Ok(settings)
    }
}

/// `[gains]` as written: per-link gains may be one number.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct GainsFile {
    #[serde(with = "number::required")]
    alpha: f64,
    #[serde(with = "number::required")]
    mu: f64,
    gamma: PerLink,
    upsilon: PerLink,
    phi: PerLink,
}

/// `[[obstacles]]` as written: [`Obstacle`] with its numbers as [`number`] spells them, so that
/// one that is not finite survives JSON (the model crate's own serde writes it as `null`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    #[serde(with = "number::required")]
    ox: f64,
    #[serde(with = "number::required")]
    oy: f64,
    #[serde(with = "number::required")]
    ro: f64,
    #[serde(with = "number::required")]
    beta: f64,
}

impl From<ObstacleFile> for Obstacle<f64> {
    fn from(ObstacleFile { ox, oy, ro, beta }: ObstacleFile) -> Self {
        Obstacle { ox, oy, ro, beta }
    }
}

impl From<Obstacle<f64>> for ObstacleFile {
    fn from(Obstacle { ox, oy, ro, beta }: Obstacle<f64>) -> Self {
        ObstacleFile { ox, oy, ro, beta }
    }
}

/// The file's layout, which both [`ScenarioFile`] and [`Scenario`] serialize through (a
/// `Scenario` reads a whole file and keeps the scenario; it writes no name and no `[simulation]`).
#[doc(hidden)]
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FileRepr {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    description: Option<String>,
    #[serde(default)]
    coverage: Coverage,
    #[serde(deserialize_with = "table::one")]
    arm: Arm,
    #[serde(deserialize_with = "table::one")]
    initial: JointState,
    #[serde(deserialize_with = "table::one")]
    target: Target,
    #[serde(
        default,
        deserialize_with = "table::many",
        skip_serializing_if = "Vec::is_empty"
    )]
    waypoints: Vec<Target>,
    #[serde(deserialize_with = "table::one")]
    gains: GainsFile,
    #[serde(default, deserialize_with = "table::many")]
    obstacles: Vec<ObstacleFile>,
    #[serde(
        default,
        deserialize_with = "table::one",
        skip_serializing_if = "SimulationFile::is_empty"
    )]
    simulation: SimulationFile,
}

impl From<FileRepr> for ScenarioFile {
    fn from(file: FileRepr) -> Self {
        let n = file.arm.r_max.len();
        let gains = &file.gains;
        let scenario = Scenario {
            gains: Gains {
                alpha: gains.alpha,
                mu: gains.mu,
                gamma: gains.gamma.expand(n),
                upsilon: gains.upsilon.expand(n),
                phi: gains.phi.expand(n),
            },
            arm: file.arm,
            target: file.target,
            waypoints: file.waypoints,
            obstacles: file.obstacles.into_iter().map(Obstacle::from).collect(),
            coverage: file.coverage,
            initial: file.initial,
        };
        ScenarioFile {
            name: file.name,
            description: file.description,
            scenario,
            simulation: file.simulation,
        }
    }
}

/// Per-link gains are compacted to one number where every link has the same value.
impl From<ScenarioFile> for FileRepr {
    fn from(file: ScenarioFile) -> Self {
        let Scenario {
            arm,
            gains,
            target,
            waypoints,
            obstacles,
            coverage,
            initial,
        } = file.scenario;
        let n = arm.r_max.len();
        FileRepr {
            name: file.name,
            description: file.description,
            coverage,
            arm,
            initial,
            target,
            waypoints,
            gains: GainsFile {
                alpha: gains.alpha,
                mu: gains.mu,
                gamma: PerLink::compact(&gains.gamma, n),
                upsilon: PerLink::compact(&gains.upsilon, n),
                phi: PerLink::compact(&gains.phi, n),
            },
            obstacles: obstacles.into_iter().map(ObstacleFile::from).collect(),
            simulation: file.simulation,
        }
    }
}

impl From<FileRepr> for Scenario {
    fn from(file: FileRepr) -> Self {
        ScenarioFile::from(file).scenario
    }
}

impl From<Scenario> for FileRepr {
    fn from(scenario: Scenario) -> Self {
        ScenarioFile::new(scenario).into()
    }
}

/// Tables (TOML tables, JSON objects), never positional lists, and a per-link gain that is a
/// number or a list.
mod table {
    use std::fmt;
    use std::marker::PhantomData;

    use serde::Deserialize;
    use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};

    use super::{PerLink, number};

    /// A table of named fields: serde's derive would accept `target = [1.2, 1.2, 0.05]` as the
    /// fields in order, which hides a mistake.
    pub(super) struct Table<T>(pub(super) T);

    impl<'de, T: Deserialize<'de>> Deserialize<'de> for Table<T> {
        fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
            struct TableVisitor<T>(PhantomData<T>);
            impl<'de, T: Deserialize<'de>> Visitor<'de> for TableVisitor<T> {
                type Value = Table<T>;
                fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                    f.write_str("a table of named fields (not a list)")
                }
                fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Table<T>, A::Error> {
                    T::deserialize(de::value::MapAccessDeserializer::new(map)).map(Table)
                }
            }
            deserializer.deserialize_map(TableVisitor(PhantomData))
        }
    }

    pub(super) fn one<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        deserializer: D,
    ) -> Result<T, D::Error> {
        Table::deserialize(deserializer).map(|Table(value)| value)
    }

    pub(super) fn many<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        deserializer: D,
    ) -> Result<Vec<T>, D::Error> {
        let tables = Vec::<Table<T>>::deserialize(deserializer)?;
        Ok(tables.into_iter().map(|Table(value)| value).collect())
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
                fn visit_str<E: de::Error>(self, text: &str) -> Result<PerLink, E> {
                    number::spelled(text)
                        .map(PerLink::All)
                        .ok_or_else(|| E::invalid_value(de::Unexpected::Str(text), &self))
                }
                fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PerLink, A::Error> {
                    let mut values = Vec::new();
                    while let Some(number::Required(value)) = seq.next_element()? {
                        values.push(value);
                    }
                    Ok(PerLink::Each(values))
                }
            }
            deserializer.deserialize_any(PerLinkVisitor)
        }
    }
}
