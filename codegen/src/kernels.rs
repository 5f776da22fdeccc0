//! The kernels: what is traced through the model for each, and the Rust function around the body.

use lbcs_model::{Coverage, Globals, Link, Obstacle, Pose, QuarterTurn};
use proc_macro2::TokenStream;
use quote::quote;

use crate::emit::{Body, emit_body, ident};
use crate::graph::{ExternalCall, Graph, NodeId, Op, Sym, with_active};
use crate::{ClampRule, Error, KernelStats, Mutation, Options};

/// A traced kernel: its graph and the nodes of its outputs.
pub struct Traced {
    /// The graph, with the partials built into it.
    pub graph: Graph,
    /// The output nodes, in the order of the kernel's result.
    pub outputs: Vec<NodeId>,
}

/// The names of the inputs of the per-`n` kernels.
pub(crate) fn link_field_names(k: usize) -> [String; 3] {
    [
        format!("r_max_{k}"),
        format!("gamma_{k}"),
        format!("upsilon_{k}"),
    ]
}

/// How many derivatives a kernel computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Order {
    /// The value alone.
    Value,
    /// The value and the gradient.
    Gradient,
    /// The value, the gradient and the Hessian's upper triangle.
    Hessian,
}

impl Order {
    fn of_gradient(gradient: bool) -> Order {
        if gradient {
            Order::Gradient
        } else {
            Order::Value
        }
    }
}

/// Traces `L` for `n` links; with `gradient`, also its partials `(∂/∂θ, ∂/∂r_k…)`.
///
/// Outputs: `[L]`, or `[L, ∂L/∂θ, ∂L/∂r_0, …]`.
pub fn trace_links(n: usize, gradient: bool, options: &Options) -> Traced {
    trace_links_to(n, Order::of_gradient(gradient), options)
}

/// [`trace_links`] up to `order`; the Hessian's upper triangle follows the gradient, row by row
/// (see [`crate::hessian::upper_triangle`]).
pub(crate) fn trace_links_to(n: usize, order: Order, options: &Options) -> Traced {
    let (mut graph, (value, theta, r)) = Graph::trace(|| {
        let theta = Sym::input("theta");
        let r: Vec<Sym> = (0..n).map(|k| Sym::input(&format!("r_{k}"))).collect();
        let links: Vec<Link<Sym>> = (0..n)
            .map(|k| {
                let [r_max, gamma, upsilon] = link_field_names(k);
                Link {
                    r_max: Sym::input(&r_max),
                    gamma: Sym::input(&gamma),
                    upsilon: Sym::input(&upsilon),
                }
            })
            .collect();
        let globals = Globals {
            base: Sym::input("base"),
            alpha: Sym::input("alpha"),
            a: Sym::input("a"),
            b: Sym::input("b"),
        };
        let pose = Pose::new(theta, globals.base, &r);
        let obstacle_sum = obstacle_sum_call(&pose, theta, order, options);
        let value = lbcs_model::lyapunov_with_obstacles(&pose, &r, &links, &globals, obstacle_sum);
        (value, theta, r)
    });
    let mut outputs = vec![value.id()];
    if order >= Order::Gradient {
        let first = graph.next_id();
        let wrt: Vec<NodeId> = std::iter::once(theta.id())
            .chain(r.iter().map(|r| r.id()))
            .collect();
        // The mutation drops the first reciprocal's adjoint: that of γ_0/Q_0, the first link
        // barrier the model builds.
        let skip = (options.mutation == Some(Mutation::FirstLinkBarrier)).then(|| {
            (0..graph.len())
                .map(|index| NodeId(index as u32))
                .find(|id| matches!(graph.op(*id), Op::Recip(_)))
        });
        outputs.extend(graph.gradient_skipping(
            value.id(),
            &wrt,
            ClampRule::Envelope,
            skip.flatten(),
        ));
        outputs = reassociated(&mut graph, outputs, first, options);
        if order == Order::Hessian {
            let gradient = outputs[1..].to_vec();
            outputs.extend(crate::hessian::upper_triangle(&mut graph, &gradient, &wrt));
        }
    }
    Traced { graph, outputs }
}

