//! `lbcs sweep`: every output file exists and parses, the sweep file and its errors, settings as
//! `simulate` takes them (infinities kept, NaN refused, and recorded faithfully), the point
//! and thread caps, resumption after a crash, a cut-off row and Ctrl-C, and the refusals that keep rows of
//! another sweep, or files lbcs did not write, from being reused or replaced.

use std::collections::BTreeSet;
mod common;

use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

use common::{assert_exit, command, lbcs, p, stderr, stdout, temp_dir};

/// A 3 × 3 target grid of paper-rp3: (0.5, b) lies inside the base radius, so three points are
/// invalid. Short runs (t_final 3000) keep the test quick.
const GRID: [&str; 6] = [
    "--axis",
    "target.a=0.5,3.5,4",
    "--axis",
    "target.b=2.5:3.5:3",
    "--t-final",
    "3000",
];

/// `lbcs sweep` of paper-rp3 into `out` on two jobs, before its axes.
fn sweep_of_rp3(out: &Path) -> Vec<&str> {
    vec![
        "sweep",
        "--base",
        "paper-rp3",
        "--out",
        p(out),
        "--jobs",
        "2",
    ]
}

fn sweep(out: &Path, extra: &[&str]) -> Output {
    let mut args = sweep_of_rp3(out);
    args.extend(GRID);
    args.extend(extra);
    lbcs(&args)
}

/// A sweep of paper-rp3 over `axes` (each `PATH=SPEC`), to `t_final`.
fn sweep_over(out: &Path, axes: &[&str], t_final: &str) -> Output {
    let mut args = sweep_of_rp3(out);
    for axis in axes {
        args.extend(["--axis", axis]);
    }
    args.extend(["--t-final", t_final]);
    lbcs(&args)
}

/// The data rows of sweep.csv, each as its fields.
fn rows(out: &Path) -> Vec<csv::StringRecord> {
    let mut reader = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    reader.records().map(Result::unwrap).collect()
}

fn points(rows: &[csv::StringRecord]) -> Vec<usize> {
    rows.iter().map(|r| r[0].parse().unwrap()).collect()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn sweep_writes_a_table_a_summary_and_a_map() {
    let out = temp_dir("outputs");
    let output = sweep(&out, &[]);
    assert_exit(&output, 0);
    assert!(stdout(&output).contains("9 points"), "{}", stdout(&output));

    let mut reader = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        [
            "point",
            "target.a",
            "target.b",
            "outcome",
            "arrival_time",
            "final_distance",
            "min_clearance",
            "final_L",
            "gradient_evaluations",
            "wall_time_s",
            "error"
        ]
    );
    let rows = rows(&out);
    let mut indices = points(&rows);
    indices.sort();
    assert_eq!(indices, (0..9).collect::<Vec<_>>());
    for row in &rows {
        let (a, outcome, error) = (&row[1], &row[3], &row[10]);
        if a == "0.5" {
            // Out of reach: a warning, so the point runs and ends short of the target.
            assert_ne!(outcome, "arrived", "{row:?}");
        } else {
            assert_ne!(outcome, "invalid", "{row:?}");
            assert!(
                error.is_empty() && row[8].parse::<u64>().unwrap() > 0,
                "{row:?}"
            );
        }
    }
    // (3.5, 3.5), the built-in's own target, arrives.
    let base = rows
        .iter()
        .find(|r| &r[1] == "3.5" && &r[2] == "3.5")
        .unwrap();
    assert_eq!(&base[3], "arrived");
    assert!(base[4].parse::<f64>().unwrap() > 1000.0);

    let summary = summary(&out);
    assert_eq!(summary["complete"], true);
    assert_eq!(summary["points"], 9);
    let counts = summary["counts"].as_object().unwrap();
    let total: u64 = counts.values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(total, 9);
    // The unreachable targets are warnings now: no point of this grid is invalid.
    assert_eq!(counts["invalid"], 0);
    assert!(summary["slowest"].as_array().unwrap().len() <= 9);
    assert_eq!(summary["definition"]["simulation"]["t_final"], 3000.0);

    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("map.svg is XML");
    let class = |name: &str| {
        doc.descendants()
            .filter(|n| n.attribute("class") == Some(name))
            .count()
    };
    assert_eq!(class("cell"), 9);
    // target.a is a value list: equal cells, not to scale, so no scene (see the map tests below).
    assert_eq!(class("obstacle"), 0);
    let invalid = doc
        .descendants()
        .filter(|n| n.attribute("data-outcome") == Some("invalid"))
        .count();
    assert_eq!(invalid, 0);
    let short = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("cell"))
        .filter(|n| n.attribute("data-outcome") != Some("arrived"))
        .count();
    assert!(short >= 3, "the unreachable targets are not arrivals");
}

/// Numbers are written with the shortest digits that read back exactly, with an exponent when
/// very small or large: `1e-7`, not `0.0000001`; `1e300`, not 301 digits.
#[test]
fn numbers_are_written_short_and_exact() {
    let out = temp_dir("short-numbers");
    let output = sweep_over(&out, &["gains.alpha=1e-7,1e300,0.5"], "10");
    assert_exit(&output, 0);
    // Rows come in the order the two jobs finish them: read them by point.
    let mut rows = rows(&out);
    rows.sort_by_key(|row| row[0].parse::<usize>().unwrap());
    assert_eq!(points(&rows), [0, 1, 2]);
    let alphas: Vec<&str> = rows.iter().map(|row| &row[1]).collect();
    assert_eq!(alphas, ["1e-7", "1e300", "0.5"]);
    for row in &rows {
        for field in row.iter().skip(1).take(7).filter(|f| !f.is_empty()) {
            assert!(field.len() <= 24, "{field}");
        }
    }
}

