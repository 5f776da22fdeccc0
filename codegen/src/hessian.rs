//! The Hessian kernels: the generator differentiates its own gradient graph once more.
//!
//! Each partial `∂L/∂z_i` is a node of the arena, so a second reverse pass from it gives row `i`
//! of the Hessian (reverse over reverse), built into the same arena: the second partials share
//! subexpressions with the value, the gradient and each other. Only the upper triangle is
//! traced (`j ≥ i`); the kernels read the lower one from it, so each entry is computed once.
//!
//! The obstacle sum is an external call: its second partials `∂²/∂θ², ∂²/∂θ∂R, ∂²/∂R²` are three
//! more outputs of the call, which the obstacle Hessian kernels compute.

use proc_macro2::TokenStream;
use quote::quote;

use crate::ClampRule;
use crate::emit::ident;
use crate::graph::{Graph, NodeId};
use crate::kernels::Signature;

/// The fields of `ObstacleHessianSum`, in the order of the external call's outputs.
pub(crate) const OBSTACLE_SUM_FIELDS: [&str; 6] = [
    "value",
    "d_theta",
    "d_prismatic",
    "d_theta_theta",
    "d_theta_prismatic",
    "d_prismatic_prismatic",
];

/// The upper triangle, row by row (`(i, j)` for `j ≥ i`), of the Jacobian of the partials
/// `gradient` by the variables `wrt`: the Hessian, by one reverse pass per row.
///
/// The first pass took the envelope rule at the clamp, which holds for the minimised distance
/// only; the partials are not minimised, so this pass takes the chain rule (math.md).
pub(crate) fn upper_triangle(
    graph: &mut Graph,
    gradient: &[NodeId],
    wrt: &[NodeId],
) -> Vec<NodeId> {
    let mut entries = Vec::new();
    for (i, &partial) in gradient.iter().enumerate() {
        entries.extend(graph.gradient(partial, &wrt[i..], ClampRule::ChainRule));
    }
    entries
}

/// The position of entry `(i, j)` of an `m × m` symmetric matrix in its upper triangle, row by
/// row; `(j, i)` shares it.
fn triangle_index(m: usize, i: usize, j: usize) -> usize {
    let (i, j) = (i.min(j), i.max(j));
    i * m - i * (i + 1) / 2 + j
}

