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

use core::fmt;

pub use graph::{ExternalCall, Graph, NodeId, Op, Sym};
pub use kernels::{Traced, trace_links, trace_obstacle};

/// How the derivative of the clamp `t = clamp(u·o, start, ρ)` (the closest point's distance along
/// the arm) is taken in the gradient. Both give the same gradient (the model's docs,
/// "Differentiating through the clamp"); second derivatives always use the chain rule.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ClampRule {
    /// The clamp contributes nothing: `t` minimises `W` over the segment, so `∂W/∂t = 0` in the
    /// interior, and at the clamps `t` follows the segment's end. It prunes the projection's
    /// subgraph from the derivative.
    #[default]
    Envelope,
    /// The chain rule through the clamp: its derivative is `1` for `0 < Ω < 1`, else `0`.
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
    /// `theta.polynomial_sin_cos()`: the runtime's inlined fdlibm polynomials,
    /// `lbcs::trig::sin_cos` (within 2 ulp of the library, property-tested against it), which
    /// vectorise across the lanes of a batch.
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

/// A deliberate error in the derivative, for tests that must prove they catch one. Never use it to
/// generate real kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mutation {
    /// Drop `R̄ += Ō·∂(obstacle sum)/∂R` in the per-`n` kernels.
    ObstacleSumPrismatic,
    /// Drop `θ̄ += Ō·∂(obstacle sum)/∂θ` in the per-`n` kernels.
    ObstacleSumTheta,
    /// Drop the adjoint of link 0's extension barrier `γ_0/Q_0` in the per-`n` kernels.
    FirstLinkBarrier,
    /// Drop the `cos θ·∂/∂sin θ` term of `∂/∂θ` in the obstacle kernels.
    ObstacleThetaSinTerm,
    /// Drop `∂(∂(obstacle sum)/∂θ)/∂R`, one second-derivative term, in the per-`n` Hessian
    /// kernels.
    HessianObstacleCross,
}

impl Mutation {
    fn name(self) -> &'static str {
        match self {
            Mutation::ObstacleSumPrismatic => "obstacle-sum-prismatic",
            Mutation::ObstacleSumTheta => "obstacle-sum-theta",
            Mutation::FirstLinkBarrier => "first-link-barrier",
            Mutation::ObstacleThetaSinTerm => "obstacle-theta-sin-term",
            Mutation::HessianObstacleCross => "hessian-obstacle-cross",
        }
    }
}

/// Generator options.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Options {
    /// How the clamp of the closest-point parameter is differentiated.
    pub clamp: ClampRule,
    /// Compute two reciprocals with one division, `1/a = b/(a·b)` and `1/b = a/(a·b)` (on by
    /// default: it halves the divisions of the link barriers, for about one ulp).
    pub pair_reciprocals: bool,
    /// How `sin θ, cos θ` are evaluated.
    pub trig: Trig,
    /// Test only: a deliberate error in the derivative.
    #[doc(hidden)]
    pub mutation: Option<Mutation>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            clamp: ClampRule::default(),
            pair_reciprocals: true,
            trig: Trig::default(),
            mutation: None,
        }
    }
}

impl Options {
    /// The default options, with `trig` from the environment variable `LBCS_TRIG` (`polynomial`,
    /// the default, or `library`): what `build.rs` generates, so that `lbcs codegen` can print the
    /// same. An unknown value is an error that names it.
    pub fn from_env() -> Result<Options, Error> {
        let trig = match std::env::var("LBCS_TRIG").as_deref() {
            Ok("polynomial") | Err(_) => Trig::Polynomial,
            Ok("library") => Trig::Library,
            Ok(other) => return Err(Error::UnknownTrig(other.to_string())),
        };
        Ok(Options {
            trig,
            ..Options::default()
        })
    }