#[test]
fn a_sweep_file_gives_the_same_sweep_and_errors_are_located() {
    let dir = temp_dir("file");
    let file = dir.join("s.toml");
    std::fs::write(
        &file,
        "base = \"paper-rp3\"\n\n[[axis]]\npath = \"target.a\"\nvalues = [0.5, 3.5, 4]\n\n\
         [[axis]]\npath = \"target.b\"\nrange = { start = 2.5, stop = 3.5, steps = 3 }\n\n\
         [simulation]\nt_final = 3000\n",
    )
    .unwrap();
    let (from_file, from_flags) = (dir.join("file"), dir.join("flags"));
    assert_exit(&lbcs(&["sweep", p(&file), "--out", p(&from_file)]), 0);
    assert_exit(&sweep(&from_flags, &[]), 0);
    let classes = |out: &Path| {
        let mut rows: Vec<(usize, String)> = rows(out)
            .iter()
            .map(|r| (r[0].parse().unwrap(), r[3].to_string()))
            .collect();
        rows.sort();
        rows
    };
    assert_eq!(classes(&from_file), classes(&from_flags));

    for (text, expected) in [
        (
            "base = \"paper-rp3\"\ncolour = 1\n",
            "s.toml:2:1: unknown field `colour`",
        ),
        (
            "base = \"paper-rp3\"\n[[axis]]\npath = \"target.a\"\nrange = { start = 1, stop = 2, steps = \"x\" }\n",
            "(field `axis[0].range.steps`)",
        ),
        (
            "base = \"paper-rp3\"\n[[axis]]\npath = \"target.a\"\nvalues = [1]\nrange = { start = 1, stop = 2, steps = 2 }\n",
            "axis[0] (`target.a`): give exactly one of `values` and `range`",
        ),
        (
            "base = \"paper-rp3\"\n[[axis]]\npath = \"target.c\"\nvalues = [1]\n",
            "`target.c` is not a field of the scenario",
        ),
        (
            "base = \"paper-rp3\"\n[[axis]]\npath = \"obstacles[3].ox\"\nvalues = [1]\n",
            "`obstacles[3].ox`: index 3 is out of range (obstacles has 1 entries)",
        ),
        (
            "base = \"nope\"\n[[axis]]\npath = \"target.a\"\nvalues = [1]\n",
            "no built-in scenario called `nope`",
        ),
    ] {
        std::fs::write(&file, text).unwrap();
        let output = lbcs(&["sweep", p(&file), "--out", p(&dir.join("bad"))]);
        assert_exit(&output, 1);
        assert!(stderr(&output).contains(expected), "{}", stderr(&output));
    }
    // A file that never ends is refused by its size, as a scenario file is.
    #[cfg(unix)]
    {
        let endless = dir.join("endless.toml");
        std::os::unix::fs::symlink("/dev/zero", &endless).unwrap();
        let output = lbcs(&["sweep", p(&endless), "--out", p(&dir.join("bad"))]);
        assert_exit(&output, 1);
        assert!(
            stderr(&output).contains("is larger than 16 MiB"),
            "{}",
            stderr(&output)
        );
    }
}

#[test]
fn bad_command_lines_are_rejected_before_running() {
    let out = temp_dir("usage");
    let output = lbcs(&["sweep", "--axis", "target.a=2:8", "--out", p(&out)]);
    assert_exit(&output, 2);
    assert!(
        stderr(&output).contains("--axis target.a=2:8"),
        "{}",
        stderr(&output)
    );
    let output = sweep(&out, &["--max-points", "4"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("--max-points 4: the sweep has 9 points")
            && stderr(&output).contains("raise --max-points"),
        "{}",
        stderr(&output)
    );
    let output = sweep(&out, &["--record-every", "1"]);
    assert_exit(&output, 2);
    let output = lbcs(&["sweep", "--axis", "target.a=2:2:5", "--out", p(&out)]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("axis `target.a`: range start = stop = 2: all 5 steps"),
        "{}",
        stderr(&output)
    );
}

/// A base invalid in a field that no axis sets makes every point invalid: an input error of the
/// sweep, refused before anything is written. An axis that sets the field makes it a sweep.
#[test]
fn a_sweep_with_no_valid_point_is_refused_before_anything_is_written() {
    let dir = temp_dir("no-valid-point");
    let text = stdout(&lbcs(&["scenarios", "--show", "paper-rp3"]));
    let invalid = text.replacen("\nmu = ", "\nmu = \"nan\"\n# was ", 1);
    assert_ne!(invalid, text);
    let base = dir.join("nan.toml");
    std::fs::write(&base, invalid).unwrap();
    let out = dir.join("out");
    let args = ["sweep", "--base-file", p(&base), "--out", p(&out), "-q"];
    let output = lbcs(&[&args[..], &["--axis", "target.a=3,4"]].concat());
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("no point of the sweep is a valid scenario")
            && stderr(&output).contains("gains.mu = NaN"),
        "{}",
        stderr(&output)
    );
    assert!(!out.exists(), "a refused run writes nothing");
    let output = lbcs(&[&args[..], &["--axis", "gains.mu=1e-3", "--t-final", "10"]].concat());
    assert_exit(&output, 0);
}

/// A value listed twice runs twice, and the map would draw both in one cell: a note says so.
#[test]
fn a_value_listed_twice_gets_a_note() {
    let out = temp_dir("listed-twice");
    let output = sweep_over(&out, &["gains.mu=1e-3,2e-3,1e-3"], "10");
    assert_exit(&output, 0);
    assert!(
        stderr(&output).contains("note: gains.mu lists 0.001 more than once"),
        "{}",
        stderr(&output)
    );
    assert_eq!(rows(&out).len(), 3);
    let once = sweep_over(&temp_dir("listed-once"), &["gains.mu=1e-3,2e-3"], "10");
    assert!(
        !stderr(&once).contains("more than once"),
        "{}",
        stderr(&once)
    );
}

#[test]
fn too_many_threads_are_refused_before_anything_is_written() {
    let dir = temp_dir("jobs");
    let out = dir.join("out");
    let args = ["sweep", "--out", p(&out), "--axis", "target.a=2:8:5", "-q"];
    for jobs in ["1025", "18446744073709551615"] {
        let output = lbcs(&[&args[..], &["--jobs", jobs]].concat());
        assert_exit(&output, 2);
        assert!(
            stderr(&output).contains(&format!("--jobs {jobs}: more than the 1024 worker threads")),
            "{}",
            stderr(&output)
        );
        assert!(!out.exists(), "a refused run writes nothing");
    }
    let output = command(&args)
        .env("RAYON_NUM_THREADS", "100000")
        .output()
        .unwrap();
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("RAYON_NUM_THREADS = 100000: more than the 1024"),
        "{}",
        stderr(&output)
    );
    assert!(!out.exists(), "a refused run writes nothing");
}