/// `outputs` with the nodes from `first` on, those of the derivative, reassociated for latency
/// if `options` say so (`Graph::reassociated_for_latency`). Before a Hessian is taken of them, so
/// that a Hessian kernel's gradient has the gradient kernel's bits.
pub(crate) fn reassociated(
    graph: &mut Graph,
    outputs: Vec<NodeId>,
    first: NodeId,
    options: &Options,
) -> Vec<NodeId> {
    if options.reassociate_products {
        graph.reassociated_for_latency(&outputs, first)
    } else {
        outputs
    }
}

/// The caller's obstacle sum, as an external call on the pose. With a gradient its result is an
/// `ObstacleSum` whose `d_theta` and `d_prismatic` give the call's reverse-mode rule; with a
/// Hessian, an `ObstacleHessianSum` whose second partials give the rules of those two.
pub(crate) fn obstacle_sum_call(
    pose: &Pose<Sym>,
    theta: Sym,
    order: Order,
    options: &Options,
) -> Sym {
    let arguments = vec![
        ("cos".to_owned(), pose.cos.id()),
        ("sin".to_owned(), pose.sin.id()),
        ("base".to_owned(), pose.base.id()),
        ("prismatic".to_owned(), pose.prismatic.id()),
    ];
    let (theta, prismatic) = (theta.id(), pose.prismatic.id());
    let mut partials = Vec::new();
    if order >= Order::Gradient {
        if options.mutation != Some(Mutation::ObstacleSumTheta) {
            partials.push((0, theta, 1));
        }
        if options.mutation != Some(Mutation::ObstacleSumPrismatic) {
            partials.push((0, prismatic, 2));
        }
    }
    if order == Order::Hessian {
        partials.push((1, theta, 3));
        if options.mutation != Some(Mutation::HessianObstacleCross) {
            partials.push((1, prismatic, 4));
        }
        partials.extend([(2, theta, 4), (2, prismatic, 5)]);
    }
    let fields: &[&str] = match order {
        Order::Value => &[],
        Order::Gradient => &["value", "d_theta", "d_prismatic"],
        Order::Hessian => &crate::hessian::OBSTACLE_SUM_FIELDS,
    };
    let outputs = if fields.is_empty() {
        vec![None]
    } else {
        fields.iter().map(|f| Some((*f).to_owned())).collect()
    };
    let call = ExternalCall {
        callee: "obstacles".to_owned(),
        binding: "obstacle_sum".to_owned(),
        argument_type: "Pose".to_owned(),
        arguments,
        quarter_of: Some(theta),
        outputs,
        partials,
    };
    Sym(with_active(|graph| graph.external(call))[0])
}

/// The pose and obstacle fields, the inputs of the obstacle kernels.
pub(crate) const POSE_FIELDS: [&str; 4] = ["cos", "sin", "base", "prismatic"];
pub(crate) const OBSTACLE_FIELDS: [&str; 4] = ["ox", "oy", "ro", "beta"];

/// Traces one obstacle's `W` and `β/W`; with `gradient`, also `∂(β/W)/∂θ` and `∂(β/W)/∂R`.
///
/// Outputs: `[W, β/W]`, or `[W, β/W, ∂/∂θ, ∂/∂R]`.
pub fn trace_obstacle(coverage: Coverage, gradient: bool, options: &Options) -> Traced {
    trace_obstacle_to(coverage, Order::of_gradient(gradient), options)
}

