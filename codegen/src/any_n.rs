//! The kernels for any number of links: one per link, one per pose.
//!
//! `L = H·(α + Σ_k ℓ_k(r_k) + Σ_i β_i/W_i)` reads the extensions only through `R = Σ r_k` (in the
//! pose and so in `H` and `W_i`) and the link sum `Σ_k ℓ_k` (the model's `lyapunov_with_sums`).
//! So `∂L/∂r_k = ∂L/∂R + ∂L/∂(Σ ℓ)·ℓ_k'(r_k)`, with `∂L/∂(Σ ℓ) = H`. The generator emits
//!
//! * `link_barrier_term(r, link)`: `ℓ_k` and `ℓ_k'` of one link, traced from `link_barrier`;
//! * `pose_value_gradient(θ, R, Σ ℓ, globals, obstacles)`: `L`, `∂L/∂θ`, `∂L/∂R` (the sums held
//!   fixed) and `∂L/∂(Σ ℓ)`, traced from `lyapunov_with_sums` with the obstacle sum as an external
//!   call (as in the per-`n` kernels);
//! * their value-only forms, `link_barrier_value` and `pose_value`.
//!
//! The runtime loops over the links once: `O(n + q)` work for any `n`, with no allocation.

use lbcs_model::{Globals, Link, Pose};
use proc_macro2::TokenStream;
use quote::quote;

use crate::emit::{emit_body, ident};
use crate::graph::{Graph, Sym};
use crate::kernels::{
    Order, Reads, Traced, destructure, destructure_globals, obstacle_sum_call, pattern,
    reassociated, stats,
};
use crate::{ClampRule, Error, KernelStats, Options};

/// The link's fields, as inputs of the link kernel.
const LINK_FIELDS: [&str; 3] = ["r_max", "gamma", "upsilon"];
/// The globals' fields, as inputs of the pose kernel.
const GLOBAL_FIELDS: [&str; 4] = ["base", "alpha", "a", "b"];

/// Traces one link's barrier `ℓ = γ/Q + Υ/S`; with a gradient, also `ℓ' = dℓ/dr`.
///
/// Outputs: `[ℓ]` or `[ℓ, ℓ']`.
pub(crate) fn trace_link(order: Order) -> Traced {
    let (mut graph, (value, r)) = Graph::trace(|| {
        let r = Sym::input("r");
        let [r_max, gamma, upsilon] = LINK_FIELDS.map(Sym::input);
        let link = Link {
            r_max,
            gamma,
            upsilon,
        };
        (lbcs_model::link_barrier(r, &link), r)
    });
    let mut outputs = vec![value.id()];
    if order >= Order::Gradient {
        outputs.extend(graph.gradient(value.id(), &[r.id()], ClampRule::Envelope));
    }
    Traced { graph, outputs }
}

/// Traces `L` from the pose `(θ, R)`, the link sum and the obstacle sum (an external call on the
/// pose); with a gradient, also `∂L/∂θ`, `∂L/∂R` and `∂L/∂(Σ ℓ)`, the sums held fixed except
/// through the obstacle call's own partials.
///
/// Outputs: `[L]` or `[L, ∂L/∂θ, ∂L/∂R, ∂L/∂(Σ ℓ)]`.
pub(crate) fn trace_pose(order: Order, options: &Options) -> Traced {
    let (mut graph, (value, wrt)) = Graph::trace(|| {
        let theta = Sym::input("theta");
        let prismatic = Sym::input("prismatic");
        let link_sum = Sym::input("link_sum");
        let [base, alpha, a, b] = GLOBAL_FIELDS.map(Sym::input);
        let globals = Globals { base, alpha, a, b };
        let pose = Pose::new(theta, base, &[prismatic]);
        let obstacle_sum = obstacle_sum_call(&pose, theta, order, options);
        let value = lbcs_model::lyapunov_with_sums(&pose, &globals, link_sum, obstacle_sum);
        (value, [theta.id(), prismatic.id(), link_sum.id()])
    });
    let mut outputs = vec![value.id()];
    if order >= Order::Gradient {
        let first = graph.next_id();
        outputs.extend(graph.gradient(value.id(), &wrt, options.clamp));
        outputs = reassociated(&mut graph, outputs, first, options);
    }
    Traced { graph, outputs }
}

