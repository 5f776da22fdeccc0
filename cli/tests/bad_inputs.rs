//! A table of bad scenario files and command lines: each one's exit code, and the field or the
//! `file:line:` position its message names.

mod common;

use common::{lbcs, stderr, stdout, temp_dir};

const SMALL: &str = include_str!("data/small.toml");
const SMALL_JSON: &str = include_str!("data/small.json");

/// One bad file: its name and extension, its text, the exit code of `lbcs check` and what the
/// message must contain (`@` stands for the file's name, so `@:20:` is a position).
struct Case {
    name: &'static str,
    ext: &'static str,
    text: String,
    code: i32,
    expect: &'static [&'static str],
}

/// `small.toml` with `from` replaced by `to`.
fn toml(
    name: &'static str,
    from: &str,
    to: &str,
    code: i32,
    expect: &'static [&'static str],
) -> Case {
    assert!(
        SMALL.contains(from),
        "{name}: `{from}` is not in small.toml"
    );
    Case {
        name,
        ext: "toml",
        text: SMALL.replacen(from, to, 1),
        code,
        expect,
    }
}

/// `small.json` with `from` replaced by `to`.
fn json(
    name: &'static str,
    from: &str,
    to: &str,
    code: i32,
    expect: &'static [&'static str],
) -> Case {
    assert!(
        SMALL_JSON.contains(from),
        "{name}: `{from}` is not in small.json"
    );
    Case {
        name,
        ext: "json",
        text: SMALL_JSON.replacen(from, to, 1),
        code,
        expect,
    }
}

fn raw(
    name: &'static str,
    ext: &'static str,
    text: &str,
    code: i32,
    expect: &'static [&'static str],
) -> Case {
    Case {
        name,
        ext,
        text: text.to_string(),
        code,
        expect,
    }
}

const TARGET: &str = "[target]\na = 1.2\nb = 1.2\nradius = 0.05\n";
const ARM: &str = "[arm]\nbase = 1.0\nr_max = [1.0, 1.0]\n";
const OBSTACLE: &str = "[[obstacles]]\nox = 1.9\noy = 0.7\nro = 0.2\nbeta = 0.01\n";
const SIMULATION: &str =
    "[simulation]\nintegrator = \"rk4\"\nstep = 0.25\nt_final = 300.0\nrecord_every = 1.0\n";
const NAME: &str = "name = \"small\"";

/// small.toml without the table `table`, and with `line` after its name instead.
fn toml_inline(
    name: &'static str,
    table: &str,
    line: &str,
    expect: &'static [&'static str],
) -> Case {
    let text = SMALL
        .replacen(table, "", 1)
        .replacen(NAME, &format!("{NAME}\n{line}"), 1);
    Case {
        name,
        ext: "toml",
        text,
        code: 1,
        expect,
    }
}