/// [`trace_obstacle`] up to `order`; with the Hessian, the outputs go on with `∂²/∂θ²`,
/// `∂²/∂θ∂R` and `∂²/∂R²`.
pub(crate) fn trace_obstacle_to(coverage: Coverage, order: Order, options: &Options) -> Traced {
    let (mut graph, (clearance, barrier, pose, frame)) = Graph::trace(|| {
        let [cos, sin, base, prismatic] = POSE_FIELDS.map(Sym::input);
        let [ox, oy, ro, beta] = OBSTACLE_FIELDS.map(Sym::input);
        let pose = Pose {
            cos,
            sin,
            base,
            prismatic,
            quarter: QuarterTurn::none(cos, sin),
        };
        let obstacle = Obstacle { ox, oy, ro, beta };
        let clearance = lbcs_model::obstacle_clearance(&pose, &obstacle, coverage);
        let barrier = lbcs_model::obstacle_barrier(&pose, &obstacle, coverage);
        let (along, across) = lbcs_model::obstacle_in_arm_frame(&pose, &obstacle);
        (clearance, barrier, pose, [along.id(), across.id()])
    });
    let mut outputs = vec![clearance.id(), barrier.id()];
    if order >= Order::Gradient {
        let first = graph.next_id();
        let partials = pose_partials(
            &mut graph,
            &pose,
            frame,
            barrier.id(),
            options.clamp,
            options.mutation,
        );
        outputs.extend(partials);
        outputs = reassociated(&mut graph, outputs, first, options);
        let [d_theta, d_prismatic] = [outputs[2], outputs[3]];
        if order == Order::Hessian {
            // The envelope rule holds for `W`, which the clamp minimises, not for its partials:
            // the second pass takes the chain rule through the clamp (math.md).
            let [theta_theta, theta_prismatic] = pose_partials(
                &mut graph,
                &pose,
                frame,
                d_theta,
                ClampRule::ChainRule,
                None,
            );
            let prismatic_prismatic =
                graph.gradient(d_prismatic, &[pose.prismatic.id()], ClampRule::ChainRule)[0];
            outputs.extend([theta_theta, theta_prismatic, prismatic_prismatic]);
        }
    }
    Traced { graph, outputs }
}

/// `[∂f/∂θ, ∂f/∂R]` of a function `f` of the pose. θ turns the arm's frame `[along, across]`
/// (`u·o`, `u⊥·o`: [`lbcs_model::obstacle_in_arm_frame`]): `∂along/∂θ = −across`,
/// `∂across/∂θ = along`. Where `f` reads cos and sin only through the frame, as the obstacle
/// terms do, `∂f/∂θ = along·∂f/∂across − across·∂f/∂along`, on adjoints that the gradient
/// computes anyway, with their common factors taken out (for `β/W`, `(across·t)·W̄`: docs/math.md).
/// Otherwise, the chain rule through cos and sin (inputs): `cos·∂f/∂sin − sin·∂f/∂cos`. The
/// mutation `ObstacleThetaFirstTerm` drops the first term.
fn pose_partials(
    graph: &mut Graph,
    pose: &Pose<Sym>,
    frame: [NodeId; 2],
    f: NodeId,
    clamp: ClampRule,
    mutation: Option<Mutation>,
) -> [NodeId; 2] {
    let trig = [pose.cos.id(), pose.sin.id()];
    // `∂f/∂θ = a·∂f/∂b − b·∂f/∂a` for `[a, b]` the frame, or cos and sin.
    let [a, b] = if graph.depends_only_through(f, &trig, &frame) {
        frame
    } else {
        trig
    };
    let partials = graph.gradient(f, &[a, b, pose.prismatic.id()], clamp);
    let d_theta = if mutation == Some(Mutation::ObstacleThetaFirstTerm) {
        let second = graph.mul(b, partials[0]);
        graph.neg(second)
    } else {
        graph.difference_of_products([a, partials[1]], [b, partials[0]])
    };
    [d_theta, partials[2]]
}

/// Which of a kernel's inputs a destructuring binds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Reads {
    /// Every input the body reads.
    All,
    /// Those that the statements up to the obstacle call read (what the pose needs).
    BeforeCall,
    /// The others, read after the call: LLVM holds a value read before the obstacle loop across
    /// it, in a register or spilled to the stack, where it would not reload it (measured: `n = 16`,
    /// `control` 912 → 839 instructions per call).
    AfterCall,
}