/// `link_barrier_term` (with a gradient) or `link_barrier_value`.
fn link_function(order: Order, options: &Options) -> Result<(TokenStream, KernelStats), Error> {
    let traced = trace_link(order);
    let graph = &traced.graph;
    let body = emit_body(graph, &traced.outputs, options)?;
    let r = pattern(graph, &body, "r");
    let link = destructure(
        graph,
        &body,
        "Link",
        &LINK_FIELDS.map(|f| (f, f)),
        quote!(link),
        Reads::All,
    );
    let statements = &body.statements;
    let outputs = &body.outputs;
    let value = &outputs[0];
    let (name, doc, result_type, result) = if order >= Order::Gradient {
        let d_r = &outputs[1];
        (
            "link_barrier_term",
            " One link's barrier `ℓ = γ/Q + Υ/S` and its derivative by the extension `r`; the \
             caller checks `0 < r < r_max`.",
            quote!(LinkBarrierTerm<S>),
            quote!(LinkBarrierTerm { value: #value, d_r: #d_r }),
        )
    } else {
        (
            "link_barrier_value",
            " One link's barrier `ℓ = γ/Q + Υ/S`; the caller checks `0 < r < r_max`.",
            quote!(S),
            quote!(#value),
        )
    };
    let function_name = ident(name);
    let tokens = quote! {
        #[doc = #doc]
        #[inline(always)]
        #[must_use]
        #[allow(clippy::let_and_return)]
        pub fn #function_name<S: Real>(#r: S, link: &Link<S>) -> #result_type {
            #link
            #(#statements)*
            #result
        }
    };
    Ok((tokens, stats(name.to_owned(), &body)))
}

/// `pose_value_gradient` (with a gradient) or `pose_value`.
fn pose_function(order: Order, options: &Options) -> Result<(TokenStream, KernelStats), Error> {
    let traced = trace_pose(order, options);
    let graph = &traced.graph;
    let body = emit_body(graph, &traced.outputs, options)?;
    let [theta, prismatic, link_sum] = ["theta", "prismatic", "link_sum"].map(|name| {
        let pattern = pattern(graph, &body, name);
        quote!(#pattern: S)
    });
    let [early_globals, late_globals] = destructure_globals(graph, &body);
    let (before_call, after_call) = body.statements.split_at(body.before_call.0);
    let outputs = &body.outputs;
    let value = &outputs[0];
    let (name, doc, sum_type, result_type, result) = if order >= Order::Gradient {
        let (d_theta, d_prismatic, d_link_sum) = (&outputs[1], &outputs[2], &outputs[3]);
        (
            "pose_value_gradient",
            " `L` at the pose `(θ, R)` with the link sum `Σ ℓ_k`, and its partials by θ, `R` and \
             the link sum (`∂L/∂r_k = d_prismatic + d_link_sum·ℓ_k'`); `obstacles` supplies the \
             obstacle sum and its partials at the pose (and may reject the state).",
            quote!(ObstacleSum<S>),
            quote!(PoseGradient<S>),
            quote!(PoseGradient {
                value: #value,
                d_theta: #d_theta,
                d_prismatic: #d_prismatic,
                d_link_sum: #d_link_sum,
            }),
        )
    } else {
        (
            "pose_value",
            " `L` at the pose `(θ, R)` with the link sum `Σ ℓ_k`; `obstacles` supplies the \
             obstacle sum at the pose (and may reject the state).",
            quote!(S),
            quote!(S),
            quote!(#value),
        )
    };
    let function_name = ident(name);
    let tokens = quote! {
        #[doc = #doc]
        #[inline(always)]
        pub fn #function_name<S: Real, E>(
            #theta,
            #prismatic,
            #link_sum,
            globals: &Globals<S>,
            obstacles: impl FnOnce(&Pose<S>) -> Result<#sum_type, E>,
        ) -> Result<#result_type, E> {
            #early_globals
            #(#before_call)*
            #late_globals
            #(#after_call)*
            Ok(#result)
        }
    };
    Ok((tokens, stats(name.to_owned(), &body)))
}

/// The tokens and op counts of the four kernels for any `n`.
pub(crate) fn parts(options: &Options) -> Result<(TokenStream, Vec<KernelStats>), Error> {
    let mut tokens = TokenStream::new();
    let mut all_stats = Vec::new();
    for order in [Order::Gradient, Order::Value] {
        for (kernel, kernel_stats) in [
            link_function(order, options)?,
            pose_function(order, options)?,
        ] {
            tokens.extend(kernel);
            all_stats.push(kernel_stats);
        }
    }
    Ok((tokens, all_stats))
}
