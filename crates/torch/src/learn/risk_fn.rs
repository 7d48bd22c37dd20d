//! The risk term of the risk-sensitive loss (§2.13): a differentiable ρ_α(θ, ω, εθ, εω),
//! either looked up in the solved table ([`RiskLookup`]) or a trained surrogate network
//! ([`crate::learn::risk_surrogate::Surrogate`], the paper's choice, §2.12).

use tch::Tensor;

use crate::learn::risk_lookup::RiskLookup;

/// ρ_α at queries `[B, 4]` of (θ, ω, εθ, εω), differentiable in the queries; returns `[B]`.
pub trait RiskFn {
    /// The risk of each query.
    fn risk(&self, queries: &Tensor) -> Tensor;
}

impl RiskFn for RiskLookup {
    fn risk(&self, queries: &Tensor) -> Tensor {
        self.forward(queries)
    }
}
