//! Build-time generator of the closed-form lbcs kernels.
//!
//! The model (`lbcs-model`) is written once, generically over its `Scalar` trait. This crate runs
//! it on a symbolic scalar, [`Sym`], which records every operation into a hash-consed expression
//! DAG ([`Graph`]); differentiates that DAG in reverse mode into the same arena, so the partials
//! share subexpressions with the value; and prints the result as straight-line Rust.
//! Differentiating the partials once more gives the Hessian kernels ([`hessian_kernels`]).
//!
//! ```no_run
//! // build.rs
//! let options = lbcs_codegen::Options::default();
//! let source = lbcs_codegen::link_kernels(3, &options).unwrap();
//! std::fs::write("links_n03.rs", source).unwrap();
//! ```
//!
//! The generated files are meant to be `include!`d into the lbcs runtime's `kernels` module, which
//! defines the types they use (`ObstacleTerm`, `ObstacleSum`, `ValueGradient`, …).
#![forbid(unsafe_code)]

mod any_n;
mod emit;
mod graph;
mod hessian;
mod kernels;
mod mutation;
mod stats;

use mutation::Mutation;
#[cfg(feature = "mutants")]
pub use mutation::mutants;
pub use stats::{KernelStats, OpCounts};

use core::fmt;

pub use graph::{ExternalCall, Graph, NodeId, Op, Sym};
pub use kernels::{Traced, trace_links, trace_obstacle};

/// How the derivative of the clamp `t = clamp(u·o, start, ρ)` (the closest point's distance along
/// the arm) is taken in the gradient. Both give the same gradient (the model's docs,
/// "Differentiating through the clamp"); second derivatives always use the chain rule.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ClampRule {
    /// The envelope theorem: `t` minimises `W` over the segment, so `∂W/∂t = 0` where `t = u·o`
    /// is interior, and only a clamped bound (`start` or `ρ`) passes its derivative on. The
    /// projection `u·o` then drops out of the derivative.
    #[default]
    Envelope,
    /// The chain rule through the clamp: `∂t/∂(u·o)` is `1` where `start < u·o < ρ`, else `0`,
    /// and a clamped bound passes its derivative on.
    ChainRule,
}

impl ClampRule {
    /// The name used in generated headers.
    pub fn name(self) -> &'static str {
        match self {
            ClampRule::Envelope => "envelope",
            ClampRule::ChainRule => "chain-rule",
        }
    }
}

/// How the kernels evaluate `sin θ, cos θ` (once per call, the only transcendental in them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Trig {
    /// `theta.sin_cos()`: the C library, a call the optimiser cannot see into.
    Library,
    /// `theta.polynomial_quarter_turn()`: the runtime's inlined fdlibm polynomials,
    /// `lbcs::trig::quarter_turn` (its `sin_cos` within 2 ulp of the library, property-tested
    /// against it), which vectorise across the lanes of a batch. The obstacle sums evaluate in
    /// the quarter turn's frame (`lbcs_model::QuarterTurn`).
    #[default]
    Polynomial,
}

impl Trig {
    /// The name used in generated headers.
    pub fn name(self) -> &'static str {
        match self {
            Trig::Library => "library",
            Trig::Polynomial => "polynomial",
        }
    }
}

/// Generator options. Start from [`Options::default`] or [`Options::from_env`] and set fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub struct Options {
    /// How the clamp of the closest-point parameter is differentiated.
    pub clamp: ClampRule,
    /// Compute two reciprocals with one division, `1/a = b/(a·b)` and `1/b = a/(a·b)` (on by
    /// default: it halves the divisions of the link barriers, for about one ulp).
    pub pair_reciprocals: bool,
    /// How `sin θ, cos θ` are evaluated.
    pub trig: Trig,
    /// Reassociate the derivative's products and sums near the critical path, earliest-ready
    /// first, so that a late value waits for one operation, not for every factor after it (on
    /// by default; it changes rounding, not values: see `graph::reassociate`).
    pub reassociate_products: bool,
    /// A deliberate error in the derivative: set only by [`mutants`] (feature `mutants`, for the
    /// test crate), so never in a user's kernels.
    pub(crate) mutation: Option<Mutation>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            clamp: ClampRule::default(),
            pair_reciprocals: true,
            trig: Trig::default(),
            reassociate_products: true,
            mutation: None,
        }
    }
}

