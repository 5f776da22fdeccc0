//! `lbcs analyze`: a saddle, a local minimum checked against an independent Newton solve, a
//! target, a run that records nothing, and the errors.

mod common;

use std::path::PathBuf;

use approx::assert_abs_diff_eq;
use common::{assert_exit, lbcs, p, stderr, stdout, temp_dir};
use lbcs::{DynController, Model};
use nalgebra::{DMatrix, DVector};
use serde_json::Value;

/// Runs `lbcs` with `args`, which must succeed, and returns its stdout.
#[track_caller]
fn succeed(args: &[&str]) -> String {
    let output = lbcs(args);
    assert_exit(&output, 0);
    stdout(&output)
}

fn json(args: &[&str]) -> Value {
    serde_json::from_str(&succeed(args)).expect("JSON out")
}

fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// paper-rp3 as printed by `lbcs scenarios --show`, with the target moved to bearing 45°,
/// distance 6.6 from the base: the obstacle at (5.2, 2.1) stops the arm's sweep.
fn trapped_file() -> PathBuf {
    let text = succeed(&["scenarios", "--show", "paper-rp3"]);
    let along = 6.6 * std::f64::consts::FRAC_PI_4.cos();
    let moved = text
        .replace("a = 3.5\n", &format!("a = {along:?}\n"))
        .replace("b = 3.5\n", &format!("b = {along:?}\n"));
    assert_ne!(moved, text, "the target lines were found");
    let path = temp_dir("trapped").join("trapped.toml");
    std::fs::write(&path, moved).unwrap();
    path
}

/// Newton on `∇L = 0` with the library's num-dual gradient (`lbcs::reference`) and a
/// central-difference Jacobian of it: independent of the generated Hessian and of
/// `lbcs::analysis`. Stops when the step is at rounding level.
fn independent_newton(model: &Model<'_>, start: &[f64]) -> Vec<f64> {
    let gradient = |z: &[f64]| {
        let g = lbcs::reference::value_gradient(model, z[0], &z[1..]).unwrap();
        DVector::from_iterator(z.len(), g.gradient())
    };
    let mut z = DVector::from_column_slice(start);
    for _ in 0..50 {
        let m = z.len();
        let h = 1e-6;
        let jacobian = DMatrix::from_fn(m, m, |i, j| {
            let (mut plus, mut minus) = (z.clone(), z.clone());
            plus[j] += h;
            minus[j] -= h;
            (gradient(plus.as_slice())[i] - gradient(minus.as_slice())[i]) / (2.0 * h)
        });
        let step = jacobian.lu().solve(&gradient(z.as_slice())).unwrap();
        z -= &step;
        if step.amax() < 1e-15 {
            break;
        }
    }
    z.as_slice().to_vec()
}

#[test]
fn pointing_away_with_short_links_is_a_saddle() {
    let away = (3.5f64).atan2(3.5) + std::f64::consts::PI;
    let theta = format!("{away}");
    let args = [
        "analyze",
        "--builtin",
        "paper-rp3",
        "--theta",
        &theta,
        "--r",
        "0.3,0.3,0.3",
    ];
    let report = json(&[&args[..], &["--json"]].concat());
    assert_eq!(report["class"], "saddle", "{report}");
    assert_eq!(report["unstable_directions"], 1);
    let eigenvalues = numbers(&report["eigenvalues"]);
    assert_eq!(
        eigenvalues.iter().filter(|l| **l < 0.0).count(),
        1,
        "{eigenvalues:?}"
    );
    assert!(report["time_constant"].is_null());
    assert!(
        report["start_passes_basin_test"].is_null(),
        "only a minimum has a basin: {report}"
    );
    let text = succeed(&args);
    assert!(text.contains("saddle (1 unstable direction)"), "{text}");
    assert!(!text.contains("time constant"), "{text}");
}

