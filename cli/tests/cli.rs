//! Integration tests of the `lbcs` binary: every subcommand, happy paths, bad inputs, exit codes,
//! and the figures' structure.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{assert_exit, command, data, lbcs, p, stderr, stdout, temp_dir, with_stdin};

const SMALL: &str = include_str!("data/small.toml");

/// Writes `contents` to `name` in a fresh folder and returns the path.
fn scenario_file(name: &str, contents: &str) -> PathBuf {
    let path = temp_dir(name.split('.').next().unwrap_or("f")).join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

/// An error is one readable paragraph: no panic, no backtrace.
#[track_caller]
fn assert_clean_error(output: &Output) {
    let err = stderr(output);
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("RUST_BACKTRACE"), "{err}");
    assert!(err.contains("error"), "{err}");
}

// ---- simulate ----

fn parse_svg(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn simulate_small_file_writes_data_and_figures() {
    let out = temp_dir("sim");
    let output = lbcs(&["simulate", p(&data("small.toml")), "--out", p(&out)]);
    assert_exit(&output, 0);
    let text = stdout(&output);
    for word in [
        "outcome",
        "arrival time",
        "gradient evaluations",
        "min clearance",
        "final distance",
    ] {
        assert!(text.contains(word), "summary lacks {word}:\n{text}");
    }

    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("t,theta,r_1,r_2,x,y,L,L_dot,clearance_0,step,leg")
    );
    assert!(lines.count() > 10);

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["outcome"]["kind"].is_string());
    assert!(summary["stats"]["gradient_evaluations"].as_u64().unwrap() > 0);
    assert_eq!(
        summary["audit"]["min_clearance"].as_array().unwrap().len(),
        1
    );

    // arm.svg: one group per snapshot arm, a circle per obstacle and one for the target (the
    // figures' structure in detail: tests/figures.rs).
    let svg = parse_svg(&out.join("arm.svg"));
    let doc = roxmltree::Document::parse(&svg).expect("arm.svg is XML");
    let class = |node: &roxmltree::Node, c: &str| node.attribute("class") == Some(c);
    let arms: Vec<_> = doc.descendants().filter(|n| class(n, "snapshot")).collect();
    assert!(arms.len() >= 3, "only {} arms", arms.len());
    for arm in &arms {
        assert!(arm.attribute("data-t").unwrap().parse::<f64>().is_ok());
    }
    let circles: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .collect();
    assert_eq!(circles.iter().filter(|c| class(c, "obstacle")).count(), 1);
    assert_eq!(circles.iter().filter(|c| class(c, "target")).count(), 1);
    assert_eq!(
        doc.descendants()
            .filter(|n| class(n, "end-effector-path"))
            .count(),
        1
    );

    for name in ["lyapunov.svg", "joints.svg"] {
        let svg = parse_svg(&out.join(name));
        let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(doc.root_element().has_tag_name("svg"));
        assert!(
            doc.descendants().any(|n| n.has_tag_name("polyline")),
            "{name} has no line series"
        );
    }
}

/// The outputs record the scenario as the file has it: its description too.
#[test]
fn the_outputs_keep_the_scenarios_description() {
    let described = SMALL.replacen(
        "name = \"small\"",
        "name = \"small\"\ndescription = \"two links, <one> obstacle\"",
        1,
    );
    let file = scenario_file("described.toml", &described);
    let out = temp_dir("described");
    assert_exit(&lbcs(&["simulate", p(&file), "--out", p(&out)]), 0);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["scenario"]["description"],
        "two links, <one> obstacle"
    );
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("description = &quot;two links, &lt;one&gt; obstacle&quot;"));
}

/// The report's scenario file reproduces the run: its `[simulation]` table is the settings the
/// run ran with, the command line's included, not the file's table as written.
#[test]
fn the_reports_scenario_file_reproduces_the_run() {
    let (out, small) = (temp_dir("reproduced"), data("small.toml"));
    let args = ["simulate", p(&small), "--step", "0.5", "--out", p(&out)];
    assert_exit(&lbcs(&args), 0);
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    let start = report.find(r#"<pre id="scenario">"#).unwrap() + r#"<pre id="scenario">"#.len();
    let end = start + report[start..].find("</pre>").unwrap();
    let file = (report[start..end].replace("&lt;", "<").replace("&gt;", ">"))
        .replace("&quot;", "\"")
        .replace("&amp;", "&");
    assert!(
        file.contains("[simulation]\nintegrator = \"rk4\"\nstep = 0.5\n"),
        "{file}"
    );
    let again = temp_dir("reproduced");
    let path = scenario_file("reproduced.toml", &file);
    assert_exit(&lbcs(&["simulate", p(&path), "--out", p(&again)]), 0);
    let csv = |dir: &Path| std::fs::read(dir.join("trajectory.csv")).unwrap();
    assert_eq!(csv(&out), csv(&again));
}

#[test]
fn simulate_json_file_has_the_same_schema() {
    let (a, b) = (temp_dir("toml"), temp_dir("json"));
    assert_exit(
        &lbcs(&["simulate", "-q", p(&data("small.toml")), "--out", p(&a)]),
        0,
    );
    assert_exit(
        &lbcs(&["simulate", "-q", p(&data("small.json")), "--out", p(&b)]),
        0,
    );
    assert_eq!(
        std::fs::read_to_string(a.join("trajectory.csv")).unwrap(),
        std::fs::read_to_string(b.join("trajectory.csv")).unwrap()
    );
}

#[test]
fn simulate_command_line_overrides_the_file() {
    let out = temp_dir("override");
    let output = lbcs(&[
        "simulate",
        "-q",
        p(&data("small.toml")),
        "--out",
        p(&out),
        "--step",
        "0.5",
        "--t-final",
        "3",
    ]);
    // The time limit comes before arrival: the run ended short of the target.
    assert_exit(&output, 3);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["settings"]["integrator"], "rk4");
    assert_eq!(summary["settings"]["step"], 0.5);
    assert_eq!(summary["settings"]["t_final"], 3.0);
    // Every setting, as a `[simulation]` table that reads back to the same settings.
    let settings: lbcs::simulation::Settings =
        serde_json::from_value(summary["settings"].clone()).unwrap();
    assert_eq!(settings.t_final, 3.0);
    assert_eq!(summary["settings"]["verify_below"], 0.01);
}

