//! Risk weights w_α(s): how much the risk at a state depends on the perception error, the
//! weight that puts the data budget where errors matter (paper eq. `eq:risk_weight`).

use serde::{Deserialize, Serialize};

/// Which difference a weight takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum WeightRule {
    /// The paper's max_ε ρ(s, ε) − ρ(s, 0) (what the pendulum's data generation uses).
    MaxMinusZero,
    /// The authors' plotting and DAA code: max_ε ρ − min_ε ρ.
    MaxMinusMin,
}

/// The weight from ρ at every error grid point (`rho_at_errors`) and at zero error.
pub fn risk_weight(rule: WeightRule, rho_at_errors: &[f64], rho_at_zero: f64) -> f64 {
    let max = rho_at_errors
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    match rule {
        WeightRule::MaxMinusZero => max - rho_at_zero,
        WeightRule::MaxMinusMin => {
            max - rho_at_errors.iter().copied().fold(f64::INFINITY, f64::min)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_differ_as_documented() {
        let r = [0.3, 0.1, 0.5];
        assert!((risk_weight(WeightRule::MaxMinusZero, &r, 0.2) - 0.3).abs() < 1e-12);
        assert!((risk_weight(WeightRule::MaxMinusMin, &r, 0.2) - 0.4).abs() < 1e-12);
    }
}
