//! Tracing: the symbolic scalar [`Sym`] records the model's arithmetic into the arena of the active
//! [`Graph::trace`].

use core::cell::RefCell;
use core::ops::{Add, Div, Mul, Neg, Sub};

use lbcs_model::Scalar;

use super::{Graph, NodeId};

thread_local! {
    /// The graph that [`Sym`] arithmetic records into, set by [`Graph::trace`].
    static ACTIVE: RefCell<Option<Graph>> = const { RefCell::new(None) };
}

/// Runs `f` on the graph of the innermost active [`Graph::trace`].
///
/// # Panics
/// When no trace is active: a `Sym` only means something inside the trace that made it.
pub(crate) fn with_active<R>(f: impl FnOnce(&mut Graph) -> R) -> R {
    ACTIVE.with_borrow_mut(|graph| f(graph.as_mut().expect("Sym used outside Graph::trace")))
}

impl Graph {
    /// Runs `f` with a fresh graph active for [`Sym`] arithmetic and returns the recorded graph.
    ///
    /// Traces nest; the previous graph is restored even if `f` panics.
    pub fn trace<T>(f: impl FnOnce() -> T) -> (Graph, T) {
        struct Restore(Option<Graph>);
        impl Drop for Restore {
            fn drop(&mut self) {
                let previous = self.0.take();
                ACTIVE.with_borrow_mut(|graph| *graph = previous);
            }
        }
        let restore = Restore(ACTIVE.with_borrow_mut(|graph| graph.replace(Graph::new())));
        let value = f();
        let graph = ACTIVE
            .with_borrow_mut(Option::take)
            .expect("the traced graph is still installed");
        drop(restore);
        (graph, value)
    }
}

/// The symbolic scalar: a handle to a node of the graph of the active [`Graph::trace`].
///
/// It implements [`Scalar`], so the model's generic functions, run on `Sym`, record themselves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sym(pub NodeId);

impl Sym {
    /// The runtime value `name`, in the active trace.
    pub fn input(name: &str) -> Sym {
        Sym(with_active(|graph| graph.input(name)))
    }

    /// `self^k` by multiplications.
    pub fn powi(self, k: i32) -> Sym {
        Sym(with_active(|graph| graph.powi(self.0, k)))
    }

    /// The node.
    pub fn id(self) -> NodeId {
        self.0
    }
}

macro_rules! binary {
    ($($trait:ident $method:ident),*) => {$(
        impl $trait for Sym {
            type Output = Sym;
            fn $method(self, rhs: Sym) -> Sym {
                Sym(with_active(|graph| graph.$method(self.0, rhs.0)))
            }
        }
    )*};
}
binary!(Add add, Sub sub, Mul mul, Div div);

impl Neg for Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        Sym(with_active(|graph| graph.neg(self.0)))
    }
}

impl Scalar for Sym {
    fn constant(value: f64) -> Self {
        Sym(with_active(|graph| graph.constant(value)))
    }
    fn sin_cos(self) -> (Self, Self) {
        with_active(|graph| (Sym(graph.sin(self.0)), Sym(graph.cos(self.0))))
    }
    fn clamp_between(self, lower: Self, upper: Self) -> Self {
        Sym(with_active(|graph| graph.clamp(self.0, lower.0, upper.0)))
    }
    fn named(self, symbol: &'static str, index: Option<usize>) -> Self {
        let label = match index {
            Some(index) => format!("{symbol}_{index}"),
            None => symbol.to_owned(),
        };
        with_active(|graph| graph.set_label(self.0, label));
        self
    }
}
