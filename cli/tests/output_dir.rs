//! The output folder's guarantees, through the `lbcs` binary: a refused run changes nothing, a file
//! lbcs did not write (or that changed since) is kept, links are never followed, a read-only folder
//! is reported before the run, and a run killed at any moment leaves only whole files and a marker
//! that says whether the run finished. (Links, permissions and signals: Unix only.)
#![cfg(unix)]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Output};
use std::time::{Duration, Instant};

use common::{assert_exit, command, data, lbcs, p, stderr, temp_dir};

use sha2::{Digest, Sha256};

const MARKER: &str = ".lbcs-output";
const OUTPUTS: [&str; 5] = [
    "trajectory.csv",
    "summary.json",
    "arm.svg",
    "lyapunov.svg",
    "joints.svg",
];

/// `lbcs simulate` of the small test scenario into `out`, with `extra` arguments.
fn simulate(out: &Path, extra: &[&str]) -> Output {
    let file = data("small.toml");
    let mut args = vec!["simulate", p(&file), "--out", p(out)];
    args.extend_from_slice(extra);
    lbcs(&args)
}

/// Every entry of a folder: its name, and its bytes (a file) or its target (a link).
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| {
            let entry = entry.unwrap();
            let path = entry.path();
            let kind = entry.file_type().unwrap();
            let contents = if kind.is_symlink() {
                let target = std::fs::read_link(&path).unwrap();
                format!("link to {}", target.display()).into_bytes()
            } else {
                std::fs::read(&path).unwrap()
            };
            (entry.file_name().to_string_lossy().into_owned(), contents)
        })
        .collect()
}

fn marker(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join(MARKER)).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("marker: {e}\n{text}"))
}

fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn a_refused_write_leaves_the_folder_exactly_as_it_was() {
    let out = temp_dir("refused");
    std::fs::write(out.join("arm.svg"), "mine\n").unwrap();
    std::fs::write(out.join("joints.svg"), "also mine\n").unwrap();
    let before = snapshot(&out);
    for _ in 0..2 {
        let output = lbcs(&["simulate", "--builtin", "paper-rp3", "--out", p(&out), "-q"]);
        assert_exit(&output, 1);
        let err = stderr(&output);
        assert!(err.contains("nothing was written"), "{err}");
        // Every conflict at once, each with the way out.
        assert!(
            err.contains("arm.svg") && err.contains("joints.svg"),
            "{err}"
        );
        assert!(err.contains("--force"), "{err}");
        assert_eq!(snapshot(&out), before, "the folder changed");
    }
}

