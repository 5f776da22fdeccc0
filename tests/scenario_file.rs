//! The scenario loader: every built-in round-trips through its printed file, and a property
//! test feeds the loader mutated valid files.

use lbcs::Scenario;
use lbcs::file::{Format, ScenarioFile};
use lbcs::simulation::Settings;
use proptest::prelude::*;

fn parse(text: &str, format: Format, origin: &str) -> Result<ScenarioFile, lbcs::file::FileError> {
    ScenarioFile::parse(text, format, origin)
}

/// What `lbcs scenarios --show NAME` prints (a name and description, the scenario, no
/// `[simulation]`) reads back to the same scenario, bit for bit.
#[test]
fn every_builtin_round_trips_through_its_printed_file() {
    for (name, description) in lbcs::BUILTINS {
        let scenario = lbcs::builtin(name).unwrap();
        let printed = ScenarioFile {
            name: Some(name.to_string()),
            description: Some(description.to_string()),
            ..ScenarioFile::new(scenario.clone())
        }
        .to_toml();
        assert_eq!(
            Scenario::from_toml_str(&printed).unwrap(),
            scenario,
            "{printed}"
        );
        assert_eq!(
            Scenario::from_toml_str(&lbcs::file::to_toml(&scenario)).unwrap(),
            scenario
        );
        let file = ScenarioFile::from_toml_str(&printed).unwrap();
        assert_eq!(file.name.as_deref(), Some(name));
        assert_eq!(file.settings().unwrap(), Settings::default());
        let json = serde_json::to_string(&scenario).unwrap();
        assert_eq!(Scenario::from_json_str(&json).unwrap(), scenario, "{json}");
    }
}

/// One number for a per-link gain is the same for every link; a uniform list is written back as
/// one number, a varying one as a list.
#[test]
fn one_number_is_every_link() {
    let scenario = Scenario::from_toml_str(SMALL_TOML).unwrap();
    assert_eq!(scenario.gains.gamma, vec![0.001; 2]);
    let written = lbcs::file::to_toml(&scenario);
    assert!(written.contains("gamma = 0.001\n"), "{written}");
    assert!(written.contains("upsilon = 0.001\n"), "{written}");
    assert!(written.contains("phi = [0.05, 0.04]\n"), "{written}");
}

/// A list of the wrong length is written as a list, whatever its values: read back, it is the
/// same scenario, with the same error (one number would have become valid for every link).
#[test]
fn a_list_of_the_wrong_length_is_written_back_as_a_list() {
    let mut scenario = Scenario::from_toml_str(SMALL_TOML).unwrap();
    for (gamma, phi) in [(vec![0.5], vec![0.05; 2]), (vec![0.001; 2], vec![0.05; 3])] {
        (scenario.gains.gamma, scenario.gains.phi) = (gamma, phi);
        let written = lbcs::file::to_toml(&scenario);
        match Scenario::from_toml_str(&written) {
            Ok(read) => {
                assert_eq!(read, scenario, "{written}");
                assert!(read.validate().is_err(), "{written}");
            }
            Err(error) => assert!(error.to_string().contains("gains."), "{error}"),
        }
        let json = serde_json::to_string(&scenario).unwrap();
        if let Ok(read) = Scenario::from_json_str(&json) {
            assert_eq!(read, scenario, "{json}");
        }
    }
}

/// Settings serialize with the file's `[simulation]` names and read back to the same settings;
/// invalid ones are refused on reading, with the field's name.
#[test]
fn settings_round_trip_with_the_file_names() {
    use lbcs::simulation::{Integrator, Recording};
    let settings = Settings {
        integrator: Integrator::Rk4 { step: 0.25 },
        recording: Recording::Every(2.0),
        ..Settings::default()
    };
    let json = serde_json::to_value(settings).unwrap();
    assert_eq!(json["integrator"], "rk4");
    assert_eq!(json["step"], 0.25);
    assert_eq!(json["record_every"], 2.0);
    assert_eq!(serde_json::from_value::<Settings>(json).unwrap(), settings);
    let bad = serde_json::json!({"integrator": "rk4", "step": -1.0});
    let error = serde_json::from_value::<Settings>(bad)
        .unwrap_err()
        .to_string();
    assert_eq!(error, "simulation.step = -1 must be positive");
}