/// The integrator the command line picks replaces the file's, with its settings: the file's
/// fields of the other integrator are set aside, in a note, rather than refused.
#[test]
fn the_command_line_integrator_sets_the_files_other_settings_aside() {
    let run = |contents: &str, flags: &[&str]| {
        let path = scenario_file("integrator.toml", contents);
        let out = temp_dir("integrator");
        let mut args = vec![
            "simulate",
            "-q",
            p(&path),
            "--out",
            p(&out),
            "--t-final",
            "3",
        ];
        args.extend(flags);
        let output = lbcs(&args);
        let summary = std::fs::read_to_string(out.join("summary.json")).unwrap_or_default();
        (
            output,
            serde_json::from_str::<serde_json::Value>(&summary).ok(),
        )
    };
    let tolerances = SMALL.replace("integrator = \"rk4\"\nstep = 0.25\n", "rtol = 1e-6\n");
    assert!(tolerances.contains("rtol = 1e-6\nt_final"), "{tolerances}");
    let (output, summary) = run(&tolerances, &["--step", "0.5"]);
    assert_exit(&output, 3);
    let note = "lbcs: note: the command line picks rk4: the file's simulation.rtol does not apply";
    assert!(stderr(&output).contains(note), "{}", stderr(&output));
    let summary = summary.unwrap();
    assert_eq!(summary["settings"]["integrator"], "rk4");
    assert_eq!(summary["settings"]["step"], 0.5);

    // And the other way: a tolerance on the command line picks Dormand–Prince over the file's RK4.
    let (output, summary) = run(SMALL, &["--rtol", "1e-7"]);
    assert_exit(&output, 3);
    assert!(
        stderr(&output).contains("the file's simulation.step does not apply"),
        "{}",
        stderr(&output)
    );
    let summary = summary.unwrap();
    assert_eq!(summary["settings"]["integrator"], "dormand_prince");
    assert_eq!(summary["settings"]["rtol"], 1e-7);

    // Settings of both integrators on one command line are a usage error.
    let (output, _) = run(SMALL, &["--step", "0.5", "--atol", "1e-9"]);
    assert_exit(&output, 2);

    // A file that contradicts itself is an input error whatever the command line picks, as
    // `check` says without one.
    let contradicting = SMALL.replace("step = 0.25\n", "step = 0.25\nrtol = 1e-6\n");
    for flags in [
        &[][..],
        &["--rtol", "1e-7"],
        &["--integrator", "dp"],
        &["--step", "0.5"],
    ] {
        let (output, _) = run(&contradicting, flags);
        assert_exit(&output, 1);
        assert!(
            stderr(&output).contains("simulation.rtol applies to"),
            "{}",
            stderr(&output)
        );
    }
}

#[test]
fn simulate_protects_files_it_did_not_write() {
    let out = temp_dir("foreign");
    std::fs::write(out.join("arm.svg"), "mine").unwrap();
    let file = data("small.toml");
    let args = ["simulate", "-q", p(&file), "--out", p(&out)];
    let output = lbcs(&args);
    assert_exit(&output, 1);
    assert_clean_error(&output);
    assert!(stderr(&output).contains("--force"));
    assert_eq!(
        std::fs::read_to_string(out.join("arm.svg")).unwrap(),
        "mine"
    );

    let mut forced = args.to_vec();
    forced.push("--force");
    assert_exit(&lbcs(&forced), 0);
    // Now the folder is lbcs's own: a second run overwrites without --force.
    assert_exit(&lbcs(&args), 0);
}

#[test]
fn simulate_creates_nested_output_folders() {
    let out = temp_dir("nested").join("a/b");
    assert_exit(
        &lbcs(&["simulate", "-q", p(&data("small.toml")), "--out", p(&out)]),
        0,
    );
    assert!(out.join("arm.svg").is_file());
}

#[test]
fn simulate_png_writes_copies_or_says_why_not() {
    let out = temp_dir("png");
    let output = lbcs(&[
        "simulate",
        "-q",
        p(&data("small.toml")),
        "--out",
        p(&out),
        "--png",
    ]);
    match output.status.code() {
        Some(0) => {
            let png = std::fs::read(out.join("arm.png")).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        }
        Some(1) => {
            assert_clean_error(&output);
            assert!(stderr(&output).contains("PNG") || stderr(&output).contains("font"));
        }
        other => panic!("exit {other:?}: {}", stderr(&output)),
    }
}