impl Options {
    /// The default options, with `trig` from the environment variable `LBCS_TRIG` (`polynomial`,
    /// the default, or `library`): what `build.rs` generates, so that `lbcs codegen` can print the
    /// same. An unknown value is an error that names it.
    pub fn from_env() -> Result<Options, Error> {
        let trig = match std::env::var("LBCS_TRIG") {
            Err(std::env::VarError::NotPresent) => Trig::Polynomial,
            Ok(value) if value == "polynomial" => Trig::Polynomial,
            Ok(value) if value == "library" => Trig::Library,
            Ok(other) => return Err(Error::UnknownTrig(other)),
            Err(std::env::VarError::NotUnicode(other)) => {
                return Err(Error::UnknownTrig(other.to_string_lossy().into_owned()));
            }
        };
        Ok(Options {
            trig,
            ..Options::default()
        })
    }

    fn describe(&self) -> String {
        let mut text = format!(
            "clamp = {}, pair_reciprocals = {}, trig = {}, reassociate_products = {}",
            self.clamp.name(),
            self.pair_reciprocals,
            self.trig.name(),
            self.reassociate_products
        );
        if let Some(mutation) = self.mutation {
            text.push_str(&format!(
                ", MUTATION = {} (test only, wrong)",
                mutation.name()
            ));
        }
        text
    }
}

/// Why a kernel could not be generated.
#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// Kernels exist for `n ≥ 1` only.
    InvalidLinkCount(usize),
    /// `LBCS_TRIG` holds neither `polynomial` nor `library`.
    UnknownTrig(String),
    /// A NaN or infinite constant reached the output; Rust has no literal for it.
    NonFinite(f64),
    /// The generated tokens did not parse as a Rust file (a generator bug).
    Syntax(String),
    /// An inconsistency inside the generator (a generator bug).
    Internal(String),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidLinkCount(n) => {
                write!(f, "no kernel for n = {n}: an arm has n ≥ 1 links")
            }
            Error::UnknownTrig(value) => {
                write!(
                    f,
                    "LBCS_TRIG must be `polynomial` or `library`, got {value:?}"
                )
            }
            Error::NonFinite(value) => write!(f, "the kernel would contain the constant {value}"),
            Error::Syntax(message) => write!(f, "generated code does not parse: {message}"),
            Error::Internal(message) => write!(f, "generator bug: {message}"),
        }
    }
}

impl std::error::Error for Error {}

/// Parses and pretty-prints `tokens` behind the `@generated` header.
fn render(
    what: &str,
    options: Option<&Options>,
    stats: &[KernelStats],
    tokens: proc_macro2::TokenStream,
) -> Result<String, Error> {
    let file: syn::File = syn::parse2(tokens).map_err(|error| Error::Syntax(error.to_string()))?;
    let mut text = format!(
        "// @generated by lbcs-codegen {}, do not edit.\n// {what}\n",
        env!("CARGO_PKG_VERSION")
    );
    if let Some(options) = options {
        text.push_str(&format!("// options: {}\n", options.describe()));
    }
    for kernel in stats {
        text.push_str(&format!(
            "// {}:\n//   before CSE: {}\n//   after CSE:  {}\n",
            kernel.name, kernel.before_cse, kernel.after_cse
        ));
    }
    text.push('\n');
    text.push_str(&comments_from_markers(&prettyplease::unparse(&file)));
    Ok(text)
}