    fn describe(&self) -> String {
        let mut text = format!(
            "clamp = {}, pair_reciprocals = {}, trig = {}",
            self.clamp.name(),
            self.pair_reciprocals,
            self.trig.name()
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

/// Arithmetic operations by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct OpCounts {
    /// Additions.
    pub add: u64,
    /// Subtractions.
    pub sub: u64,
    /// Multiplications.
    pub mul: u64,
    /// Divisions (including reciprocals `1/x`).
    pub div: u64,
    /// Negations.
    pub neg: u64,
    /// Sines (a `sin_cos` counts one sine and one cosine).
    pub sin: u64,
    /// Cosines.
    pub cos: u64,
    /// Clamps (the projection onto the covered segment).
    pub clamp: u64,
    /// Selects (which branch of a clamp is taken, for its derivative).
    pub select: u64,
    /// Calls of a caller-supplied function (the obstacle sum).
    pub call: u64,
}

impl OpCounts {
    /// The sum, saturating.
    pub fn plus(self, other: OpCounts) -> OpCounts {
        OpCounts {
            add: self.add.saturating_add(other.add),
            sub: self.sub.saturating_add(other.sub),
            mul: self.mul.saturating_add(other.mul),
            div: self.div.saturating_add(other.div),
            neg: self.neg.saturating_add(other.neg),
            sin: self.sin.saturating_add(other.sin),
            cos: self.cos.saturating_add(other.cos),
            clamp: self.clamp.saturating_add(other.clamp),
            select: self.select.saturating_add(other.select),
            call: self.call.saturating_add(other.call),
        }
    }

    /// The counts with their names, in the order of the generated headers.
    pub fn by_kind(&self) -> [(&'static str, u64); 10] {
        [
            ("add", self.add),
            ("sub", self.sub),
            ("mul", self.mul),
            ("div", self.div),
            ("neg", self.neg),
            ("sin", self.sin),
            ("cos", self.cos),
            ("clamp", self.clamp),
            ("select", self.select),
            ("call", self.call),
        ]
    }

    /// All operations, saturating.
    pub fn total(&self) -> u64 {
        self.by_kind()
            .into_iter()
            .fold(0, |total, (_, count)| total.saturating_add(count))
    }
}

impl fmt::Display for OpCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (index, (kind, count)) in self.by_kind().into_iter().enumerate() {
            let separator = if index == 0 { "" } else { ", " };
            write!(f, "{separator}{kind} {count}")?;
        }
        write!(f, " (total {})", self.total())
    }
}

/// The op counts of one generated kernel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KernelStats {
    /// The kernel's function name.
    pub name: String,
    /// The expression tree's operations, shared subexpressions counted once per use.
    pub before_cse: OpCounts,
    /// The operations actually emitted.
    pub after_cse: OpCounts,
}

impl fmt::Display for KernelStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: before CSE: {}; after CSE: {}",
            self.name, self.before_cse, self.after_cse
        )
    }
}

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
    text.push_str(&prettyplease::unparse(&file));
    Ok(text)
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

/// The source of `value_gradient_{n}` and `value_{n}`, exactly as `build.rs` writes it.
pub fn link_kernels(n: usize, options: &Options) -> Result<String, Error> {
    let (tokens, stats) = link_parts(n, options)?;
    render(&format!("n = {n}"), Some(options), &stats, tokens)
}

/// The op counts of `value_gradient_{n}` and `value_{n}` (for `lbcs codegen --stats`).
pub fn link_kernel_stats(n: usize, options: &Options) -> Result<Vec<KernelStats>, Error> {
    link_parts(n, options).map(|(_, stats)| stats)
}

fn obstacle_parts(
    options: &Options,
) -> Result<(proc_macro2::TokenStream, Vec<KernelStats>), Error> {
    let mut tokens = proc_macro2::TokenStream::new();
    let mut stats = Vec::new();
    for coverage in lbcs_model::Coverage::ALL {
        for gradient in [true, false] {
            let (kernel, kernel_stats) = kernels::obstacle_function(coverage, gradient, options)?;
            tokens.extend(kernel);
            stats.push(kernel_stats);
        }
    }
    tokens.extend(kernels::obstacle_dispatch());
    Ok((tokens, stats))
}

/// The source of the obstacle kernels (both coverage modes) and `obstacle_term`/`obstacle_value`.
pub fn obstacle_kernels(options: &Options) -> Result<String, Error> {
    let (tokens, stats) = obstacle_parts(options)?;
    render("obstacle kernels", Some(options), &stats, tokens)
}

/// The op counts of the obstacle kernels.
pub fn obstacle_kernel_stats(options: &Options) -> Result<Vec<KernelStats>, Error> {
    obstacle_parts(options).map(|(_, stats)| stats)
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
    let mut tokens = proc_macro2::TokenStream::new();
    let mut stats = Vec::new();
    for coverage in lbcs_model::Coverage::ALL {
        let (kernel, kernel_stats) =
            kernels::obstacle_function_to(coverage, kernels::Order::Hessian, options)?;
        tokens.extend(kernel);
        stats.push(kernel_stats);
    }
    tokens.extend(hessian::obstacle_dispatch());
    Ok((tokens, stats))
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
