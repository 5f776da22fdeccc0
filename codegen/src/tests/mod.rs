//! Unit tests: the simplifier, the printer, the derivative of every op, and the kernels against
//! the model in f64 (finite differences) in all three regimes of the clamp.

mod differentiation;
mod emitted;
mod fixtures;
mod interpreter;
mod kernels;
mod printer;
mod reassociation;
mod simplifier;
