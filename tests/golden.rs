//! The generated kernels, pinned: `tests/golden/*.rs` must equal fresh `lbcs-codegen` output, so
//! that any change to the generated code is visible in review.
//!
//! `LBCS_BLESS=1 cargo test --test golden` rewrites the files. They are named as build.rs names
//! the files it writes into OUT_DIR (`links_n03.rs`).

use std::path::PathBuf;

use lbcs_codegen::Options;

fn golden_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name)
}

/// Compares `fresh` with the golden file `name`, or rewrites it under `LBCS_BLESS=1`.
fn check(name: &str, fresh: &str) {
    let path = golden_path(name);
    if std::env::var_os("LBCS_BLESS").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, fresh).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(&path).unwrap_or_else(|error| {
        panic!(
            "cannot read {}: {error}; run LBCS_BLESS=1 cargo test --test golden to regenerate",
            path.display()
        )
    });
    if golden == fresh {
        return;
    }
    let (line, expected, actual) = golden
        .lines()
        .map(Some)
        .chain(std::iter::repeat(None))
        .zip(fresh.lines().map(Some).chain(std::iter::repeat(None)))
        .enumerate()
        .find(|(_, (a, b))| a != b)
        .map(|(i, (a, b))| {
            (
                i + 1,
                a.unwrap_or("<end of file>"),
                b.unwrap_or("<end of file>"),
            )
        })
        .unwrap_or((0, "<same lines>", "<different line endings>"));
    panic!(
        "{} differs from the generator's output at line {line}:\n  golden: {expected}\n  fresh:  \
         {actual}\nrun LBCS_BLESS=1 cargo test --test golden to regenerate",
        path.display()
    );
}

#[test]
fn link_kernels_match_golden_files() {
    for n in 1..=3 {
        let fresh = lbcs_codegen::link_kernels(n, &Options::default()).unwrap();
        check(&format!("links_n{n:02}.rs"), &fresh);
    }
}

#[test]
fn obstacle_kernels_match_golden_file() {
    let fresh = lbcs_codegen::obstacle_kernels(&Options::default()).unwrap();
    check("obstacles.rs", &fresh);
}

#[test]
fn hessian_kernels_match_golden_files() {
    for n in 1..=3 {
        let fresh = lbcs_codegen::hessian_kernels(n, &Options::default()).unwrap();
        check(&format!("hessian_n{n:02}.rs"), &fresh);
    }
}

#[test]
fn obstacle_hessian_kernels_match_golden_file() {
    let fresh = lbcs_codegen::obstacle_hessian_kernels(&Options::default()).unwrap();
    check("obstacle_hessians.rs", &fresh);
}
