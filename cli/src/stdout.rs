//! Standard output without `println!`'s panics: a reader that has gone away (`lbcs … | head`) ends
//! the output quietly, and the command's outcome still sets its exit code; any other failure to
//! write (a full disk behind a redirection) is reported when the command ends ([`finish`]), so
//! that no output is lost silently. Both it and standard error ([`errln!`]) show control
//! characters escaped ([`printable`]).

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
    let text = args.to_string();
    let written = out.write_all(printable(&text).as_bytes()).and_then(|()| {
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

/// `text` safe to show on a terminal: every control character but line feed and tab (escape,
/// bell, carriage return, backspace, DEL, the C1 controls such as CSI) written out as `\u{1b}`.
/// Names, paths and messages quote scenario files, and a file must not be able to send the
/// terminal escape sequences (colours, a new title, a cleared screen) through them. Only what is
/// shown is changed: the files lbcs writes keep the text as it was.
pub fn printable(text: &str) -> std::borrow::Cow<'_, str> {
    let unsafe_char = |c: char| c.is_control() && c != '\n' && c != '\t';
    if !text.chars().any(unsafe_char) {
        return text.into();
    }
    let mut shown = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if unsafe_char(c) {
            shown.extend(c.escape_unicode());
        } else {
            shown.push(c);
        }
    }
    shown.into()
}

/// Writes `args` and a newline to standard error, through [`printable`] (see [`errln!`]). A
/// failure to write there has nowhere to be reported, and is ignored.
pub fn write_err(args: fmt::Arguments<'_>) {
    let text = args.to_string();
    let mut err = std::io::stderr().lock();
    let _ = err
        .write_all(printable(&text).as_bytes())
        .and_then(|()| err.write_all(b"\n"));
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

/// `print!` through [`write`](fn@write).
macro_rules! out {
    ($($arg:tt)*) => { $crate::stdout::write(format_args!($($arg)*), false) };
}

/// `println!` through [`write`](fn@write).
macro_rules! outln {
    () => { $crate::stdout::write(format_args!(""), true) };
    ($($arg:tt)*) => { $crate::stdout::write(format_args!($($arg)*), true) };
}

/// `eprintln!` through [`write_err`], so that what a file says reaches the terminal as text.
macro_rules! errln {
    ($($arg:tt)*) => { $crate::stdout::write_err(format_args!($($arg)*)) };
}

pub(crate) use {errln, out, outln};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_shown_escaped() {
        assert_eq!(printable("plain\tline\n"), "plain\tline\n");
        assert_eq!(
            printable("a\u{1b}[31m\u{7}\r\u{7f}\u{9b}é"),
            r"a\u{1b}[31m\u{7}\u{d}\u{7f}\u{9b}é"
        );
    }
}