fn file_cases() -> Vec<Case> {
    vec![
        // TOML syntax: a position.
        toml("syntax-eq", "mu = 0.05", "mu = = 0.05", 1, &["@:20:"]),
        toml("unclosed-string", NAME, "name = \"small", 1, &["@:2:"]),
        toml(
            "unclosed-array",
            "r_max = [1.0, 1.0]",
            "r_max = [1.0, 1.0",
            1,
            &["@:9:"],
        ),
        toml("unclosed-header", "[arm]", "[arm", 1, &["@:5:"]),
        toml(
            "truncated",
            "phi = [0.05, 0.04]",
            "phi = [0.05,",
            1,
            &["@:26:"],
        ),
        raw("empty", "toml", "", 1, &["@:1:", "missing field `arm`"]),
        raw("binary", "toml", "\u{0}\u{1}binary", 1, &["@:1:"]),
        raw(
            "cut-in-gains",
            "toml",
            &SMALL[..SMALL.find("[gains]").unwrap() + 12],
            1,
            &["@:19:"],
        ),
        // Duplicates: the key's name and its table.
        toml(
            "duplicate-key",
            "mu = 0.05",
            "mu = 0.05\nmu = 0.06",
            1,
            &["@:21:", "`mu` in `[gains]`"],
        ),
        toml(
            "duplicate-key-spaced",
            "alpha = 0.5",
            "alpha = 0.5\n  alpha   =   0.7",
            1,
            &["@:20:", "`alpha` in `[gains]`"],
        ),
        toml(
            "duplicate-top-key",
            NAME,
            "name = \"small\"\nname = \"again\"",
            1,
            &["@:3:", "`name`"],
        ),
        toml(
            "duplicate-table",
            "[[obstacles]]",
            "[gains]\nalpha = 1.0\n\n[[obstacles]]",
            1,
            &["`[gains]` is defined twice"],
        ),
        toml(
            "duplicate-obstacle-key",
            "beta = 0.01",
            "beta = 0.01\nbeta = 0.02",
            1,
            &["`beta` in `[[obstacles]]`"],
        ),
        // Unknown and missing fields.
        toml(
            "unknown-top",
            NAME,
            "name = \"small\"\ncolour = \"red\"",
            1,
            &["@:3:", "`colour`"],
        ),
        toml(
            "unknown-arm",
            "base = 1.0",
            "base = 1.0\nlength = 2.0",
            1,
            &["@:7:", "field `arm.length`"],
        ),
        toml(
            "unknown-simulation",
            "step = 0.25",
            "step = 0.25\nstepp = 1",
            1,
            &["@:34:", "field `simulation.stepp`"],
        ),
        toml(
            "unknown-obstacle",
            "beta = 0.01",
            "beta = 0.01\ngamma = 1",
            1,
            &["@:30:", "field `obstacles[0].gamma`"],
        ),
        toml("missing-arm", ARM, "", 1, &["@:1:", "missing field `arm`"]),
        toml(
            "missing-base",
            "base = 1.0\n",
            "",
            1,
            &["@:5:", "`base`", "field `arm`"],
        ),
        toml(
            "missing-r-max",
            "r_max = [1.0, 1.0]\n",
            "",
            1,
            &["@:5:", "`r_max`", "field `arm`"],
        ),
        toml(
            "missing-target-a",
            "a = 1.2\n",
            "",
            1,
            &["`a`", "field `target`"],
        ),
        toml(
            "missing-phi",
            "phi = [0.05, 0.04]\n",
            "",
            1,
            &["`phi`", "field `gains`"],
        ),
        toml(
            "missing-theta",
            "theta = 0.0\n",
            "",
            1,
            &["`theta`", "field `initial`"],
        ),
        // Wrong types.
        toml(
            "string-mu",
            "mu = 0.05",
            "mu = \"fast\"",
            1,
            &["@:20:", "field `gains.mu`"],
        ),
        toml(
            "bool-alpha",
            "alpha = 0.5",
            "alpha = true",
            1,
            &["@:19:", "field `gains.alpha`"],
        ),
        toml(
            "string-in-list",
            "r_max = [1.0, 1.0]",
            "r_max = [1.0, \"x\"]",
            1,
            &["@:7:", "field `arm.r_max[1]`"],
        ),
        toml(
            "nested-list",
            "r_max = [1.0, 1.0]",
            "r_max = [[1.0], 1.0]",
            1,
            &["@:7:", "field `arm.r_max[0]`"],
        ),
        toml(
            "gamma-table",
            "gamma = 0.001",
            "gamma = { a = 1 }",
            1,
            &["@:21:", "field `gains.gamma`"],
        ),
        toml(
            "huge-integer",
            "base = 1.0",
            "base = 99999999999999999999999",
            1,
            &["@:6:", "field `arm.base`"],
        ),
        toml(
            "bad-coverage",
            "coverage = \"prismatic\"",
            "coverage = \"everything\"",
            1,
            &["@:3:", "field `coverage`"],
        ),
        toml(
            "bad-integrator",
            "integrator = \"rk4\"",
            "integrator = \"euler\"",
            1,
            &["@:32:", "field `simulation.integrator`"],
        ),
        toml(
            "negative-max-steps",
            "t_final = 300.0",
            "t_final = 300.0\nmax_steps = -5",
            1,
            &["@:35:", "field `simulation.max_steps`"],
        ),
        toml(
            "fractional-max-steps",
            "t_final = 300.0",
            "t_final = 300.0\nmax_steps = 1.5",
            1,
            &["@:35:", "field `simulation.max_steps`"],
        ),
        toml(
            "string-bool",
            "t_final = 300.0",
            "t_final = 300.0\ncontinue_after_arrival = \"yes\"",
            1,
            &["@:35:", "field `simulation.continue_after_arrival`"],
        ),
        // A list or a number where a table belongs.
        toml_inline(
            "target-as-list",
            TARGET,
            "target = [1.2, 1.2, 0.05]",
            &["@:3:", "field `target`"],
        ),
        toml_inline(
            "arm-as-list",
            ARM,
            "arm = [1.0, [1.0, 1.0]]",
            &["@:3:", "field `arm`"],
        ),
        toml_inline("arm-as-number", ARM, "arm = 4.0", &["@:3:", "field `arm`"]),
        toml_inline(
            "obstacle-as-list",
            OBSTACLE,
            "obstacles = [[1.9, 0.7, 0.2, 0.01]]",
            &["@:3:", "field `obstacles[0]`"],
        ),
        toml_inline(
            "simulation-as-list",
            SIMULATION,
            "simulation = [1, 2]",
            &["@:3:", "field `simulation`"],
        ),
        // Numbers the library rejects: the field.
        toml(
            "nan-alpha",
            "alpha = 0.5",
            "alpha = nan",
            1,
            &["gains.alpha"],
        ),
        toml("inf-base", "base = 1.0", "base = inf", 1, &["arm.base"]),
        toml(
            "negative-alpha",
            "alpha = 0.5",
            "alpha = -0.5",
            1,
            &["gains.alpha"],
        ),
        toml("zero-mu", "mu = 0.05", "mu = 0.0", 1, &["gains.mu"]),
        toml(
            "negative-radius",
            "radius = 0.05",
            "radius = -0.05",
            1,
            &["target.radius"],
        ),
        toml(
            "negative-ro",
            "ro = 0.2",
            "ro = -0.2",
            1,
            &["obstacles[0].ro"],
        ),
        toml(
            "negative-beta",
            "beta = 0.01",
            "beta = -0.01",
            1,
            &["obstacles[0].beta"],
        ),
        toml("nan-ox", "ox = 1.9", "ox = nan", 1, &["obstacles[0].ox"]),
        toml(
            "nan-theta",
            "theta = 0.0",
            "theta = nan",
            1,
            &["initial.theta"],
        ),
        toml(
            "negative-r-max",
            "r_max = [1.0, 1.0]",
            "r_max = [1.0, -1.0]",
            1,
            &["r_max"],
        ),
        toml(
            "no-links",
            "r_max = [1.0, 1.0]",
            "r_max = []",
            1,
            &["n = 0"],
        ),
        toml(
            "r-beyond-limit",
            "r = [0.5, 0.5]",
            "r = [0.5, 1.5]",
            1,
            &["initial.r[1]"],
        ),
        toml(
            "r-at-zero",
            "r = [0.5, 0.5]",
            "r = [0.0, 0.5]",
            1,
            &["initial.r[0]"],
        ),
        toml(
            "r-too-short",
            "r = [0.5, 0.5]",
            "r = [0.5]",
            1,
            &["initial.r"],
        ),
        toml(
            "phi-too-short",
            "phi = [0.05, 0.04]",
            "phi = [0.05]",
            1,
            &["gains.phi"],
        ),
        toml(
            "upsilon-too-long",
            "upsilon = [0.001, 0.001]",
            "upsilon = [0.001, 0.001, 0.001]",
            1,
            &["gains.upsilon"],
        ),
        toml(
            "negative-gamma",
            "gamma = 0.001",
            "gamma = -0.001",
            1,
            &["gains.gamma"],
        ),
        toml("nan-target", "a = 1.2", "a = nan", 1, &["target.a"]),
        toml(
            "start-in-obstacle",
            "oy = 0.7",
            "oy = 0.0",
            1,
            &["obstacles[0]"],
        ),
        // Simulation settings.
        toml(
            "negative-step",
            "step = 0.25",
            "step = -1.0",
            1,
            &["simulation.step"],
        ),
        toml(
            "zero-step",
            "step = 0.25",
            "step = 0.0",
            1,
            &["simulation.step"],
        ),
        toml(
            "rk4-without-step",
            "step = 0.25\n",
            "",
            1,
            &["simulation.step"],
        ),
        toml(
            "rk4-with-rtol",
            "step = 0.25",
            "step = 0.25\nrtol = 1e-6",
            1,
            &["simulation.rtol"],
        ),
        toml(
            "dormand-prince-with-step",
            "integrator = \"rk4\"",
            "integrator = \"dormand_prince\"",
            1,
            &["simulation.step"],
        ),
        toml(
            "negative-t-final",
            "t_final = 300.0",
            "t_final = -1.0",
            1,
            &["simulation.t_final"],
        ),
        toml(
            "nan-t-final",
            "t_final = 300.0",
            "t_final = nan",
            1,
            &["simulation.t_final"],
        ),
        toml(
            "negative-record-every",
            "record_every = 1.0",
            "record_every = -1.0",
            1,
            &["simulation.record_every"],
        ),
        toml(
            "zero-max-steps",
            "t_final = 300.0",
            "t_final = 300.0\nmax_steps = 0",
            1,
            &["simulation.max_steps"],
        ),
        toml(
            "negative-converged-value",
            "t_final = 300.0",
            "t_final = 300.0\nconverged_value = -1.0",
            1,
            &["simulation.converged_value"],
        ),
        // JSON.
        json(
            "trailing-comma",
            "\"radius\": 0.05}",
            "\"radius\": 0.05,}",
            1,
            &["@:5:", "field `target`"],
        ),
        raw(
            "unclosed",
            "json",
            SMALL_JSON.trim_end().trim_end_matches('}'),
            1,
            &["@:9:1:"],
        ),
        raw("empty", "json", "", 1, &["@:1:1:"]),
        raw(
            "top-level-list",
            "json",
            "[1, 2, 3]",
            1,
            &["@:1:", "not a list"],
        ),
        raw("top-level-number", "json", "42", 1, &["@:1:", "a table"]),
        json(
            "arm-as-list",
            "{\"base\": 1.0, \"r_max\": [1.0, 1.0]}",
            "[1.0, [1.0, 1.0]]",
            1,
            &["@:3:", "field `arm`"],
        ),
        json(
            "obstacle-as-list",
            "[{\"ox\": 1.9, \"oy\": 0.7, \"ro\": 0.2, \"beta\": 0.01}]",
            "[[1.9, 0.7, 0.2, 0.01]]",
            1,
            &["@:7:", "field `obstacles[0]`"],
        ),
        json(
            "simulation-as-list",
            "{\"integrator\": \"rk4\", \"step\": 0.25, \"t_final\": 300.0, \"record_every\": 1.0}",
            "[0.25]",
            1,
            &["@:8:", "field `simulation`"],
        ),
        json(
            "string-ro",
            "\"ro\": 0.2",
            "\"ro\": \"big\"",
            1,
            &["@:7:", "field `obstacles[0].ro`"],
        ),
        json(
            "null-base",
            "\"base\": 1.0",
            "\"base\": null",
            1,
            &["@:3:", "field `arm.base`"],
        ),
        json(
            "unknown-key",
            "\"radius\": 0.05",
            "\"radius\": 0.05, \"colour\": 1",
            1,
            &["@:5:", "field `target.colour`"],
        ),
        json(
            "duplicate-key",
            "\"radius\": 0.05",
            "\"radius\": 0.05, \"radius\": 0.06",
            1,
            &["@:5:", "`radius`", "field `target`"],
        ),
        json(
            "missing-target",
            "  \"target\": {\"a\": 1.2, \"b\": 1.2, \"radius\": 0.05},\n",
            "",
            1,
            &["@:", "missing field `target`"],
        ),
        json(
            "trailing-text",
            "\"record_every\": 1.0}\n}",
            "\"record_every\": 1.0}\n}\n{}",
            1,
            &["@:10:"],
        ),
        json(
            "nan-literal",
            "\"alpha\": 0.5",
            "\"alpha\": NaN",
            1,
            &["@:6:", "field `gains.alpha`"],
        ),
        json(
            "out-of-range",
            "\"alpha\": 0.5",
            "\"alpha\": 1e999",
            1,
            &["@:6:", "field `gains.alpha`"],
        ),
        json(
            "gamma-object",
            "\"gamma\": 0.001",
            "\"gamma\": {\"all\": 0.001}",
            1,
            &["@:6:", "field `gains.gamma`"],
        ),
        json(
            "bad-integrator",
            "\"integrator\": \"rk4\"",
            "\"integrator\": \"rk5\"",
            1,
            &["@:8:", "field `simulation.integrator`"],
        ),
        json(
            "negative-alpha",
            "\"alpha\": 0.5",
            "\"alpha\": -0.5",
            1,
            &["gains.alpha"],
        ),
        raw(
            "comment",
            "json",
            &format!("// a comment\n{SMALL_JSON}"),
            1,
            &["@:1:1:"],
        ),
        // Every error of the file, the scenario's and the settings' alike, not the first.
        raw(
            "every-error",
            "toml",
            &SMALL
                .replacen("mu = 0.05", "mu = -1", 1)
                .replacen("ro = 0.2", "ro = 0", 1)
                .replacen(
                    SIMULATION,
                    "[simulation]\nrtol = 1\natol = 0\nt_final = -1\n",
                    1,
                ),
            1,
            &[
                "gains.mu",
                "obstacles[0].ro",
                "simulation.rtol = 1",
                "simulation.atol = 0",
                "simulation.t_final = -1",
                "(5 errors)",
            ],
        ),
        // Files that are not scenario files.
        raw("yaml", "yaml", SMALL, 1, &["@", ".toml or .json"]),
        raw("no-extension", "", SMALL, 1, &[".toml or .json"]),
    ]
}