#[test]
fn simulate_unknown_builtin_is_a_usage_error() {
    let output = lbcs(&["simulate", "--builtin", "nope", "--out", p(&temp_dir("x"))]);
    assert_exit(&output, 2);
    assert_clean_error(&output);
    assert!(stderr(&output).contains("paper-rp3"));
}

#[test]
fn simulate_file_and_builtin_together_is_a_usage_error() {
    let output = lbcs(&["simulate", p(&data("small.toml")), "--builtin", "paper-rp3"]);
    assert_exit(&output, 2);
}

#[test]
fn simulate_with_an_unreachable_target_warns_and_ends_short() {
    let path = scenario_file(
        "far.toml",
        &SMALL.replace("a = 1.2\nb = 1.2", "a = 5.0\nb = 5.0"),
    );
    let output = lbcs(&["simulate", "-q", p(&path), "--out", p(&temp_dir("far"))]);
    assert_exit(&output, 3);
    assert!(
        stderr(&output).contains("lbcs: warning: small: target:"),
        "{}",
        stderr(&output)
    );
}

/// A step limit that ends the run before `t_final` is a warning, from `check` and `simulate`
/// alike, and in summary.json; the run stops at the limit, as warned.
#[test]
fn a_step_limit_before_t_final_is_warned_and_the_run_stops_there() {
    let limited = "step = 0.5\nt_final = 1000.0\nmax_steps = 40";
    let path = scenario_file(
        "limited.toml",
        &SMALL.replace("step = 0.25\nt_final = 300.0", limited),
    );
    let warning = "simulation.max_steps = 40: that many steps of at most step = 0.5 end by \
                   t = 20, before t_final = 1000: a run that does not end sooner stops at the step limit";
    let check = lbcs(&["check", p(&path)]);
    assert_exit(&check, 0);
    assert!(
        stdout(&check).contains(&format!("warning: {warning}")),
        "{}",
        stdout(&check)
    );

    let out = temp_dir("limited");
    let output = lbcs(&["simulate", "-q", p(&path), "--out", p(&out)]);
    assert_exit(&output, 3);
    assert!(stderr(&output).contains(warning), "{}", stderr(&output));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"]["kind"], "step_limit", "{summary}");
    // analyze starts from the end of such a run: it warns too.
    let analyze = lbcs(&["analyze", p(&path)]);
    assert!(stderr(&analyze).contains(warning), "{}", stderr(&analyze));
    // At the boundary, 40 steps of 0.5 reach t_final = 20 (and 6 of 0.3 reach 1.8, though the
    // product rounds below it): no warning.
    for (step, t_final, steps) in [("0.5", "20", "40"), ("0.3", "1.8", "6")] {
        let flags = ["--step", step, "--t-final", t_final, "--max-steps", steps];
        let out = temp_dir("boundary");
        let output = lbcs(&[&["simulate", "-q", p(&path), "--out", p(&out)], &flags[..]].concat());
        assert!(
            !stderr(&output).contains("step limit"),
            "{}",
            stderr(&output)
        );
    }
    assert_eq!(
        summary["warnings"][0]["field"], "simulation.max_steps",
        "{summary}"
    );
}

