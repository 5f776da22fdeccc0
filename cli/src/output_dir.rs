//! The output folder, written so that no run can lose data.
//!
//! A command first [plans](OutputDir::plan) every file name it will write: every conflict is
//! found, and the folder is proven writable, before anything is simulated or written. Then each
//! [`write`](OutputDir::write) goes to a temporary name in the same folder and is renamed into
//! place, so a final name only ever holds a whole file. The marker [`MARKER`] is written first as
//! `incomplete` and marked `complete` by [`finish`](OutputDir::finish), so an interrupted run leaves
//! a folder that says so. The marker records the size and SHA-256 of every file lbcs wrote; a file
//! that is not recorded, or whose contents changed since, is never replaced without `--force`.
//! A folder holds the outputs of its last run alone: a recorded file, unchanged, that the run
//! does not write (`arm.png` after a run without `--png`) is removed by `finish`. A journal is
//! not: its rows are a sweep's results, kept for that sweep to resume.
//! Symbolic links in the folder are never followed or replaced.
//!
//! A *journal* (`sweep.csv`) is the exception to writing whole files: it grows by appending, so
//! the marker records the size and SHA-256 of its beginning as lbcs last left it, and a journal
//! that still starts with those bytes is lbcs's (rows appended since included). It is created
//! like any file (a temporary name, renamed), and opened again only after checking that the
//! handle is the regular file at its name, never a link's target.

use std::collections::BTreeMap;
use std::fs;
use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{CliError, Result};

/// The marker: says lbcs writes into this folder, whether its last run finished, and what it wrote.
pub const MARKER: &str = ".lbcs-output";

/// The journal of `lbcs sweep`: a marker that records it (as a journal, or as a whole file, as an
/// older lbcs wrote it) belongs to a sweep's folder, and it is never removed as superseded.
const SWEEP_JOURNAL: &str = "sweep.csv";

/// Appended (with a leading dot) to a file's name while it is being written.
const TEMP_SUFFIX: &str = ".lbcs-tmp";

/// The largest marker lbcs reads; a real one is well under a kilobyte per file.
const MARKER_LIMIT: u64 = 1 << 20;

/// Enough to recognise a file lbcs wrote: its size and the SHA-256 of its contents.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
struct Fingerprint {
    size: u64,
    sha256: String,
}

impl Fingerprint {
    fn of(bytes: &[u8]) -> Fingerprint {
        Fingerprint::from_digest(bytes.len() as u64, Sha256::digest(bytes).as_slice())
    }

    /// The fingerprint of the file at `path`, read in pieces (it may be large).
    #[cfg(test)]
    fn of_file(path: &Path) -> std::io::Result<Fingerprint> {
        Fingerprint::of_reader(fs::File::open(path)?)
    }

    /// The fingerprint of the first `size` bytes of the file at `path` (fewer if it is shorter).
    fn of_prefix(path: &Path, size: u64) -> std::io::Result<Fingerprint> {
        Fingerprint::of_reader(fs::File::open(path)?.take(size))
    }

    fn of_reader(mut file: impl Read) -> std::io::Result<Fingerprint> {
        let mut hasher = Sha256::new();
        let mut buffer = vec![0; 1 << 16];
        let mut size = 0;
        loop {
            match file.read(&mut buffer)? {
                0 => break,
                read => {
                    hasher.update(&buffer[..read]);
                    size += read as u64;
                }
            }
        }
        Ok(Fingerprint::from_digest(size, hasher.finalize().as_slice()))
    }

    fn from_digest(size: u64, digest: &[u8]) -> Fingerprint {
        Fingerprint {
            size,
            sha256: digest.iter().map(|b| format!("{b:02x}")).collect(),
        }
    }
}

/// A writer that takes the fingerprint of what passes through it.
struct Hashing<W> {
    inner: W,
    hasher: Sha256,
    size: u64,
}

impl<W: Write> Hashing<W> {
    fn new(inner: W) -> Self {
        Hashing {
            inner,
            hasher: Sha256::new(),
            size: 0,
        }
    }
}

impl Hashing<std::io::BufWriter<fs::File>> {
    /// Flushes and syncs the file; the file and the fingerprint of everything written.
    fn finish(self) -> std::io::Result<(fs::File, Fingerprint)> {
        let file = self.inner.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        let print = Fingerprint::from_digest(self.size, self.hasher.finalize().as_slice());
        Ok((file, print))
    }
}

/// A file written and synced at a temporary name beside its final one, not yet in place.
struct Staged {
    temp: PathBuf,
    path: PathBuf,
    file: fs::File,
    print: Fingerprint,
}

impl Staged {
    /// Renames the file into place (a rename replaces a name, never what a link points to); the
    /// handle, open for appending, is the file now at the name.
    fn commit(self) -> Result<fs::File> {
        match fs::rename(&self.temp, &self.path) {
            Ok(()) => Ok(self.file),
            Err(e) => Err(self.discard(cannot_write(&self.path, e))),
        }
    }

    /// Removes the temporary file; `error` is why.
    fn discard(&self, error: CliError) -> CliError {
        let _ = fs::remove_file(&self.temp);
        error
    }
}

/// A removal that found nothing to remove has done its work.
fn absent_is_removed(e: std::io::Error) -> std::io::Result<()> {
    if e.kind() == ErrorKind::NotFound {
        Ok(())
    } else {
        Err(e)
    }
}

fn cannot_write(path: &Path, e: std::io::Error) -> CliError {
    CliError::input(format!("cannot write {}: {e}", path.display()))
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        let written = self.inner.write(bytes)?;
        self.hasher.update(&bytes[..written]);
        self.size += written as u64;
        Ok(written)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Whether the run that last wrote into the folder finished.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum State {
    Incomplete,
    Complete,
}

/// The marker's contents (JSON; fields a later lbcs may add are ignored).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Marker {
    about: String,
    generator: String,
    state: State,
    /// Every file lbcs wrote here, with the versions it may hold: one, or two while it is being
    /// replaced (the old until the rename, the new after it).
    files: BTreeMap<String, Vec<Fingerprint>>,
    /// Every journal lbcs wrote here, with the versions of its beginning it may start with (two
    /// while it is being replaced or cut back).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    journals: BTreeMap<String, Vec<Fingerprint>>,
}

