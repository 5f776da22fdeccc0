//! Test support shared by the CLI's integration tests: test data, fresh folders, and runs of the
//! `lbcs` binary.
#![allow(
    dead_code,
    reason = "each test crate uses some of these helpers, not all"
)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A file of `cli/tests/data`.
pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A fresh, empty folder for one test, named after the test crate, the process and `tag`.
pub fn temp_dir(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "lbcs-{}-{}-{tag}-{}",
        env!("CARGO_CRATE_NAME"),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The `lbcs` binary with `args`, stdin closed, stdout and stderr captured.
pub fn command(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_lbcs"));
    command
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command
}

/// Runs `lbcs` with `args` to the end.
pub fn lbcs(args: &[&str]) -> Output {
    command(args).output().expect("run lbcs")
}

/// Runs `command` to the end with `input` on its stdin.
pub fn with_stdin(mut command: Command, input: &str) -> Output {
    let mut child = command.stdin(Stdio::piped()).spawn().expect("run lbcs");
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(input.as_bytes()).unwrap();
    drop(stdin);
    child.wait_with_output().unwrap()
}

/// The captured stdout, as text.
pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// The captured stderr, as text.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Asserts the exit code, showing the output on failure.
#[track_caller]
pub fn assert_exit(output: &Output, code: i32) {
    assert_eq!(
        output.status.code(),
        Some(code),
        "stdout:\n{}\nstderr:\n{}",
        stdout(output),
        stderr(output)
    );
}

/// A path as a command-line argument.
pub fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Simulates paper-rp3 with RK4 steps of 150 into `out`: the path crosses its obstacle between
/// t = 45 and 133, where the states lie outside the model's domain and have no `L` (exit 4).
pub fn simulate_rk4_through_the_obstacle(out: &Path) {
    let args = [
        "simulate",
        "-q",
        "--builtin",
        "paper-rp3",
        "--integrator",
        "rk4",
        "--step",
        "150",
        "--out",
        p(out),
    ];
    assert_exit(&lbcs(&args), 4);
}