/// The printed file with each comment marker statement (see [`emit::COMMENT_MARKER`]), which the
/// printer may break over several lines, turned into a `// …` line at its indentation.
fn comments_from_markers(printed: &str) -> String {
    let prefix = format!("{}!(", emit::COMMENT_MARKER);
    let mut text = String::with_capacity(printed.len());
    let mut marker: Option<(String, String)> = None; // (indentation, arguments so far)
    for line in printed.lines() {
        let trimmed = line.trim_start();
        if marker.is_none()
            && let Some(rest) = trimmed.strip_prefix(&prefix)
        {
            marker = Some((line[..line.len() - trimmed.len()].to_owned(), String::new()));
            text_of_marker(&mut marker, rest, &mut text);
            continue;
        }
        if marker.is_some() {
            text_of_marker(&mut marker, trimmed, &mut text);
            continue;
        }
        text.push_str(line);
        text.push('\n');
    }
    text
}

/// Adds `part` to the open comment `marker`; at its closing `);`, writes the comment to `text`.
fn text_of_marker(marker: &mut Option<(String, String)>, part: &str, text: &mut String) {
    let Some((indent, arguments)) = marker else {
        return;
    };
    arguments.push_str(part);
    let Some(literal) = arguments.strip_suffix(");") else {
        return;
    };
    let comment = syn::parse_str::<syn::LitStr>(literal.trim_end_matches(','))
        .map(|literal| literal.value())
        .unwrap_or_else(|_| literal.to_owned());
    text.push_str(&format!("{indent}// {comment}\n"));
    *marker = None;
}