/// A number JSON cannot hold (`stall_window = inf` turns stall detection off) survives a round
/// trip through JSON as through TOML, in every `[simulation]` field; it read back as unset.
#[test]
fn numbers_json_cannot_hold_round_trip_in_both_formats() {
    use lbcs::file::SimulationFile;
    let stall_off = Settings {
        stall_window: f64::INFINITY,
        ..Settings::default()
    };
    let json = serde_json::to_string(&stall_off).unwrap();
    assert!(json.contains(r#""stall_window":"inf""#), "{json}");
    assert_eq!(serde_json::from_str::<Settings>(&json).unwrap(), stall_off);
    for x in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
        let mut table = SimulationFile::default();
        let fields = [
            &mut table.rtol,
            &mut table.atol,
            &mut table.initial_step,
            &mut table.max_step,
            &mut table.step,
            &mut table.t_final,
            &mut table.record_every,
            &mut table.converged_value,
            &mut table.converged_gradient,
            &mut table.stall_window,
            &mut table.stall_tolerance,
            &mut table.value_rise_tolerance,
            &mut table.verify_below,
        ];
        let count = fields.len();
        for field in fields {
            *field = Some(x);
        }
        let json = serde_json::to_string(&table).unwrap();
        let toml = toml::to_string(&table).unwrap();
        for back in [
            serde_json::from_str::<SimulationFile>(&json).unwrap(),
            toml::from_str::<SimulationFile>(&toml).unwrap(),
        ] {
            let bits = |t: &SimulationFile| format!("{:?}", serde_json::to_value(t).unwrap());
            assert_eq!(bits(&back), bits(&table), "{json} / {toml}");
            assert_eq!(back.stall_window.map(f64::to_bits), Some(x.to_bits()));
        }
        assert_eq!(json.matches(['"']).count(), 4 * count, "{json}");
    }
    // TOML's own spelling reads as well, and a word that is no number is an error.
    let native: SimulationFile = toml::from_str("stall_window = inf\nt_final = -inf").unwrap();
    assert_eq!(native.stall_window, Some(f64::INFINITY));
    assert_eq!(native.t_final, Some(f64::NEG_INFINITY));
    let error = serde_json::from_str::<SimulationFile>(r#"{"t_final": "forever"}"#).unwrap_err();
    assert!(
        error.to_string().contains(r#"a number (or "inf""#),
        "{error}"
    );
}

/// The scenario's numbers too: one that is not finite (which validation then refuses by name)
/// survives a round trip through JSON, as a string, and through TOML, in every kind of field:
/// the arm, a gain for every link and one per link, the target, a waypoint, an obstacle, the
/// start. A JSON file that spells one reads as the TOML file does.
#[test]
fn a_scenarios_numbers_that_are_not_finite_round_trip_in_both_formats() {
    for x in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
        let mut scenario = lbcs::builtin("paper-rp4").unwrap();
        scenario.waypoints.push(scenario.target);
        let fields = [
            &mut scenario.arm.base,
            &mut scenario.arm.r_max[1],
            &mut scenario.gains.mu,
            &mut scenario.target.a,
            &mut scenario.waypoints[0].b,
            &mut scenario.obstacles[1].ro,
            &mut scenario.initial.theta,
            &mut scenario.initial.r[2],
        ];
        for field in fields {
            *field = x;
        }
        scenario.gains.gamma = vec![x; 4];
        scenario.gains.upsilon[3] = x;
        let json = serde_json::to_string(&scenario).unwrap();
        assert!(!json.contains("null"), "{json}");
        let toml = lbcs::file::to_toml(&scenario);
        for back in [
            serde_json::from_str::<Scenario>(&json).unwrap(),
            parse(&toml, Format::Toml, "x.toml").unwrap().scenario,
            parse(&json, Format::Json, "x.json").unwrap().scenario,
        ] {
            assert_eq!(
                format!("{back:?}"),
                format!("{scenario:?}"),
                "{json}\n{toml}"
            );
        }
    }
    let toml = lbcs::file::to_toml(&lbcs::builtin("paper-rp3").unwrap());
    let json = serde_json::to_string(&lbcs::builtin("paper-rp3").unwrap()).unwrap();
    let (toml, json) = (
        toml.replacen("mu = 0.001", "mu = inf", 1),
        json.replacen(r#""mu":0.001"#, r#""mu":"inf""#, 1),
    );
    assert!(toml.contains("mu = inf") && json.contains(r#""mu":"inf""#));
    for (text, format) in [(toml, Format::Toml), (json, Format::Json)] {
        let file = parse(&text, format, "x").unwrap();
        let error = file.scenario.validate().unwrap_err().to_string();
        assert!(error.contains("gains.mu"), "{error}");
    }
}

/// `record_every = 0` records every step; `-0` is as negative a spacing as `-1`.
#[test]
fn a_negative_zero_spacing_is_no_spacing_of_zero() {
    use lbcs::file::SimulationFile;
    use lbcs::simulation::Recording;
    let every = |dt: f64| {
        SimulationFile {
            record_every: Some(dt),
            ..SimulationFile::default()
        }
        .settings()
    };
    assert_eq!(every(0.0).unwrap().recording, Recording::EveryStep);
    // A negative spacing (−0 too) is refused with what the field takes, 0 included.
    for dt in [-0.0, -1.0] {
        let error = every(dt).unwrap_err().to_string();
        let expected = "must be positive, or 0 to record every step";
        assert!(error.starts_with("simulation.record_every = -") && error.ends_with(expected));
    }
}

/// Errors from strings and files lead with the origin and position, and name the field.
#[test]
fn errors_are_located() {
    let error = Scenario::from_toml_str(&SMALL_TOML.replace("mu =", "mu = true #")).unwrap_err();
    let message = error.to_string();
    assert!(has_position(&message, "<string>"), "{message}");
    assert!(message.ends_with("(field `gains.mu`)"), "{message}");
    let error = Scenario::from_json_str("{\"arm\": []}")
        .unwrap_err()
        .to_string();
    assert!(has_position(&error, "<string>"), "{error}");
    assert!(error.contains("(field `arm`)"), "{error}");
    let error = Scenario::from_path("no/such/file.toml")
        .unwrap_err()
        .to_string();
    assert!(
        error.starts_with("cannot read no/such/file.toml: "),
        "{error}"
    );
    let error = Scenario::from_path("scenario.yaml")
        .unwrap_err()
        .to_string();
    assert_eq!(
        error,
        "scenario.yaml: a scenario file must end in .toml or .json"
    );
}

#[test]
fn a_byte_order_mark_is_ignored() {
    let plain = parse(SMALL_TOML, Format::Toml, "a.toml").unwrap();
    let marked = parse(&format!("\u{feff}{SMALL_TOML}"), Format::Toml, "a.toml").unwrap();
    assert_eq!(plain, marked);
    let plain = parse(SMALL_JSON, Format::Json, "a.json").unwrap();
    let marked = parse(&format!("\u{feff}{SMALL_JSON}"), Format::Json, "a.json").unwrap();
    assert_eq!(plain, marked);
}

const SMALL_TOML: &str = include_str!("../cli/tests/data/small.toml");
const SMALL_JSON: &str = include_str!("../cli/tests/data/small.json");

/// What replaces a number: extremes, non-numbers and other types.
const REPLACEMENTS: &[&str] = &[
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "5e-324",
    "1e-300",
    "1e999",
    "nan",
    "inf",
    "-inf",
    "99999999999999999999999",
    "-1",
    "\"text\"",
    "true",
    "[]",
    "{}",
    "[1.0, 2.0]",
    "",
];

/// One edit of a file's text; the numbers pick a line, a number or a place modulo their count.
#[derive(Clone, Debug)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    ReplaceNumber(usize, usize),
    Truncate(usize),
    Insert(usize, char),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let any = 0..10_000usize;
    prop_oneof![
        any.clone().prop_map(Mutation::DeleteLine),
        any.clone().prop_map(Mutation::DuplicateLine),
        (any.clone(), any.clone()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        (any.clone(), 0..REPLACEMENTS.len()).prop_map(|(a, b)| Mutation::ReplaceNumber(a, b)),
        any.clone().prop_map(Mutation::Truncate),
        (
            any,
            prop::sample::select(vec![
                '[', ']', '{', '}', '=', '"', ',', '\n', '#', 'x', '\u{feff}'
            ])
        )
            .prop_map(|(a, c)| Mutation::Insert(a, c)),
    ]
}

/// The byte ranges of the numbers in `text`.
fn numbers(text: &str) -> Vec<std::ops::Range<usize>> {
    let mut spans = Vec::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit() || (bytes[i] == b'-' && i + 1 < bytes.len());
        if starts && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric() && bytes[i - 1] != b'_') {
            let start = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE+-".contains(&bytes[i])) {
                i += 1;
            }
            spans.push(start..i);
        } else {
            i += 1;
        }
    }
    spans
}

/// The nearest char boundary at or before `at`.
fn boundary(text: &str, at: usize) -> usize {
    (0..=at.min(text.len()))
        .rev()
        .find(|&i| text.is_char_boundary(i))
        .unwrap_or(0)
}

fn apply(text: &str, mutation: &Mutation) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    let n = lines.len().max(1);
    match *mutation {
        Mutation::DeleteLine(i) if !lines.is_empty() => {
            lines.remove(i % n);
        }
        Mutation::DuplicateLine(i) if !lines.is_empty() => lines.insert(i % n, lines[i % n]),
        Mutation::SwapLines(a, b) if !lines.is_empty() => lines.swap(a % n, b % n),
        Mutation::ReplaceNumber(k, r) => {
            let spans = numbers(text);
            if spans.is_empty() {
                return text.to_string();
            }
            let span = spans[k % spans.len()].clone();
            return format!(
                "{}{}{}",
                &text[..span.start],
                REPLACEMENTS[r],
                &text[span.end..]
            );
        }
        Mutation::Truncate(at) => return text[..boundary(text, at % (text.len() + 1))].to_string(),
        Mutation::Insert(at, c) => {
            let at = boundary(text, at % (text.len() + 1));
            return format!("{}{c}{}", &text[..at], &text[at..]);
        }
        _ => {}
    }
    lines.join("\n")
}

/// A parse error leads with `origin:line:column:`.
fn has_position(message: &str, origin: &str) -> bool {
    let Some(rest) = message.strip_prefix(&format!("{origin}:")) else {
        return false;
    };
    let mut parts = rest.splitn(3, ':');
    let mut number = || {
        parts
            .next()
            .is_some_and(|p| p.parse::<usize>().is_ok_and(|n| n >= 1))
    };
    number() && number()
}

/// A validation message names a field of the file.
fn names_a_field(message: &str) -> bool {
    [
        "arm",
        "gains",
        "initial",
        "target",
        "obstacles",
        "simulation",
        "coverage",
    ]
    .iter()
    .any(|field| message.contains(field))
}

/// Loads `text` as the commands do (parse, then validate the scenario and the settings); every
/// error must name a field or a position.
fn check_loader(text: &str, format: Format, origin: &str) -> Result<(), TestCaseError> {
    let file = match parse(text, format, origin) {
        Ok(file) => file,
        Err(error) => {
            let message = error.to_string();
            prop_assert!(
                has_position(&message, origin) || message.contains("(field `"),
                "no position or field: {message}\n--- text:\n{text}"
            );
            return Ok(());
        }
    };
    let report = file.scenario.check();
    for error in &report.errors {
        let message = error.to_string();
        prop_assert!(
            names_a_field(&message),
            "no field: {message}\n--- text:\n{text}"
        );
    }
    if let Err(error) = file.settings().and_then(|s| s.validate()) {
        let message = error.to_string();
        prop_assert!(
            message.contains("simulation."),
            "no field: {message}\n--- text:\n{text}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1500))]

    #[test]
    fn mutated_toml_never_panics_and_every_error_is_located(
        mutations in prop::collection::vec(mutation(), 1..4)
    ) {
        let text = mutations.iter().fold(SMALL_TOML.to_string(), |t, m| apply(&t, m));
        check_loader(&text, Format::Toml, "fuzz.toml")?;
    }

    #[test]
    fn mutated_json_never_panics_and_every_error_is_located(
        mutations in prop::collection::vec(mutation(), 1..4)
    ) {
        let text = mutations.iter().fold(SMALL_JSON.to_string(), |t, m| apply(&t, m));
        check_loader(&text, Format::Json, "fuzz.json")?;
    }
}

/// `[[waypoints]]` are read into `Scenario::waypoints` and written back.
#[test]
fn waypoints_round_trip() {
    let text = format!("{SMALL_TOML}\n[[waypoints]]\na = 1.5\nb = 0.25\nradius = 0.1\n");
    let scenario = Scenario::from_toml_str(&text).unwrap();
    assert_eq!(scenario.waypoints.len(), 1);
    assert_eq!(
        (scenario.waypoints[0].a, scenario.waypoints[0].b),
        (1.5, 0.25)
    );
    let written = lbcs::file::to_toml(&scenario);
    assert_eq!(
        Scenario::from_toml_str(&written).unwrap(),
        scenario,
        "{written}"
    );
    let listed = format!("waypoints = [[1.5, 0.25, 0.1]]\n{SMALL_TOML}");
    let error = Scenario::from_toml_str(&listed).unwrap_err().to_string();
    assert!(error.contains("a table of named fields"), "{error}");
}

/// A domain error that reports a number that is not finite (a NaN angle, an infinite `W`) reads
/// back from JSON as it was (a run's outcome holds one): JSON has no such numbers, and
/// `serde_json` wrote `null`, which did not read back at all.
#[test]
fn domain_errors_with_numbers_that_are_not_finite_round_trip_through_json() {
    use lbcs::DomainError;
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, 1.5e300] {
        let errors = [
            DomainError::Angle { theta: x },
            DomainError::Obstacle { obstacle: 2, w: x },
            DomainError::Extension {
                link: 1,
                r: x,
                r_max: 2.0,
            },
        ];
        for error in errors {
            let json = serde_json::to_string(&error).unwrap();
            let read: DomainError = serde_json::from_str(&json).unwrap();
            // NaN is not equal to itself: compare the messages, which print every field.
            assert_eq!(read.to_string(), error.to_string(), "{json}");
            if x.is_nan() {
                assert!(json.contains(r#""nan""#), "{json}");
            }
        }
    }
    // What serde_json wrote before: `null` reads as NaN.
    let read: DomainError = serde_json::from_str(r#"{"Angle":{"theta":null}}"#).unwrap();
    assert!(matches!(read, DomainError::Angle { theta } if theta.is_nan()));
}