impl Marker {
    fn new() -> Marker {
        Marker {
            about: "lbcs writes into this folder; it replaces or removes only the files listed \
                    here, and only while their size and SHA-256 match."
                .to_string(),
            generator: format!("lbcs {}", env!("CARGO_PKG_VERSION")),
            state: State::Incomplete,
            files: BTreeMap::new(),
            journals: BTreeMap::new(),
        }
    }
}

/// What a name in the folder holds now.
enum Existing {
    /// Nothing.
    Absent,
    /// A file lbcs wrote, unchanged since.
    Ours(Fingerprint),
    /// Something lbcs may not replace: the reason.
    Refused(String),
    /// A regular file lbcs did not write or that changed since, replaced because of `--force`.
    Forced,
}

/// How lbcs writes a name: whole, or by appending (a journal).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    File,
    Journal,
}

/// An output folder whose files have been planned; see the module documentation.
#[derive(Debug)]
pub struct OutputDir {
    path: PathBuf,
    force: bool,
    planned: Vec<String>,
    /// The journals planned, and of those the ones that hold lbcs's data (which may be resumed).
    journals: Vec<String>,
    resumable: Vec<String>,
    marker: Marker,
    notes: Vec<String>,
    /// The folders the plan created, the innermost first (removed again if nothing was
    /// written).
    created: Vec<PathBuf>,
    /// The folder, open and locked for this run (see [`lock_folder`]); unlocked when dropped.
    _lock: Option<fs::File>,
    /// Temporary files of an interrupted run, removed before the first write.
    stale: Vec<PathBuf>,
    /// Files an earlier run wrote, still lbcs's, that this run does not write: kept in the
    /// marker until [`finish`](OutputDir::finish) removes them.
    superseded: Vec<String>,
    /// The marker has been written (as incomplete).
    started: bool,
    /// The previous run in the folder did not finish (its marker says incomplete).
    interrupted: bool,
    written: Vec<String>,
}

impl OutputDir {
    /// The preflight: decides that every one of `names` may be written into `path` (creating the
    /// folder if missing) and that the folder is writable, or says why not, naming every
    /// conflict. Nothing in an existing folder is changed.
    pub fn plan(path: &Path, names: &[String], force: bool) -> Result<OutputDir> {
        OutputDir::plan_with_journals(path, names, &[], force)
    }

    /// [`plan`](OutputDir::plan), and also `journals`: files lbcs appends to. A journal that
    /// holds lbcs's data may be [resumed](OutputDir::resume_journal); one lbcs did not write, or
    /// whose recorded beginning changed, is refused unless `force`; a link is always refused.
    pub fn plan_with_journals(
        path: &Path,
        names: &[String],
        journals: &[String],
        force: bool,
    ) -> Result<OutputDir> {
        let created = open_folder(path)?;
        let lock = lock_folder(path)?;
        let (previous, interrupted, notes) = read_marker(path, force)?;
        if !force {
            check_same_command(path, &previous, names, journals)?;
        }
        let mut dir = OutputDir {
            path: path.to_path_buf(),
            force,
            planned: names.to_vec(),
            journals: journals.to_vec(),
            resumable: Vec::new(),
            marker: Marker::new(),
            notes,
            created,
            _lock: lock,
            stale: Vec::new(),
            superseded: Vec::new(),
            started: false,
            interrupted,
            written: Vec::new(),
        };
        let planned: Vec<&String> = names.iter().chain(journals).collect();
        let mut refusals: Vec<String> = planned.iter().filter_map(|n| unsafe_name(n)).collect();
        let known = known_names(&previous, names, journals);
        for &(name, kind) in &known {
            let planned = planned.iter().any(|p| *p == name);
            dir.adopt(name, kind, &previous, planned, &mut refusals);
        }
        dir.find_leftovers(&known, interrupted, &mut refusals);
        if !refusals.is_empty() {
            return Err(CliError::input(format!(
                "nothing was written: {}",
                refusals.join("; ")
            )));
        }
        dir.probe()?;
        Ok(dir)
    }

    /// Takes over the previous marker's record of `name` if the folder still holds that file
    /// (a journal this run plans becomes resumable, a file it does not plan is superseded: removed
    /// by [`finish`](OutputDir::finish)); a file that is not lbcs's and that this run would write
    /// (it is `planned`) is a refusal, with the reason.
    fn adopt(
        &mut self,
        name: &str,
        kind: Kind,
        previous: &Marker,
        planned: bool,
        refusals: &mut Vec<String>,
    ) {
        let recorded = match kind {
            Kind::File => previous.files.get(name),
            Kind::Journal => previous.journals.get(name),
        };
        match self.examine(name, kind, recorded, unrecorded(previous, name, kind)) {
            Existing::Ours(print) => {
                let kept = match kind {
                    Kind::File => &mut self.marker.files,
                    Kind::Journal => &mut self.marker.journals,
                };
                kept.insert(name.to_string(), vec![print]);
                if kind == Kind::File && !planned && name != SWEEP_JOURNAL {
                    self.superseded.push(name.to_string());
                }
                if kind == Kind::Journal && self.journals.iter().any(|j| j == name) {
                    self.resumable.push(name.to_string());
                }
            }
            // Not ours (any more), but this run does not write it: lbcs forgets it.
            Existing::Refused(_) if !planned => {}
            Existing::Refused(reason) => refusals.push(reason),
            Existing::Absent | Existing::Forced => {}
        }
    }

    /// Collects the temporary files a run left (of the `known` names, and the marker's), or the
    /// reasons they are not lbcs's. The files' temporaries exist only while the marker says
    /// `interrupted`; the marker's own is judged by [`marker_leftover`].
    fn find_leftovers(
        &mut self,
        known: &[(&str, Kind)],
        interrupted: bool,
        refusals: &mut Vec<String>,
    ) {
        let marker_temp = self.temporary(MARKER);
        let marker_judged = marker_leftover(&marker_temp, interrupted, self.force);
        let files = known.iter().map(|&(name, _)| {
            let temp = self.temporary(name);
            let judged = leftover(&temp, interrupted, self.force);
            (temp, judged)
        });
        let judged: Vec<_> = files.chain([(marker_temp, marker_judged)]).collect();
        for (temp, judged) in judged {
            match judged {
                Ok(false) => {}
                Ok(true) => self.stale.push(temp),
                Err(reason) => refusals.push(reason),
            }
        }
    }