#[test]
fn a_file_lbcs_wrote_but_the_user_edited_is_kept_without_force() {
    let out = temp_dir("edited");
    assert_exit(&simulate(&out, &["-q"]), 0);
    assert_eq!(marker(&out)["state"], "complete");
    // Unchanged files are lbcs's own: a second run replaces them.
    assert_exit(&simulate(&out, &["-q"]), 0);

    let mut edited = std::fs::read(out.join("joints.svg")).unwrap();
    edited.extend_from_slice(b"<!-- my note -->\n");
    std::fs::write(out.join("joints.svg"), &edited).unwrap();
    let before = snapshot(&out);
    let output = simulate(&out, &["-q"]);
    assert_exit(&output, 1);
    let err = stderr(&output);
    assert!(
        err.contains("joints.svg") && err.contains("changed since"),
        "{err}"
    );
    assert_eq!(snapshot(&out), before);

    // The same edit of a file of the same size is caught by the hash.
    let mut same_size = std::fs::read(out.join("summary.json")).unwrap();
    same_size[0] = b' ';
    let mut restored = std::fs::read(out.join("joints.svg")).unwrap();
    restored.truncate(restored.len() - b"<!-- my note -->\n".len());
    std::fs::write(out.join("joints.svg"), &restored).unwrap();
    std::fs::write(out.join("summary.json"), &same_size).unwrap();
    let output = simulate(&out, &["-q"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("summary.json"),
        "{}",
        stderr(&output)
    );

    assert_exit(&simulate(&out, &["-q", "--force"]), 0);
    let summary = std::fs::read(out.join("summary.json")).unwrap();
    let record = &marker(&out)["files"]["summary.json"];
    assert_eq!(record[0]["sha256"], sha256(&summary));
    assert_eq!(record[0]["size"], summary.len());
}

#[test]
fn a_symlink_is_never_followed_or_replaced() {
    let out = temp_dir("link");
    let elsewhere = temp_dir("link-target").join("precious.json");
    std::fs::write(&elsewhere, "precious\n").unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("summary.json")).unwrap();
    let before = snapshot(&out);
    for force in [false, true] {
        let output = simulate(&out, if force { &["-q", "--force"] } else { &["-q"] });
        assert_exit(&output, 1);
        assert!(
            stderr(&output).contains("symbolic link"),
            "{}",
            stderr(&output)
        );
        assert_eq!(snapshot(&out), before);
        assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "precious\n");
    }

    // Nor is a marker that is a link.
    let out = temp_dir("link-marker");
    std::os::unix::fs::symlink(&elsewhere, out.join(MARKER)).unwrap();
    assert_exit(&simulate(&out, &["-q", "--force"]), 1);
    assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "precious\n");

    // An output path that is a dangling link, or a link to a file, is not followed either.
    let dir = temp_dir("link-out");
    let dangling = dir.join("out");
    std::os::unix::fs::symlink(dir.join("nowhere"), &dangling).unwrap();
    assert_exit(&simulate(&dangling, &["-q", "--force"]), 1);
    assert!(!dir.join("nowhere").exists());
    let to_file = dir.join("to-file");
    std::os::unix::fs::symlink(&elsewhere, &to_file).unwrap();
    let output = simulate(&to_file, &["-q", "--force"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("not a folder"),
        "{}",
        stderr(&output)
    );
    assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "precious\n");

    // A link under a name lbcs does not write is left alone.
    let out = temp_dir("link-other");
    std::os::unix::fs::symlink(&elsewhere, out.join("notes.txt")).unwrap();
    assert_exit(&simulate(&out, &["-q"]), 0);
    assert!(out.join("notes.txt").is_symlink());
    assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "precious\n");
}

