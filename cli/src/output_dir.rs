//! The output folder, written so that no run can lose data.
//!
//! A command first [plans](OutputDir::plan) every file name it will write: every conflict is
//! found, and the folder is proven writable, before anything is simulated or written. Then each
//! [`write`](OutputDir::write) goes to a temporary name in the same folder and is renamed into
//! place, so a final name only ever holds a whole file. The marker [`MARKER`] is written first as
//! `incomplete` and marked `complete` by [`finish`](OutputDir::finish), so an interrupted run leaves
//! a folder that says so. The marker records the size and SHA-256 of every file lbcs wrote; a file
//! that is not recorded, or whose contents changed since, is never replaced without `--force`.
//! Symbolic links in the folder are never followed or replaced.

use std::collections::BTreeMap;
use std::fs;
use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{CliError, Result};

/// The marker: says lbcs writes into this folder, whether its last run finished, and what it wrote.
pub const MARKER: &str = ".lbcs-output";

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
    fn of_file(path: &Path) -> std::io::Result<Fingerprint> {
        let mut file = fs::File::open(path)?;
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
}

impl Marker {
    fn new() -> Marker {
        Marker {
            about: "lbcs writes into this folder; it replaces only the files listed here, and \
                    only while their size and SHA-256 match."
                .to_string(),
            generator: format!("lbcs {}", env!("CARGO_PKG_VERSION")),
            state: State::Incomplete,
            files: BTreeMap::new(),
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

/// An output folder whose files have been planned; see the module documentation.
#[derive(Debug)]
pub struct OutputDir {
    path: PathBuf,
    force: bool,
    planned: Vec<String>,
    marker: Marker,
    notes: Vec<String>,
    /// The folders the plan created, the innermost first (removed again if nothing was
    /// written).
    created: Vec<PathBuf>,
    /// Temporary files of an interrupted run, removed before the first write.
    stale: Vec<PathBuf>,
    /// The marker has been written (as incomplete).
    started: bool,
    written: Vec<String>,
}

impl OutputDir {
    /// The preflight: decides that every one of `names` may be written into `path` (creating the
    /// folder if missing) and that the folder is writable, or says why not, naming every
    /// conflict. Nothing in an existing folder is changed.
    pub fn plan(path: &Path, names: &[String], force: bool) -> Result<OutputDir> {
        let created = open_folder(path)?;
        let (previous, interrupted, notes) = read_marker(path, force)?;
        let mut dir = OutputDir {
            path: path.to_path_buf(),
            force,
            planned: names.to_vec(),
            marker: Marker::new(),
            notes,
            created,
            stale: Vec::new(),
            started: false,
            written: Vec::new(),
        };
        let mut refusals = Vec::new();
        for name in names {
            if let Some(reason) = unsafe_name(name) {
                refusals.push(reason);
            }
        }
        let recorded = previous.files.keys().filter(|name| !names.contains(name));
        let known: Vec<&String> = names
            .iter()
            .chain(recorded)
            .filter(|name| unsafe_name(name).is_none())
            .collect();
        for name in &known {
            match dir.examine(name, previous.files.get(*name)) {
                Existing::Ours(print) => {
                    dir.marker.files.insert(name.to_string(), vec![print]);
                }
                // Not ours (any more), but this run does not write it: lbcs forgets it.
                Existing::Refused(_) if !names.contains(name) => {}
                Existing::Refused(reason) => refusals.push(reason),
                Existing::Absent | Existing::Forced => {}
            }
        }
        // The marker's own temporary can be left by a signal between its write and its rename
        // whatever the marker says; the files' exist only while it says incomplete.
        let marker = MARKER.to_string();
        for name in known.into_iter().chain([&marker]) {
            let temp = dir.temporary(name);
            match leftover(&temp, interrupted || *name == marker, force) {
                Ok(false) => {}
                Ok(true) => dir.stale.push(temp),
                Err(reason) => refusals.push(reason),
            }
        }
        if !refusals.is_empty() {
            return Err(CliError::input(format!(
                "nothing was written: {}",
                refusals.join("; ")
            )));
        }
        dir.probe()?;
        Ok(dir)
    }

    /// What the user should know about the folder (a previous run that did not finish).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Writes `name`, which must have been planned: to a temporary name, then renamed into place.
    /// The first write marks the folder incomplete.
    pub fn write(&mut self, name: &str, contents: &[u8]) -> Result<PathBuf> {
        if !self.planned.iter().any(|p| p == name) {
            return Err(CliError::internal(format!(
                "{name} was not planned for {}",
                self.path.display()
            )));
        }
        // The folder may have changed while the simulation ran.
        if let Existing::Refused(reason) = self.examine(name, self.marker.files.get(name)) {
            let state = if self.started {
                "; the folder is marked incomplete"
            } else {
                ", nothing was written"
            };
            return Err(CliError::input(format!("{reason}{state}")));
        }
        if !self.started {
            self.remove_stale_temporaries()?;
            self.save_marker()?;
            self.started = true;
        }
        let print = Fingerprint::of(contents);
        let versions = self.marker.files.entry(name.to_string()).or_default();
        if !versions.contains(&print) {
            versions.push(print.clone());
            self.save_marker()?;
        }
        let path = self.write_atomically(name, contents)?;
        self.marker.files.insert(name.to_string(), vec![print]);
        self.written.push(name.to_string());
        Ok(path)
    }

    /// Marks the folder complete, once every planned file is written; returns `dir/{a, b, c}`.
    pub fn finish(mut self) -> Result<String> {
        if let Some(missing) = self.planned.iter().find(|n| !self.written.contains(n)) {
            return Err(CliError::internal(format!(
                "{missing} was planned for {} but not written",
                self.path.display()
            )));
        }
        self.marker.state = State::Complete;
        self.save_marker()?;
        Ok(format!(
            "{}/{{{}}}",
            self.path.display(),
            self.planned.join(", ")
        ))
    }

    /// What `name` holds now, judged against the versions the marker recorded for it.
    fn examine(&self, name: &str, recorded: Option<&Vec<Fingerprint>>) -> Existing {
        let path = self.path.join(name);
        let metadata = match fs::symlink_metadata(&path) {
            Err(e) if e.kind() == ErrorKind::NotFound => return Existing::Absent,
            Err(e) => return Existing::Refused(format!("cannot inspect {}: {e}", path.display())),
            Ok(metadata) => metadata,
        };
        if metadata.file_type().is_symlink() {
            return Existing::Refused(format!(
                "{} is a symbolic link, which lbcs never follows or replaces \
                 (remove it, or choose another --out)",
                path.display()
            ));
        }
        if !metadata.is_file() {
            return Existing::Refused(format!(
                "{} exists and is not a regular file (remove it, or choose another --out)",
                path.display()
            ));
        }
        let versions = recorded.map_or(&[][..], Vec::as_slice);
        if versions.iter().any(|v| v.size == metadata.len()) {
            match Fingerprint::of_file(&path) {
                Ok(print) => {
                    if versions.contains(&print) {
                        return Existing::Ours(print);
                    }
                }
                Err(e) => {
                    return Existing::Refused(format!("cannot read {}: {e}", path.display()));
                }
            }
        }
        if self.force {
            return Existing::Forced;
        }
        let why = if versions.is_empty() {
            "already exists and was not written by lbcs"
        } else {
            "was written by lbcs but has changed since (its size or SHA-256 differs from the \
             record in .lbcs-output)"
        };
        Existing::Refused(format!(
            "{} {why}; use --force to overwrite it, or choose another --out",
            path.display()
        ))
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
                .or_else(|e| {
                    if e.kind() == ErrorKind::NotFound {
                        Ok(())
                    } else {
                        Err(e)
                    }
                })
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
        self.write_atomically(MARKER, text.as_bytes()).map(|_| ())
    }

    /// Writes `contents` to a new temporary file beside `name`, syncs it and renames it to `name`
    /// (a rename replaces a name, never what a link points to).
    fn write_atomically(&self, name: &str, contents: &[u8]) -> Result<PathBuf> {
        let temp = self.temporary(name);
        let path = self.path.join(name);
        let failed = |e| CliError::input(format!("cannot write {}: {e}", path.display()));
        // Only a temporary this run created is removed on failure.
        let mut file = (fs::OpenOptions::new())
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(failed)?;
        let result = (file.write_all(contents))
            .and_then(|()| file.sync_all())
            .and_then(|()| fs::rename(&temp, &path));
        result.map(|()| path.clone()).map_err(|e| {
            let _ = fs::remove_file(&temp);
            failed(e)
        })
    }
}

impl Drop for OutputDir {
    /// The folders created by a plan that wrote nothing are removed again (each only if empty).
    fn drop(&mut self) {
        if !self.started {
            for folder in &self.created {
                if fs::remove_dir(folder).is_err() {
                    break;
                }
            }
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
    let mut text = String::new();
    let read = fs::File::open(&path).and_then(|f| f.take(MARKER_LIMIT).read_to_string(&mut text));
    let parsed = read
        .map_err(|e| e.to_string())
        .and_then(|_| serde_json::from_str::<Marker>(&text).map_err(|e| e.to_string()));
    match parsed {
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
}