/// `--memory-limit` bounds the points run at once: jobs asked for beyond it, or a point alone
/// beyond it, are refused before anything is written; the default of one per core is lowered
/// to what fits, with a note.
#[test]
fn the_memory_limit_bounds_the_points_run_at_once() {
    let dir = temp_dir("memory");
    let out = dir.join("out");
    let args = ["sweep", "--out", p(&out), "--axis", "target.a=2:8:5", "-q"];
    for (extra, wanted) in [
        (&["--memory-limit", "1"][..], "in its table alone"),
        (
            &["--memory-limit", "6000"][..],
            "less the 5.1 KiB kept for the sweep's table; one point alone does not fit",
        ),
        (
            &["--memory-limit", "8000", "--jobs", "2"][..],
            "run at most 1 at a time",
        ),
    ] {
        let output = lbcs(&[&args[..], extra].concat());
        assert_exit(&output, 1);
        let text = stderr(&output);
        assert!(
            text.contains("simulation.memory_limit") && text.contains(wanted),
            "{text}"
        );
        assert!(!out.exists(), "a refused run writes nothing");
    }
    // About 2.5 kB per point of paper-rp3 (lbcs::sweep::Sweep::point_bytes) beside 1 kB per
    // point of the table (the command's RunOptions::kept_per_point): one at a time.
    let output = command(&[&args[..], &["--memory-limit", "8000"]].concat())
        .env_remove("RAYON_NUM_THREADS")
        .output()
        .unwrap();
    assert_exit(&output, 0);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores > 1 {
        assert!(
            stderr(&output).contains("1 at a time"),
            "{}",
            stderr(&output)
        );
    }
    assert_eq!(rows(&out).len(), 5);
    // RAYON_NUM_THREADS is lowered as the default is; --jobs beyond the limit names the flag.
    let fresh = [&args[..], &["--memory-limit", "8000", "--fresh"]].concat();
    let output = command(&fresh)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert_exit(&output, 0);
    assert!(
        stderr(&output).contains("1 at a time, not 2"),
        "{}",
        stderr(&output)
    );
    let output = lbcs(&[&fresh[..], &["--jobs", "2"]].concat());
    assert_exit(&output, 1);
    assert!(
        stderr(&output).starts_with("lbcs: error: --jobs 2: "),
        "{}",
        stderr(&output)
    );
}

#[test]
fn random_samples_over_three_axes_have_no_map() {
    let out = temp_dir("samples");
    let output = lbcs(&[
        "sweep",
        "--out",
        p(&out),
        "--samples",
        "5",
        "--seed",
        "3",
        "--t-final",
        "1000",
        "--axis",
        "target.a=3:4:2",
        "--axis",
        "target.b=3.5:4.5:2",
        "--axis",
        "gains.mu=1e-3,2e-3",
    ]);
    assert_exit(&output, 0);
    assert_eq!(rows(&out).len(), 5);
    assert!(!out.join("map.svg").exists());
    assert!(
        stderr(&output).contains("no map.svg for 3 axes"),
        "{}",
        stderr(&output)
    );
    let again = temp_dir("samples");
    let output = lbcs(&[
        "sweep",
        "--out",
        p(&again),
        "--samples",
        "5",
        "--seed",
        "3",
        "--t-final",
        "1000",
        "--axis",
        "target.a=3:4:2",
        "--axis",
        "target.b=3.5:4.5:2",
        "--axis",
        "gains.mu=1e-3,2e-3",
    ]);
    assert_exit(&output, 0);
    let values = |out: &Path| {
        let mut rows: Vec<Vec<String>> = rows(out)
            .iter()
            .map(|r| r.iter().take(4).map(String::from).collect())
            .collect();
        rows.sort();
        rows
    };
    assert_eq!(values(&out), values(&again));
}

