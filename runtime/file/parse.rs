//! Reading scenario files: the size cap, UTF-8, the byte order mark, and errors that lead with
//! `origin:line:column` and name the field (through `serde_path_to_error`).

#[cfg(feature = "toml")]
use std::path::Path;

use super::ScenarioFile;
use super::table::Table;
use crate::Scenario;

/// The origin that errors name for text given as a string.
const STRING_ORIGIN: &str = "<string>";

/// Why a scenario file could not be read or parsed. The message leads with the file (and, for a
/// parse error, `:line:column`) and names the field where one is known.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// The file name ends in neither `.toml` nor `.json`.
    #[error("{path}: a scenario file must end in .toml or .json")]
    Extension {
        /// The file.
        path: String,
    },
    /// The file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_FILE_BYTES`] (it is refused before it is read).
    #[error(
        "{path} is larger than {} MiB, far beyond any scenario or sweep (a few kilobytes); is it the right file?",
        MAX_FILE_BYTES >> 20
    )]
    TooLarge {
        /// The file.
        path: String,
    },
    /// The file is not UTF-8 text; the position is that of the first invalid byte.
    #[error("{origin}:{line}:{column}: not UTF-8 text (an input file must be UTF-8)")]
    NotUtf8 {
        /// The file.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
    },
    /// The text is not valid TOML or JSON, or does not match the schema.
    #[error("{}", located(origin, *position, message, field.as_deref()))]
    Parse {
        /// The file, or `<string>`.
        origin: String,
        /// 1-based line and column, where the parser gives one.
        position: Option<(usize, usize)>,
        /// The parser's message.
        message: String,
        /// The field path (`gains.gamma`), where known.
        field: Option<String>,
    },
}

fn located(
    origin: &str,
    position: Option<(usize, usize)>,
    message: &str,
    field: Option<&str>,
) -> String {
    let location = match position {
        Some((line, column)) => format!("{origin}:{line}:{column}"),
        None => origin.to_string(),
    };
    let field = field.map_or(String::new(), |f| format!(" (field `{f}`)"));
    format!("{location}: {message}{field}")
}

/// File formats, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.toml`
    #[cfg(feature = "toml")]
    Toml,
    /// `.json`
    Json,
}

#[cfg(feature = "toml")]
impl Format {
    /// The format of `path`, from its extension: `.toml` or `.json` (in any case).
    pub fn of(path: &Path) -> Result<Format, FileError> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("toml") => Ok(Format::Toml),
            Some(e) if e.eq_ignore_ascii_case("json") => Ok(Format::Json),
            _ => Err(FileError::Extension {
                path: path.display().to_string(),
            }),
        }
    }
}

/// The largest scenario file read (a scenario with 10⁴ links is well under 1 MiB): 16 MiB.
/// Parsing holds the document's tree, about 50 times the text (a 16 MiB TOML file of 1.7·10⁶
/// links peaked at 875 MB), so the cap also bounds what a file can make the parser allocate.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// The text of an input file (a scenario or a sweep): at most [`MAX_FILE_BYTES`] are read, and
/// a longer file (or a device that never ends) is refused; text that is not UTF-8 is refused at
/// its first invalid byte.
pub fn read_text(path: &Path) -> Result<String, FileError> {
    use std::io::Read as _;
    let origin = path.display().to_string();
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|file| file.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|source| FileError::Io {
            path: origin.clone(),
            source,
        })?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(FileError::TooLarge { path: origin });
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let text = String::from_utf8_lossy(&e.as_bytes()[..valid]);
        let (line, column) = line_column(&text, valid);
        FileError::NotUtf8 {
            origin,
            line,
            column,
        }
    })
}

impl ScenarioFile {
    /// Reads and parses a `.toml` or `.json` scenario file (no validation yet). A file larger
    /// than [`MAX_FILE_BYTES`] is refused before it is read.
    #[cfg(feature = "toml")]
    pub fn from_path(path: impl AsRef<Path>) -> Result<ScenarioFile, FileError> {
        let path = path.as_ref();
        let format = Format::of(path)?;
        let text = read_text(path)?;
        ScenarioFile::parse(&text, format, &path.display().to_string())
    }

    /// Parses TOML text (no validation yet).
    #[cfg(feature = "toml")]
    pub fn from_toml_str(text: &str) -> Result<ScenarioFile, FileError> {
        ScenarioFile::parse(text, Format::Toml, STRING_ORIGIN)
    }

    /// Parses JSON text (no validation yet).
    pub fn from_json_str(text: &str) -> Result<ScenarioFile, FileError> {
        ScenarioFile::parse(text, Format::Json, STRING_ORIGIN)
    }

    /// Parses `text` in `format`; `origin` names the file in errors. A leading UTF-8 byte order
    /// mark is ignored in both formats (editors on Windows write one).
    pub fn parse(text: &str, format: Format, origin: &str) -> Result<ScenarioFile, FileError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        match format {
            #[cfg(feature = "toml")]
            Format::Toml => parse_toml(text, origin).map(|Table(file)| file),
            Format::Json => {
                let mut deserializer = serde_json::Deserializer::from_str(text);
                let Table(file) =
                    serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
                        let path = e.path().to_string();
                        json_error(origin, &e.into_inner(), Some(path))
                    })?;
                deserializer
                    .end()
                    .map_err(|e| json_error(origin, &e, None))?;
                Ok(file)
            }
        }
    }

    /// The file as TOML text.
    #[cfg(feature = "toml")]
    pub fn to_toml(&self) -> String {
        toml::to_string(self)
            .expect("a scenario file is a TOML document: tables of numbers and strings")
    }
}