/// Command lines: the arguments, the exit code and what the message names.
fn command_cases() -> Vec<(Vec<&'static str>, i32, &'static [&'static str])> {
    let small = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/small.toml");
    vec![
        (
            vec!["simulate", small, "--t-final", "-1"],
            1,
            &["simulation.t_final"][..],
        ),
        (
            vec!["simulate", small, "--step", "0"],
            1,
            &["simulation.step"],
        ),
        (
            vec!["simulate", small, "--record-every", "nan"],
            1,
            &["simulation.record_every"],
        ),
        (
            vec!["simulate", small, "--max-steps", "0"],
            1,
            &["simulation.max_steps"],
        ),
        (
            vec!["simulate", small, "--max-steps", "-3"],
            2,
            &["--max-steps"],
        ),
        (
            vec!["simulate", small, "--integrator", "rk4", "--rtol", "1e-8"],
            2,
            &["--rtol does not apply to --integrator rk4"],
        ),
        (
            vec![
                "simulate",
                small,
                "--integrator",
                "rk4",
                "--rtol",
                "1e-8",
                "--atol",
                "1e-9",
            ],
            2,
            &["--rtol, --atol do not apply to --integrator rk4"],
        ),
        (
            vec!["simulate", "--builtin", "paper-rp3", "--integrator", "rk4"],
            2,
            &["--integrator rk4 needs --step"],
        ),
        (
            vec!["simulate", small, "--integrator", "dp", "--step", "0.5"],
            2,
            &["--step does not apply to --integrator dormand_prince"],
        ),
        (
            vec![
                "sweep",
                "--axis",
                "target.a=3,4",
                "--integrator",
                "dp",
                "--step",
                "0.5",
            ],
            2,
            &["--step does not apply to --integrator dormand_prince"],
        ),
        (
            vec!["simulate", small, "--step", "-1e-3"],
            1,
            &["simulation.step = -0.001 must be positive"],
        ),
        (
            vec!["sweep", "--axis", "target.a=3,4", "--step", "-1"],
            1,
            &["simulation.step = -1 must be positive"],
        ),
        (
            vec!["simulate", "--builtin", "paper-rp9"],
            2,
            &["paper-rp9", "paper-rp3"],
        ),
        (
            vec!["simulate", small, "--builtin", "paper-rp3"],
            2,
            &["--builtin"],
        ),
        (
            vec!["check", "/nonexistent/lbcs.toml"],
            1,
            &["/nonexistent/lbcs.toml"],
        ),
        (vec!["check"], 2, &["--builtin"]),
        (vec!["eval", small, "--r", "1,2,3"], 1, &["3 link"]),
        (vec!["eval", small, "--r", "a,b"], 2, &["--r"]),
        // Given twice, the lists do not join into one state.
        (
            vec!["eval", small, "--r", "1", "--r", "2"],
            2,
            &["--r", "cannot be used multiple times"],
        ),
        (
            vec!["analyze", small, "--r", "1", "--r", "2"],
            2,
            &["--r", "cannot be used multiple times"],
        ),
        (vec!["eval", small, "--theta", "x"], 2, &["--theta"]),
        (
            vec!["codegen", "--n", "257"],
            2,
            &["'257' for '--n <N>'", "from 1 to 256"],
        ),
        (
            vec!["codegen", "--n", "99999999999999999999"],
            2,
            &["from 1 to 256"],
        ),
        (
            vec!["codegen", "--n", "65", "--hessian"],
            2,
            &["--n 65 --hessian", "1 to 64 links"],
        ),
        (vec!["codegen", "--n", "-1"], 2, &["--n"]),
        (vec!["codegen"], 2, &["--n"]),
        (vec!["scenarios", "--show", "nope"], 2, &["nope"]),
    ]
}

/// The exit code and everything `lbcs` printed.
fn run(args: &[&str]) -> (Option<i32>, String) {
    let output = lbcs(args);
    let text = format!("{}{}", stdout(&output), stderr(&output));
    (output.status.code(), text)
}

/// What is wrong with one run's answer, if anything.
fn judge(case: &str, got: (Option<i32>, String), code: i32, expect: &[String]) -> Option<String> {
    let (status, text) = got;
    let missing: Vec<&String> = expect
        .iter()
        .filter(|e| !text.contains(e.as_str()))
        .collect();
    let broken = text.contains("panicked") || !text.contains("error");
    (status != Some(code) || !missing.is_empty() || broken)
        .then(|| format!("{case}: exit {status:?} (want {code}), missing {missing:?}:\n{text}"))
}

#[test]
fn every_bad_input_fails_cleanly_and_names_its_field_or_position() {
    let dir = temp_dir("files");
    let files = file_cases();
    let commands = command_cases();
    assert!(files.len() + commands.len() >= 60);
    let mut failures = Vec::new();
    for case in &files {
        let file_name = if case.ext.is_empty() {
            case.name.to_string()
        } else {
            format!("{}.{}", case.name, case.ext)
        };
        let path = dir.join(&file_name);
        std::fs::write(&path, &case.text).unwrap();
        let expect: Vec<String> = case
            .expect
            .iter()
            .map(|e| e.replace('@', &file_name))
            .collect();
        let got = run(&["check", path.to_str().unwrap()]);
        failures.extend(judge(&file_name, got, case.code, &expect));
    }
    for (args, code, expect) in &commands {
        let expect: Vec<String> = expect.iter().map(|e| e.to_string()).collect();
        failures.extend(judge(&args.join(" "), run(args), *code, &expect));
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        files.len() + commands.len(),
        failures.join("\n")
    );
}