/// Starts the sweep `args` and kills it (SIGKILL: no chance to record anything) once more than
/// `rows` rows are on disk.
fn killed(args: &[&str], out: &Path, rows: usize) {
    let mut child = command(args).spawn().unwrap();
    let started = Instant::now();
    while std::fs::read_to_string(out.join("sweep.csv")).map_or(0, |t| t.lines().count()) <= rows {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no rows appeared"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

/// 400 points, most of them trapped behind the obstacle (milliseconds each): still running
/// when a test stops it.
fn slow_grid(out: &Path) -> Vec<&str> {
    vec![
        "sweep",
        "--out",
        p(out),
        "--jobs",
        "1",
        "--axis",
        "target.a=5:8:20",
        "--axis",
        "target.b=4:8:20",
    ]
}

#[test]
fn a_rerun_after_a_crash_runs_only_the_missing_points() {
    let out = temp_dir("resume");
    let args = slow_grid(&out);
    killed(&args, &out, 6);
    // The marker recorded the journal's header only: the rows after it are the crashed run's.
    // Drop one of them and cut the last kept one short, as an interrupted write would.
    let csv = out.join("sweep.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let kept = [lines[0], lines[1], lines[2], lines[4]];
    let cut = &lines[5][..lines[5].len() / 2];
    std::fs::write(&csv, format!("{}\n{cut}", kept.join("\n"))).unwrap();

    let output = lbcs(&args);
    assert_exit(&output, 0);
    assert!(
        stdout(&output).contains("ran:      397 points")
            && stdout(&output).contains("3 were already done"),
        "{}",
        stdout(&output)
    );
    let after = std::fs::read_to_string(&csv).unwrap();
    assert!(
        after.starts_with(&format!("{}\n", kept.join("\n"))),
        "kept rows changed:\n{after}"
    );
    let mut indices = points(&rows(&out));
    indices.sort();
    assert_eq!(indices, (0..400).collect::<Vec<_>>(), "every point once");
    assert_eq!(summary(&out)["complete"], true);
}

#[test]
fn a_finished_sweep_runs_nothing_again_and_fresh_starts_over() {
    let out = temp_dir("rerun");
    assert_exit(&sweep(&out, &[]), 0);
    // Nothing is left: a third run runs nothing, and --fresh runs everything again.
    let output = sweep(&out, &[]);
    assert!(
        stdout(&output).contains("ran:      0 points"),
        "{}",
        stdout(&output)
    );
    let output = sweep(&out, &["--fresh"]);
    assert!(
        stdout(&output).contains("ran:      9 points"),
        "{}",
        stdout(&output)
    );
    assert_eq!(rows(&out).len(), 9);
}

/// Random points with the seed unset are the default seed's: spelled out or left unset, the
/// same sweep resumes; another seed is another sweep.
#[test]
fn the_default_seed_given_or_not_is_one_sweep() {
    let out = temp_dir("seed");
    let seed = lbcs::sweep::DEFAULT_SEED.to_string();
    assert_exit(&sweep(&out, &["--samples", "4"]), 0);
    for extra in [
        &["--samples", "4", "--seed", &seed][..],
        &["--samples", "4"],
    ] {
        let output = sweep(&out, extra);
        assert_exit(&output, 0);
        assert!(
            stdout(&output).contains("ran:      0 points"),
            "{}",
            stderr(&output)
        );
    }
    let output = sweep(&out, &["--samples", "4", "--seed", "5"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("seed was 24301, now 5"),
        "{}",
        stderr(&output)
    );
}

/// A folder whose summary.json `lbcs simulate` replaced keeps its sweep.csv, but not the record
/// of the sweep it holds: resuming is refused, and the message says what the summary is.
#[test]
fn a_summary_that_simulate_wrote_is_no_record_of_a_sweep() {
    let out = temp_dir("simulated-over");
    assert_exit(&sweep(&out, &[]), 0);
    let args = [
        "simulate",
        "-q",
        "--builtin",
        "paper-rp3",
        "--out",
        p(&out),
        "--force",
    ];
    assert_exit(&lbcs(&args), 0);
    let output = sweep(&out, &[]);
    assert_exit(&output, 1);
    let text = stderr(&output);
    assert!(
        text.contains("no sweep's summary") && text.contains("lbcs simulate"),
        "{text}"
    );
}

#[test]
fn another_sweep_or_a_foreign_file_in_the_folder_is_refused() {
    let out = temp_dir("refuse");
    assert_exit(&sweep(&out, &[]), 0);
    let output = sweep(&out, &["--rtol", "1e-7"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("holds another sweep"),
        "{}",
        stderr(&output)
    );
    assert_exit(&sweep(&out, &["--rtol", "1e-7", "--fresh"]), 0);

    let foreign = temp_dir("foreign");
    std::fs::write(foreign.join("sweep.csv"), "mine\n").unwrap();
    let output = sweep(&foreign, &[]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("not written by lbcs"),
        "{}",
        stderr(&output)
    );
    assert_eq!(
        std::fs::read_to_string(foreign.join("sweep.csv")).unwrap(),
        "mine\n"
    );
    assert_exit(&sweep(&foreign, &["--force"]), 0);
    assert_eq!(rows(&foreign).len(), 9);
}

#[test]
fn ctrl_c_keeps_the_finished_rows_and_a_rerun_completes_the_sweep() {
    interrupted_sweep_resumes("-INT");
}

/// SIGTERM, a scheduler's or `timeout`'s stop, as Ctrl-C.
#[test]
fn sigterm_keeps_the_finished_rows_and_a_rerun_completes_the_sweep() {
    interrupted_sweep_resumes("-TERM");
}

/// Runs the sweep `args` into `out` and sends it `signal` once rows appear, `times` times in a
/// row: its output.
fn stopped(args: &[&str], out: &Path, signal: &str, times: usize) -> Output {
    let child = command(args).spawn().unwrap();
    let started = Instant::now();
    while std::fs::read_to_string(out.join("sweep.csv")).map_or(0, |t| t.lines().count()) < 4 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no rows appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // One `kill` for every signal: they arrive microseconds apart, as a process group's do.
    let pid = child.id().to_string();
    let status = std::process::Command::new("kill")
        .arg(signal)
        .args(std::iter::repeat_n(&pid, times))
        .status()
        .unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}

/// `timeout` and schedulers signal the process and then its group: one stop that arrives twice
/// at once still stops cleanly, with the summary and the map of the rows done.
#[test]
fn a_stop_that_arrives_twice_at_once_is_one_clean_stop() {
    let out = temp_dir("stop-twice");
    let args = slow_grid(&out);
    let output = stopped(&args, &out, "-TERM", 2);
    assert_exit(&output, 130);
    let done = rows(&out).len();
    assert_eq!(summary(&out)["done"], done, "{}", stderr(&output));
    assert!(out.join("map.svg").exists(), "{}", stderr(&output));
}

/// A sweep stopped cleanly recorded every row it wrote: a row added after them is not lbcs's,
/// however well formed (here a finished point's figures under the values of the last point, not
/// yet run), and is refused.
#[test]
fn a_row_added_after_a_clean_stop_is_refused() {
    let out = temp_dir("added-after-stop");
    let args = slow_grid(&out);
    assert_exit(&stopped(&args, &out, "-INT", 1), 130);
    let csv = out.join("sweep.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let last = text.lines().last().unwrap();
    let fields: Vec<&str> = last.split(',').collect();
    let added = format!("{text}399,8,8,{}\n", fields[3..].join(","));
    std::fs::write(&csv, &added).unwrap();
    let output = lbcs(&args);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("rows were added"),
        "{}",
        stderr(&output)
    );
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), added);
    // Without the added row, it resumes.
    std::fs::write(&csv, &text).unwrap();
    assert_exit(&lbcs(&args), 0);
    assert_eq!(rows(&out).len(), 400);
}

/// Stops a sweep with `signal` once rows appear, then reruns it to completion.
fn interrupted_sweep_resumes(signal: &str) {
    // 400 points, most of them trapped behind the obstacle (milliseconds each): the sweep is
    // still running when the signal comes.
    let out = temp_dir(&format!("interrupt{signal}"));
    let args = [
        "sweep",
        "--out",
        p(&out),
        "--jobs",
        "1",
        "--axis",
        "target.a=5:8:20",
        "--axis",
        "target.b=4:8:20",
    ];
    let csv = out.join("sweep.csv");
    let output = stopped(&args, &out, signal, 1);
    assert_exit(&output, 130);
    assert!(stderr(&output).contains("to resume"), "{}", stderr(&output));
    let before = rows(&out);
    assert!((3..400).contains(&before.len()), "{} rows", before.len());
    assert_eq!(summary(&out)["complete"], false);
    let before_text = std::fs::read_to_string(&csv).unwrap();

    let output = lbcs(&args);
    assert_exit(&output, 0);
    let ran = 400 - before.len();
    assert!(
        stdout(&output).contains(&format!("ran:      {ran} points")),
        "{}",
        stdout(&output)
    );
    assert!(
        std::fs::read_to_string(&csv)
            .unwrap()
            .starts_with(&before_text)
    );
    let indices: BTreeSet<usize> = points(&rows(&out)).into_iter().collect();
    assert_eq!(
        (indices.len(), rows(&out).len()),
        (400, 400),
        "every point, once"
    );
    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let cells = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("cell"))
        .count();
    assert_eq!(cells, 400);
}

#[test]
fn the_readme_sweep_file_is_valid() {
    let readme = include_str!("../../README.md");
    let example = readme
        .split("```toml sweep\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("a sweep file in the README");
    let dir = temp_dir("readme");
    let file = dir.join("sweep.toml");
    std::fs::write(&file, example).unwrap();
    // Parsed and built in full: only the cap stops it (61 × 3 points).
    let output = lbcs(&[
        "sweep",
        p(&file),
        "--out",
        p(&dir.join("out")),
        "--max-points",
        "1",
    ]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("--max-points 1: the sweep has 183 points"),
        "{}",
        stderr(&output)
    );
}

/// `sweep --base-file base.toml` over GRID into `out`, run in `cwd`.
fn sweep_in(cwd: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["sweep", "--base-file", "base.toml", "--out", p(out)];
    args.extend(GRID);
    args.extend(extra);
    command(&args).current_dir(cwd).output().unwrap()
}

fn write_base(dir: &Path, ro: &str) {
    let text = stdout(&lbcs(&["scenarios", "--show", "paper-rp3"]));
    assert!(text.contains("\nro = 0.5\n"), "{text}");
    let text = text.replace("\nro = 0.5\n", &format!("\nro = {ro}\n"));
    std::fs::write(dir.join("base.toml"), text).unwrap();
}

#[test]
fn rows_of_another_base_scenario_are_not_resumed() {
    let dir = temp_dir("edited");
    let out = dir.join("out");
    write_base(&dir, "0.5");
    assert_exit(&sweep_in(&dir, &out, &[]), 0);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let recorded = std::fs::read_to_string(out.join("summary.json")).unwrap();

    // The same path, edited: the rows came from another scenario.
    write_base(&dir, "0.9");
    let output = sweep_in(&dir, &out, &[]);
    assert_exit(&output, 1);
    let error = stderr(&output);
    assert!(
        error.contains("holds another sweep")
            && error.contains("base.obstacles[0].ro was 0.5, now 0.9")
            && error.contains("--fresh"),
        "{error}"
    );
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), csv);
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        recorded
    );

    // The same relative path from another folder names another file.
    let elsewhere = temp_dir("elsewhere");
    write_base(&elsewhere, "0.9");
    let output = sweep_in(&elsewhere, &out, &[]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("ro was 0.5, now 0.9"),
        "{}",
        stderr(&output)
    );

    // The same contents under another name, or read from another folder, resume.
    write_base(&dir, "0.5");
    let output = sweep_in(&dir, &out, &[]);
    assert_exit(&output, 0);
    assert!(
        stdout(&output).contains("ran:      0 points"),
        "{}",
        stdout(&output)
    );
    let output = sweep(&out, &[]);
    assert_exit(&output, 0);
    assert!(
        stdout(&output).contains("ran:      0 points"),
        "{}",
        stdout(&output)
    );

    // --fresh starts over from the edited file.
    let output = sweep_in(&elsewhere, &out, &["--fresh"]);
    assert_exit(&output, 0);
    assert!(
        stdout(&output).contains("ran:      9 points"),
        "{}",
        stdout(&output)
    );
    assert_eq!(summary(&out)["base_scenario"]["obstacles"][0]["ro"], 0.9);
}