fn link_parts(
    n: usize,
    options: &Options,
) -> Result<(proc_macro2::TokenStream, Vec<KernelStats>), Error> {
    if n == 0 {
        return Err(Error::InvalidLinkCount(n));
    }
    let (gradient, gradient_stats) = kernels::link_function(n, true, options)?;
    let (value, value_stats) = kernels::link_function(n, false, options)?;
    Ok((
        quote::quote!(#gradient #value),
        vec![gradient_stats, value_stats],
    ))
}

/// The most links for which `build.rs` generates link kernels (`LBCS_N_MAX`), and `lbcs codegen`
/// prints them: every `n` up to it is compiled, so a build's time and memory grow with its
/// square. At 256, 8 minutes and 8.1 GB of memory on two cores (Zen 5); beyond, the kernels for
/// any `n` serve (within 2× of a generated kernel at n = 20).
pub const LINKS_LIMIT: usize = 256;

/// The most links for which `build.rs` generates Hessian kernels (`LBCS_HESSIAN_N_MAX`), and
/// `lbcs codegen --hessian` prints them: a Hessian kernel grows with `n²`, their sum with `n³`.
/// At 64 (and `LBCS_N_MAX = 64`), 2.6 minutes and 1.5 GB; beyond, the Hessian from `L`'s pose
/// form is `O(n² + q)` anyway.
pub const HESSIAN_LINKS_LIMIT: usize = 64;

/// The source of `value_gradient_{n}` and `value_{n}`, exactly as `build.rs` writes it.
pub fn link_kernels(n: usize, options: &Options) -> Result<String, Error> {
    let (tokens, stats) = link_parts(n, options)?;
    render(&format!("n = {n}"), Some(options), &stats, tokens)
}

/// The op counts of `value_gradient_{n}` and `value_{n}` (for `lbcs codegen --stats`).
pub fn link_kernel_stats(n: usize, options: &Options) -> Result<Vec<KernelStats>, Error> {
    link_parts(n, options).map(|(_, stats)| stats)
}

/// The obstacle kernels of `orders` for both coverage modes, followed by `dispatch`.
fn obstacle_parts(
    orders: &[kernels::Order],
    dispatch: proc_macro2::TokenStream,
    options: &Options,
) -> Result<(proc_macro2::TokenStream, Vec<KernelStats>), Error> {
    let mut tokens = proc_macro2::TokenStream::new();
    let mut stats = Vec::new();
    for coverage in lbcs_model::Coverage::ALL {
        for &order in orders {
            let (kernel, kernel_stats) = kernels::obstacle_function_to(coverage, order, options)?;
            tokens.extend(kernel);
            stats.push(kernel_stats);
        }
    }
    tokens.extend(dispatch);
    Ok((tokens, stats))
}

/// The first-order obstacle kernels: with the gradient, and the value alone.
fn obstacle_first_order_parts(
    options: &Options,
) -> Result<(proc_macro2::TokenStream, Vec<KernelStats>), Error> {
    let orders = [kernels::Order::Gradient, kernels::Order::Value];
    obstacle_parts(&orders, kernels::obstacle_dispatch(), options)
}

/// The source of the obstacle kernels (both coverage modes) and `obstacle_term`/`obstacle_value`.
pub fn obstacle_kernels(options: &Options) -> Result<String, Error> {
    let (tokens, stats) = obstacle_first_order_parts(options)?;
    render("obstacle kernels", Some(options), &stats, tokens)
}

/// The op counts of the obstacle kernels.
pub fn obstacle_kernel_stats(options: &Options) -> Result<Vec<KernelStats>, Error> {
    obstacle_first_order_parts(options).map(|(_, stats)| stats)
}

/// The source of the kernels for any `n` (`link_barrier_term`, `pose_value_gradient` and their
/// value-only forms): `L` through `R = Σ r_k` and the link sum, for a loop over the links.
pub fn any_n_kernels(options: &Options) -> Result<String, Error> {
    let (tokens, stats) = any_n::parts(options)?;
    render("kernels for any n", Some(options), &stats, tokens)
}

/// The op counts of the kernels for any `n`.
pub fn any_n_kernel_stats(options: &Options) -> Result<Vec<KernelStats>, Error> {
    any_n::parts(options).map(|(_, stats)| stats)
}

/// The source of `N_MAX`, `dispatch_value_gradient` and `dispatch_value` for kernels `1..=n_max`.
pub fn dispatch(n_max: usize) -> Result<String, Error> {
    render(
        &format!("dispatch for n = 1..={n_max}"),
        None,
        &[],
        kernels::dispatch_tokens(n_max),
    )
}

fn hessian_parts(
    n: usize,
    options: &Options,
) -> Result<(proc_macro2::TokenStream, Vec<KernelStats>), Error> {
    if n == 0 {
        return Err(Error::InvalidLinkCount(n));
    }
    let (tokens, stats) = kernels::link_function_to(n, kernels::Order::Hessian, options)?;
    Ok((tokens, vec![stats]))
}

/// The source of `value_gradient_hessian_{n}`: `L`, its gradient and its Hessian's upper
/// triangle, by differentiating the gradient graph once more (reverse over reverse).
pub fn hessian_kernels(n: usize, options: &Options) -> Result<String, Error> {
    let (tokens, stats) = hessian_parts(n, options)?;
    render(&format!("Hessian, n = {n}"), Some(options), &stats, tokens)
}

/// The op counts of `value_gradient_hessian_{n}`.
pub fn hessian_kernel_stats(n: usize, options: &Options) -> Result<Vec<KernelStats>, Error> {
    hessian_parts(n, options).map(|(_, stats)| stats)
}

fn obstacle_hessian_parts(
    options: &Options,
) -> Result<(proc_macro2::TokenStream, Vec<KernelStats>), Error> {
    obstacle_parts(
        &[kernels::Order::Hessian],
        hessian::obstacle_dispatch(),
        options,
    )
}

/// The source of the obstacle Hessian kernels (both coverage modes) and `obstacle_hessian`.
pub fn obstacle_hessian_kernels(options: &Options) -> Result<String, Error> {
    let (tokens, stats) = obstacle_hessian_parts(options)?;
    render("obstacle Hessian kernels", Some(options), &stats, tokens)
}

/// The op counts of the obstacle Hessian kernels.
pub fn obstacle_hessian_kernel_stats(options: &Options) -> Result<Vec<KernelStats>, Error> {
    obstacle_hessian_parts(options).map(|(_, stats)| stats)
}

/// The source of `HESSIAN_N_MAX` and `dispatch_value_gradient_hessian` for the Hessian kernels
/// `1..=bound`.
pub fn hessian_dispatch(bound: usize) -> Result<String, Error> {
    render(
        &format!("Hessian dispatch for n = 1..={bound}"),
        None,
        &[],
        hessian::dispatch_tokens(bound),
    )
}

#[cfg(test)]
mod tests;