    /// Whether `name` held, when the folder was planned, a file that lbcs wrote and that has not
    /// changed since. A file replaced because of `--force` does not: it may be overwritten, but
    /// not trusted.
    pub fn holds_ours(&self, name: &str) -> bool {
        self.marker.files.contains_key(name)
    }

    /// The folders the plan created, the innermost first.
    pub fn created(&self) -> &[PathBuf] {
        &self.created
    }

    /// What the user should know about the folder (a previous run that did not finish).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Writes `name`, which must have been planned: to a temporary name, then renamed into place.
    /// The first write marks the folder incomplete.
    pub fn write(&mut self, name: &str, contents: &[u8]) -> Result<PathBuf> {
        self.write_with(name, |out| out.write_all(contents))
    }

    /// [`write`](OutputDir::write), with the contents made by `produce` straight into the
    /// temporary file (a long trajectory's CSV is never whole in memory). Its fingerprint,
    /// taken on the way, is recorded in the marker before the rename puts it in place.
    pub fn write_with(
        &mut self,
        name: &str,
        produce: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<PathBuf> {
        if !self.planned.iter().any(|p| p == name) {
            return Err(CliError::internal(format!(
                "{name} was not planned for {}",
                self.path.display()
            )));
        }
        // The folder may have changed while the simulation ran.
        if let Existing::Refused(reason) =
            self.examine(name, Kind::File, self.marker.files.get(name), NOT_OURS)
        {
            let state = if self.started {
                "; the folder is marked incomplete"
            } else {
                ", nothing was written"
            };
            return Err(CliError::input(format!("{reason}{state}")));
        }
        self.begin()?;
        let staged = self.stage(name, produce)?;
        let versions = self.marker.files.entry(name.to_string()).or_default();
        if !versions.contains(&staged.print) {
            versions.push(staged.print.clone());
            self.save_marker().map_err(|e| staged.discard(e))?;
        }
        let (path, print) = (staged.path.clone(), staged.print.clone());
        staged.commit()?;
        self.marker.files.insert(name.to_string(), vec![print]);
        self.written.push(name.to_string());
        Ok(path)
    }

    /// Marks the folder complete, once every planned file is written, after removing the
    /// superseded files (so that a folder marked complete holds one run's outputs); returns
    /// `dir/{a, b, c}`.
    pub fn finish(mut self) -> Result<String> {
        if let Some(missing) = self.planned.iter().find(|n| !self.written.contains(n)) {
            return Err(CliError::internal(format!(
                "{missing} was planned for {} but not written",
                self.path.display()
            )));
        }
        self.begin()?;
        self.remove_superseded()?;
        self.marker.state = State::Complete;
        self.save_marker()?;
        Ok(format!(
            "{}/{{{}}}",
            self.path.display(),
            self.planned.join(", ")
        ))
    }

    /// The first write: removes an interrupted run's temporary files and marks the folder
    /// incomplete.
    fn begin(&mut self) -> Result<()> {
        if !self.started {
            self.remove_stale_temporaries()?;
            self.save_marker()?;
            self.started = true;
        }
        Ok(())
    }

    /// Removes each superseded file that is still lbcs's (unchanged since the plan: the marker,
    /// incomplete until now, still records it, so a run stopped here leaves it to the next), and
    /// drops it from the marker. One that changed during the run is the user's: kept, forgotten.
    fn remove_superseded(&mut self) -> Result<()> {
        for name in std::mem::take(&mut self.superseded) {
            let recorded = self.marker.files.remove(&name);
            if let Existing::Ours(_) = self.examine(&name, Kind::File, recorded.as_ref(), NOT_OURS)
            {
                let path = self.path.join(&name);
                fs::remove_file(&path)
                    .or_else(absent_is_removed)
                    .map_err(|e| {
                        CliError::input(format!("cannot remove {}: {e}", path.display()))
                    })?;
            }
        }
        Ok(())
    }

    /// What `name` holds now, judged against the versions the marker recorded for it: the whole
    /// file for a [`Kind::File`], its beginning for a [`Kind::Journal`]. `unrecorded` is the
    /// reason a file with no recorded version is refused ([`unrecorded`]).
    fn examine(
        &self,
        name: &str,
        kind: Kind,
        recorded: Option<&Vec<Fingerprint>>,
        unrecorded: &str,
    ) -> Existing {
        let path = self.path.join(name);
        let metadata = match regular_file(&path) {
            Ok(Some(metadata)) => metadata,
            Ok(None) => return Existing::Absent,
            Err(reason) => return Existing::Refused(reason),
        };
        let versions = recorded.map_or(&[][..], Vec::as_slice);
        // A journal may have grown past its record only if the run appending to it did not
        // finish; a finished run recorded all it wrote, so what follows is not lbcs's.
        let mut grown = false;
        for version in versions {
            let fits = match kind {
                Kind::File => version.size == metadata.len(),
                Kind::Journal => version.size <= metadata.len(),
            };
            if !fits {
                continue;
            }
            match Fingerprint::of_prefix(&path, version.size) {
                Ok(print) if print != *version => {}
                Ok(_)
                    if kind == Kind::Journal
                        && !self.interrupted
                        && version.size < metadata.len() =>
                {
                    grown = true;
                }
                Ok(print) => return Existing::Ours(print),
                Err(e) => {
                    return Existing::Refused(format!("cannot read {}: {e}", path.display()));
                }
            }
        }
        if self.force {
            return Existing::Forced;
        }
        let why = match (versions.is_empty(), kind) {
            (true, _) => unrecorded,
            (false, Kind::Journal) if grown => {
                "holds more than lbcs wrote (it continues past the rows recorded in .lbcs-output, \
                 and the run that wrote them finished: rows were added)"
            }
            (false, Kind::File) => {
                "was written by lbcs but has changed since (its size or SHA-256 differs from the \
                 record in .lbcs-output)"
            }
            (false, Kind::Journal) => {
                "was written by lbcs but has changed since (it no longer starts with the bytes \
                 recorded in .lbcs-output: a row was edited or removed)"
            }
        };
        Existing::Refused(format!(
            "{} {why}; use --force to overwrite it, or choose another --out",
            path.display()
        ))
    }

    /// The text of the planned journal `name` if it holds lbcs's data (see
    /// [`plan_with_journals`](OutputDir::plan_with_journals)); `None` if it is absent, or not
    /// lbcs's and replaced because of `--force`. Nothing is written.
    pub fn read_journal(&self, name: &str) -> Result<Option<String>> {
        if !self.resumable.iter().any(|r| r == name) {
            return Ok(None);
        }
        let path = self.path.join(name);
        let mut file = open_regular(&path, fs::OpenOptions::new().read(true))?;
        let mut text = String::new();
        file.read_to_string(&mut text)
            .map_err(|e| CliError::input(format!("cannot read {}: {e}", path.display())))?;
        Ok(Some(text))
    }

    /// Creates the planned journal `name` holding `header` (replacing what is there, as
    /// [`write`](OutputDir::write) replaces a file), open for appending.
    pub fn start_journal(&mut self, name: &str, header: &[u8]) -> Result<Journal> {
        self.check_journal(name)?;
        self.begin()?;
        let print = Fingerprint::of(header);
        self.record_version(name, print.clone())?;
        let file = self.stage(name, |out| out.write_all(header))?.commit()?;
        self.marker.journals.insert(name.to_string(), vec![print]);
        Ok(Journal::new(self.path.join(name), file, header))
    }

    /// Opens the planned journal `name`, which must hold lbcs's data, to append to it, cut back
    /// to its first `kept.len()` bytes, which must be `kept` (what
    /// [`read_journal`](OutputDir::read_journal) gave, less an unfinished last line).
    pub fn resume_journal(&mut self, name: &str, kept: &[u8]) -> Result<Journal> {
        self.check_journal(name)?;
        if !self.resumable.iter().any(|r| r == name) {
            return Err(CliError::internal(format!(
                "{name} in {} holds no data of lbcs to resume",
                self.path.display()
            )));
        }
        self.begin()?;
        let path = self.path.join(name);
        let file = open_regular(&path, fs::OpenOptions::new().read(true).append(true))?;
        let size = file
            .metadata()
            .map_err(|e| CliError::input(format!("cannot inspect {}: {e}", path.display())))?
            .len();
        if (kept.len() as u64) < size {
            self.record_version(name, Fingerprint::of(kept))?;
            file.set_len(kept.len() as u64)
                .map_err(|e| CliError::input(format!("cannot cut {}: {e}", path.display())))?;
        }
        Ok(Journal::new(path, file, kept))
    }

    /// Records what `journal` holds now in the marker: the beginning a later run must find.
    pub fn record(&mut self, name: &str, journal: &Journal) -> Result<()> {
        self.check_journal(name)?;
        self.marker
            .journals
            .insert(name.to_string(), vec![journal.fingerprint()]);
        self.save_marker()
    }

    fn check_journal(&self, name: &str) -> Result<()> {
        if self.journals.iter().any(|j| j == name) {
            return Ok(());
        }
        Err(CliError::internal(format!(
            "{name} was not planned as a journal for {}",
            self.path.display()
        )))
    }

    /// Adds `print` to the versions the marker accepts for the journal `name`, before the file
    /// changes to it.
    fn record_version(&mut self, name: &str, print: Fingerprint) -> Result<()> {
        let versions = self.marker.journals.entry(name.to_string()).or_default();
        if !versions.contains(&print) {
            versions.push(print);
            self.save_marker()?;
        }
        Ok(())
    }

    /// Creates and removes a file of a name no one else uses (this process's id, and a count
    /// past names that exist), so that a read-only folder is reported before the run.
    fn probe(&self) -> Result<()> {
        let id = std::process::id();
        let mut tried = 0;
        loop {
            let name = format!(".lbcs-write-test-{id}-{tried}{TEMP_SUFFIX}");
            let path = self.path.join(name);
            let created = fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path);
            let error = match created {
                Ok(_) => match fs::remove_file(&path) {
                    Ok(()) => return Ok(()),
                    Err(e) => e,
                },
                Err(e) if e.kind() == ErrorKind::AlreadyExists && tried < 16 => {
                    tried += 1;
                    continue;
                }
                Err(e) => e,
            };
            return Err(CliError::input(format!(
                "cannot write into the output folder {}: {error}",
                self.path.display()
            )));
        }
    }

