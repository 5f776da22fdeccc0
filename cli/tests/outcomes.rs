//! What `lbcs` tells about a run: the exit codes, the collision verdict, the warnings, `eval` on
//! any state in the domain, exact number round trips, and the README's shell examples.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{command, temp_dir, with_stdin};
use proptest::prelude::*;

/// Runs `lbcs` in `dir` with `input` (or nothing) on its stdin.
fn lbcs_in(dir: &Path, args: &[&str], input: Option<&str>) -> Output {
    let mut command = command(args);
    command.current_dir(dir);
    with_stdin(command, input.unwrap_or(""))
}

fn code(output: &Output) -> i32 {
    output.status.code().expect("an exit code")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// paper-rp3 as a file, edited by `edit`, in a fresh folder.
fn rp3_file(tag: &str, edit: impl Fn(String) -> String) -> (PathBuf, PathBuf) {
    let dir = temp_dir(tag);
    let shown = lbcs_in(&dir, &["scenarios", "--show", "paper-rp3"], None);
    assert_eq!(code(&shown), 0);
    let path = dir.join("scenario.toml");
    std::fs::write(&path, edit(text(&shown.stdout))).unwrap();
    (dir, path)
}

/// paper-rp3 with its obstacle inside radius l, on the arm's way: the base link sweeps through it
/// under the paper's coverage.
fn base_link_in_the_way(coverage: &str) -> impl Fn(String) -> String {
    move |file: String| {
        file.replace("ox = 5.2", "ox = 2.6")
            .replace("oy = 2.1", "oy = 1.5")
            .replace("coverage = \"prismatic\"", coverage)
    }
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_base_link_collision_is_reported_first_everywhere_and_exits_4() {
    let (dir, path) = rp3_file(
        "collision",
        base_link_in_the_way("coverage = \"prismatic\""),
    );
    let out = dir.join("out");
    let output = lbcs_in(
        &dir,
        &["simulate", path.to_str().unwrap(), "--out", "out"],
        None,
    );
    assert_eq!(code(&output), 4, "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    let verdict = stdout.lines().find(|l| l.starts_with("verdict:")).unwrap();
    assert!(verdict.contains("collided"), "{stdout}");
    let outcome = stdout.lines().find(|l| l.starts_with("outcome:")).unwrap();
    assert!(
        outcome.contains("COLLIDED: the base link crossed obstacle 0"),
        "{stdout}"
    );
    assert!(outcome.contains("then arrived"), "{stdout}");
    let json = summary(&out);
    assert_eq!(json["verdict"], "collided");
    assert_eq!(json["outcome"]["kind"], "arrived");
    let collision = &json["audit"]["collisions"][0];
    assert_eq!(collision["part"], "the base link");
    assert!(collision["depth"].as_f64().unwrap() > 0.49);
    assert!(
        json["audit"]["min_clearance"][0]["clearance"]
            .as_f64()
            .unwrap()
            < 0.0
    );
    // The warning that predicted it, on stderr and in summary.json, even with -q.
    let quiet = lbcs_in(
        &dir,
        &["simulate", "-q", path.to_str().unwrap(), "--out", "out"],
        None,
    );
    assert_eq!(code(&quiet), 4);
    assert!(quiet.stdout.is_empty());
    assert!(text(&quiet.stderr).contains("lbcs: warning: paper-rp3: obstacles[0] reaches inside"));
    assert_eq!(json["warnings"][0]["field"], "obstacles[0]");
    // The figure's title says it too.
    let svg = std::fs::read_to_string(out.join("arm.svg")).unwrap();
    assert!(svg.contains("COLLIDED"));
}

/// A path beyond a link's travel between accepted steps (loose tolerances) is a run that left
/// the domain, exit 3, even though the controller then arrived: the verdict, the headline,
/// `summary.json` and the figures' titles say so.
#[test]
fn a_path_beyond_a_links_travel_exits_3_and_says_so_everywhere() {
    let (dir, path) = rp3_file("beyond-travel", |file| {
        file.replace(
            "a = 3.5\nb = 3.5\nradius = 0.1",
            "a = 4.05\nb = 0.0\nradius = 0.01",
        )
        .replace("phi = 0.0002", "phi = 0.005")
    });
    let args = ["--rtol", "0.3", "--atol", "0.3", "--t-final", "5000"];
    let run = [
        &["simulate", path.to_str().unwrap(), "--out", "out"],
        &args[..],
    ]
    .concat();
    let output = lbcs_in(&dir, &run, None);
    assert_eq!(code(&output), 3, "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    assert!(
        stdout.starts_with("verdict:         left_domain\n"),
        "{stdout}"
    );
    assert!(stdout.contains("LEFT THE DOMAIN: the path between accepted steps took link 2"));
    assert!(stdout.contains("then arrived"), "{stdout}");
    let json = summary(&dir.join("out"));
    assert_eq!(json["verdict"], "left_domain");
    assert_eq!(json["outcome"]["kind"], "arrived");
    assert_eq!(json["beyond_travel"]["link"], 2);
    assert!(json["beyond_travel"]["r"].as_f64().unwrap() <= 0.0);
    for figure in ["arm.svg", "lyapunov.svg", "joints.svg"] {
        let svg = std::fs::read_to_string(dir.join("out").join(figure)).unwrap();
        assert!(
            svg.contains("LEFT THE DOMAIN: r₃ beyond its travel"),
            "{figure}"
        );
    }
}

#[test]
fn the_same_obstacle_under_the_default_coverage_is_never_hit() {
    // Without a `coverage` line the file means whole_arm.
    let (dir, path) = rp3_file("default", base_link_in_the_way(""));
    let output = lbcs_in(
        &dir,
        &["simulate", path.to_str().unwrap(), "--out", "out"],
        None,
    );
    let json = summary(&dir.join("out"));
    assert_eq!(json["scenario"]["coverage"], "whole_arm");
    assert!(json["audit"]["collisions"].as_array().unwrap().is_empty());
    assert!(
        json["audit"]["min_clearance"][0]["clearance"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert_ne!(code(&output), 4);
}

#[test]
fn every_exit_code_is_produced() {
    let dir = temp_dir("codes");
    let run = |args: &[&str]| code(&lbcs_in(&dir, args, None));
    assert_eq!(run(&["simulate", "-q", "--out", "a"]), 0, "arrived");
    assert_eq!(run(&["simulate", "no-such-file.toml"]), 1, "input error");
    assert_eq!(run(&["simulate", "--no-such-flag"]), 2, "usage error");
    let short = ["simulate", "-q", "--out", "b", "--t-final", "100"];
    assert_eq!(run(&short), 3, "ended without arriving");
    // A fixed step far too large for the barriers steps out of the domain: the integration
    // failed, and the arm, which never left the domain, is not unsafe (a collision's exit 4 is
    // tested with the base link in the way).
    let huge_step = ["simulate", "-q", "--out", "c", "--step", "400"];
    assert_eq!(run(&huge_step), 3, "a step left the domain");
    assert_eq!(summary(&dir.join("c"))["verdict"], "left_domain");
    let help = text(&lbcs_in(&dir, &["simulate", "--help"], None).stdout);
    for line in [
        "0  arrived",
        "3  ended without arriving",
        "4  unsafe: a part",
    ] {
        assert!(help.contains(line), "--help lacks {line}");
    }
}

#[test]
fn eval_evaluates_a_scenario_whose_target_is_out_of_reach() {
    let (dir, path) = rp3_file("far", |f| f.replace("a = 3.5", "a = 30.0"));
    let output = lbcs_in(&dir, &["eval", path.to_str().unwrap()], None);
    assert_eq!(code(&output), 0, "{}", text(&output.stderr));
    assert!(text(&output.stderr).contains("lbcs: warning: paper-rp3: target"));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(json["L"].as_f64().unwrap() > 0.0);
    assert!(json["obstacles"][0]["clearance"].as_f64().unwrap() > 0.0);
}

#[test]
fn eval_stdin_answers_every_line_even_past_states_outside_the_domain() {
    let dir = temp_dir("stdin");
    let input = "{\"theta\":0.9,\"r\":[1,1.2,0.8]}\n\
                 {\"theta\":0.3,\"r\":[1,1.2,0.8]}\n\
                 {\"theta\":0.9,\"r\":[1,1.2,9]}\n\
                 not json\n\
                 {\"theta\":1.0,\"r\":[1,1,1]}\n";
    let args = ["eval", "--builtin", "paper-rp3", "--stdin"];
    let output = lbcs_in(&dir, &args, Some(input));
    assert_eq!(code(&output), 1);
    let lines: Vec<serde_json::Value> = text(&output.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5);
    assert!(lines[0]["L"].is_number() && lines[4]["L"].is_number());
    assert_eq!(lines[1]["error"]["kind"], "obstacle");
    assert_eq!(lines[1]["error"]["index"], 0);
    assert!(lines[1]["error"]["W"].as_f64().unwrap() < 0.0);
    assert_eq!(lines[2]["error"]["kind"], "extension");
    assert_eq!(lines[2]["error"]["index"], 2);
    assert_eq!(lines[3]["error"]["kind"], "parse");
    // Every line fine: exit 0.
    let fine = lbcs_in(&dir, &args, Some("{\"theta\":0.9,\"r\":[1,1.2,0.8]}\n"));
    assert_eq!(code(&fine), 0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Any f64 that `eval` prints reads back bit for bit: each case pipes 64 random states
    /// through `--stdin` and compares the echoed θ and r.
    #[test]
    fn numbers_printed_by_eval_read_back_bit_for_bit(
        thetas in prop::collection::vec(-1e3..1e3f64, 64),
        links in prop::collection::vec(prop::array::uniform3(1e-3..2.499f64), 64),
    ) {
        let dir = temp_dir("roundtrip");
        let input: String = thetas.iter().zip(&links).map(|(theta, r)| {
            serde_json::json!({"theta": theta, "r": r}).to_string() + "\n"
        }).collect();
        let args = ["eval", "--builtin", "paper-rp3", "--stdin"];
        let output = lbcs_in(&dir, &args, Some(&input));
        let mut evaluated = Vec::new();
        for ((line, theta), r) in text(&output.stdout).lines().zip(&thetas).zip(&links) {
            let json: serde_json::Value = serde_json::from_str(line).unwrap();
            // Every state echoes its numbers exactly, inside the domain or not.
            let echoed = if json.get("error").is_some() { None } else { Some(&json) };
            if let Some(json) = echoed {
                prop_assert_eq!(json["theta"].as_f64().unwrap().to_bits(), theta.to_bits());
                for (k, r) in r.iter().enumerate() {
                    prop_assert_eq!(json["r"][k].as_f64().unwrap().to_bits(), r.to_bits());
                }
                evaluated.push(json.clone());
            }
        }
        // And eval's own output, piped back in, is the same states with the same values.
        let again: String = evaluated.iter().map(|json| {
            serde_json::json!({"theta": json["theta"], "r": json["r"]}).to_string() + "\n"
        }).collect();
        let back = lbcs_in(&dir, &args, Some(&again));
        let back: Vec<serde_json::Value> = text(&back.stdout).lines()
            .map(|l| serde_json::from_str(l).unwrap()).collect();
        prop_assert_eq!(&back, &evaluated);
    }

    /// The same through a JSON scenario file and summary.json: a random θ₀ written as shortest
    /// round-trip text comes back in summary.json's scenario bit for bit.
    #[test]
    fn numbers_in_a_json_scenario_read_back_bit_for_bit(theta in -0.1..0.1f64) {
        let dir = temp_dir("jsonfile");
        let shown = lbcs_in(&dir, &["scenarios", "--show", "paper-rp3"], None);
        let mut file: serde_json::Value =
            toml::from_str::<serde_json::Value>(&text(&shown.stdout)).unwrap();
        file["initial"]["theta"] = serde_json::json!(theta);
        std::fs::write(dir.join("s.json"), file.to_string()).unwrap();
        let args = ["simulate", "-q", "s.json", "--out", "o", "--t-final", "1"];
        lbcs_in(&dir, &args, None);
        let json = summary(&dir.join("o"));
        let read = json["scenario"]["initial"]["theta"].as_f64().unwrap();
        prop_assert_eq!(read.to_bits(), theta.to_bits());
        let csv = std::fs::read_to_string(dir.join("o/trajectory.csv")).unwrap();
        let first = csv.lines().nth(1).unwrap().split(',').nth(1).unwrap();
        prop_assert_eq!(first.parse::<f64>().unwrap().to_bits(), theta.to_bits());
    }
}

/// The README's shell examples, each run as written (in a fresh folder, with `lbcs` on the PATH).
/// A line ending in `# exit N` must exit with N; every other line must succeed. Lines that run
/// cargo are the README's own set-up and are left to CI, and lines marked `# slow` (a full sweep)
/// are left to the sweep's own tests.
#[test]
fn the_readme_shell_examples_run() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md"))
            .unwrap();
    let dir = temp_dir("readme");
    let bin = Path::new(env!("CARGO_BIN_EXE_lbcs")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut in_sh = false;
    let mut ran = 0;
    for line in readme.lines() {
        if line.starts_with("```") {
            in_sh = line == "```sh";
            continue;
        }
        let command = line.split("  #").next().unwrap_or("").trim();
        let slow = line.contains("# slow");
        if !in_sh || command.is_empty() || command.contains("cargo ") || slow {
            continue;
        }
        let expected: i32 = line
            .split("# exit ")
            .nth(1)
            .and_then(|c| c.split(':').next())
            .map_or(0, |c| c.trim().parse().unwrap());
        let output = Command::new("sh")
            .args(["-c", command])
            .current_dir(&dir)
            .env("PATH", &path)
            .output()
            .unwrap();
        assert_eq!(
            output.status.code(),
            Some(expected),
            "README example `{command}`:\n{}{}",
            text(&output.stdout),
            text(&output.stderr)
        );
        ran += 1;
    }
    assert!(ran >= 6, "only {ran} examples found");
}

#[test]
fn escape_turns_a_trapped_run_into_an_arrival() {
    let (dir, path) = rp3_file("escape", |f| {
        f.replace("a = 3.5\nb = 3.5", "a = 4.667\nb = 4.667")
    });
    let path = path.to_str().unwrap();
    let trapped = lbcs_in(&dir, &["simulate", "-q", path, "--out", "a"], None);
    assert_eq!(code(&trapped), 3);
    assert_eq!(summary(&dir.join("a"))["verdict"], "local_minimum");
    assert!(summary(&dir.join("a"))["escape_end"].is_null());
    let escaped = lbcs_in(
        &dir,
        &["simulate", path, "--out", "b", "--escape", "3"],
        None,
    );
    assert_eq!(code(&escaped), 0, "{}", text(&escaped.stdout));
    let stdout = text(&escaped.stdout);
    assert!(
        stdout.contains("attempt 0:") && stdout.contains("attempt 1:"),
        "{stdout}"
    );
    let json = summary(&dir.join("b"));
    assert_eq!(json["verdict"], "arrived");
    assert_eq!(json["escape_end"]["name"], "not_trapped");
    assert_eq!(json["scenario"]["waypoints"].as_array().unwrap().len(), 1);
    // Every attempt is reported, each on the one clock of the escape.
    let attempts = json["escape_attempts"].as_array().unwrap();
    assert_eq!(attempts.len(), 2);
    assert_eq!(attempts[0]["verdict"], "local_minimum");
    assert!(attempts[0]["waypoint"].is_null() && attempts[1]["waypoint"]["a"].is_number());
    assert_eq!(attempts[1]["verdict"], "arrived");
    assert_eq!(attempts[1]["start_time"], attempts[0]["end_time"]);
    // The files show the last attempt on its own clock; its record, on the escape's.
    let time = |value: &serde_json::Value| value.as_f64().unwrap();
    let start = time(&attempts[1]["start_time"]);
    assert!(start > 0.0);
    assert_eq!(
        time(&attempts[1]["arrival_time"]),
        start + time(&json["arrival_time"])
    );
    assert_eq!(
        time(&attempts[1]["end_time"]),
        start + time(&json["final_time"])
    );
    // The headline's times are the attempt's own, as the files' are, and it says so.
    let headline = attempts[1]["headline"].as_str().unwrap();
    let own = format!(
        "{} (on the attempt's own clock)",
        json["headline"].as_str().unwrap()
    );
    assert_eq!(headline, own);
    assert!(
        std::fs::read_to_string(dir.join("b/arm.svg"))
            .unwrap()
            .contains("class=\"waypoint\"")
    );
}

#[test]
fn escape_never_continues_a_run_that_collided() {
    // The trapped scenario with a small obstacle that the base link sweeps through on the way.
    let (dir, path) = rp3_file("escape-collided", |f| {
        f.replace("a = 3.5\nb = 3.5", "a = 4.667\nb = 4.667")
            + "\n[[obstacles]]\nox = 1.96\noy = 0.4\nro = 0.05\nbeta = 0.01\n"
    });
    let path = path.to_str().unwrap();
    let output = lbcs_in(&dir, &["simulate", "-q", path, "--escape", "3"], None);
    assert_eq!(code(&output), 4, "{}", text(&output.stderr));
    let json = summary(&dir.join("out"));
    assert_eq!(json["verdict"], "collided");
    assert_eq!(json["escape_attempts"].as_array().unwrap().len(), 1);
    assert_eq!(json["escape_end"]["name"], "collided");
    assert_eq!(json["audit"]["collisions"][0]["proven"], true);
}

/// Trapped behind the obstacle whatever the waypoint: from the 10th attempt on, the waypoint's
/// disk held the whole reach, and every attempt passed it at t = 0 and fell back into the same
/// minimum. `--escape 10000` made them all (6.4 s, a 4.2 MB summary); the largest K never ended.
#[test]
fn escape_ends_when_no_margin_is_left_however_large_k() {
    let (dir, path) = rp3_file("escape-margins", |f| {
        f.replace("a = 3.5\nb = 3.5", "a = 7\nb = 3")
    });
    let path = path.to_str().unwrap();
    let k = u64::MAX.to_string();
    let output = lbcs_in(&dir, &["simulate", path, "--escape", &k], None);
    assert_eq!(code(&output), 3, "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("escape ended:    the margin reached its cap"),
        "{stdout}"
    );
    let json = summary(&dir.join("out"));
    assert_eq!(json["verdict"], "local_minimum");
    assert_eq!(json["escape_attempts"].as_array().unwrap().len(), 9);
    assert_eq!(json["escape_end"]["name"], "margins");
    let message = json["escape_end"]["message"].as_str().unwrap();
    assert!(message.contains("9 waypoints not tried"), "{message}");
}

#[test]
fn a_target_disk_wider_than_half_of_f64_is_drawn_without_a_panic() {
    let (dir, path) = rp3_file("huge-radius", |f| {
        f.replacen("radius = 0.1", "radius = 9e307", 1)
    });
    let output = lbcs_in(&dir, &["simulate", "-q", path.to_str().unwrap()], None);
    assert_eq!(code(&output), 0, "{}", text(&output.stderr));
    let arm = std::fs::read_to_string(dir.join("out/arm.svg")).unwrap();
    assert!(!arm.contains("NaN") && !arm.contains("inf"), "{arm}");
}

#[test]
fn the_verdict_is_the_summarys_first_line() {
    let (dir, path) = rp3_file("first", base_link_in_the_way("coverage = \"prismatic\""));
    let output = lbcs_in(
        &dir,
        &["simulate", path.to_str().unwrap(), "--out", "o"],
        None,
    );
    let stdout = text(&output.stdout);
    let mut lines = stdout.lines();
    assert_eq!(lines.next(), Some("verdict:         collided"), "{stdout}");
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("outcome:         COLLIDED")
    );
}

/// A warning only the run finds (a recording far sparser than the run) reaches stderr and
/// summary.json; after an escape, the warnings printed before the run are not printed again
/// from the last attempt, whose scenario numbers its waypoints differently.
#[test]
fn warnings_found_by_the_run_are_printed_once_and_recorded() {
    let (dir, path) = rp3_file("sparse-recording", |f| {
        f.replacen("\nmu = ", "\nmu = 1000.0\n# was ", 1).replacen(
            "\nphi = ",
            "\nphi = 200.0\n# was ",
            1,
        )
    });
    let path = path.to_str().unwrap();
    let fast = lbcs_in(&dir, &["simulate", "-q", path, "--out", "fast"], None);
    assert_eq!(code(&fast), 0, "{}", text(&fast.stderr));
    let stderr = text(&fast.stderr);
    assert_eq!(
        stderr.matches("simulation.record_every = 1:").count(),
        1,
        "{stderr}"
    );
    let warnings = summary(&dir.join("fast"))["warnings"].clone();
    assert_eq!(
        warnings[0]["field"], "simulation.record_every",
        "{warnings}"
    );

    // Trapped on the way to waypoints[0]; waypoints[1] is out of reach (a warning). The escape's
    // attempt puts its own waypoint first, so its scenario's waypoints[2] is the file's [1].
    let (dir, path) = rp3_file("escape-warnings", |f| {
        f + "\n[[waypoints]]\na = 4.667\nb = 4.667\nradius = 0.1\n\
             \n[[waypoints]]\na = 11.6\nb = 0.0\nradius = 0.2\n"
    });
    let path = path.to_str().unwrap();
    let escaped = lbcs_in(
        &dir,
        &["simulate", "-q", path, "--out", "e", "--escape", "1"],
        None,
    );
    let stderr = text(&escaped.stderr);
    assert_eq!(stderr.matches("waypoints[1]").count(), 1, "{stderr}");
    assert!(!stderr.contains("waypoints[2]"), "{stderr}");
}