#[test]
fn rows_without_the_record_of_their_sweep_are_not_resumed() {
    let out = temp_dir("unrecorded");
    assert_exit(&sweep(&out, &[]), 0);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let output = sweep(&out, &[]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("cannot tell whether they belong to this sweep")
            && stderr(&output).contains("summary.json"),
        "{}",
        stderr(&output)
    );
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), csv);
    assert!(!out.join("summary.json").exists());

    assert_exit(&sweep(&out, &["--fresh"]), 0);
}

/// `--force` lets a sweep replace a `summary.json` that was edited, but not trust it: an edited
/// record that now claims another `t_final` does not make the rows of this one that sweep's.
#[test]
fn an_edited_record_is_not_trusted_even_with_force() {
    let out = temp_dir("edited-record");
    assert_exit(&sweep(&out, &[]), 0);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut record = summary(&out);
    assert_eq!(record["definition"]["simulation"]["t_final"], 3000.0);
    record["definition"]["simulation"]["t_final"] = 6000.0.into();
    let edited = serde_json::to_string_pretty(&record).unwrap();
    std::fs::write(out.join("summary.json"), &edited).unwrap();

    let mut args = sweep_of_rp3(&out);
    args.extend(&GRID[..4]);
    args.extend(["--t-final", "6000", "--force"]);
    let output = lbcs(&args);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("is not as lbcs wrote it")
            && stderr(&output).contains("cannot tell whether they belong to this sweep"),
        "{}",
        stderr(&output)
    );
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), csv);
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        edited
    );

    args.push("--fresh");
    let output = lbcs(&args);
    assert_exit(&output, 0);
    assert!(
        stdout(&output).contains("ran:      9 points"),
        "{}",
        stdout(&output)
    );
}

/// Rows a crashed run appended after the journal's record are read back only if each has the
/// columns of its class, as lbcs writes them: a forged or damaged row is refused, naming its
/// line, and the journal is left as it was.
#[test]
fn an_unrecorded_row_that_lbcs_could_not_have_written_is_refused() {
    let out = temp_dir("malformed-row");
    let args = slow_grid(&out);
    killed(&args, &out, 3);
    let csv = out.join("sweep.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let row: Vec<String> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(String::from)
        .collect();
    assert!(row[column("error")].is_empty(), "a run: {row:?}");
    let forged = |edits: &[(&str, &str)]| {
        let mut row = row.clone();
        for (name, value) in edits {
            row[column(name)] = value.to_string();
        }
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        lines[1] = row.join(",");
        lines.join("\n") + "\n"
    };
    let cases: [(&str, &[(&str, &str)]); 7] = [
        (
            "an arrival without its time",
            &[("outcome", "arrived"), ("arrival_time", "")],
        ),
        ("a NaN", &[("final_L", "NaN")]),
        ("a run without its figures", &[("final_distance", "")]),
        (
            "an invalid point with figures",
            &[("outcome", "invalid"), ("error", "made up")],
        ),
        ("a negative duration", &[("wall_time_s", "-1")]),
        ("a negative distance", &[("final_distance", "-1.0")]),
        ("a negative L", &[("final_L", "-0.5")]),
    ];
    for (case, edits) in cases {
        let damaged = forged(edits);
        std::fs::write(&csv, &damaged).unwrap();
        let output = lbcs(&args);
        assert_exit(&output, 1);
        assert!(
            stderr(&output).contains("is not from this sweep (line 2: its "),
            "{case}: {}",
            stderr(&output)
        );
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), damaged, "{case}");
    }
    // The rows as lbcs wrote them resume.
    std::fs::write(&csv, &text).unwrap();
    assert_exit(&lbcs(&args), 0);
    assert_eq!(rows(&out).len(), 400);
}