    /// Removes the temporary files an interrupted run left (lbcs's own names, found by the plan).
    fn remove_stale_temporaries(&self) -> Result<()> {
        for temp in &self.stale {
            fs::remove_file(temp)
                .or_else(absent_is_removed)
                .map_err(|e| CliError::input(format!("cannot remove {}: {e}", temp.display())))?;
        }
        Ok(())
    }

    fn temporary(&self, name: &str) -> PathBuf {
        self.path.join(format!(".{name}{TEMP_SUFFIX}"))
    }

    fn save_marker(&self) -> Result<()> {
        let mut text = serde_json::to_string_pretty(&self.marker)
            .map_err(|e| CliError::internal(format!("cannot write the marker: {e}")))?;
        text.push('\n');
        self.stage(MARKER, |out| out.write_all(text.as_bytes()))?
            .commit()
            .map(|_| ())
    }

    /// Writes what `produce` makes to a new temporary file beside `name` and syncs it. The file is
    /// created here (never opened if it exists), so a temporary removed on failure is always this
    /// run's own.
    fn stage(
        &self,
        name: &str,
        produce: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<Staged> {
        let (temp, path) = (self.temporary(name), self.path.join(name));
        let file = (fs::OpenOptions::new())
            .append(true)
            .create_new(true)
            .open(&temp)
            .map_err(|e| cannot_write(&path, e))?;
        let mut out = Hashing::new(std::io::BufWriter::new(file));
        let written = produce(&mut out).and_then(|()| out.finish());
        match written {
            Ok((file, print)) => Ok(Staged {
                temp,
                path,
                file,
                print,
            }),
            Err(e) => {
                let _ = fs::remove_file(&temp);
                Err(cannot_write(&path, e))
            }
        }
    }
}

/// A journal lbcs appends to, open (see the module documentation); it keeps the SHA-256 of
/// everything the file holds, so that [`OutputDir::record`] needs no second read.
pub struct Journal {
    path: PathBuf,
    file: fs::File,
    hasher: Sha256,
    size: u64,
}

impl Journal {
    fn new(path: PathBuf, file: fs::File, contents: &[u8]) -> Journal {
        let mut hasher = Sha256::new();
        hasher.update(contents);
        Journal {
            path,
            file,
            hasher,
            size: contents.len() as u64,
        }
    }

