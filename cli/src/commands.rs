//! The small subcommands: `codegen`, `scenarios` and `check`.

use std::path::Path;
use std::process::ExitCode;

use crate::error::{CliError, Result};
use crate::source::{self, Loaded};
use crate::stdout::{errln, out, outln};

/// `--n` of `lbcs codegen`: a number of links that `build.rs` can generate kernels for.
pub fn link_count(text: &str) -> Result<usize, String> {
    let limit = lbcs_codegen::LINKS_LIMIT;
    match text.parse::<usize>() {
        Ok(n @ 1..) if n <= limit => Ok(n),
        _ => Err(format!(
            "give a number of links from 1 to {limit}, as build.rs generates (the library \
             evaluates larger arms with its kernels for any n, one per link and one per pose, \
             which `lbcs codegen` does not print)"
        )),
    }
}

/// `lbcs codegen`: the kernel source on stdout, exactly as `build.rs` writes it; `--stats` appends
/// the op counts as comments, so that the output stays a Rust file; `--hessian` prints the
/// Hessian kernels instead.
pub fn codegen(n: Option<usize>, stats: bool, obstacles: bool, hessian: bool) -> Result<ExitCode> {
    let failed_env = |e: lbcs_codegen::Error| CliError::input(e.to_string());
    let options = lbcs_codegen::Options::from_env().map_err(failed_env)?;
    let failed =
        |e: lbcs_codegen::Error| CliError::input(format!("cannot generate the kernels: {e}"));
    let limit = lbcs_codegen::HESSIAN_LINKS_LIMIT;
    if let Some(n) = n.filter(|&n| hessian && n > limit) {
        return Err(CliError::usage(format!(
            "--n {n} --hessian: build.rs generates Hessian kernels for 1 to {limit} links; give \
             --n {limit} or fewer (the library takes larger arms' Hessians from L's pose form)"
        )));
    }
    let (source, kernel_stats) = match (obstacles, n, hessian) {
        (true, _, false) => (
            lbcs_codegen::obstacle_kernels(&options),
            lbcs_codegen::obstacle_kernel_stats(&options),
        ),
        (true, _, true) => (
            lbcs_codegen::obstacle_hessian_kernels(&options),
            lbcs_codegen::obstacle_hessian_kernel_stats(&options),
        ),
        (false, Some(n), false) => (
            lbcs_codegen::link_kernels(n, &options),
            lbcs_codegen::link_kernel_stats(n, &options),
        ),
        (false, Some(n), true) => (
            lbcs_codegen::hessian_kernels(n, &options),
            lbcs_codegen::hessian_kernel_stats(n, &options),
        ),
        (false, None, _) => return Err(CliError::usage("give --n N or --obstacles")),
    };
    let (source, kernel_stats) = (source.map_err(failed)?, kernel_stats.map_err(failed)?);
    out!("{source}");
    if stats {
        outln!("\n// Op counts (lbcs codegen --stats):");
        for kernel in &kernel_stats {
            outln!("// {kernel}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `lbcs scenarios`: the built-ins, or one of them as a TOML file.
pub fn scenarios(show: Option<&str>) -> Result<ExitCode> {
    match show {
        None => {
            for (name, description) in lbcs::BUILTINS {
                let marker = if name == lbcs::DEFAULT_BUILTIN {
                    " (default)"
                } else {
                    ""
                };
                outln!("{name:<12} {description}{marker}");
            }
        }
        Some(name) => {
            let file = source::builtin_file(name)?;
            outln!(
                "# The built-in scenario `{name}` as a scenario file: copy it, edit it, and run\n\
                 # `lbcs simulate FILE`. Its start angle, target and obstacles are a reconstruction\n\
                 # of the paper's lost figures; the arm, gains and initial links are the paper's.\n\
                 # See the README (section \"Scenario files\") for every field, including [simulation].\n"
            );
            out!("{}", file.to_toml());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `lbcs check`: every error and warning, exit 1 on an error.
pub fn check(file: Option<&Path>, builtin: Option<&str>) -> Result<ExitCode> {
    let loaded = source::load(file, builtin, false)?;
    let (errors, warnings) = report(&loaded);
    for error in &errors {
        outln!("error: {error}");
    }
    for warning in &warnings {
        outln!("warning: {warning}");
    }
    if errors.is_empty() {
        outln!(
            "{}: valid (n = {}, {}, {})",
            loaded.shown_name(),
            counted(loaded.scenario.links(), "link"),
            counted(loaded.scenario.obstacles.len(), "obstacle"),
            counted(warnings.len(), "warning")
        );
        Ok(ExitCode::SUCCESS)
    } else {
        errln!(
            "lbcs: error: {} is not a valid scenario ({})",
            loaded.shown_name(),
            counted(errors.len(), "error")
        );
        Ok(ExitCode::from(1))
    }
}

/// `check`'s report: the errors of the scenario and of its `[simulation]` table, every one, and
/// then what `simulate` refuses before a run (without --png or --escape), and the warnings.
fn report(loaded: &Loaded) -> (Vec<String>, Vec<lbcs::ScenarioWarning>) {
    let mut report = loaded.scenario.check();
    let mut errors: Vec<String> = report.errors.iter().map(ToString::to_string).collect();
    let settings = match crate::simulate::unvalidated(&loaded.simulation, &Default::default()) {
        Ok(settings) => {
            let invalid = settings.errors();
            errors.extend(invalid.iter().map(ToString::to_string));
            invalid.is_empty().then_some(settings)
        }
        Err(error) => {
            errors.push(error.to_string());
            None
        }
    };
    if let Some(settings) = &settings {
        report.warnings.extend(settings.warnings());
        if errors.is_empty() {
            let memory = crate::simulate::check_memory(loaded, settings, false, 0);
            errors.extend(memory.err().map(|e| e.to_string()));
        }
    }
    (errors, report.warnings)
}

/// `count` and `noun`, plural unless one: "1 error", "2 errors".
fn counted(count: usize, noun: &str) -> String {
    format!("{count} {noun}{}", if count == 1 { "" } else { "s" })
}