#[test]
fn a_link_at_sweep_csv_is_never_followed_even_with_force() {
    let dir = temp_dir("link");
    let victim = dir.join("victim.txt");
    std::fs::write(&victim, "precious\n").unwrap();
    let out = dir.join("out");
    std::fs::create_dir(&out).unwrap();
    std::os::unix::fs::symlink(&victim, out.join("sweep.csv")).unwrap();
    for extra in [&[][..], &["--force"], &["--fresh", "--force"]] {
        let output = sweep(&out, extra);
        assert_exit(&output, 1);
        assert!(
            stderr(&output).contains("sweep.csv is a symbolic link")
                && stderr(&output).contains("nothing was written"),
            "{}",
            stderr(&output)
        );
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious\n");
        assert!(out.join("sweep.csv").is_symlink());
        assert!(!out.join("summary.json").exists() && !out.join(".lbcs-output").exists());
    }

    // A dangling link: no file appears where it points.
    let dangling = dir.join("dangling");
    std::fs::create_dir(&dangling).unwrap();
    let target = dir.join("created-outside.csv");
    std::os::unix::fs::symlink(&target, dangling.join("sweep.csv")).unwrap();
    let output = sweep(&dangling, &[]);
    assert_exit(&output, 1);
    assert!(!target.exists());
}

#[test]
fn a_sweep_csv_lbcs_did_not_write_or_that_was_edited_is_not_replaced_without_force() {
    let out = temp_dir("edited-row");
    std::fs::write(out.join("sweep.csv"), "mine\n").unwrap();
    let output = sweep(&out, &["--fresh"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("not written by lbcs"),
        "{}",
        stderr(&output)
    );
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
        "mine\n"
    );

    // A finished sweep's rows are recorded: an edited row is a change, not a result.
    assert_exit(&sweep(&out, &["--force"]), 0);
    let csv = out.join("sweep.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let edited = text.replacen("arrived", "collided", 1);
    assert_ne!(edited, text);
    std::fs::write(&csv, &edited).unwrap();
    for extra in [&[][..], &["--fresh"]] {
        let output = sweep(&out, extra);
        assert_exit(&output, 1);
        assert!(
            stderr(&output).contains("has changed since"),
            "{}",
            stderr(&output)
        );
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), edited);
    }
    let output = sweep(&out, &["--force"]);
    assert_exit(&output, 0);
    assert!(
        stdout(&output).contains("ran:      9 points"),
        "{}",
        stdout(&output)
    );
    // Rows appended by a resumed run are recorded too.
    let output = sweep(&out, &[]);
    assert!(
        stdout(&output).contains("ran:      0 points"),
        "{}",
        stdout(&output)
    );
}

#[test]
fn a_sweep_too_large_for_memory_is_an_error_not_an_abort() {
    let dir = temp_dir("huge");
    let out = dir.join("out");
    // 2⁶¹ points: the list of points to run alone would be 2⁶⁴ bytes.
    let output = lbcs(&[
        "sweep",
        "--out",
        p(&out),
        "--axis",
        "target.a=1:2:2305843009213693952",
        "--max-points",
        "4611686018427387904",
    ]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("--max-points 4611686018427387904")
            && stderr(&output).contains("in its table alone"),
        "{}",
        stderr(&output)
    );
    assert!(!out.exists(), "a refused run writes nothing");

    // 10⁹ points under a 4 GB address-space limit, the memory limit lifted: 8 GB of indices do
    // not fit, and the reservation says so rather than aborting.
    let script = format!(
        "ulimit -v 4000000 && exec \"$0\" sweep --out {} --axis target.a=1:2:1000000000 \
         --max-points 2000000000 --memory-limit 18446744073709551615",
        p(&out)
    );
    let output = std::process::Command::new("sh")
        .args(["-c", &script, env!("CARGO_BIN_EXE_lbcs")])
        .output()
        .unwrap();
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("8000000000 bytes"),
        "{}",
        stderr(&output)
    );
    assert!(!out.exists(), "a refused run writes nothing");
}

/// paper-rp3 with its target at (7, 5), a local minimum that stall detection finds within the
/// default window, with `simulation` appended as its `[simulation]` table.
fn trapped_base(dir: &Path, simulation: &str) -> std::path::PathBuf {
    let text = stdout(&lbcs(&["scenarios", "--show", "paper-rp3"]));
    assert!(text.contains("\na = 3.5\nb = 3.5\n"), "{text}");
    let text = text.replace("\na = 3.5\nb = 3.5\n", "\na = 7.0\nb = 5.0\n");
    let path = dir.join("trapped.toml");
    std::fs::write(&path, format!("{text}\n[simulation]\n{simulation}")).unwrap();
    path
}