impl Scenario {
    /// Parses a scenario from TOML text in the file schema ([`crate::file`]); a `name`,
    /// `description` or `[simulation]` table is checked and dropped (read a
    /// [`ScenarioFile`] to keep them). Not yet validated.
    ///
    /// ```
    /// let text = lbcs::file::to_toml(&lbcs::builtin("paper-rp3").unwrap());
    /// let scenario = lbcs::Scenario::from_toml_str(&text)?;
    /// assert_eq!(scenario, lbcs::builtin("paper-rp3").unwrap());
    ///
    /// let error = lbcs::Scenario::from_toml_str(&text.replace("mu =", "mu = \"fast\" #")).unwrap_err();
    /// assert!(error.to_string().starts_with("<string>:"), "{error}");
    /// assert!(error.to_string().ends_with("(field `gains.mu`)"), "{error}");
    /// # Ok::<(), lbcs::file::FileError>(())
    /// ```
    #[cfg(feature = "toml")]
    pub fn from_toml_str(text: &str) -> Result<Scenario, FileError> {
        ScenarioFile::from_toml_str(text).map(|file| file.scenario)
    }

    /// Parses a scenario from JSON text in the file schema, as [`Scenario::from_toml_str`].
    ///
    /// ```
    /// let scenario = lbcs::builtin("paper-rp3").unwrap();
    /// let text = serde_json::to_string(&scenario).unwrap();
    /// assert_eq!(lbcs::Scenario::from_json_str(&text)?, scenario);
    /// # Ok::<(), lbcs::file::FileError>(())
    /// ```
    pub fn from_json_str(text: &str) -> Result<Scenario, FileError> {
        ScenarioFile::from_json_str(text).map(|file| file.scenario)
    }

    /// Reads a scenario from a `.toml` or `.json` file, as [`ScenarioFile::from_path`].
    ///
    /// ```
    /// let scenario = lbcs::builtin("paper-rp3").unwrap();
    /// let path = std::env::temp_dir().join(format!("lbcs-doc-{}.toml", std::process::id()));
    /// std::fs::write(&path, lbcs::file::to_toml(&scenario))?;
    /// assert_eq!(lbcs::Scenario::from_path(&path)?, scenario);
    ///
    /// // Errors name the file, the position and the field.
    /// std::fs::write(&path, "[arm]\nbase = -1\n")?;
    /// let error = lbcs::Scenario::from_path(&path).unwrap_err();
    /// assert!(error.to_string().contains(".toml"), "{error}");
    /// std::fs::remove_file(&path)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[cfg(feature = "toml")]
    pub fn from_path(path: impl AsRef<Path>) -> Result<Scenario, FileError> {
        ScenarioFile::from_path(path).map(|file| file.scenario)
    }
}

/// Parses TOML `text` into any schema, with the errors of scenario files: `origin:line:col:
/// message (field `path`)`, duplicate keys named (for files that sit beside scenario files, such
/// as sweep definitions).
#[cfg(feature = "toml")]
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
) -> Result<T, FileError> {
    let deserializer =
        toml::Deserializer::parse(text).map_err(|e| toml_error(origin, text, &e, None))?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        toml_error(origin, text, e.inner(), Some(path))
    })
}

/// `scenario` as a TOML scenario file, per-link gains compacted to one number where every link
/// has the same value; [`Scenario::from_toml_str`] reads it back to the same scenario.
#[cfg(feature = "toml")]
pub fn to_toml(scenario: &Scenario) -> String {
    ScenarioFile::new(scenario.clone()).to_toml()
}

/// `origin:line:col: message (field path)` from a TOML error's byte span.
#[cfg(feature = "toml")]
fn toml_error(
    origin: &str,
    text: &str,
    error: &toml::de::Error,
    path: Option<String>,
) -> FileError {
    let mut message = error.message().trim_end().to_string();
    if let Some(key) = error
        .span()
        .and_then(|span| duplicate(text, &message, span))
    {
        message = format!("{message} {key}");
    }
    FileError::Parse {
        origin: origin.to_string(),
        position: error.span().map(|span| line_column(text, span.start)),
        message,
        field: known_field(path),
    }
}

/// The name (and table) of a duplicate key or table, which the TOML parser's message leaves out:
/// the text its span covers, and the `[header]` above it.
#[cfg(feature = "toml")]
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

fn json_error(origin: &str, error: &serde_json::Error, path: Option<String>) -> FileError {
    // serde_json appends " at line L column C" to its message; drop it, the position leads.
    let message = error.to_string();
    let message = message
        .rsplit_once(" at line ")
        .map_or(message.as_str(), |(head, _)| head);
    FileError::Parse {
        origin: origin.to_string(),
        // serde_json counts columns from 1, but says 0 at the start of a line.
        position: Some((error.line(), error.column().max(1))),
        message: message.to_string(),
        field: known_field(path),
    }
}

/// The field path without its unknown segments (`?`, where parsing stopped); `None` if empty.
fn known_field(path: Option<String>) -> Option<String> {
    let path = path.unwrap_or_default();
    let known: Vec<&str> = path
        .split('.')
        .filter(|s| !s.is_empty() && *s != "?")
        .collect();
    (!known.is_empty()).then(|| known.join("."))
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::line_column;

    #[test]
    fn line_column_counts_from_one() {
        assert_eq!(line_column("ab\ncd", 0), (1, 1));
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
        assert_eq!(line_column("é\nx", 3), (2, 1));
    }
}
