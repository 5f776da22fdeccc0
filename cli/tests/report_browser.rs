//! `report.html` in a real browser: headless Chromium opens the page from disk at two scrubber
//! positions (set by the address's `#frame=0` and `#at=1`), and the test checks that the script ran without a
//! console message, that it showed the frame asked for, that the arm moved between the two
//! screenshots, and that `#play` advances the animation. Without Chromium the test is skipped, unless `CI=true`, where it must run.

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{assert_exit, data, lbcs, p, simulate_rk4_through_the_obstacle, temp_dir};

use resvg::tiny_skia::Pixmap;

/// The window, in CSS pixels (the screenshots are taken at device scale 1).
const WINDOW: (u32, u32) = (1400, 1100);

fn chromium() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("CHROMIUM").map(PathBuf::from),
        Some(PathBuf::from("/usr/bin/chromium")),
        Some(PathBuf::from("/usr/bin/chromium-browser")),
    ];
    candidates.into_iter().flatten().find(|p| p.is_file())
}

/// How long one Chromium run may take before the test kills it and fails (a hung browser must
/// not hang the test suite).
const DEADLINE: Duration = Duration::from_secs(60);

/// Runs Chromium headless on `url` with `extra` arguments and a fresh profile.
fn run_chromium(chromium: &Path, profile: &Path, url: &str, extra: &[String]) -> Output {
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--window-size={},{}", WINDOW.0, WINDOW.1))
        .args(extra)
        .arg(url)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start chromium");
    // Drain both pipes while waiting, so that a full pipe cannot stall the browser.
    let drain = |pipe: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut pipe) = pipe {
                let _ = pipe.read_to_end(&mut bytes);
            }
            bytes
        })
    };
    let stdout = drain(
        child
            .stdout
            .take()
            .map(|p| Box::new(p) as Box<dyn Read + Send>),
    );
    let stderr = drain(
        child
            .stderr
            .take()
            .map(|p| Box::new(p) as Box<dyn Read + Send>),
    );
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for chromium") {
            break status;
        }
        if started.elapsed() > DEADLINE {
            let _ = child.kill();
            panic!("chromium did not finish {url} within {DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let output = Output {
        status,
        stdout: stdout.join().expect("chromium's stdout"),
        stderr: stderr.join().expect("chromium's stderr"),
    };
    assert!(
        output.status.success(),
        "chromium failed on {url}:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// What the page wrote into `<body>`: its status, the frame shown and the arm figure's box.
struct PageState {
    status: String,
    frame: usize,
    arm_box: [u32; 4],
}

fn attribute<'a>(body: &'a str, name: &str) -> &'a str {
    let key = format!("{name}=\"");
    let start = body
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} in {body}"))
        + key.len();
    let end = body[start..].find('"').unwrap() + start;
    &body[start..end]
}

fn page_state(dom: &str) -> PageState {
    let start = dom.find("<body").expect("a <body> in the DOM");
    let body = &dom[start..start + dom[start..].find('>').unwrap()];
    let numbers: Vec<u32> = attribute(body, "data-arm-box")
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    PageState {
        status: attribute(body, "data-status").to_string(),
        frame: attribute(body, "data-frame").parse().unwrap(),
        arm_box: numbers.try_into().expect("four numbers"),
    }
}

/// Console messages that the page logged (Chromium prints them as `INFO:CONSOLE`).
fn console_lines(output: &Output) -> Vec<String> {
    String::from_utf8_lossy(&output.stderr)
        .lines()
        .filter(|l| l.contains(":CONSOLE") || l.contains("Uncaught"))
        .map(str::to_string)
        .collect()
}

/// Pixels that differ between the two screenshots inside `region`.
fn changed_pixels(a: &Pixmap, b: &Pixmap, [x, y, w, h]: [u32; 4]) -> usize {
    let mut changed = 0;
    for row in y..(y + h).min(a.height()).min(b.height()) {
        for column in x..(x + w).min(a.width()).min(b.width()) {
            if a.pixel(column, row) != b.pixel(column, row) {
                changed += 1;
            }
        }
    }
    changed
}

/// Chromium, or `None` where it is missing and the test may skip (not with `CI=true`).
fn chromium_or_skip() -> Option<PathBuf> {
    let found = chromium();
    if found.is_none() {
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!("CI=true but Chromium is missing (install the `chromium` package)");
        }
        eprintln!("skipped: Chromium is not installed (/usr/bin/chromium); CI runs this test");
    }
    found
}