/// Waits for `child` at most `limit`; kills it and fails the test after that.
fn wait_at_most(mut child: Child, limit: Duration) -> Output {
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("lbcs still ran after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// The arguments of a run of many minutes into `out`.
fn endless(out: &Path) -> Vec<String> {
    let file = data("small.toml");
    let args = [
        "simulate",
        p(&file),
        "--out",
        p(out),
        "-q",
        "--step",
        "1e-4",
    ];
    let more = ["--t-final", "1e9", "--max-steps", "100000000000"];
    let rest = ["--record-every", "1e6", "--continue-after-arrival"];
    [&args[..], &more, &rest]
        .concat()
        .into_iter()
        .map(String::from)
        .collect()
}

/// Ctrl-C, or SIGTERM (a scheduler's or `timeout`'s stop), while the run simulates.
#[test]
fn ctrl_c_while_simulating_removes_the_folders_the_run_created() {
    for (tag, sent) in [("ctrl-c", "-INT"), ("sigterm", "-TERM")] {
        let parent = temp_dir(tag);
        let out = parent.join("new/nested");
        let args = endless(&out);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let mut child = command(&args).spawn().unwrap();
        let started = Instant::now();
        while !out.exists() && child.try_wait().unwrap().is_none() {
            assert!(started.elapsed() < Duration::from_secs(60), "no folder");
            std::thread::sleep(Duration::from_millis(5));
        }
        // The plan, and the handler after it, take far less than this.
        std::thread::sleep(Duration::from_millis(500));
        assert!(
            child.try_wait().unwrap().is_none(),
            "{tag}: the run ended by itself"
        );
        let output = signal(child, sent);
        assert_exit(&output, 130);
        assert!(
            !parent.join("new").exists(),
            "{tag}: the created folders stayed"
        );
        assert!(parent.exists());
    }
}

#[test]
fn a_read_only_folder_is_reported_before_the_run() {
    use std::os::unix::fs::PermissionsExt;
    let out = temp_dir("read-only");
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o555)).unwrap();
    // Root writes into a read-only folder anyway; /sys refuses even root.
    let out = if std::fs::write(out.join("probe"), "").is_ok() {
        PathBuf::from("/sys")
    } else {
        out
    };
    if std::fs::write(out.join("probe"), "").is_ok() {
        eprintln!("skipped: no folder here refuses writes");
        return;
    }
    // A run of many minutes: only a check before it can answer within the limit.
    let args = endless(&out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let child = command(&args).spawn().unwrap();
    let output = wait_at_most(child, Duration::from_secs(30));
    assert_exit(&output, 1);
    let err = stderr(&output);
    assert!(err.contains("cannot write into the output folder"), "{err}");
    assert!(err.contains(p(&out)), "{err}");
}

/// Every final name holds a whole file that the marker records; without a marker, no file at all.
fn assert_consistent(out: &Path, when: &str) {
    let entries = snapshot(out);
    let Some(marker_text) = entries.get(MARKER) else {
        let finals: Vec<_> = OUTPUTS
            .iter()
            .filter(|n| entries.contains_key(**n))
            .collect();
        assert!(finals.is_empty(), "{when}: {finals:?} without a marker");
        return;
    };
    let marker: serde_json::Value = serde_json::from_slice(marker_text)
        .unwrap_or_else(|e| panic!("{when}: the marker is not whole: {e}"));
    let state = marker["state"].as_str().unwrap();
    assert!(
        state == "incomplete" || state == "complete",
        "{when}: {state}"
    );
    for name in OUTPUTS {
        let Some(bytes) = entries.get(name) else {
            assert_ne!(state, "complete", "{when}: {name} missing");
            continue;
        };
        let hash = sha256(bytes);
        let versions = marker["files"][name]
            .as_array()
            .cloned()
            .unwrap_or_default();
        assert!(
            versions.iter().any(|v| v["sha256"] == hash.as_str()),
            "{when}: {name} ({} bytes) is not a version the marker records",
            bytes.len()
        );
    }
    if let Some(csv) = entries.get("trajectory.csv") {
        let text = String::from_utf8(csv.clone()).unwrap();
        assert!(text.ends_with('\n'), "{when}: trajectory.csv cut short");
        let widths: Vec<usize> = text.lines().map(|l| l.split(',').count()).collect();
        assert!(
            widths.windows(2).all(|w| w[0] == w[1]),
            "{when}: a short row"
        );
    }
}

/// Sends SIGINT to `child` (with the `kill` command: no unsafe code) and waits for it.
fn interrupt(child: Child) -> Output {
    signal(child, "-INT")
}

/// Sends `signal` (`-INT`, `-TERM`) to `child` and waits for it.
fn signal(child: Child, signal: &str) -> Output {
    let id = child.id().to_string();
    let _ = std::process::Command::new("kill")
        .args([signal, &id])
        .status()
        .unwrap();
    wait_at_most(child, Duration::from_secs(120))
}

/// Waits until the marker's bytes differ from `before` (the run's first write), or the run ends.
fn wait_for_the_first_write(out: &Path, before: &Option<Vec<u8>>, child: &mut Child) {
    while child.try_wait().unwrap().is_none() {
        let now = std::fs::read(out.join(MARKER)).ok();
        if now.is_some() && now != *before {
            return;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

#[test]
fn a_run_killed_at_any_moment_leaves_whole_files_and_an_honest_marker() {
    // paper-rp3 recording every 0.01: about 40 MB of output, so writing takes a while.
    let out = temp_dir("killed");
    let args = |record: &'static str| {
        let mut args = vec!["simulate", "--builtin", "paper-rp3", "--out", p(&out)];
        args.extend(["-q", "--record-every", record]);
        args
    };
    let started = Instant::now();
    assert_exit(&lbcs(&args("0.01")), 0);
    let whole_run = started.elapsed();
    assert_consistent(&out, "after a whole run");

    let mut incomplete = 0;
    // Alternate the settings, so that old and new files differ.
    let record = |step: u32| {
        if step.is_multiple_of(2) {
            "0.01"
        } else {
            "0.011"
        }
    };
    // Signals spread over the whole run (most land while it simulates) ...
    for step in 1..=4u32 {
        let child = command(&args(record(step))).spawn().unwrap();
        std::thread::sleep(whole_run * step / 5);
        let output = interrupt(child);
        assert_consistent(
            &out,
            &format!("killed at {step}/5 of {whole_run:?} ({:?})", output.status),
        );
    }
    // ... and at growing delays after the first write, while it writes.
    for (step, delay_ms) in [0u64, 1, 3, 10, 30, 60, 120, 250, 500]
        .into_iter()
        .enumerate()
    {
        let before = std::fs::read(out.join(MARKER)).ok();
        let mut child = command(&args(record(step as u32))).spawn().unwrap();
        wait_for_the_first_write(&out, &before, &mut child);
        std::thread::sleep(Duration::from_millis(delay_ms));
        let output = interrupt(child);
        assert_consistent(
            &out,
            &format!("killed {delay_ms} ms into writing ({:?})", output.status),
        );
        if marker(&out)["state"] == "incomplete" {
            incomplete += 1;
        }
    }
    assert!(
        incomplete > 0,
        "no signal landed while the files were written"
    );
    // Whatever state the kills left, the next run proceeds without --force and says so.
    let leftover = marker(&out)["state"] == "incomplete";
    let output = lbcs(&args("0.01"));
    assert_exit(&output, 0);
    assert_eq!(stderr(&output).contains("did not finish"), leftover);
    assert_consistent(&out, "after the last run");
    assert_eq!(marker(&out)["state"], "complete");
    let temporaries: Vec<_> = snapshot(&out)
        .into_keys()
        .filter(|n| n.ends_with(".lbcs-tmp"))
        .collect();
    assert!(temporaries.is_empty(), "{temporaries:?}");
    eprintln!("{incomplete} of 9 signals during the writes left the folder marked incomplete");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_interrupted_run_is_reported_and_its_temporary_files_removed() {
    let out = temp_dir("interrupted");
    assert_exit(&simulate(&out, &["-q"]), 0);
    let text = std::fs::read_to_string(out.join(MARKER)).unwrap();
    let text = text.replace("\"complete\"", "\"incomplete\"");
    std::fs::write(out.join(MARKER), text).unwrap();
    std::fs::write(out.join(".trajectory.csv.lbcs-tmp"), "t,theta\n1,").unwrap();

    let output = simulate(&out, &["-q"]);
    assert_exit(&output, 0);
    let err = stderr(&output);
    assert!(
        err.contains("did not finish") && err.contains("incomplete"),
        "{err}"
    );
    assert!(!out.join(".trajectory.csv.lbcs-tmp").exists());
    assert_eq!(marker(&out)["state"], "complete");
}

#[test]
fn a_file_at_a_temporary_name_without_an_interrupted_run_is_the_users() {
    let out = temp_dir("user-temporary");
    let temp = out.join(".summary.json.lbcs-tmp");
    std::fs::write(&temp, "precious\n").unwrap();
    let before = snapshot(&out);
    let output = simulate(&out, &["-q"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains(".summary.json.lbcs-tmp"),
        "{}",
        stderr(&output)
    );
    assert_eq!(snapshot(&out), before, "a refused run changed the folder");
    // A link there is never removed, not even with --force.
    std::fs::remove_file(&temp).unwrap();
    std::os::unix::fs::symlink(out.join("elsewhere"), &temp).unwrap();
    assert_exit(&simulate(&out, &["-q", "--force"]), 1);
    assert!(std::fs::symlink_metadata(&temp).unwrap().is_symlink());
    // With --force, a regular file there is replaced.
    std::fs::remove_file(&temp).unwrap();
    std::fs::write(&temp, "mine\n").unwrap();
    assert_exit(&simulate(&out, &["-q", "--force"]), 0);
    assert!(!temp.exists());
}

#[test]
fn a_file_at_the_markers_temporary_name_in_a_folder_without_a_marker_is_the_users() {
    let out = temp_dir("marker-temporary");
    let temp = out.join(format!(".{MARKER}.lbcs-tmp"));
    std::fs::write(&temp, "precious\n").unwrap();
    let before = snapshot(&out);
    let output = simulate(&out, &["-q"]);
    assert_exit(&output, 1);
    let err = stderr(&output);
    assert!(err.contains(p(&temp)) && err.contains("--force"), "{err}");
    assert_eq!(snapshot(&out), before, "a refused run changed the folder");
    assert_exit(&simulate(&out, &["-q", "--force"]), 0);
    assert!(!temp.exists());
}

#[test]
fn a_marker_lbcs_cannot_read_is_refused_without_force() {
    let out = temp_dir("old-marker");
    let old = "This folder holds output of `lbcs simulate`, which may overwrite its files.\n";
    std::fs::write(out.join(MARKER), old).unwrap();
    std::fs::write(out.join("arm.svg"), "whose?\n").unwrap();
    let before = snapshot(&out);
    let output = simulate(&out, &["-q"]);
    assert_exit(&output, 1);
    assert!(stderr(&output).contains(MARKER), "{}", stderr(&output));
    assert_eq!(snapshot(&out), before);
    assert_exit(&simulate(&out, &["-q", "--force"]), 0);
    assert_eq!(marker(&out)["state"], "complete");
}

#[test]
fn an_output_path_that_is_a_file_is_refused() {
    let file = temp_dir("out-file").join("out");
    std::fs::write(&file, "data\n").unwrap();
    let output = simulate(&file, &["-q", "--force"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("not a folder"),
        "{}",
        stderr(&output)
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "data\n");
}

#[test]
fn a_second_lbcs_writing_into_the_same_folder_is_refused() {
    let out = temp_dir("locked");
    // A sweep of 6561 points, one at a time: running for several seconds.
    let sweep = |out: &Path| {
        let args = [
            "sweep",
            "-q",
            "-j1",
            "--out",
            p(out),
            "--axis",
            "target.a=2:8:81",
        ];
        command(&[&args[..], &["--axis", "target.b=2:8:81"]].concat())
    };
    let mut first = sweep(&out).spawn().unwrap();
    let started = Instant::now();
    while !out.join("sweep.csv").exists() && first.try_wait().unwrap().is_none() {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the sweep did not start"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let second = sweep(&out).output().unwrap();
    let third = simulate(&out, &["-q", "--force"]);
    let still_running = first.try_wait().unwrap().is_none();
    interrupt(first);
    assert!(
        still_running,
        "the first sweep ended before the others tried"
    );
    for output in [second, third] {
        assert_exit(&output, 1);
        assert!(
            stderr(&output).contains("another lbcs is writing"),
            "{}",
            stderr(&output)
        );
    }
    // Once the first has stopped, the folder is free.
    assert_exit(&sweep(&out).output().unwrap(), 0);
}

#[test]
fn a_folder_of_one_command_is_refused_to_the_other() {
    let sweep = |out: &Path, extra: &[&str]| {
        let args = ["sweep", "-q", "--out", p(out), "--axis", "target.a=3,4"];
        lbcs(&[&args[..], extra].concat())
    };
    let swept = temp_dir("swept");
    assert_exit(&sweep(&swept, &[]), 0);
    let before = snapshot(&swept);
    let output = simulate(&swept, &["-q"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("lbcs sweep"),
        "{}",
        stderr(&output)
    );
    assert_eq!(snapshot(&swept), before);

    let simulated = temp_dir("simulated");
    assert_exit(&simulate(&simulated, &["-q"]), 0);
    let before = snapshot(&simulated);
    assert_exit(&sweep(&simulated, &[]), 1);
    assert_eq!(snapshot(&simulated), before);
    assert_exit(&sweep(&simulated, &["--force"]), 0);
}

#[test]
fn a_folder_holds_only_the_outputs_of_its_last_run() {
    let out = temp_dir("last-run");
    let sweep = |axes: &[&str], extra: &[&str]| {
        let mut args = vec!["sweep", "-q", "--out", p(&out), "--t-final", "1000"];
        for axis in axes {
            args.extend(["--axis", axis]);
        }
        lbcs(&[&args[..], extra].concat())
    };
    assert_exit(&sweep(&["target.a=3,4", "target.b=3.5,4.5"], &[]), 0);
    assert!(out.join("map.svg").exists());
    let three = ["target.a=3,4", "target.b=3.5,4.5", "gains.mu=1e-3,2e-3"];
    assert_exit(&sweep(&three, &["--fresh"]), 0);
    assert!(
        !out.join("map.svg").exists(),
        "the first sweep's map stayed"
    );
    assert!(marker(&out)["files"].get("map.svg").is_none());
    assert_eq!(marker(&out)["state"], "complete");
    assert!(out.join("sweep.csv").exists() && out.join("summary.json").exists());
}