#[test]
fn simulate_rejects_a_start_inside_an_obstacle() {
    let path = scenario_file("inside.toml", &SMALL.replace("oy = 0.7", "oy = 0.0"));
    let output = lbcs(&["simulate", p(&path), "--out", p(&temp_dir("inside"))]);
    assert_exit(&output, 1);
    assert_clean_error(&output);
    assert!(
        stderr(&output).contains("obstacles[0]"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn simulate_rejects_bad_integrator_settings_by_name() {
    let path = scenario_file(
        "bad-step.toml",
        &SMALL.replace("step = 0.25", "step = -1.0"),
    );
    let output = lbcs(&["simulate", p(&path), "--out", p(&temp_dir("badstep"))]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("simulation.step"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn check_refuses_what_simulate_refuses_before_the_run() {
    let path = scenario_file(
        "memory.toml",
        &SMALL.replace(
            "record_every = 1.0",
            "record_every = 0.001\nmemory_limit = 100000",
        ),
    );
    let simulate = lbcs(&["simulate", p(&path), "--out", p(&temp_dir("memory"))]);
    assert_exit(&simulate, 1);
    assert_clean_error(&simulate);
    assert!(stderr(&simulate).contains("simulation.memory_limit = 100000 bytes"));
    // `check` reports it as it reports every error: a line of its report, then the verdict.
    let check = lbcs(&["check", p(&path)]);
    assert_exit(&check, 1);
    let report = stdout(&check);
    assert!(
        report.starts_with("error: small: with the run's working memory")
            && report.contains("simulation.memory_limit = 100000 bytes"),
        "{report}"
    );
    assert!(stderr(&check).contains("small is not a valid scenario (1 error)"));
}

/// The figures of a long arm grow with its links: an arm of 2·10⁴ links over 302 samples could
/// hold about 300 MiB of figures and report, which the recording's estimate (48 MB) left out.
#[test]
fn an_arm_whose_figures_could_exceed_memory_limit_is_refused_before_the_run() {
    let n = 20_000;
    let list = |x: &str| format!("[{}]", vec![x; n].join(", "));
    let obstacle = SMALL.find("[[obstacles]]").unwrap()..SMALL.find("[simulation]").unwrap();
    let mut contents = SMALL.replace(&SMALL[obstacle], "");
    for (from, to) in [
        ("r_max = [1.0, 1.0]", format!("r_max = {}", list("1.0"))),
        ("r = [0.5, 0.5]", format!("r = {}", list("0.5"))),
        ("upsilon = [0.001, 0.001]", "upsilon = 0.001".into()),
        ("phi = [0.05, 0.04]", "phi = 0.05".into()),
    ] {
        contents = contents.replace(from, &to);
    }
    let path = scenario_file("long.toml", &(contents + "memory_limit = 200000000\n"));
    for output in [
        lbcs(&["check", p(&path)]),
        lbcs(&["simulate", p(&path), "--out", p(&temp_dir("long"))]),
    ] {
        assert_exit(&output, 1);
        assert_clean_error(&output);
        // `check` reports it on stdout, `simulate` as its error on stderr.
        let text = format!("{}{}", stdout(&output), stderr(&output));
        assert!(text.contains("its figures and report"), "{text}");
        assert!(
            text.contains("simulation.memory_limit = 200000000 bytes"),
            "{text}"
        );
    }
}

// ---- scenario files ----

#[test]
fn malformed_toml_names_the_file_line_and_column() {
    let path = scenario_file("broken.toml", &SMALL.replace("mu = 0.05", "mu = = 0.05"));
    let output = lbcs(&["check", p(&path)]);
    assert_exit(&output, 1);
    assert_clean_error(&output);
    let err = stderr(&output);
    let line = SMALL.lines().position(|l| l == "mu = 0.05").unwrap() + 1;
    assert!(err.contains(&format!("broken.toml:{line}:")), "{err}");
}

#[test]
fn an_unknown_key_is_rejected_with_its_name_and_place() {
    let path = scenario_file(
        "unknown.toml",
        &SMALL.replace("mu = 0.05", "mu = 0.05\nmuu = 1.0"),
    );
    let output = lbcs(&["check", p(&path)]);
    assert_exit(&output, 1);
    let err = stderr(&output);
    let line = SMALL.lines().position(|l| l == "mu = 0.05").unwrap() + 2;
    assert!(err.contains("muu"), "{err}");
    assert!(err.contains(&format!("unknown.toml:{line}:")), "{err}");
}

#[test]
fn a_wrong_type_names_the_field() {
    let path = scenario_file("type.toml", &SMALL.replace("mu = 0.05", "mu = \"fast\""));
    let err = stderr(&lbcs(&["check", p(&path)]));
    assert!(err.contains("gains.mu"), "{err}");

    let json = std::fs::read_to_string(data("small.json"))
        .unwrap()
        .replace("\"ro\": 0.2", "\"ro\": \"big\"");
    let path = scenario_file("type.json", &json);
    let output = lbcs(&["check", p(&path)]);
    assert_exit(&output, 1);
    let err = stderr(&output);
    assert!(err.contains("obstacles[0].ro"), "{err}");
    assert!(err.contains("type.json:7:"), "{err}");
}

#[test]
fn an_unknown_key_in_json_is_rejected() {
    let json = std::fs::read_to_string(data("small.json"))
        .unwrap()
        .replace("\"radius\": 0.05", "\"radius\": 0.05, \"colour\": 1");
    let output = lbcs(&["check", p(&scenario_file("unknown.json", &json))]);
    assert_exit(&output, 1);
    assert!(stderr(&output).contains("colour"));
}

#[test]
fn a_file_without_a_known_extension_is_an_input_error() {
    let output = lbcs(&["check", p(&scenario_file("scenario.yaml", SMALL))]);
    assert_exit(&output, 1);
    assert_clean_error(&output);
    assert!(stderr(&output).contains(".toml or .json"));
}

#[test]
fn a_file_far_larger_than_any_scenario_is_refused_unread() {
    let huge = format!("{SMALL}#{}\n", " ".repeat(17 << 20));
    let output = lbcs(&["check", p(&scenario_file("huge.toml", &huge))]);
    assert_exit(&output, 1);
    assert_clean_error(&output);
    assert!(
        stderr(&output).contains("larger than 16 MiB"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn a_list_where_a_table_belongs_names_the_field() {
    let toml = SMALL
        .replace("[target]\na = 1.2\nb = 1.2\nradius = 0.05\n", "")
        .replace(
            "name = \"small\"",
            "name = \"small\"\ntarget = [1.2, 1.2, 0.05]",
        );
    let output = lbcs(&["check", p(&scenario_file("list.toml", &toml))]);
    assert_exit(&output, 1);
    let err = stderr(&output);
    assert!(
        err.contains("field `target`") && err.contains("list.toml:3:"),
        "{err}"
    );

    let json = std::fs::read_to_string(data("small.json"))
        .unwrap()
        .replace(
            "{\"base\": 1.0, \"r_max\": [1.0, 1.0]}",
            "[1.0, [1.0, 1.0]]",
        );
    let output = lbcs(&["check", p(&scenario_file("list.json", &json))]);
    assert_exit(&output, 1);
    let err = stderr(&output);
    assert!(
        err.contains("field `arm`") && err.contains("list.json:3:"),
        "{err}"
    );
}

#[test]
fn a_duplicate_toml_key_is_named_with_its_table() {
    let toml = SMALL.replace("mu = 0.05", "mu = 0.05\nmu = 0.06");
    let output = lbcs(&["check", p(&scenario_file("dup.toml", &toml))]);
    assert_exit(&output, 1);
    let err = stderr(&output);
    assert!(err.contains("duplicate key `mu` in `[gains]`"), "{err}");
}

#[test]
fn a_byte_order_mark_is_ignored_in_both_formats() {
    let json = std::fs::read_to_string(data("small.json")).unwrap();
    for (name, text) in [("bom.toml", SMALL.to_string()), ("bom.json", json)] {
        let plain = stdout(&lbcs(&["eval", p(&scenario_file(name, &text))]));
        let marked = format!("\u{feff}{text}");
        let output = lbcs(&["eval", p(&scenario_file(name, &marked))]);
        assert_exit(&output, 0);
        assert_eq!(stdout(&output), plain, "{name}");
    }
}

#[test]
fn a_missing_file_is_an_error() {
    let output = lbcs(&["check", "/nonexistent/lbcs.toml"]);
    assert_exit(&output, 1);
    assert_clean_error(&output);
}

#[test]
fn a_single_gain_applies_to_every_link() {
    let listed = SMALL.replace("gamma = 0.001", "gamma = [0.001, 0.001]");
    let a = stdout(&lbcs(&["eval", p(&data("small.toml"))]));
    let b = stdout(&lbcs(&["eval", p(&scenario_file("listed.toml", &listed))]));
    assert!(!a.is_empty());
    assert_eq!(a, b);
}

#[test]
fn a_gain_list_of_the_wrong_length_names_the_field() {
    let path = scenario_file(
        "short.toml",
        &SMALL.replace("phi = [0.05, 0.04]", "phi = [0.05]"),
    );
    let output = lbcs(&["check", p(&path)]);
    assert_exit(&output, 1);
    assert!(stdout(&output).contains("gains.phi"), "{}", stdout(&output));
}

// ---- eval ----

fn eval_json(args: &[&str]) -> serde_json::Value {
    let output = lbcs(args);
    assert_exit(&output, 0);
    serde_json::from_str(&stdout(&output)).unwrap()
}

#[test]
fn eval_reports_the_controller_at_the_initial_state() {
    let v = eval_json(&["eval", p(&data("small.toml"))]);
    for key in [
        "L",
        "dL_dtheta",
        "dL_dr",
        "omega",
        "v",
        "l_dot",
        "x",
        "y",
        "obstacles",
    ] {
        assert!(!v[key].is_null(), "missing {key}: {v}");
    }
    assert_eq!(v["x"], 2.0);
    assert!(v["l_dot"].as_f64().unwrap() < 0.0);
    let omega = v["omega"].as_f64().unwrap();
    let d_theta = v["dL_dtheta"].as_f64().unwrap();
    assert!((omega + 0.05 * d_theta).abs() < 1e-12);
    let obstacle = &v["obstacles"][0];
    assert!(obstacle["W"].as_f64().unwrap() > 0.0);
    assert_eq!(obstacle["regime"], "interior");
}

/// `small.toml` with two waypoints, the first around its start: a run switches past it at once.
const SMALL_WITH_WAYPOINTS: &str = "[[waypoints]]\na = 2.0\nb = 0.05\nradius = 0.1\n\
                                    [[waypoints]]\na = 1.5\nb = 0.8\nradius = 0.1\n";

/// With waypoints, `eval` evaluates the `L` of the leg a run from the state drives on, the same
/// `L` as the run's first row, and says which; `--leg` and a line's `"leg"` choose another.
#[test]
fn eval_with_waypoints_evaluates_the_leg_a_run_drives_on() {
    let file = scenario_file("legs.toml", &(SMALL.to_owned() + SMALL_WITH_WAYPOINTS));
    let v = eval_json(&["eval", p(&file)]);
    assert_eq!(v["leg"]["index"], 1, "{v}");
    assert_eq!(v["leg"]["to"], "waypoints[1]", "{v}");
    let out = temp_dir("legs-run");
    assert_exit(
        &lbcs(&["simulate", p(&file), "--out", p(&out), "--force"]),
        0,
    );
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let (header, first) = (csv.lines().next().unwrap(), csv.lines().nth(1).unwrap());
    let column = |name: &str| header.split(',').position(|c| c == name).unwrap();
    let first: Vec<&str> = first.split(',').collect();
    let recorded: f64 = first[column("L")].parse().unwrap();
    assert_eq!(v["L"].as_f64().unwrap(), recorded, "{v}");
    assert_eq!(first[column("leg")], "1");

    let scenario: lbcs::Scenario =
        toml::from_str(&std::fs::read_to_string(&file).unwrap()).expect("a scenario");
    let (theta, r) = (scenario.initial.theta, scenario.initial.r.clone());
    for leg in 0..3 {
        let target = *scenario.route().nth(leg).unwrap();
        let want = scenario
            .leg(target)
            .controller()
            .unwrap()
            .control(theta, &r)
            .unwrap();
        let v = eval_json(&["eval", p(&file), "--leg", &leg.to_string()]);
        assert_eq!(v["leg"]["index"], leg, "{v}");
        assert_eq!(
            v["L"].as_f64().unwrap(),
            want.scalars.value,
            "leg {leg}: {v}"
        );
        assert_eq!(
            v["omega"].as_f64().unwrap(),
            want.scalars.omega,
            "leg {leg}: {v}"
        );
    }
    let output = lbcs(&["eval", p(&file), "--leg", "3"]);
    assert_exit(&output, 1);
    assert!(stderr(&output).contains("--leg 3: the route has legs 0 to 2"));

    let lines = "{\"theta\":0,\"r\":[0.5,0.5],\"leg\":0}\n{\"theta\":0,\"r\":[0.5,0.5]}\n\
                 {\"theta\":0,\"r\":[0.5,0.5],\"leg\":9}\n";
    let output = with_stdin(command(&["eval", p(&file), "--stdin", "--leg", "2"]), lines);
    let answers: Vec<serde_json::Value> = (stdout(&output).lines())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(answers[0]["leg"]["index"], 0);
    assert_eq!(answers[1]["leg"]["index"], 2, "--leg is the lines' default");
    assert_eq!(answers[2]["error"]["kind"], "leg");
}

/// Without waypoints there is one leg, 0, and nothing to name.
#[test]
fn eval_without_waypoints_has_one_leg() {
    let v = eval_json(&["eval", p(&data("small.toml")), "--leg", "0"]);
    assert!(v.get("leg").is_none(), "{v}");
    let output = lbcs(&["eval", p(&data("small.toml")), "--leg", "1"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("no waypoints"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn eval_at_a_given_state_reports_each_lambda_regime() {
    // Arm along +y: the obstacle at (1.9, 0.7) is behind the segment's base → clamp1.
    let v = eval_json(&[
        "eval",
        p(&data("small.toml")),
        "--theta",
        "1.5",
        "--r",
        "0.2,0.2",
    ]);
    assert_eq!(v["r"], serde_json::json!([0.2, 0.2]));
    assert_eq!(v["obstacles"][0]["regime"], "clamp1");
    // Arm short and pointing at the obstacle, far from it → the end effector is closest: clamp0.
    let theta = (0.7f64).atan2(1.9).to_string();
    // (Options in any order: `--r` takes one comma-separated value, not the arguments after it.)
    let v = eval_json(&[
        "eval",
        "--r",
        "0.1,0.1",
        "--theta",
        &theta,
        p(&data("small.toml")),
    ]);
    assert_eq!(v["r"], serde_json::json!([0.1, 0.1]));
    assert_eq!(v["obstacles"][0]["regime"], "clamp0");
}

#[test]
fn eval_inside_an_obstacle_names_the_barrier() {
    // θ = atan2(0.7, 1.9) points the arm through the obstacle's centre.
    let theta = (0.7f64).atan2(1.9).to_string();
    let output = lbcs(&[
        "eval",
        p(&data("small.toml")),
        "--theta",
        &theta,
        "--r",
        "0.5,0.5",
    ]);
    assert_exit(&output, 1);
    assert_clean_error(&output);
    assert!(
        stderr(&output).contains("obstacle 0"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn eval_beyond_a_link_limit_names_the_barrier() {
    // Inside the domain, a hair's breadth from a barrier, the gradient overflows: that state
    // is not called outside the domain.
    for (r, reason, outside) in [
        ("1.5,0.5", "extension barrier", true),
        ("-0.1,0.5", "retraction barrier", true),
        ("1e-300,0.5", "is not evaluable in f64", false),
    ] {
        let output = lbcs(&["eval", p(&data("small.toml")), "--theta", "2", "--r", r]);
        assert_exit(&output, 1);
        let text = stderr(&output);
        assert!(text.contains(reason), "{text}");
        assert_eq!(text.contains("outside the domain"), outside, "{text}");
    }
}

#[test]
fn eval_with_the_wrong_number_of_links_is_an_error() {
    let output = lbcs(&["eval", p(&data("small.toml")), "--theta", "2", "--r", "0.5"]);
    assert_exit(&output, 1);
    assert!(stderr(&output).contains("2 links"), "{}", stderr(&output));
}

#[test]
fn eval_stdin_answers_one_line_per_state() {
    let input = "{\"theta\": 0.0, \"r\": [0.5, 0.5]}\n{\"theta\": 1.0, \"r\": [0.4, 0.3]}\n";
    let output = with_stdin(command(&["eval", p(&data("small.toml")), "--stdin"]), input);
    assert_exit(&output, 0);
    let text = stdout(&output);
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[1]["theta"], 1.0);
    // The same numbers as the one-shot form.
    let single = eval_json(&["eval", p(&data("small.toml"))]);
    assert_eq!(lines[0]["L"], single["L"]);
}

#[test]
fn eval_stdin_answers_a_bad_line_with_an_error_and_goes_on() {
    let input = "{\"theta\": 0.0, \"r\": [0.5, 0.5]}\n{\"theta\": 0.0}\n{\"theta\": 0.1, \"r\": [0.5, 0.5]}\n";
    let output = with_stdin(command(&["eval", p(&data("small.toml")), "--stdin"]), input);
    assert_exit(&output, 1);
    let lines: Vec<serde_json::Value> = stdout(&output)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[1]["error"]["kind"], "parse");
    assert!(lines[2]["L"].is_number());
}

#[test]
fn eval_without_a_scenario_is_a_usage_error() {
    assert_exit(&lbcs(&["eval"]), 2);
}

#[test]
fn eval_with_a_malformed_state_is_a_usage_error() {
    assert_exit(&lbcs(&["eval", p(&data("small.toml")), "--r", "a,b"]), 2);
}

// ---- codegen ----

#[test]
fn codegen_prints_the_kernel_exactly_as_the_generator_does() {
    let output = lbcs(&["codegen", "--n", "2"]);
    assert_exit(&output, 0);
    let expected =
        lbcs_codegen::link_kernels(2, &lbcs_codegen::Options::from_env().unwrap()).unwrap();
    assert_eq!(stdout(&output), expected);
}

#[test]
fn codegen_stats_adds_op_counts() {
    let output = lbcs(&["codegen", "--n", "2", "--stats"]);
    assert_exit(&output, 0);
    let text = stdout(&output);
    assert!(text.contains("Op counts"), "{text}");
    assert!(text.contains("total"), "{text}");
}

#[test]
fn codegen_obstacles_prints_the_obstacle_kernels() {
    let output = lbcs(&["codegen", "--obstacles"]);
    assert_exit(&output, 0);
    assert_eq!(
        stdout(&output),
        lbcs_codegen::obstacle_kernels(&lbcs_codegen::Options::from_env().unwrap()).unwrap()
    );
}

#[test]
fn codegen_follows_lbcs_trig_like_build_rs() {
    let run = |trig: &std::ffi::OsStr| {
        command(&["codegen", "--n", "1"])
            .env("LBCS_TRIG", trig)
            .output()
            .expect("run lbcs")
    };
    let library = run("library".as_ref());
    assert_exit(&library, 0);
    assert!(String::from_utf8_lossy(&library.stdout).contains("= theta.sin_cos();"));
    let polynomial = run("polynomial".as_ref());
    assert!(
        String::from_utf8_lossy(&polynomial.stdout).contains("= theta.polynomial_quarter_turn();")
    );
    // Not UTF-8 is as unknown as a misspelling: not the default.
    use std::os::unix::ffi::OsStrExt as _;
    for trig in ["fast".as_ref(), std::ffi::OsStr::from_bytes(b"\xff")] {
        let unknown = run(trig);
        assert_exit(&unknown, 1);
        assert_clean_error(&unknown);
        assert!(String::from_utf8_lossy(&unknown.stderr).contains("LBCS_TRIG"));
    }
}

#[test]
fn codegen_rejects_zero_links_and_missing_n() {
    let output = lbcs(&["codegen", "--n", "0"]);
    assert_exit(&output, 2);
    assert_clean_error(&output);
    assert_exit(&lbcs(&["codegen"]), 2);
}

#[test]
fn codegen_caps_n_and_says_how() {
    assert_exit(&lbcs(&["codegen", "--n", "256"]), 0);
    assert_exit(&lbcs(&["codegen", "--n", "64", "--hessian"]), 0);
    // Every --n outside the range is the same usage error, however far outside.
    for n in ["257", "100000", "99999999999999999999", "0", "-1"] {
        let output = lbcs(&["codegen", "--n", n]);
        assert_exit(&output, 2);
        assert_clean_error(&output);
        let err = stderr(&output);
        assert!(err.contains("from 1 to 256"), "{err}");
        assert!(stdout(&output).is_empty());
    }
    let output = lbcs(&["codegen", "--n", "65", "--hessian"]);
    assert_exit(&output, 2);
    assert!(stderr(&output).contains("--n 64 or fewer"));
    let help = stdout(&lbcs(&["codegen", "--help"]));
    assert!(help.contains("1 to 256 (1 to 64 with --hessian)"), "{help}");
}

// ---- scenarios ----

#[test]
fn scenarios_lists_the_builtins() {
    let output = lbcs(&["scenarios"]);
    assert_exit(&output, 0);
    let text = stdout(&output);
    assert!(
        text.contains("paper-rp3") && text.contains("paper-rp4"),
        "{text}"
    );
}

#[test]
fn scenarios_show_round_trips_through_a_file() {
    for name in ["paper-rp3", "paper-rp4"] {
        let output = lbcs(&["scenarios", "--show", name]);
        assert_exit(&output, 0);
        let path = scenario_file(&format!("{name}.toml"), &stdout(&output));
        // Same scenario: the same evaluation as the built-in itself, bit for bit.
        let from_file = eval_json(&["eval", p(&path)]);
        let builtin = eval_json(&["eval", "--builtin", name]);
        assert_eq!(from_file, builtin, "{name}");
        assert_exit(&lbcs(&["check", p(&path)]), 0);
    }
}

#[test]
fn scenarios_show_unknown_is_a_usage_error() {
    let output = lbcs(&["scenarios", "--show", "paper-rp9"]);
    assert_exit(&output, 2);
    assert_clean_error(&output);
}

// ---- check ----

#[test]
fn check_accepts_a_valid_file() {
    let output = lbcs(&["check", p(&data("small.toml"))]);
    assert_exit(&output, 0);
    assert!(stdout(&output).contains("valid"));
}

#[test]
fn check_prints_every_error_and_fails() {
    let bad = SMALL
        .replace("a = 1.2\nb = 1.2", "a = 5.0\nb = 5.0")
        .replace("oy = 0.7", "oy = 0.0");
    let output = lbcs(&["check", p(&scenario_file("bad.toml", &bad))]);
    assert_exit(&output, 1);
    let text = stdout(&output);
    // The unreachable target is a warning; the start inside an obstacle is the error.
    assert!(text.contains("warning: target"), "{text}");
    assert!(text.contains("error: obstacles[0]"), "{text}");
}

/// A name's control characters are shown escaped: a newline in it cannot forge a message's line.
#[test]
fn a_scenario_name_cannot_forge_a_line() {
    let forged = SMALL.replacen(
        "name = \"small\"",
        "name = \"x\\nlbcs: error: forged\\u001b[2J\\u202e\"",
        1,
    );
    let valid = scenario_file("forged.toml", &forged);
    let invalid = scenario_file(
        "forged-bad.toml",
        &forged.replacen("mu = 0.05", "mu = -1", 1),
    );
    for path in [&valid, &invalid] {
        let output = lbcs(&["check", p(path)]);
        let text = format!("{}{}", stdout(&output), stderr(&output));
        assert!(
            text.contains("x\\nlbcs: error: forged\\u{1b}[2J\\u{202e}"),
            "{text}"
        );
        assert!(!text.contains('\u{202e}'), "{text}");
        assert!(
            !text
                .lines()
                .any(|line| line.starts_with("lbcs: error: forged")),
            "{text}"
        );
        assert!(!text.contains('\u{1b}'), "{text}");
    }
}

#[test]
fn check_prints_warnings_without_failing() {
    // An obstacle on the line of sight from the base to the target, clear of the start pose.
    let blocked = SMALL.replace("ox = 1.9\noy = 0.7", "ox = 0.9\noy = 0.9");
    let output = lbcs(&["check", p(&scenario_file("blocked.toml", &blocked))]);
    assert_exit(&output, 0);
    assert!(
        stdout(&output).contains("warning: obstacles[0] blocks the line of sight"),
        "{}",
        stdout(&output)
    );
}

#[test]
fn check_reports_a_bad_number_by_field() {
    let path = scenario_file("neg.toml", &SMALL.replace("alpha = 0.5", "alpha = -0.5"));
    let output = lbcs(&["check", p(&path)]);
    assert_exit(&output, 1);
    assert!(
        stdout(&output).contains("gains.alpha"),
        "{}",
        stdout(&output)
    );
}

// ---- conventions ----

#[test]
fn every_subcommand_help_has_an_example() {
    for command in ["simulate", "eval", "codegen", "scenarios", "check"] {
        let output = lbcs(&[command, "--help"]);
        assert_exit(&output, 0);
        let text = stdout(&output);
        assert!(
            text.contains("Examples:") && text.contains(&format!("lbcs {command}")),
            "{command}: {text}"
        );
    }
}

#[test]
fn an_unknown_subcommand_or_flag_is_a_usage_error() {
    assert_exit(&lbcs(&["frobnicate"]), 2);
    assert_exit(&lbcs(&["check", "--frob"]), 2);
}

#[test]
fn the_readme_example_is_a_valid_scenario() {
    let readme = include_str!("../../README.md");
    let example = readme
        .split("```toml\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("a TOML example in the README");
    let output = lbcs(&["check", p(&scenario_file("readme.toml", example))]);
    assert_exit(&output, 0);
}

#[test]
fn no_subcommand_simulates_the_default_builtin_into_out() {
    // paper-rp3 with the default integrator is a few thousand evaluations: fast enough here.
    let dir = temp_dir("default");
    let output = command(&[]).current_dir(&dir).output().unwrap();
    assert_exit(&output, 0);
    assert!(stdout(&output).contains("paper-rp3"));
    assert!(stdout(&output).contains("reconstructed"));
    assert!(dir.join("out/arm.svg").is_file());
}

// ---- standard output ----

/// A reader that goes away (`lbcs … | head`) ends the output quietly: no panic, the command's own
/// exit code. The kernel source for 256 links (330 KB) outgrows the pipe's buffer, so the child
/// writes into the closed pipe whatever the timing.
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    let mut child = command(&["codegen", "--n", "256"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let output = child.wait_with_output().unwrap();
    assert_exit(&output, 0);
    assert_eq!(stderr(&output), "");
}

/// Any other failure to write is an error with exit 1, not a panic and not silent.
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_behind_stdout_is_an_error() {
    let full = std::fs::File::create("/dev/full").unwrap();
    let output = command(&["scenarios", "--show", "paper-rp3"])
        .stdout(full)
        .output()
        .unwrap();
    assert_exit(&output, 1);
    assert_clean_error(&output);
    assert!(stderr(&output).contains("cannot write to standard output"));
}

/// A scenario name with an escape sequence, a bell and a C1 CSI reaches the terminal escaped (in
/// the summary, `check`'s verdict and an error), and summary.json keeps it as written.
#[test]
fn control_characters_from_a_file_are_escaped_on_the_terminal() {
    let raw = "evil\u{1b}]0;owned\u{7}\u{9b}31m";
    let named = SMALL.replace(
        "name = \"small\"",
        r#"name = "evil\u001b]0;owned\u0007\u009b31m""#,
    );
    assert!(named.contains("evil"));
    let invalid = named.replace("base = 1.0", "base = -1.0");
    let file = scenario_file("evil.toml", &named);
    let bad = scenario_file("evil-bad.toml", &invalid);
    let out = temp_dir("evil-out").join("out");
    let outputs = [
        lbcs(&["check", p(&file)]),
        lbcs(&["check", p(&bad)]),
        command(&["simulate", p(&file), "--out", p(&out)])
            .output()
            .unwrap(),
    ];
    for output in &outputs {
        let text = stdout(output) + &stderr(output);
        assert!(text.contains(r"evil\u{1b}]0;owned\u{7}\u{9b}31m"), "{text}");
        assert!(
            !text
                .chars()
                .any(|c| c.is_control() && c != '\n' && c != '\t'),
            "{text:?}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario_name"], raw);
}