/// A sweep file over the single point (7, 5) of paper-rp3, with `simulation` as its table.
fn trapped_sweep(dir: &Path, name: &str, simulation: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    let text = format!(
        "base = \"paper-rp3\"\n[[axis]]\npath = \"target.a\"\nvalues = [7.0]\n\
         [[axis]]\npath = \"target.b\"\nvalues = [5.0]\n[simulation]\n{simulation}"
    );
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn an_infinite_stall_window_is_kept_and_a_point_runs_as_simulate_runs_it() {
    let dir = temp_dir("inf-window");
    let table = "t_final = 30000\nstall_window = inf\n";
    let base = trapped_base(&dir, table);
    let single = dir.join("single");
    assert_exit(&lbcs(&["simulate", p(&base), "--out", p(&single), "-q"]), 3);
    let simulated = summary(&single);
    assert_eq!(
        simulated["headline"],
        "reached t_final = 30000.00 without arriving"
    );

    // The table in the sweep file, and in the base file.
    let in_sweep = trapped_sweep(&dir, "sweep.toml", table);
    let from_base = dir.join("from_base.toml");
    std::fs::write(
        &from_base,
        "base_file = \"trapped.toml\"\n[[axis]]\npath = \"target.a\"\nvalues = [7.0]\n",
    )
    .unwrap();
    for (file, out) in [(&in_sweep, "in_sweep"), (&from_base, "from_base")] {
        let out = dir.join(out);
        assert_exit(&lbcs(&["sweep", p(file), "--out", p(&out), "-q"]), 0);
        let row = &rows(&out)[0];
        let field = |name: &str| {
            let header = csv::Reader::from_path(out.join("sweep.csv"))
                .unwrap()
                .headers()
                .unwrap()
                .clone();
            row[header.iter().position(|h| h == name).unwrap()].to_string()
        };
        assert_eq!(field("outcome"), "time_limit", "{row:?}");
        assert_eq!(
            field("final_distance").parse::<f64>().unwrap(),
            simulated["final_distance"].as_f64().unwrap()
        );
        assert_eq!(
            summary(&out)["definition"]["simulation"],
            serde_json::json!({"t_final": 30000.0, "stall_window": "inf"})
        );
    }
}

#[test]
fn a_non_finite_command_line_setting_is_an_error_naming_the_field() {
    let dir = temp_dir("non-finite");
    for (flag, value, field) in [
        ("--t-final", "nan", "simulation.t_final"),
        ("--rtol", "nan", "simulation.rtol"),
        ("--atol", "inf", "simulation.atol"),
        ("--max-step", "inf", "simulation.max_step"),
        ("--step", "inf", "simulation.step"),
        ("--step", "nan", "simulation.step"),
    ] {
        let out = dir.join("out");
        let swept = lbcs(&[
            "sweep",
            "--axis",
            "target.a=3",
            flag,
            value,
            "--out",
            p(&out),
        ]);
        assert_exit(&swept, 1);
        let error = stderr(&swept);
        assert!(
            error.contains(&format!("{field} = ")) && error.contains("is not a finite number"),
            "{flag} {value}: {error}"
        );
        assert!(!out.exists(), "{flag} {value}: the sweep ran");
        let sim_out = dir.join("sim");
        let simulated = lbcs(&[
            "simulate",
            "--builtin",
            "paper-rp3",
            flag,
            value,
            "--out",
            p(&sim_out),
            "-q",
        ]);
        assert_exit(&simulated, 1);
        assert_eq!(error, stderr(&simulated), "{flag} {value}");
    }
}

#[test]
fn definitions_differing_only_by_an_infinite_stall_window_do_not_resume_each_other() {
    let dir = temp_dir("inf-resume");
    let finite = trapped_sweep(&dir, "finite.toml", "t_final = 30000\n");
    let infinite = trapped_sweep(
        &dir,
        "infinite.toml",
        "t_final = 30000\nstall_window = inf\n",
    );
    for (first, second, difference) in [
        (
            &finite,
            &infinite,
            "simulation.stall_window was 2000.0, now \"inf\"",
        ),
        (
            &infinite,
            &finite,
            "simulation.stall_window was \"inf\", now 2000.0",
        ),
    ] {
        let out = dir.join("out");
        assert_exit(
            &lbcs(&["sweep", p(first), "--out", p(&out), "--fresh", "-q"]),
            0,
        );
        let output = lbcs(&["sweep", p(second), "--out", p(&out), "-q"]);
        assert_exit(&output, 1);
        assert!(
            stderr(&output).contains("holds another sweep") && stderr(&output).contains(difference),
            "{}",
            stderr(&output)
        );
        // The same definition resumes.
        let output = lbcs(&["sweep", p(first), "--out", p(&out)]);
        assert_exit(&output, 0);
        assert!(
            stdout(&output).contains("ran:      0 points"),
            "{}",
            stdout(&output)
        );
    }
}

#[test]
fn the_command_line_overrides_a_base_file_as_in_simulate() {
    let dir = temp_dir("as-simulate");
    let base = trapped_base(&dir, "integrator = \"dormand_prince\"\nrtol = 1e-6\n");
    let (swept, simulated) = (dir.join("swept"), dir.join("simulated"));
    // `--step` picks RK4 over the file's Dormand–Prince, whose `rtol` is set aside, in both.
    let sweep = lbcs(&[
        "sweep",
        "-q",
        "--base-file",
        p(&base),
        "--axis",
        "target.a=7",
        "--step",
        "0.5",
        "--out",
        p(&swept),
    ]);
    assert_exit(&sweep, 0);
    let simulate = lbcs(&[
        "simulate",
        "-q",
        p(&base),
        "--step",
        "0.5",
        "--out",
        p(&simulated),
    ]);
    assert_exit(&simulate, 3);
    let note = "lbcs: note: the command line picks rk4: the file's simulation.rtol does not apply";
    assert!(stderr(&simulate).contains(note), "{}", stderr(&simulate));
    let note = "lbcs: note: the command line picks rk4: the sweep file and base scenario's \
                simulation.rtol does not apply";
    assert!(stderr(&sweep).contains(note), "{}", stderr(&sweep));
    assert_eq!(
        summary(&swept)["definition"]["simulation"],
        serde_json::json!({"integrator": "rk4", "step": 0.5})
    );
    assert_eq!(summary(&simulated)["settings"]["integrator"], "rk4");
}

/// The sweep file's `[simulation]` over the base file's follows the same rule as the command line
/// over a file: its integrator replaces the base's, with its settings. A sweep file's table is an
/// overlay, so it picks the integrator its settings belong to (`rtol`: Dormand–Prince, `step`:
/// RK4), as the command line's flags do.
#[test]
fn the_sweep_files_integrator_replaces_the_base_files() {
    let cases = [
        (
            "integrator = \"rk4\"\nstep = 0.5\n",
            "rtol = 1e-6\n",
            "the sweep file picks dormand_prince: the base scenario's simulation.step does not apply",
            serde_json::json!({"integrator": "dormand_prince", "rtol": 1e-6}),
        ),
        (
            "rtol = 1e-6\natol = 1e-9\n",
            "step = 0.5\n",
            "the sweep file picks rk4: the base scenario's simulation.rtol, simulation.atol do not \
             apply",
            serde_json::json!({"integrator": "rk4", "step": 0.5}),
        ),
    ];
    for (i, (base_table, sweep_table, note, layered)) in cases.into_iter().enumerate() {
        let dir = temp_dir(&format!("sweep-over-base-{i}"));
        let base = trapped_base(&dir, base_table);
        let sweep_file = dir.join("sweep.toml");
        let text = format!(
            "base_file = {:?}\n[[axis]]\npath = \"target.a\"\nvalues = [7.0]\n[simulation]\n{sweep_table}",
            base.to_str().unwrap()
        );
        std::fs::write(&sweep_file, text).unwrap();
        let out = dir.join("out");
        let output = lbcs(&["sweep", "-q", p(&sweep_file), "--out", p(&out)]);
        assert_exit(&output, 0);
        let note = format!("lbcs: note: {note}");
        assert!(stderr(&output).contains(&note), "{}", stderr(&output));
        assert_eq!(summary(&out)["definition"]["simulation"], layered);
    }
}

#[cfg(unix)]
#[test]
fn a_base_file_whose_path_is_not_utf8_is_swept_and_resumed() {
    use std::os::unix::ffi::OsStrExt;
    let dir = temp_dir("non-utf8-base");
    let shown = lbcs(&["scenarios", "--show", "paper-rp3"]);
    let base = dir.join(std::ffi::OsStr::from_bytes(b"base\xff.toml"));
    std::fs::write(&base, &shown.stdout).unwrap();
    let out = dir.join("out");
    let args = ["sweep", "-q", "--out", p(&out), "--axis", "target.a=3,4"];
    let run = || {
        let mut command = command(&args);
        command.arg("--base-file").arg(&base);
        command.output().unwrap()
    };
    assert_exit(&run(), 0);
    assert!(
        summary(&out)["definition"]["axis"].is_array(),
        "{}",
        summary(&out)
    );
    assert_exit(&run(), 0);
    assert_eq!(rows(&out).len(), 2);
}

/// A tick label of the map: its text, x and y.
type Tick = (String, f64, f64);

/// The map's cells (`x`, `y`, `width`, `height`, by point), its tick labels, and its text.
fn map_of(out: &Path) -> (Vec<[f64; 4]>, Vec<Tick>, String) {
    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let number = |n: &roxmltree::Node, a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    let mut cells: Vec<(usize, [f64; 4])> = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("cell"))
        .map(|n| {
            let point = n.attribute("data-point").unwrap().parse().unwrap();
            let b = ["x", "y", "width", "height"].map(|a| number(&n, a));
            (point, b)
        })
        .collect();
    cells.sort_by_key(|c| c.0);
    let axes = doc
        .descendants()
        .find(|n| n.attribute("class") == Some("axes"))
        .unwrap();
    let ticks = axes
        .descendants()
        .filter(|n| n.has_tag_name("text") && n.attribute("fill") == Some("#333"))
        .map(|n| {
            (
                n.text().unwrap().to_string(),
                number(&n, "x"),
                number(&n, "y"),
            )
        })
        .collect();
    (cells.into_iter().map(|c| c.1).collect(), ticks, svg)
}