#[test]
fn the_trapped_scenario_ends_at_a_verified_local_minimum() {
    let file = trapped_file();
    let file = file.to_str().unwrap();
    // By default Newton starts from the end of a simulation run.
    let report = json(&["analyze", file, "--json"]);
    assert_eq!(report["class"], "local-minimum", "{report}");
    assert_eq!(report["converged"], true);
    assert!(report["L"].as_f64().unwrap() > 0.0);
    let eigenvalues = numbers(&report["eigenvalues"]);
    assert!(eigenvalues.iter().all(|l| *l > 0.0), "{eigenvalues:?}");
    let rates = numbers(&report["rates"]);
    let time_constant = report["time_constant"].as_f64().unwrap();
    assert_abs_diff_eq!(
        time_constant,
        1.0 / rates[0],
        epsilon = 1e-6 * time_constant
    );
    assert_eq!(report["start_passes_basin_test"], true);
    // The test is evidence, and the text says so rather than claiming the basin.
    let text = succeed(&["analyze", file]);
    assert!(
        text.contains("basin test at the start: passed") && text.contains("evidence, not proof"),
        "{text}"
    );

    let point: Vec<f64> = std::iter::once(report["theta"].as_f64().unwrap())
        .chain(numbers(&report["r"]))
        .collect();
    let loaded = lbcs::builtin("paper-rp3").unwrap();
    let along = 6.6 * std::f64::consts::FRAC_PI_4.cos();
    let scenario = lbcs::Scenario {
        target: lbcs::Target {
            a: along,
            b: along,
            ..loaded.target
        },
        ..loaded
    };
    let controller = DynController::new(&scenario).unwrap();
    let exact = independent_newton(&controller.model(), &point);
    for (got, want) in point.iter().zip(&exact) {
        assert_abs_diff_eq!(*got, *want, epsilon = 1e-9);
    }
    let text = succeed(&["analyze", file]);
    assert!(text.contains("critical point: local-minimum"), "{text}");
    assert!(text.contains("time constant of the approach"), "{text}");
}

/// A run trapped on its way to a waypoint is trapped in that leg's `L`: the analysis of its end
/// state is of that leg (it was of the target's `L`, where the state is not critical).
#[test]
fn the_end_of_a_run_trapped_before_a_waypoint_is_analysed_on_its_leg() {
    let text = succeed(&["scenarios", "--show", "paper-rp3"]);
    let along = 6.6 * std::f64::consts::FRAC_PI_4.cos();
    let waypoint = format!("\n[[waypoints]]\na = {along:?}\nb = {along:?}\nradius = 0.1\n");
    let path = temp_dir("trapped-waypoint").join("waypoint.toml");
    std::fs::write(&path, text + &waypoint).unwrap();
    let report = json(&["analyze", path.to_str().unwrap(), "--json"]);
    assert_eq!(report["class"], "local-minimum", "{report}");
    assert_eq!(report["leg"]["index"], 0, "{report}");
    assert_eq!(report["leg"]["to"], "waypoints[0]", "{report}");
    let trapped = json(&["analyze", trapped_file().to_str().unwrap(), "--json"]);
    assert!(
        trapped.get("leg").is_none(),
        "no waypoints, no leg: {trapped}"
    );
    for (got, want) in numbers(&report["r"]).iter().zip(numbers(&trapped["r"])) {
        assert_abs_diff_eq!(*got, want, epsilon = 1e-9);
    }
}

#[test]
fn paper_rp3_reaches_the_target_set_and_starts_away_from_any_critical_point() {
    let report = json(&["analyze", "--builtin", "paper-rp3", "--json"]);
    assert_eq!(report["class"], "target", "{report}");
    assert!(report["L"].as_f64().unwrap() < 1e-20);
    let at_start = json(&["analyze", "--builtin", "paper-rp3", "--at-start", "--json"]);
    let start = numbers(&at_start["start"]);
    assert_eq!(start, vec![0.0, 0.7, 0.6, 0.5]);
    // The text gives ℓ as its coordinates, in the shortest form that reads back (exponent form
    // far from 1: a 100-digit integer at lengths of 1e100).
    let text = lbcs(&["analyze", "--builtin", "paper-rp3"]);
    let length = report["length"].as_f64().unwrap();
    let shown = format!("ℓ = {length:?}:");
    assert!(
        String::from_utf8_lossy(&text.stdout).contains(&shown),
        "{shown}"
    );
}