impl Reads {
    /// Whether a destructuring for `self` binds input `index` of `body`.
    fn binds(self, body: &Body, index: usize) -> bool {
        let (used, early) = (body.used_inputs[index], body.before_call.1[index]);
        match self {
            Reads::All => used,
            Reads::BeforeCall => early,
            Reads::AfterCall => used && !early,
        }
    }
}

/// Whether `reads` binds the input `name`.
fn binds(graph: &Graph, body: &Body, name: &str, reads: Reads) -> bool {
    graph
        .input_index(name)
        .is_some_and(|index| reads.binds(body, index))
}

/// `name` if the body reads that input, else `_`.
pub(crate) fn pattern(graph: &Graph, body: &Body, name: &str) -> TokenStream {
    if binds(graph, body, name, Reads::All) {
        let name = ident(name);
        quote!(#name)
    } else {
        quote!(_)
    }
}

/// `Struct { field, other: binding, .. }` with the fields that `reads` binds (shorthand where
/// binding and field agree), or `None` where it binds none.
pub(crate) fn struct_pattern(
    graph: &Graph,
    body: &Body,
    type_name: &str,
    fields: &[(&str, &str)],
    reads: Reads,
) -> Option<TokenStream> {
    let type_name = ident(type_name);
    let bound: Vec<_> = fields
        .iter()
        .filter(|(_, binding)| binds(graph, body, binding, reads))
        .map(|(field, binding)| {
            let (field, binding) = (ident(field), ident(binding));
            if field == binding {
                quote!(#field)
            } else {
                quote!(#field: #binding)
            }
        })
        .collect();
    let rest = (bound.len() < fields.len()).then(|| quote!(..));
    (!bound.is_empty()).then(|| quote!(#type_name { #(#bound,)* #rest }))
}

/// `let Struct { … } = *source;` for the fields that `reads` binds, or nothing.
pub(crate) fn destructure(
    graph: &Graph,
    body: &Body,
    type_name: &str,
    fields: &[(&str, &str)],
    source: TokenStream,
    reads: Reads,
) -> Option<TokenStream> {
    let pattern = struct_pattern(graph, body, type_name, fields, reads)?;
    Some(quote!(let #pattern = *#source;))
}

/// `let [Link { … }, …] = links.links();` for the link fields that `reads` binds, or nothing.
fn destructure_links(graph: &Graph, body: &Body, n: usize, reads: Reads) -> Option<TokenStream> {
    let patterns: Vec<_> = (0..n)
        .map(|k| {
            let [r_max, gamma, upsilon] = link_field_names(k);
            let fields = [
                ("r_max", &*r_max),
                ("gamma", &*gamma),
                ("upsilon", &*upsilon),
            ];
            struct_pattern(graph, body, "Link", &fields, reads)
        })
        .collect();
    if patterns.iter().all(Option::is_none) {
        return None;
    }
    let patterns = patterns.into_iter().map(|p| p.unwrap_or_else(|| quote!(_)));
    Some(quote!(let [#(#patterns),*] = links.links();))
}

/// The fields of `Globals`, each bound to a name of its own.
pub(crate) const GLOBAL_FIELDS: [(&str, &str); 4] =
    [("base", "base"), ("alpha", "alpha"), ("a", "a"), ("b", "b")];

/// `let Globals { … } = *globals;` before the obstacle call and after it (either may be empty).
pub(crate) fn destructure_globals(graph: &Graph, body: &Body) -> [Option<TokenStream>; 2] {
    [Reads::BeforeCall, Reads::AfterCall].map(|reads| {
        destructure(
            graph,
            body,
            "Globals",
            &GLOBAL_FIELDS,
            quote!(globals),
            reads,
        )
    })
}

pub(crate) fn stats(name: String, body: &Body) -> KernelStats {
    KernelStats {
        name,
        before_cse: body.tree,
        after_cse: body.emitted,
    }
}

/// The name, doc, obstacle-sum type, result type and result expression of a kernel.
pub(crate) type Signature = (String, String, TokenStream, TokenStream, TokenStream);

/// `value_gradient_{n}` (with `gradient`) or `value_{n}`.
pub fn link_function(
    n: usize,
    gradient: bool,
    options: &Options,
) -> Result<(TokenStream, KernelStats), Error> {
    link_function_to(n, Order::of_gradient(gradient), options)
}

/// `value_{n}`, `value_gradient_{n}` or `value_gradient_hessian_{n}`, by `order`.
pub(crate) fn link_function_to(
    n: usize,
    order: Order,
    options: &Options,
) -> Result<(TokenStream, KernelStats), Error> {
    let traced = trace_links_to(n, order, options);
    let graph = &traced.graph;
    let body = emit_body(graph, &traced.outputs, options)?;
    let r_patterns = (0..n).map(|k| pattern(graph, &body, &format!("r_{k}")));
    let [early_links, late_links] = [Reads::BeforeCall, Reads::AfterCall]
        .map(|reads| destructure_links(graph, &body, n, reads));
    let [early_globals, late_globals] = destructure_globals(graph, &body);
    let theta = pattern(graph, &body, "theta");
    let (before_call, after_call) = body.statements.split_at(body.before_call.0);
    let outputs = &body.outputs;
    let n_literal = proc_macro2::Literal::usize_unsuffixed(n);
    let (name, doc, sum_type, result_type, result) = link_signature(n, order, outputs);
    let function_name = ident(&name);
    // Always inlined (but the large Hessians): with a plain `#[inline]` LLVM kept the kernel out
    // of line in `control`, which then paid for the call and the spills around it.
    let inline = match order {
        Order::Hessian => quote!(#[inline]),
        Order::Value | Order::Gradient => quote!(#[inline(always)]),
    };
    let tokens = quote! {
        #[doc = #doc]
        #inline
        #[allow(clippy::too_many_lines)]
        pub fn #function_name<S: Real, E>(
            #theta: S,
            r: &[S; #n_literal],
            links: impl LinkArray<S, #n_literal>,
            globals: &Globals<S>,
            obstacles: impl FnOnce(&Pose<S>) -> Result<#sum_type, E>,
        ) -> Result<#result_type, E> {
            let [#(#r_patterns),*] = *r;
            #early_links
            #early_globals
            #(#before_call)*
            #late_links
            #late_globals
            #(#after_call)*
            Ok(#result)
        }
    };
    Ok((tokens, stats(name, &body)))
}

/// The signature of the per-`n` kernel of `order`, around the body's `outputs`.
fn link_signature(n: usize, order: Order, outputs: &[TokenStream]) -> Signature {
    let n_literal = proc_macro2::Literal::usize_unsuffixed(n);
    match order {
        Order::Value => {
            let value = &outputs[0];
            (
                format!("value_{n}"),
                format!(
                    " `L` for {n} link(s); `obstacles` supplies the obstacle sum at the pose (and \
                     may reject the state)."
                ),
                quote!(S),
                quote!(S),
                quote!(#value),
            )
        }
        Order::Gradient => {
            let (value, d_theta, d_r) = (&outputs[0], &outputs[1], &outputs[2..]);
            (
                format!("value_gradient_{n}"),
                format!(
                    " `L` and its gradient for {n} link(s); `obstacles` supplies the obstacle sum \
                     and its partials at the pose (and may reject the state)."
                ),
                quote!(ObstacleSum<S>),
                quote!(ValueGradient<#n_literal, S>),
                quote!(ValueGradient { value: #value, d_theta: #d_theta, d_r: [#(#d_r),*] }),
            )
        }
        Order::Hessian => crate::hessian::link_signature(n, outputs),
    }
}

/// `obstacle_value_{mode}`, `obstacle_{mode}` or `obstacle_hessian_{mode}`, by `order`.
pub(crate) fn obstacle_function_to(
    coverage: Coverage,
    order: Order,
    options: &Options,
) -> Result<(TokenStream, KernelStats), Error> {
    let traced = trace_obstacle_to(coverage, order, options);
    let graph = &traced.graph;
    let body = emit_body(graph, &traced.outputs, options)?;
    // And the quarter turn, which an obstacle kernel never reads (its caller has turned the
    // frame): the pattern ends in `..`.
    let pose_fields: Vec<_> = POSE_FIELDS
        .iter()
        .chain(&["quarter"])
        .map(|f| (*f, *f))
        .collect();
    let obstacle_fields = OBSTACLE_FIELDS.map(|f| (f, f));
    let pose = destructure(graph, &body, "Pose", &pose_fields, quote!(pose), Reads::All);
    let obstacle = destructure(
        graph,
        &body,
        "Obstacle",
        &obstacle_fields,
        quote!(obstacle),
        Reads::All,
    );
    let statements = &body.statements;
    let outputs = &body.outputs;
    let (clearance, value) = (&outputs[0], &outputs[1]);
    let mode = coverage.name();
    let (name, doc, result_type, result) = match order {
        Order::Hessian => crate::hessian::obstacle_signature(mode, outputs),
        Order::Gradient => {
            let (d_theta, d_prismatic) = (&outputs[2], &outputs[3]);
            (
                format!("obstacle_{mode}"),
                format!(
                    " One obstacle's `β/W` with its partials by θ and `R` (`{mode}` coverage); the \
                 caller checks `clearance > 0`."
                ),
                quote!(ObstacleTerm<S>),
                quote!(ObstacleTerm {
                    clearance: #clearance,
                    value: #value,
                    d_theta: #d_theta,
                    d_prismatic: #d_prismatic,
                }),
            )
        }
        Order::Value => (
            format!("obstacle_value_{mode}"),
            format!(
                " One obstacle's `W` and `β/W` (`{mode}` coverage); the caller checks \
                 `clearance > 0`."
            ),
            quote!(ObstacleValue<S>),
            quote!(ObstacleValue { clearance: #clearance, value: #value }),
        ),
    };
    let function_name = ident(&name);
    let tokens = quote! {
        #[doc = #doc]
        #[inline(always)]
        #[must_use]
        pub fn #function_name<S: Real>(pose: &Pose<S>, obstacle: &Obstacle<S>) -> #result_type {
            #pose
            #obstacle
            #(#statements)*
            #result
        }
    };
    Ok((tokens, stats(name, &body)))
}

/// `obstacle_term` and `obstacle_value`: the kernels by coverage mode.
pub fn obstacle_dispatch() -> TokenStream {
    let modes: Vec<TokenStream> = Coverage::ALL
        .iter()
        .map(|coverage| {
            let variant = ident(match coverage {
                Coverage::Prismatic => "Prismatic",
                Coverage::WholeArm => "WholeArm",
            });
            quote!(Coverage::#variant)
        })
        .collect();
    let term_kernels = Coverage::ALL.map(|c| ident(&format!("obstacle_{}", c.name())));
    let value_kernels = Coverage::ALL.map(|c| ident(&format!("obstacle_value_{}", c.name())));
    quote! {
        /// The obstacle kernel for a coverage mode: `β/W` and its partials by θ and `R`.
        #[inline]
        #[must_use]
        pub fn obstacle_term<S: Real>(coverage: Coverage, pose: &Pose<S>, obstacle: &Obstacle<S>) -> ObstacleTerm<S> {
            match coverage {
                #(#modes => #term_kernels(pose, obstacle),)*
            }
        }

        /// The value-only obstacle kernel for a coverage mode: `W` and `β/W`.
        #[inline]
        #[must_use]
        pub fn obstacle_value<S: Real>(coverage: Coverage, pose: &Pose<S>, obstacle: &Obstacle<S>) -> ObstacleValue<S> {
            match coverage {
                #(#modes => #value_kernels(pose, obstacle),)*
            }
        }
    }
}

/// `N_MAX`, `dispatch_value_gradient`, `dispatch_value` and `with_links` for kernels
/// `1..=n_max`.
pub fn dispatch_tokens(n_max: usize) -> TokenStream {
    let n_max_literal = proc_macro2::Literal::usize_unsuffixed(n_max);
    let gradient_arms = (1..=n_max).map(|n| {
        let n_literal = proc_macro2::Literal::usize_unsuffixed(n);
        let kernel = ident(&format!("value_gradient_{n}"));
        quote! {
            #n_literal => {
                let r = <&[S; #n_literal]>::try_from(r).ok()?;
                let links = links.array::<#n_literal>()?;
                let d_r = <&mut [S; #n_literal]>::try_from(d_r).ok()?;
                Some(#kernel(theta, r, links, globals, obstacles).map(|gradient| {
                    for (out, partial) in d_r.iter_mut().zip(gradient.d_r) {
                        *out = partial;
                    }
                    (gradient.value, gradient.d_theta)
                }))
            }
        }
    });
    let value_arms = (1..=n_max).map(|n| {
        let n_literal = proc_macro2::Literal::usize_unsuffixed(n);
        let kernel = ident(&format!("value_{n}"));
        quote! {
            #n_literal => {
                let r = <&[S; #n_literal]>::try_from(r).ok()?;
                let links = <&[Link<S>; #n_literal]>::try_from(links).ok()?;
                Some(#kernel(theta, r, links, globals, obstacles))
            }
        }
    });
    let links_arms = (1..=n_max).map(|n| {
        let n_literal = proc_macro2::Literal::usize_unsuffixed(n);
        quote!(#n_literal => Some(work.run::<#n_literal>()),)
    });
    let (gradient_body, value_body, links_body) = if n_max == 0 {
        (
            quote!(let _ = (theta, r, links, globals, obstacles, d_r); None),
            quote!(let _ = (theta, r, links, globals, obstacles); None),
            quote!(let _ = (n, work); None),
        )
    } else {
        (
            quote!(match r.len() { #(#gradient_arms)* _ => None }),
            quote!(match r.len() { #(#value_arms)* _ => None }),
            quote!(match n { #(#links_arms)* _ => None }),
        )
    };
    quote! {
        /// Largest `n` with a generated kernel.
        pub const N_MAX: usize = #n_max_literal;

        /// Runs the generated value+gradient kernel for `r.len()` links, writing `∂L/∂r_k` into
        /// `d_r`; returns `(L, ∂L/∂θ)`, or `None` when no kernel exists for that `n` (or the
        /// slices disagree). Always inlined: for a compile-time `n` the `match` then folds to
        /// the one kernel, so `Controller<N>` dispatches statically.
        #[inline(always)]
        pub fn dispatch_value_gradient<S: Real, E>(
            theta: S,
            r: &[S],
            links: &[Link<S>],
            globals: &Globals<S>,
            obstacles: impl FnOnce(&Pose<S>) -> Result<ObstacleSum<S>, E>,
            d_r: &mut [S],
        ) -> Option<Result<(S, S), E>> {
            dispatch_value_gradient_from(theta, r, links, globals, obstacles, d_r)
        }

        /// [`dispatch_value_gradient`] for links stored in any [`LinkSlice`] (a controller's
        /// columns, for one): each kernel reads them where it needs them.
        #[inline(always)]
        pub(crate) fn dispatch_value_gradient_from<S: Real, E>(
            theta: S,
            r: &[S],
            links: impl LinkSlice<S>,
            globals: &Globals<S>,
            obstacles: impl FnOnce(&Pose<S>) -> Result<ObstacleSum<S>, E>,
            d_r: &mut [S],
        ) -> Option<Result<(S, S), E>> {
            #gradient_body
        }

        /// Runs the generated value-only kernel for `r.len()` links; `None` when none exists (or
        /// the slices disagree). Always inlined, like `dispatch_value_gradient`.
        #[inline(always)]
        pub fn dispatch_value<S: Real, E>(
            theta: S,
            r: &[S],
            links: &[Link<S>],
            globals: &Globals<S>,
            obstacles: impl FnOnce(&Pose<S>) -> Result<S, E>,
        ) -> Option<Result<S, E>> {
            #value_body
        }

        /// Runs `work` for `n` links fixed at compile time, or returns `None` when no kernel
        /// exists for that `n`: a run-time `n` dispatched once, to code specialised for it.
        pub fn with_links<W: ForLinks>(n: usize, work: W) -> Option<W::Output> {
            #links_body
        }
    }
}