    /// Appends `bytes` (one write, not buffered: on disk once it returns).
    pub fn append(&mut self, bytes: &[u8]) -> Result<()> {
        self.file
            .write_all(bytes)
            .map_err(|e| cannot_write(&self.path, e))?;
        self.hasher.update(bytes);
        self.size += bytes.len() as u64;
        Ok(())
    }

    fn fingerprint(&self) -> Fingerprint {
        Fingerprint::from_digest(self.size, self.hasher.clone().finalize().as_slice())
    }
}

/// The metadata of the regular file at `path`, `None` if nothing is there, or why lbcs may not
/// touch it: a link (never followed or replaced) or anything else that is not a regular file.
fn regular_file(path: &Path) -> std::result::Result<Option<fs::Metadata>, String> {
    let metadata = match fs::symlink_metadata(path) {
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("cannot inspect {}: {e}", path.display())),
        Ok(metadata) => metadata,
    };
    if metadata.file_type().is_symlink() {
        return Err(format!(
            "{} is a symbolic link, which lbcs never follows or replaces \
             (remove it, or choose another --out)",
            path.display()
        ));
    }
    if !metadata.is_file() {
        return Err(format!(
            "{} exists and is not a regular file (remove it, or choose another --out)",
            path.display()
        ));
    }
    Ok(Some(metadata))
}

/// Opens the regular file at `path` with `options` (which neither create nor truncate), then
/// checks that the handle is the file at that name and not a link's target: opening follows a
/// link, so the name is examined again after the open and must be the same regular file.
fn open_regular(path: &Path, options: &fs::OpenOptions) -> Result<fs::File> {
    let file = options
        .open(path)
        .map_err(|e| CliError::input(format!("cannot open {}: {e}", path.display())))?;
    let opened = file
        .metadata()
        .map_err(|e| CliError::input(format!("cannot inspect {}: {e}", path.display())))?;
    let named = regular_file(path).map_err(CliError::input)?;
    if named.is_some_and(|named| same_file(&named, &opened)) {
        Ok(file)
    } else {
        Err(CliError::input(format!(
            "{} changed while lbcs opened it (it is no longer the regular file lbcs checked); \
             nothing was written to it",
            path.display()
        )))
    }
}

#[cfg(unix)]
fn same_file(a: &fs::Metadata, b: &fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    (a.dev(), a.ino()) == (b.dev(), b.ino())
}

#[cfg(not(unix))]
fn same_file(a: &fs::Metadata, b: &fs::Metadata) -> bool {
    a.is_file() && b.is_file() && a.len() == b.len()
}

/// Why a file the marker records no version of is refused: by default, lbcs did not write it.
const NOT_OURS: &str = "already exists and was not written by lbcs";

/// Why `name`, planned as `kind`, is refused if the previous marker records no version of it as
/// that kind: a journal it records as a whole file was written by an older lbcs, which wrote
/// `sweep.csv` whole; such a file is not one this lbcs can append to, yet it is lbcs's.
fn unrecorded(previous: &Marker, name: &str, kind: Kind) -> &'static str {
    if kind == Kind::Journal && previous.files.contains_key(name) {
        "was written by an older lbcs, whose .lbcs-output records it as a whole file, not as a \
         journal this lbcs can resume"
    } else {
        NOT_OURS
    }
}

/// Every name the plan examines: the planned files and journals, then those the previous marker
/// recorded that this run does not write (kept if still lbcs's).
fn known_names<'a>(
    previous: &'a Marker,
    names: &'a [String],
    journals: &'a [String],
) -> Vec<(&'a str, Kind)> {
    let planned = |name: &String| names.contains(name) || journals.contains(name);
    let files = names
        .iter()
        .chain(previous.files.keys().filter(|n| !planned(n)));
    let appended = journals
        .iter()
        .chain(previous.journals.keys().filter(|n| !planned(n)));
    files
        .map(|n| (n.as_str(), Kind::File))
        .chain(appended.map(|n| (n.as_str(), Kind::Journal)))
        .filter(|(n, _)| unsafe_name(n).is_none())
        .collect()
}

impl Drop for OutputDir {
    /// The folders created by a plan that wrote nothing are removed again (each only if empty).
    fn drop(&mut self) {
        if !self.started {
            remove_empty_folders(&self.created);
        }
    }
}

/// Removes `folders` (the innermost first, as [`OutputDir::created`] lists them) while they are
/// empty: a folder that holds anything, the marker included, stays, and so do those around it.
pub fn remove_empty_folders(folders: &[PathBuf]) {
    for folder in folders {
        if fs::remove_dir(folder).is_err() {
            break;
        }
    }
}

/// A name lbcs will not write whatever the folder holds: one that is not a plain file name, or
/// is one of lbcs's own (the marker, a temporary file).
fn unsafe_name(name: &str) -> Option<String> {
    let plain = !name.is_empty()
        && name != MARKER
        && !name.ends_with(TEMP_SUFFIX)
        && Path::new(name).file_name() == Some(name.as_ref());
    (!plain).then(|| format!("`{name}` is not a plain file name lbcs may write"))
}

/// Makes sure `path` is a folder (a link to one is fine), creating it if missing; the folders
/// it created, the innermost first.
fn open_folder(path: &Path) -> Result<Vec<PathBuf>> {
    let fail = |what: &str, e: std::io::Error| {
        CliError::input(format!(
            "cannot {what} the output folder {}: {e}",
            path.display()
        ))
    };
    match fs::metadata(path) {
        Ok(metadata) if metadata.is_dir() => Ok(Vec::new()),
        Ok(_) => Err(CliError::input(format!(
            "the output path {} exists and is not a folder",
            path.display()
        ))),
        Err(e) if e.kind() == ErrorKind::NotFound && fs::symlink_metadata(path).is_err() => {
            let missing = (path.ancestors())
                .filter(|folder| !folder.as_os_str().is_empty())
                .take_while(|folder| fs::symlink_metadata(folder).is_err())
                .map(Path::to_path_buf)
                .collect();
            fs::create_dir_all(path).map_err(|e| fail("create", e))?;
            Ok(missing)
        }
        Err(e) => Err(fail("open", e)),
    }
}