#[test]
fn a_start_outside_the_domain_is_an_input_error() {
    let output = lbcs(&["analyze", "--builtin", "paper-rp3", "--r", "0.7,0.6,2.6"]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("link 2") && stderr.contains("extension barrier"),
        "{stderr}"
    );
    let output = lbcs(&[
        "analyze",
        "--builtin",
        "paper-rp3",
        "--at-start",
        "--theta",
        "1",
    ]);
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn codegen_prints_the_hessian_kernels_as_build_rs_writes_them() {
    let golden =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/hessian_n03.rs");
    let golden = std::fs::read_to_string(golden).unwrap();
    assert_eq!(succeed(&["codegen", "--n", "3", "--hessian"]), golden);
    let obstacles = succeed(&["codegen", "--obstacles", "--hessian", "--stats"]);
    assert!(obstacles.contains("pub fn obstacle_hessian_whole_arm<S: Real>"));
    assert!(obstacles.contains("// obstacle_hessian_prismatic: before CSE:"));
}

/// An arm too long for the Hessian is refused at once, before the run from its start that
/// would be wasted on it.
#[test]
fn an_arm_too_long_for_the_hessian_is_refused_before_any_run() {
    let text = succeed(&["scenarios", "--show", "paper-rp3"]);
    let list = |value: &str| format!("[{}]", vec![value; 1025].join(", "));
    let long = text
        .replacen(
            "r_max = [2.5, 2.5, 2.5]",
            &format!("r_max = {}", list("0.01")),
            1,
        )
        .replacen("r = [0.7, 0.6, 0.5]", &format!("r = {}", list("0.005")), 1);
    assert_ne!(long, text, "the arm's lines were found");
    let path = temp_dir("too-long").join("long.toml");
    std::fs::write(&path, long).unwrap();
    let started = std::time::Instant::now();
    let output = lbcs(&["analyze", p(&path)]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("an arm with 1025 links is not computed"),
        "{}",
        stderr(&output)
    );
    assert!(started.elapsed() < std::time::Duration::from_secs(20));
}

/// paper-rp3 as a file whose initial pose points the arm into the obstacle at (5.2, 2.1): the
/// end effector, 5.8 from the origin, is inside its disk.
fn start_in_the_obstacle_file() -> PathBuf {
    let text = succeed(&["scenarios", "--show", "paper-rp3"]);
    let into = (2.1f64).atan2(5.2);
    let moved = text.replacen("theta = 0.0\n", &format!("theta = {into:?}\n"), 1);
    assert_ne!(moved, text, "the initial theta line was found");
    let path = temp_dir("start-in-obstacle").join("start.toml");
    std::fs::write(&path, moved).unwrap();
    path
}

/// With an explicit state, as for `eval`, only the model must be defined: the file's own start
/// pose inside an obstacle does not stop the analysis of another state, but the given state is
/// checked, and `--at-start` or a simulation still needs a valid file.
#[test]
fn a_given_state_is_analysed_whatever_the_files_start_pose() {
    let file = start_in_the_obstacle_file();
    let file = file.to_str().unwrap();
    let away = (3.5f64).atan2(3.5) + std::f64::consts::PI;
    let theta = format!("{away}");
    let args = ["analyze", file, "--theta", &theta, "--r", "0.3,0.3,0.3"];
    let output = lbcs(&args);
    assert_exit(&output, 0);
    assert!(stdout(&output).contains("saddle"), "{}", stdout(&output));
    let inside = (2.1f64).atan2(5.2).to_string();
    let output = lbcs(&["analyze", file, "--theta", &inside, "--r", "0.7,0.6,0.5"]);
    assert_exit(&output, 1);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("obstacle 0") && stderr.contains("barrier W"),
        "{stderr}"
    );
    let output = lbcs(&["analyze", file, "--at-start"]);
    assert_exit(&output, 1);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("not a valid scenario"), "{stderr}");
}