/// The signature of `value_gradient_hessian_{n}` around the body's `outputs`
/// (`[L, ∂L/∂θ, ∂L/∂r_k…, upper triangle…]`).
pub(crate) fn link_signature(n: usize, outputs: &[TokenStream]) -> Signature {
    let n_literal = proc_macro2::Literal::usize_unsuffixed(n);
    let m = n + 1;
    let (value, d_theta, d_r) = (&outputs[0], &outputs[1], &outputs[2..m + 1]);
    let hessian = &outputs[m + 1..];
    let entry = |i: usize, j: usize| &hessian[triangle_index(m, i, j)];
    let theta_theta = entry(0, 0);
    let theta_r = (1..m).map(|k| entry(0, k));
    let r_r = (1..m).map(|j| {
        let row = (1..m).map(move |k| entry(j, k));
        quote!([#(#row),*])
    });
    (
        format!("value_gradient_hessian_{n}"),
        format!(
            " `L`, its gradient and its Hessian for {n} link(s); `obstacles` supplies the obstacle \
             sum and its first and second partials at the pose (and may reject the state)."
        ),
        quote!(ObstacleHessianSum<S>),
        quote!(ValueGradientHessian<#n_literal, S>),
        quote!(ValueGradientHessian {
            value: #value,
            d_theta: #d_theta,
            d_r: [#(#d_r),*],
            d_theta_theta: #theta_theta,
            d_theta_r: [#(#theta_r),*],
            d_r_r: [#(#r_r),*],
        }),
    )
}

/// The name, doc, result type and result of `obstacle_hessian_{mode}` around the body's
/// `outputs` (`[W, β/W, ∂/∂θ, ∂/∂R, ∂²/∂θ², ∂²/∂θ∂R, ∂²/∂R²]`).
pub(crate) fn obstacle_signature(
    mode: &str,
    outputs: &[TokenStream],
) -> (String, String, TokenStream, TokenStream) {
    let [
        clearance,
        value,
        d_theta,
        d_prismatic,
        theta_theta,
        theta_prismatic,
        prismatic_prismatic,
    ] = [0, 1, 2, 3, 4, 5, 6].map(|k| &outputs[k]);
    (
        format!("obstacle_hessian_{mode}"),
        format!(
            " One obstacle's `β/W` with its first and second partials by θ and `R` (`{mode}` \
             coverage); the caller checks `clearance > 0`."
        ),
        quote!(ObstacleHessianTerm<S>),
        quote!(ObstacleHessianTerm {
            clearance: #clearance,
            value: #value,
            d_theta: #d_theta,
            d_prismatic: #d_prismatic,
            d_theta_theta: #theta_theta,
            d_theta_prismatic: #theta_prismatic,
            d_prismatic_prismatic: #prismatic_prismatic,
        }),
    )
}

/// `obstacle_hessian`: the obstacle Hessian kernel by coverage mode.
pub(crate) fn obstacle_dispatch() -> TokenStream {
    let [prismatic, whole_arm] =
        lbcs_model::Coverage::ALL.map(|c| ident(&format!("obstacle_hessian_{}", c.name())));
    quote! {
        /// The obstacle Hessian kernel for a coverage mode: `β/W` with its first and second
        /// partials by θ and `R`.
        #[inline]
        #[must_use]
        pub fn obstacle_hessian<S: Real>(
            coverage: Coverage,
            pose: &Pose<S>,
            obstacle: &Obstacle<S>,
        ) -> ObstacleHessianTerm<S> {
            match coverage {
                Coverage::Prismatic => #prismatic(pose, obstacle),
                Coverage::WholeArm => #whole_arm(pose, obstacle),
            }
        }
    }
}

/// `HESSIAN_N_MAX` and `dispatch_value_gradient_hessian` for the Hessian kernels `1..=bound`.
pub(crate) fn dispatch_tokens(bound: usize) -> TokenStream {
    let bound_literal = proc_macro2::Literal::usize_unsuffixed(bound);
    let arms = (1..=bound).map(|n| {
        let n_literal = proc_macro2::Literal::usize_unsuffixed(n);
        let square = proc_macro2::Literal::usize_unsuffixed(n * n);
        let kernel = ident(&format!("value_gradient_hessian_{n}"));
        quote! {
            #n_literal => {
                let r = <&[S; #n_literal]>::try_from(r).ok()?;
                let links = <&[Link<S>; #n_literal]>::try_from(links).ok()?;
                let d_r = <&mut [S; #n_literal]>::try_from(d_r).ok()?;
                let d_theta_r = <&mut [S; #n_literal]>::try_from(d_theta_r).ok()?;
                let d_r_r = <&mut [S; #square]>::try_from(d_r_r).ok()?;
                Some(#kernel(theta, r, links, globals, obstacles).map(|h| {
                    *d_r = h.d_r;
                    *d_theta_r = h.d_theta_r;
                    for (row, out) in h.d_r_r.iter().zip(d_r_r.chunks_exact_mut(#n_literal)) {
                        out.copy_from_slice(row);
                    }
                    (h.value, h.d_theta, h.d_theta_theta)
                }))
            }
        }
    });
    let body = if bound == 0 {
        quote!(let _ = (theta, r, links, globals, obstacles, d_r, d_theta_r, d_r_r); None)
    } else {
        quote!(match r.len() { #(#arms)* _ => None })
    };
    quote! {
        /// Largest `n` with a generated Hessian kernel.
        pub const HESSIAN_N_MAX: usize = #bound_literal;

        /// Runs the generated Hessian kernel for `r.len()` links, writing `∂L/∂r_k` into `d_r`,
        /// `∂²L/∂θ∂r_k` into `d_theta_r` and `∂²L/∂r_j∂r_k` into `d_r_r` (`n × n`, row by
        /// row); returns `(L, ∂L/∂θ, ∂²L/∂θ²)`, or `None` when no kernel exists for that `n` (or
        /// the slices disagree). Always inlined, like `dispatch_value_gradient`.
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        pub fn dispatch_value_gradient_hessian<S: Real, E>(
            theta: S,
            r: &[S],
            links: &[Link<S>],
            globals: &Globals<S>,
            obstacles: impl FnOnce(&Pose<S>) -> Result<ObstacleHessianSum<S>, E>,
            d_r: &mut [S],
            d_theta_r: &mut [S],
            d_r_r: &mut [S],
        ) -> Option<Result<(S, S, S), E>> {
            #body
        }
    }
}

#[cfg(test)]
mod tests {
    use lbcs_model::Coverage;

    use super::triangle_index;
    use crate::kernels::{Order, trace_obstacle_to};
    use crate::{Error, Options};

    #[test]
    fn the_triangle_is_enumerated_row_by_row() {
        let m = 4;
        let mut next = 0;
        for i in 0..m {
            for j in i..m {
                assert_eq!(triangle_index(m, i, j), next);
                assert_eq!(triangle_index(m, j, i), next);
                next += 1;
            }
        }
    }

    /// The obstacle Hessian, interpreted, against central differences of the interpreted
    /// gradient, in each closest-point regime: the second pass must take the chain rule through
    /// the clamp (in the interior the path through the projection matters).
    #[test]
    fn obstacle_second_partials_match_differences_of_the_first_in_every_regime() {
        let traced = trace_obstacle_to(Coverage::Prismatic, Order::Hessian, &Options::default());
        let graph = &traced.graph;
        let eval = |theta: f64, prismatic: f64, ox: f64, oy: f64| {
            let (sin, cos) = theta.sin_cos();
            let mut inputs = vec![0.0; graph.input_names().len()];
            for (name, value) in [
                ("cos", cos),
                ("sin", sin),
                ("base", 1.0),
                ("prismatic", prismatic),
                ("ox", ox),
                ("oy", oy),
                ("ro", 0.3),
                ("beta", 0.1),
            ] {
                if let Some(index) = graph.input_index(name) {
                    inputs[index] = value;
                }
            }
            let values = graph.eval_all(&inputs, &mut |_, _| Vec::new());
            traced
                .outputs
                .iter()
                .map(|o| values[o.index()])
                .collect::<Vec<_>>()
        };
        // Interior (foot of the perpendicular on the segment), beyond the end, behind the start.
        for (ox, oy) in [(1.8, 0.9), (3.5, 0.4), (0.2, -0.9)] {
            let (theta, prismatic, h) = (0.1, 1.5, 1e-5);
            let at = eval(theta, prismatic, ox, oy);
            let by_theta = |s: f64| eval(theta + s, prismatic, ox, oy);
            let by_prismatic = |s: f64| eval(theta, prismatic + s, ox, oy);
            let difference =
                |f: &dyn Fn(f64) -> Vec<f64>, k: usize| (f(h)[k] - f(-h)[k]) / (2.0 * h);
            let expected = [
                difference(&by_theta, 2),
                difference(&by_prismatic, 2),
                difference(&by_prismatic, 3),
            ];
            for (got, want) in at[4..].iter().zip(expected) {
                assert!(
                    (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                    "obstacle at ({ox}, {oy}): {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn hessian_kernels_are_deterministic_and_need_a_link() {
        let options = Options::default();
        assert_eq!(
            crate::hessian_kernels(0, &options),
            Err(Error::InvalidLinkCount(0))
        );
        let once = crate::hessian_kernels(2, &options).unwrap();
        assert_eq!(once, crate::hessian_kernels(2, &options).unwrap());
        assert!(once.contains("pub fn value_gradient_hessian_2<S: Real, E>"));
        syn::parse_file(&once).expect("parses");
    }
}