#[test]
fn report_animates_the_arm_in_chromium() {
    let Some(chromium) = chromium_or_skip() else {
        return;
    };
    let dir = temp_dir("report");
    let out = dir.join("out");
    let scenario = data("small.toml");
    assert_exit(
        &lbcs(&["simulate", "-q", p(&scenario), "--out", p(&out)]),
        0,
    );
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    // Self-contained: nothing to fetch (the only URLs are the SVG namespace and `#` fragments).
    for fetch in ["src=", "href=", "<link", "@import", "fetch("] {
        assert!(!html.contains(fetch), "report.html contains {fetch}");
    }

    let mut shots = Vec::new();
    for (i, position) in ["frame=0", "at=1"].into_iter().enumerate() {
        let url = format!("file://{}#{position}", page.display());
        let profile = dir.join(format!("profile-{i}"));
        let dom = run_chromium(&chromium, &profile, &url, &["--dump-dom".into()]);
        assert_eq!(
            console_lines(&dom),
            Vec::<String>::new(),
            "console messages"
        );
        let state = page_state(&String::from_utf8_lossy(&dom.stdout));
        assert_eq!(state.status, "ok", "the page's script reported a problem");
        if i == 0 {
            assert_eq!(state.frame, 0);
        } else {
            assert!(
                state.frame > 10,
                "#at=1 shows the last frame, not {}",
                state.frame
            );
        }

        let shot = dir.join(format!("screenshot-{i}.png"));
        let profile = dir.join(format!("profile-shot-{i}"));
        let screenshot = format!("--screenshot={}", shot.display());
        let output = run_chromium(&chromium, &profile, &url, &[screenshot]);
        assert_eq!(console_lines(&output), Vec::<String>::new());
        let pixmap = Pixmap::load_png(&shot).expect("a PNG screenshot");
        assert_eq!((pixmap.width(), pixmap.height()), WINDOW);
        shots.push((pixmap, state.arm_box));
    }
    let (first, arm_box) = &shots[0];
    let (second, same_box) = &shots[1];
    assert_eq!(arm_box, same_box, "the layout does not depend on the frame");
    let moved = changed_pixels(first, second, *arm_box);
    assert!(moved > 300, "only {moved} pixels of the arm figure changed");

    // Play: three seconds of the browser's virtual time advance the animation (a quarter of
    // the run), and the button offers to pause.
    let url = format!("file://{}#frame=0&play", page.display());
    let budget = [
        "--dump-dom".to_string(),
        "--virtual-time-budget=3000".into(),
    ];
    let dom = run_chromium(&chromium, &dir.join("profile-play"), &url, &budget);
    assert_eq!(console_lines(&dom), Vec::<String>::new());
    let dom = String::from_utf8_lossy(&dom.stdout);
    let state = page_state(&dom);
    assert_eq!(state.status, "ok");
    assert!(state.frame > 0, "the animation did not advance");
    assert!(
        dom.contains(">Pause</button>"),
        "the button does not offer to pause"
    );
    eprintln!(
        "screenshots in {}: {moved} pixels of the arm figure changed",
        dir.display()
    );
}

/// A frame whose state lies outside the model's domain has no `L` (`null` in the page's data):
/// RK4 steps of 150 carry paper-rp3's path through its obstacle between t = 46 and 132, and
/// the page shows such a frame, saying so, without a script error.
#[test]
fn report_shows_a_frame_without_l() {
    let Some(chromium) = chromium_or_skip() else {
        return;
    };
    let dir = temp_dir("report-no-l");
    let out = dir.join("out");
    simulate_rk4_through_the_obstacle(&out);
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let row = csv
        .lines()
        .find(|l| l.starts_with("60,"))
        .expect("a row at t = 60");
    assert!(row.contains(",,"), "L is empty at t = 60: {row}");
    let url = format!("file://{}#frame=60", out.join("report.html").display());
    let dom = run_chromium(
        &chromium,
        &dir.join("profile"),
        &url,
        &["--dump-dom".into()],
    );
    assert_eq!(
        console_lines(&dom),
        Vec::<String>::new(),
        "console messages"
    );
    let dom = String::from_utf8_lossy(&dom.stdout);
    let state = page_state(&dom);
    assert_eq!((state.status.as_str(), state.frame), ("ok", 60));
    assert!(
        dom.contains("outside the domain"),
        "the readout does not say why L is missing"
    );
}
