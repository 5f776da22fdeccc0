//! Standard output without `println!`'s panics: a reader that has gone away (`lbcs … | head`) ends
//! the output quietly, and the command's outcome still sets its exit code; any other failure to
//! write (a full disk behind a redirection) is reported when the command ends ([`finish`]), so
//! that no output is lost silently.

use std::fmt;
use std::io::{ErrorKind, Write};
use std::sync::Mutex;

use crate::error::{CliError, Result};

/// What became of standard output: `None` while it takes writes.
static STOPPED: Mutex<Option<Stop>> = Mutex::new(None);

#[derive(Debug)]
enum Stop {
    /// The reader closed the pipe: drop the rest.
    Closed,
    /// Another error: drop the rest and fail the command.
    Failed(String),
}

/// Writes `args` (and a newline with [`outln!`]) to standard output, unless it has stopped.
pub fn write(args: fmt::Arguments<'_>, newline: bool) {
    let mut stopped = STOPPED.lock().unwrap_or_else(|poison| poison.into_inner());
    if stopped.is_some() {
        return;
    }
    let mut out = std::io::stdout().lock();
    let written = out.write_fmt(args).and_then(|()| {
        if newline {
            out.write_all(b"\n")
        } else {
            Ok(())
        }
    });
    if let Err(error) = written {
        *stopped = Some(if error.kind() == ErrorKind::BrokenPipe {
            Stop::Closed
        } else {
            Stop::Failed(error.to_string())
        });
    }
}

/// Whether standard output has stopped taking writes (a line-by-line command stops reading).
pub fn stopped() -> bool {
    STOPPED
        .lock()
        .unwrap_or_else(|poison| poison.into_inner())
        .is_some()
}

/// Flushes standard output and reports a write that failed for any reason but a closed pipe.
pub fn finish() -> Result<()> {
    let flushed = std::io::stdout().flush();
    let stopped = STOPPED.lock().unwrap_or_else(|poison| poison.into_inner());
    match (&*stopped, flushed) {
        (Some(Stop::Failed(error)), _) => Err(CliError::internal(format!(
            "cannot write to standard output: {error}"
        ))),
        (None, Err(error)) if error.kind() != ErrorKind::BrokenPipe => Err(CliError::internal(
            format!("cannot write to standard output: {error}"),
        )),
        _ => Ok(()),
    }
}

/// `print!` through [`write`].
macro_rules! out {
    ($($arg:tt)*) => { $crate::stdout::write(format_args!($($arg)*), false) };
}

/// `println!` through [`write`].
macro_rules! outln {
    () => { $crate::stdout::write(format_args!(""), true) };
    ($($arg:tt)*) => { $crate::stdout::write(format_args!($($arg)*), true) };
}

pub(crate) use {out, outln};