/// Refuses a folder that holds another command's output where this run would replace one of
/// its files: `simulate` and `sweep` both write a `summary.json`. A sweep's marker records its
/// journal (`sweep.csv`), a simulation's none.
fn check_same_command(
    path: &Path,
    previous: &Marker,
    names: &[String],
    journals: &[String],
) -> Result<()> {
    let sweep_folder = !previous.journals.is_empty() || previous.files.contains_key(SWEEP_JOURNAL);
    if sweep_folder != journals.is_empty() {
        return Ok(());
    }
    let Some(shared) = names.iter().find(|n| previous.files.contains_key(*n)) else {
        return Ok(());
    };
    let other = if sweep_folder {
        "the output of `lbcs sweep` (its marker records sweep.csv)"
    } else {
        "the output of another lbcs command (its marker records no sweep.csv)"
    };
    Err(CliError::input(format!(
        "nothing was written: {} holds {other}, whose {shared} this run would replace; choose \
         another --out, or use --force",
        path.display()
    )))
}

/// Locks the folder against a second lbcs writing into it at the same time (two sweeps would
/// append the same rows, or one replace the other's files under it): an advisory lock on the
/// folder itself, so that nothing is written to take it. Where a folder cannot be opened or
/// locked as a file (not on Linux), the run goes on without one.
fn lock_folder(path: &Path) -> Result<Option<fs::File>> {
    let Ok(folder) = fs::File::open(path) else {
        return Ok(None);
    };
    match folder.try_lock() {
        Ok(()) => Ok(Some(folder)),
        Err(fs::TryLockError::WouldBlock) => Err(CliError::input(format!(
            "nothing was written: another lbcs is writing into {} now; wait for it to finish, \
             or choose another --out",
            path.display()
        ))),
        Err(fs::TryLockError::Error(_)) => Ok(None),
    }
}

/// Whether the temporary name `temp` holds a leftover of an interrupted run, to remove before
/// the first write (`Ok(true)`), nothing (`Ok(false)`), or something lbcs may not remove (the
/// reason). Only a regular file that an `interrupted` run may have left is lbcs's own;
/// otherwise it is the user's, replaced only with `--force`, and a link never.
fn leftover(temp: &Path, interrupted: bool, force: bool) -> std::result::Result<bool, String> {
    let metadata = match fs::symlink_metadata(temp) {
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(format!("cannot inspect {}: {e}", temp.display())),
        Ok(metadata) => metadata,
    };
    if !metadata.is_file() {
        return Err(format!(
            "{} is lbcs's temporary name but holds a link or a folder, which lbcs never replaces \
             (remove it, or choose another --out)",
            temp.display()
        ));
    }
    if interrupted || force {
        return Ok(true);
    }
    Err(format!(
        "{} is lbcs's temporary name, but no interrupted run of lbcs is recorded here; use \
         --force to replace it, or choose another --out",
        temp.display()
    ))
}

/// [`leftover`] for the marker's temporary `temp`, left by a signal between a marker's write and
/// its rename. It is lbcs's if the marker records an `interrupted` run, or if it reads as a
/// marker (a run died writing its first marker, over none or over a complete one); anything else
/// under that name is the user's.
fn marker_leftover(
    temp: &Path,
    interrupted: bool,
    force: bool,
) -> std::result::Result<bool, String> {
    let a_marker = || matches!(regular_file(temp), Ok(Some(_))) && parse_marker(temp).is_ok();
    leftover(temp, interrupted || a_marker(), force)
}

/// The marker at `path` (at most [`MARKER_LIMIT`] bytes of it), or why it is not one.
fn parse_marker(path: &Path) -> std::result::Result<Marker, String> {
    let mut text = String::new();
    fs::File::open(path)
        .and_then(|f| f.take(MARKER_LIMIT).read_to_string(&mut text))
        .map_err(|e| e.to_string())?;
    serde_json::from_str::<Marker>(&text).map_err(|e| e.to_string())
}