/// The run to the end state records nothing: a file whose recording would exceed its
/// `memory_limit` (10¹¹ samples of `record_every = 1e-6` over `t_final = 10⁵`) is analysed, as
/// `simulate` refuses it.
#[test]
fn the_run_to_the_end_state_records_nothing() {
    let text = succeed(&["scenarios", "--show", "paper-rp3"]);
    assert!(!text.contains("\n[simulation]\n"), "{text}");
    let path = temp_dir("recording").join("recording.toml");
    let simulation =
        "\n[simulation]\nrecord_every = 1e-6\nt_final = 100000\nmemory_limit = 1000000\n";
    std::fs::write(&path, text + simulation).unwrap();
    let file = path.to_str().unwrap();
    let output = lbcs(&["simulate", file, "--out", p(&path.with_extension("out"))]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("record_every"),
        "{}",
        stderr(&output)
    );
    let report = json(&["analyze", file, "--json"]);
    assert_eq!(report["class"], "target", "{report}");
}

/// Coordinates print in their shortest round-trip form: one ulp inside the extension barrier
/// (r_max = 2.5) does not print as 2.5, a state on the barrier.
#[test]
fn coordinates_print_so_that_they_read_back_exactly() {
    let args = [
        "analyze",
        "--builtin",
        "paper-rp3",
        "--theta",
        "0.9",
        "--r",
        "2.4999999999999996,1,1",
    ];
    let text = succeed(&args);
    assert!(
        text.contains("θ = 0.9, r = [2.4999999999999996, 1.0, 1.0]"),
        "{text}"
    );
}

/// From a given state, or the start, the analysis is of the leg a run from there drives on: past
/// a waypoint around the start, the next leg. `--leg` chooses another, one the route has.
#[test]
fn a_start_inside_a_waypoint_is_analysed_on_the_next_leg() {
    let builtin = lbcs::builtin("paper-rp3").unwrap();
    let (theta, r) = (builtin.initial.theta, builtin.initial.r.clone());
    let (x, y) = lbcs::Pose::new(theta, builtin.arm.base, &r).end_effector();
    let text = succeed(&["scenarios", "--show", "paper-rp3"]);
    let waypoints = format!("\n[[waypoints]]\na = {x:?}\nb = {y:?}\nradius = 0.1\n");
    let path = temp_dir("start-waypoint").join("start.toml");
    std::fs::write(
        &path,
        text + &waypoints + &waypoints.replace("radius = 0.1", "radius = 0.2"),
    )
    .unwrap();
    let file = p(&path);
    let report = json(&["analyze", file, "--at-start", "--json"]);
    assert_eq!(report["leg"]["index"], 2, "{report}");
    assert_eq!(report["leg"]["to"], "target", "{report}");
    let state = r.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
    let report = json(&["analyze", file, "--r", &state, "--json"]);
    assert_eq!(
        report["leg"]["index"], 2,
        "the initial θ with --r alone: {report}"
    );
    let report = json(&["analyze", file, "--at-start", "--leg", "1", "--json"]);
    assert_eq!(report["leg"]["to"], "waypoints[1]", "{report}");
    let output = lbcs(&["analyze", file, "--leg", "3"]);
    assert_exit(&output, 1);
    assert!(
        stderr(&output).contains("--leg 3: the route has legs 0 to 2"),
        "{}",
        stderr(&output)
    );
}
