//! Loading a scenario from a file or a built-in, and validating it with the library.

use std::fmt::Write as _;
use std::path::Path;

use lbcs::{Report, Scenario};

use crate::error::{CliError, Result};
use crate::stdout::errln;
use lbcs::file::{ScenarioFile, SimulationFile};

/// A scenario ready to use, and where it came from.
#[derive(Debug)]
pub struct Loaded {
    /// The library's scenario, not yet validated.
    pub scenario: Scenario,
    /// The file's `[simulation]` table (empty for a built-in).
    pub simulation: SimulationFile,
    /// A name for summaries: the file's `name`, the file name or the built-in's name.
    pub name: String,
    /// The file's `description`, or the built-in's.
    pub description: Option<String>,
    /// Whether it is a built-in, whose geometry is a reconstruction of the paper's.
    pub builtin: bool,
}

/// Loads `file`, or the built-in `builtin`, or (when `default` is set) the default built-in.
pub fn load(file: Option<&Path>, builtin: Option<&str>, default: bool) -> Result<Loaded> {
    match (file, builtin) {
        (Some(path), _) => {
            let parsed =
                ScenarioFile::from_path(path).map_err(|e| CliError::input(e.to_string()))?;
            Ok(Loaded {
                scenario: parsed.scenario,
                name: parsed
                    .name
                    .clone()
                    .unwrap_or_else(|| path.display().to_string()),
                description: parsed.description,
                simulation: parsed.simulation,
                builtin: false,
            })
        }
        (None, Some(name)) => load_builtin(name),
        (None, None) if default => load_builtin(lbcs::DEFAULT_BUILTIN),
        (None, None) => Err(CliError::usage(
            "give a scenario FILE or --builtin NAME (see `lbcs scenarios`)",
        )),
    }
}

fn load_builtin(name: &str) -> Result<Loaded> {
    let scenario = lbcs::builtin(name).ok_or_else(|| {
        let names: Vec<&str> = lbcs::BUILTINS.iter().map(|(n, _)| *n).collect();
        CliError::usage(format!(
            "no built-in scenario called `{name}`; the built-ins are: {}",
            names.join(", ")
        ))
    })?;
    let description = lbcs::BUILTINS.iter().find(|(n, _)| *n == name);
    Ok(Loaded {
        scenario,
        simulation: SimulationFile::default(),
        name: name.to_string(),
        description: description.map(|(_, d)| d.to_string()),
        builtin: true,
    })
}

/// A built-in as a scenario file.
pub fn builtin_file(name: &str) -> Result<ScenarioFile> {
    let loaded = load_builtin(name)?;
    Ok(loaded.file(&loaded.scenario))
}

/// Text as the terminal shows it: control characters (a newline, an escape sequence) and the
/// marks that reorder or break a line as Rust escapes (`\n`, `\u{1b}`, `\u{202e}`), so that a
/// scenario's name cannot break a message's line, forge another one, or drive the terminal.
pub struct Shown<'a>(pub &'a str);

impl std::fmt::Display for Shown<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Besides the controls, the marks that reorder a line as shown (bidirectional
        // embeddings, overrides and isolates) and the line and paragraph separators.
        let reorders = |c: char| matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}');
        for c in self.0.chars() {
            if c.is_control() || reorders(c) || matches!(c, '\u{2028}' | '\u{2029}') {
                write!(f, "{}", c.escape_default())?;
            } else {
                f.write_char(c)?;
            }
        }
        Ok(())
    }
}

impl Loaded {
    /// `scenario` as a file with this one's name and description (no `[simulation]` table): what
    /// the outputs record of the scenario a run ran.
    pub fn file(&self, scenario: &Scenario) -> ScenarioFile {
        ScenarioFile {
            name: Some(self.name.clone()),
            description: self.description.clone(),
            ..ScenarioFile::new(scenario.clone())
        }
    }

    /// The name as the terminal shows it ([`Shown`]); the outputs' files keep it as it is.
    pub fn shown_name(&self) -> Shown<'_> {
        Shown(&self.name)
    }

    /// Validates the scenario: its warnings, or every error in one paragraph.
    pub fn validate(&self) -> Result<Report> {
        let report = self.scenario.check();
        if report.errors.is_empty() {
            Ok(report)
        } else {
            let errors: Vec<String> = report.errors.iter().map(|e| e.to_string()).collect();
            Err(CliError::input(format!(
                "{} is not a valid scenario: {}.",
                self.shown_name(),
                errors.join("; ")
            )))
        }
    }

    /// Prints warnings about the scenario (and its settings) to stderr.
    pub fn warn(&self, warnings: &[lbcs::ScenarioWarning]) {
        for warning in warnings {
            errln!("lbcs: warning: {}: {warning}", self.shown_name());
        }
    }
}
