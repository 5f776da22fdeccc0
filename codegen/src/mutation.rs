//! Deliberately wrong kernels, for the tests that must prove they catch a wrong derivative.
//!
//! Each [`Mutation`] drops one term of a derivative while the generator traces it. The kernels are
//! reachable only through [`mutants`], behind the non-default feature `mutants`, which only the
//! workspace's test crate `lbcs-mutants` enables: a user's build generates and exposes none.

/// A deliberate error in the derivative.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(not(any(test, feature = "mutants")), allow(dead_code))]
pub enum Mutation {
    /// Drop `R̄ += Ō·∂(obstacle sum)/∂R` in the per-`n` kernels.
    ObstacleSumPrismatic,
    /// Drop `θ̄ += Ō·∂(obstacle sum)/∂θ` in the per-`n` kernels.
    ObstacleSumTheta,
    /// Drop the adjoint of link 0's extension barrier `γ_0/Q_0` in the per-`n` kernels.
    FirstLinkBarrier,
    /// Drop the first term of `∂/∂θ` in the obstacle kernels: `along·∂/∂across`.
    ObstacleThetaFirstTerm,
    /// Drop `∂(∂(obstacle sum)/∂θ)/∂R`, one second-derivative term, in the per-`n` Hessian
    /// kernels.
    HessianObstacleCross,
}

impl Mutation {
    /// Every mutation, in a fixed order.
    #[cfg_attr(not(feature = "mutants"), allow(dead_code))]
    pub const ALL: [Mutation; 5] = [
        Mutation::ObstacleSumPrismatic,
        Mutation::ObstacleSumTheta,
        Mutation::FirstLinkBarrier,
        Mutation::ObstacleThetaFirstTerm,
        Mutation::HessianObstacleCross,
    ];

    /// A snake-case name, for the generated header and the mutant's module.
    pub fn name(self) -> &'static str {
        match self {
            Mutation::ObstacleSumPrismatic => "obstacle_sum_prismatic",
            Mutation::ObstacleSumTheta => "obstacle_sum_theta",
            Mutation::FirstLinkBarrier => "first_link_barrier",
            Mutation::ObstacleThetaFirstTerm => "obstacle_theta_first_term",
            Mutation::HessianObstacleCross => "hessian_obstacle_cross",
        }
    }
}

/// The mutant kernels (feature `mutants`; test only).
#[cfg(feature = "mutants")]
pub mod mutants {
    pub use super::Mutation;
    use crate::{Error, Options};

    /// The kernel file that `mutation` spoils, generated with it: the obstacle kernels for
    /// [`Mutation::ObstacleThetaFirstTerm`], the Hessian kernel for `n = 3` for
    /// [`Mutation::HessianObstacleCross`], else the per-`n` kernels for `n = 3`.
    pub fn source(mutation: Mutation, options: &Options) -> Result<String, Error> {
        let options = Options {
            mutation: Some(mutation),
            ..*options
        };
        match mutation {
            Mutation::ObstacleThetaFirstTerm => crate::obstacle_kernels(&options),
            Mutation::HessianObstacleCross => crate::hessian_kernels(3, &options),
            _ => crate::link_kernels(3, &options),
        }
    }
}