/// The folder's marker (an empty one if there is none), whether it records a run that did not
/// finish, and the notes it calls for.
fn read_marker(dir: &Path, force: bool) -> Result<(Marker, bool, Vec<String>)> {
    let path = dir.join(MARKER);
    let refuse = |why: String| {
        CliError::input(format!(
            "nothing was written: {} {why}; check the folder and use --force, or choose \
             another --out",
            path.display()
        ))
    };
    let metadata = match fs::symlink_metadata(&path) {
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok((Marker::new(), false, Vec::new())),
        Err(e) => return Err(refuse(format!("cannot be inspected ({e})"))),
        Ok(metadata) => metadata,
    };
    if metadata.file_type().is_symlink() || !metadata.is_file() {
        // Never replaced, not even with --force: lbcs does not write through links.
        return Err(CliError::input(format!(
            "{} is not a regular file (a link or a folder); remove it, or choose another --out",
            path.display()
        )));
    }
    match parse_marker(&path) {
        Ok(marker) => {
            let interrupted = marker.state == State::Incomplete;
            let notes = match marker.state {
                State::Incomplete => vec![format!(
                    "the previous run in {} did not finish (its marker says incomplete); \
                     lbcs replaces the files it recorded there",
                    dir.display()
                )],
                State::Complete => Vec::new(),
            };
            Ok((marker, interrupted, notes))
        }
        Err(_) if force => Ok((Marker::new(), false, Vec::new())),
        Err(e) => Err(refuse(format!(
            "is not a marker this lbcs can read (an older lbcs's, which records no files, or \
             an edited one: {e})"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fresh(tag: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("lbcs-output-dir-{}-{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|n| n.to_string()).collect()
    }

    fn state(dir: &Path) -> (State, BTreeMap<String, Vec<Fingerprint>>) {
        let marker: Marker =
            serde_json::from_str(&fs::read_to_string(dir.join(MARKER)).unwrap()).unwrap();
        (marker.state, marker.files)
    }

    #[test]
    fn a_fingerprint_is_the_size_and_the_sha256() {
        let print = Fingerprint::of(b"abc");
        assert_eq!(print.size, 3);
        assert_eq!(
            print.sha256,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        let dir = fresh("print");
        fs::create_dir_all(&dir).unwrap();
        let big: Vec<u8> = (0..200_000u32).map(|i| (i % 251) as u8).collect();
        fs::write(dir.join("big"), &big).unwrap();
        assert_eq!(
            Fingerprint::of_file(&dir.join("big")).unwrap(),
            Fingerprint::of(&big)
        );
    }

    #[test]
    fn only_plain_names_may_be_planned() {
        for bad in [
            "",
            "../x",
            "a/b",
            "/etc/passwd",
            ".",
            "..",
            MARKER,
            ".a.lbcs-tmp",
        ] {
            assert!(unsafe_name(bad).is_some(), "{bad}");
        }
        assert!(unsafe_name("summary.json").is_none());
        let dir = fresh("names");
        assert!(OutputDir::plan(&dir, &names(&["ok.txt", "../escape"]), true).is_err());
    }

    #[test]
    fn the_marker_is_incomplete_until_finish_and_holds_both_versions_mid_write() {
        let dir = fresh("sequence");
        let list = names(&["a.txt", "b.txt"]);
        let mut out = OutputDir::plan(&dir, &list, false).unwrap();
        out.write("a.txt", b"first a").unwrap();
        out.write("b.txt", b"first b").unwrap();
        assert_eq!(state(&dir).0, State::Incomplete);
        out.finish().unwrap();
        let (done, files) = state(&dir);
        assert_eq!(done, State::Complete);
        assert_eq!(files["a.txt"], vec![Fingerprint::of(b"first a")]);

        // A second run stopped after its first file: incomplete, and b.txt still recognised.
        let mut out = OutputDir::plan(&dir, &list, false).unwrap();
        assert!(out.notes().is_empty());
        out.write("a.txt", b"second a").unwrap();
        drop(out);
        let (stopped, files) = state(&dir);
        assert_eq!(stopped, State::Incomplete);
        assert_eq!(
            files["a.txt"],
            vec![Fingerprint::of(b"first a"), Fingerprint::of(b"second a")]
        );
        let out = OutputDir::plan(&dir, &list, false).unwrap();
        assert_eq!(out.notes().len(), 1);
        assert!(out.notes()[0].contains("did not finish"));
    }

    #[test]
    fn a_file_of_lbcs_this_run_does_not_write_is_removed_when_it_completes() {
        let dir = fresh("superseded");
        let mut out = OutputDir::plan(&dir, &names(&["a.txt", "b.txt", "c.txt"]), false).unwrap();
        for name in ["a.txt", "b.txt", "c.txt"] {
            out.write(name, name.as_bytes()).unwrap();
        }
        out.finish().unwrap();
        fs::write(dir.join("c.txt"), "edited").unwrap();

        // Stopped before finish: b.txt stays, still recorded, so the next run can remove it.
        let only_a = names(&["a.txt"]);
        let mut out = OutputDir::plan(&dir, &only_a, false).unwrap();
        out.write("a.txt", b"second a").unwrap();
        drop(out);
        assert!(dir.join("b.txt").exists());
        assert!(state(&dir).1.contains_key("b.txt"));

        let mut out = OutputDir::plan(&dir, &only_a, false).unwrap();
        out.write("a.txt", b"third a").unwrap();
        out.finish().unwrap();
        let (done, files) = state(&dir);
        assert_eq!(done, State::Complete);
        assert_eq!(files.keys().collect::<Vec<_>>(), ["a.txt"]);
        assert!(!dir.join("b.txt").exists());
        // Edited, it is the user's: kept, and not recorded.
        assert_eq!(fs::read_to_string(dir.join("c.txt")).unwrap(), "edited");
    }

    #[test]
    fn a_superseded_file_edited_during_the_run_is_kept() {
        let dir = fresh("superseded-edited");
        let mut out = OutputDir::plan(&dir, &names(&["a.txt", "b.txt"]), false).unwrap();
        out.write("a.txt", b"a").unwrap();
        out.write("b.txt", b"b").unwrap();
        out.finish().unwrap();
        let mut out = OutputDir::plan(&dir, &names(&["a.txt"]), false).unwrap();
        out.write("a.txt", b"a again").unwrap();
        fs::write(dir.join("b.txt"), "mine now").unwrap();
        out.finish().unwrap();
        assert_eq!(fs::read_to_string(dir.join("b.txt")).unwrap(), "mine now");
        assert!(!state(&dir).1.contains_key("b.txt"));
    }

    #[test]
    fn the_markers_temporary_is_lbcss_only_after_an_interrupted_run_or_if_it_is_a_marker() {
        let dir = fresh("marker-temp");
        fs::create_dir_all(&dir).unwrap();
        let temp = dir.join(format!(".{MARKER}{TEMP_SUFFIX}"));
        let list = names(&["a.txt"]);
        // No marker: a file that is no marker is the user's.
        fs::write(&temp, "precious\n").unwrap();
        let error = OutputDir::plan(&dir, &list, false).unwrap_err().to_string();
        assert!(
            error.contains("no interrupted run") && error.contains("--force"),
            "{error}"
        );
        assert_eq!(fs::read_to_string(&temp).unwrap(), "precious\n");
        // No marker, and a marker at the temporary name: the first marker write died.
        fs::write(&temp, serde_json::to_string(&Marker::new()).unwrap()).unwrap();
        let mut out = OutputDir::plan(&dir, &list, false).unwrap();
        out.write("a.txt", b"a").unwrap();
        assert!(!temp.exists());
        // A marker that records an interrupted run: whatever the temporary holds is lbcs's.
        drop(out);
        fs::write(&temp, "half a mark").unwrap();
        let mut out = OutputDir::plan(&dir, &list, false).unwrap();
        out.write("a.txt", b"a").unwrap();
        out.finish().unwrap();
        assert!(!temp.exists());
        // A complete marker: the user's again, replaced with --force.
        fs::write(&temp, "precious\n").unwrap();
        assert!(OutputDir::plan(&dir, &list, false).is_err());
        let mut out = OutputDir::plan(&dir, &list, true).unwrap();
        out.write("a.txt", b"a").unwrap();
        assert!(!temp.exists());
        // A complete marker and a marker at the temporary name: a run died writing its first
        // marker (it was refused with "no interrupted run").
        out.finish().unwrap();
        fs::write(&temp, serde_json::to_string(&Marker::new()).unwrap()).unwrap();
        let mut out = OutputDir::plan(&dir, &list, false).unwrap();
        out.write("a.txt", b"a").unwrap();
        assert!(!temp.exists());
    }

    /// A folder whose marker records `sweep.csv` as a whole file, as an older lbcs wrote it, is a
    /// sweep's: another command is refused, and `sweep.csv` is never superseded (both a
    /// `simulate` deleted it, with the map, and replaced the sweep's summary).
    #[test]
    fn an_older_sweeps_journal_is_neither_replaced_nor_removed() {
        let dir = fresh("older-sweep");
        let sweep = names(&[SWEEP_JOURNAL, "summary.json"]);
        let mut out = OutputDir::plan(&dir, &sweep, false).unwrap();
        out.write(SWEEP_JOURNAL, b"rows\n").unwrap();
        out.write("summary.json", b"{}").unwrap();
        out.finish().unwrap();
        let simulate = names(&["summary.json", "arm.svg"]);
        let error = OutputDir::plan(&dir, &simulate, false)
            .unwrap_err()
            .to_string();
        assert!(error.contains("lbcs sweep"), "{error}");
        let mut out = OutputDir::plan(&dir, &simulate, true).unwrap();
        out.write("summary.json", b"{}").unwrap();
        out.write("arm.svg", b"<svg/>").unwrap();
        out.finish().unwrap();
        assert_eq!(fs::read(dir.join(SWEEP_JOURNAL)).unwrap(), b"rows\n");
    }

    #[test]
    fn an_unplanned_write_is_refused_and_a_missing_one_fails_finish() {
        let dir = fresh("unplanned");
        let mut out = OutputDir::plan(&dir, &names(&["a.txt", "b.txt"]), false).unwrap();
        assert!(out.write("c.txt", b"c").is_err());
        out.write("a.txt", b"a").unwrap();
        assert!(out.finish().is_err());
        assert_eq!(state(&dir).0, State::Incomplete);
    }

    #[test]
    fn a_file_that_appears_during_the_run_is_not_replaced() {
        let dir = fresh("appears");
        let mut out = OutputDir::plan(&dir, &names(&["a.txt"]), false).unwrap();
        fs::write(dir.join("a.txt"), "mine").unwrap();
        let error = out.write("a.txt", b"lbcs").unwrap_err().to_string();
        assert!(error.contains("nothing was written"), "{error}");
        assert_eq!(fs::read_to_string(dir.join("a.txt")).unwrap(), "mine");
        assert!(!dir.join(MARKER).exists());
    }

    #[test]
    fn a_folder_the_plan_created_is_removed_if_nothing_was_written() {
        let dir = fresh("created");
        drop(OutputDir::plan(&dir, &names(&["a.txt"]), false).unwrap());
        assert!(!dir.exists());
        // Every level it created, and only those.
        fs::create_dir_all(&dir).unwrap();
        let nested = dir.join("a/b/c");
        drop(OutputDir::plan(&nested, &names(&["a.txt"]), false).unwrap());
        assert!(dir.exists() && !dir.join("a").exists());
        fs::remove_dir(&dir).unwrap();
    }

    #[test]
    fn a_journal_is_lbcss_while_it_starts_with_what_was_recorded() {
        let dir = fresh("journal");
        let journals = names(&["rows.csv"]);
        let mut out = OutputDir::plan_with_journals(&dir, &[], &journals, false).unwrap();
        assert_eq!(out.read_journal("rows.csv").unwrap(), None);
        let mut journal = out.start_journal("rows.csv", b"head\n").unwrap();
        journal.append(b"row 1\n").unwrap();
        out.record("rows.csv", &journal).unwrap();
        out.finish().unwrap();

        // A run that does not plan the journal keeps its record; rows appended after the
        // record by a run that did not finish (a crash before the next record) are lbcs's.
        OutputDir::plan(&dir, &[], false).unwrap().finish().unwrap();
        let mut out = OutputDir::plan_with_journals(&dir, &[], &journals, false).unwrap();
        let mut journal = out.resume_journal("rows.csv", b"head\nrow 1\n").unwrap();
        journal.append(b"row 2\n").unwrap();
        drop(out);
        let mut out = OutputDir::plan_with_journals(&dir, &[], &journals, false).unwrap();
        let text = out.read_journal("rows.csv").unwrap().unwrap();
        assert_eq!(text, "head\nrow 1\nrow 2\n");
        let mut journal = out.resume_journal("rows.csv", b"head\nrow 1\n").unwrap();
        journal.append(b"row 3\n").unwrap();
        out.record("rows.csv", &journal).unwrap();
        out.finish().unwrap();
        let text = fs::read_to_string(dir.join("rows.csv")).unwrap();
        assert_eq!(text, "head\nrow 1\nrow 3\n");

        // An edit of what was recorded is a change: refused, or with force not resumed.
        fs::write(dir.join("rows.csv"), "head\nrow 1\nrow X\n").unwrap();
        let error = OutputDir::plan_with_journals(&dir, &[], &journals, false).unwrap_err();
        assert!(error.to_string().contains("has changed since"), "{error}");
        let out = OutputDir::plan_with_journals(&dir, &[], &journals, true).unwrap();
        assert_eq!(out.read_journal("rows.csv").unwrap(), None);
    }

    #[test]
    fn a_journal_an_older_lbcs_wrote_whole_is_refused_as_such() {
        let dir = fresh("older-journal");
        let mut out = OutputDir::plan(&dir, &names(&["rows.csv"]), false).unwrap();
        out.write("rows.csv", b"head\nrow 1\n").unwrap();
        out.finish().unwrap();
        let journals = names(&["rows.csv"]);
        let error = OutputDir::plan_with_journals(&dir, &[], &journals, false).unwrap_err();
        let error = error.to_string();
        assert!(
            error.contains("rows.csv was written by an older lbcs") && error.contains("--force"),
            "{error}"
        );
        let out = OutputDir::plan_with_journals(&dir, &[], &journals, true).unwrap();
        assert_eq!(out.read_journal("rows.csv").unwrap(), None);
    }
}