#[test]
fn value_list_axes_get_equal_cells_labelled_by_their_values() {
    let out = temp_dir("lists");
    let axes = ["gains.mu=1e-4,1e-3,1e-2", "target.a=3,5,8,2"];
    assert_exit(&sweep_over(&out, &axes, "50"), 0);
    let (cells, ticks, svg) = map_of(&out);
    assert_eq!(cells.len(), 12);
    for c in &cells {
        assert!((c[2] - cells[0][2]).abs() < 0.01, "widths {cells:?}");
        assert!((c[3] - cells[0][3]).abs() < 0.01, "heights {cells:?}");
    }
    let texts: Vec<&str> = ticks.iter().map(|t| t.0.as_str()).collect();
    assert_eq!(texts, ["1e-4", "1e-3", "1e-2", "2", "3", "5", "8"]);
    // Each tick at its cell's centre: point 4·i + j is (mu_i, a_j), a = 3, 5, 8, 2 as listed.
    for (i, tick) in ticks[..3].iter().enumerate() {
        let cell = cells[4 * i];
        assert!((tick.1 - (cell[0] + 0.5 * cell[2])).abs() < 0.1, "{tick:?}");
    }
    // Sorted by value on the y axis, in the order given in the CSV: a = 2 (point 3) at the
    // bottom, a = 8 (point 2) at the top.
    let bottom = cells.iter().map(|c| c[1]).fold(0.0, f64::max);
    let top = cells.iter().map(|c| c[1]).fold(f64::INFINITY, f64::min);
    assert_eq!((cells[3][1], cells[2][1]), (bottom, top));
    // Rows come in the order they finish: point 0 to 3 are the listed a's, in the order given.
    let rows = rows(&out);
    let a = |point: &str| &rows.iter().find(|r| &r[0] == point).unwrap()[2];
    let listed: Vec<&str> = ["0", "1", "2", "3"].into_iter().map(a).collect();
    assert_eq!(
        listed,
        ["3", "5", "8", "2"],
        "the CSV keeps the order given"
    );
    assert!(
        !svg.contains("class=\"obstacle\""),
        "a list is not drawn to scale"
    );
}

#[test]
fn target_ranges_are_drawn_to_scale_with_the_scene() {
    let out = temp_dir("to-scale");
    let axes = ["target.a=3:4:2", "target.b=2.5:4.5:3"];
    assert_exit(&sweep_over(&out, &axes, "50"), 0);
    let (cells, _, svg) = map_of(&out);
    assert_eq!(cells.len(), 6);
    // Equal scales: a cell spans 1 in a and 1 in b, so it is square.
    assert!((cells[0][2] - cells[0][3]).abs() < 0.01, "{cells:?}");
    for class in ["obstacle", "reach", "arm"] {
        assert!(svg.contains(&format!("class=\"{class}\"")), "no {class}");
    }
    // Obstacles numbered as the file numbers them: obstacles[0] is O0.
    assert!(svg.contains(">O0</text>") && !svg.contains(">O1</text>"));
}

/// A sweep maps its points' outcomes: one whose every point collided still ran to the end, so it
/// exits 0, and the outcomes are in its table and counts. (`t_final` beyond the step limit's
/// reach: the settings' warning is printed once, not once per point.)
#[test]
fn a_sweep_whose_points_all_collide_succeeds_and_reports_them() {
    let out = temp_dir("all-collide");
    let mut args = sweep_of_rp3(&out);
    args.extend([
        "-q",
        "--integrator",
        "rk4",
        "--step",
        "150",
        "--axis",
        "obstacles[0].ro=0.5,0.6",
    ]);
    args.extend(["--t-final", "2e9"]);
    let output = lbcs(&args);
    assert_exit(&output, 0);
    // The settings' warning, once for the sweep.
    let warning = "lbcs: warning: paper-rp3: simulation.max_steps = 10000000: that many steps of \
                   at most step = 150";
    assert_eq!(
        stderr(&output).matches(warning).count(),
        1,
        "{}",
        stderr(&output)
    );
    let rows = rows(&out);
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|row| &row[2] == "collided"), "{rows:?}");
    assert_eq!(summary(&out)["counts"]["collided"], 2, "{}", summary(&out));
}
