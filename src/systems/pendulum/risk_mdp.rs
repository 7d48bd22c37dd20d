//! The abstracted perception MDP of the pendulum's risk function (§2.7, §2.9–2.11).
//!
//! Layers are time-to-go k = 0..20 steps over the 39 × 39 (θ, ω) grid. With error ε the
//! controller sees (θ, ω) + ε and the true state steps (§2.2). At time-to-go 0 every
//! transition ends with cost |θ| of the *current* state; above it no successor is terminal
//! (grid states have |θ| ≤ π/4), and a successor beyond ±π/4 is interpolated at the grid's
//! edge, which is how failures end on the top atom.

use crate::risk::dp::{RiskMdp, Successor};
use crate::risk::grid::{MAX_DIMS, RectangleGrid, power_spaced};
use crate::systems::pendulum::controller::control;
use crate::systems::pendulum::dynamics::{Step, step};
use crate::systems::pendulum::error_model::ErrorModel;

/// Controlled transitions in the risk horizon (20 × 0.05 s = 1 s).
pub const HORIZON: usize = 20;

/// The pendulum's risk MDP.
pub struct PendulumRiskMdp {
    /// The (θ, ω) grid of one layer.
    pub grid: RectangleGrid,
    /// The error model.
    pub errors: ErrorModel,
}

impl PendulumRiskMdp {
    /// The authors' grids: θ on ±π/4 and ω on ±2, 39 points each (N = 20, power 0.8).
    pub fn new(errors: ErrorModel) -> PendulumRiskMdp {
        PendulumRiskMdp::with_grid(errors, 20)
    }

    /// With `n` points per half-grid (2n − 1 per dimension).
    pub fn with_grid(errors: ErrorModel, n: usize) -> PendulumRiskMdp {
        let grid = RectangleGrid::new(vec![
            power_spaced(std::f64::consts::FRAC_PI_4, n, 0.8),
            power_spaced(2.0, n, 0.8),
        ])
        .expect("valid grid");
        PendulumRiskMdp { grid, errors }
    }
}

impl RiskMdp for PendulumRiskMdp {
    fn grid(&self) -> &RectangleGrid {
        &self.grid
    }

    fn layers(&self) -> usize {
        HORIZON + 1
    }

    fn errors(&self) -> usize {
        self.errors.probs.len()
    }

    fn error_probs(&self, _layer: usize, _state: usize, _point: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.errors.probs);
    }

    fn successors(
        &self,
        layer: usize,
        _state: usize,
        state: &[f64],
        error: usize,
        out: &mut Vec<Successor>,
    ) {
        let (theta, omega) = (state[0], state[1]);
        if layer == 0 {
            out.push(Successor::Terminal {
                prob: 1.0,
                cost: theta.abs(),
            });
            return;
        }
        let mut eps = [0.0; MAX_DIMS];
        self.errors.grid.vertex(error, &mut eps);
        let a = control(theta + eps[0], omega + eps[1]);
        match step([theta, omega], a) {
            Step::Next([t2, w2]) => out.push(Successor::Next {
                prob: 1.0,
                point: [t2, w2, 0.0, 0.0],
            }),
            // Grid states never fail (|θ| ≤ π/4); were one to, it would end at the top cost.
            Step::Failed => out.push(Successor::Terminal {
                prob: 1.0,
                cost: std::f64::consts::FRAC_PI_4,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::risk::atoms::CostAtoms;
    use crate::risk::dp::{Keep, solve};
    use crate::risk::tables::RiskTable;
    use crate::systems::pendulum::error_model::ErrorGrid;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    /// Golden values of spec §2.19 (an independent numpy reproduction, which matched the
    /// authors' notebook to 1e-14).
    #[test]
    fn pendulum_golden_values() {
        let mdp = PendulumRiskMdp::new(ErrorModel::paper(ErrorGrid::Default));
        let sol = solve(&mdp, &CostAtoms::pendulum(), Keep::Top);
        let t = RiskTable {
            solution: &sol,
            layer: HORIZON,
            states: &mdp.grid,
            errors: &mdp.errors.grid,
        };
        for chunk in sol.q[0].chunks(sol.atoms.len()) {
            let total: f64 = chunk.iter().sum();
            assert!((total - 1.0).abs() < 1e-9, "a distribution sums to {total}");
        }
        let s = [0.2, 0.0];
        let cases = [
            (
                [0.0, 0.0],
                [0.198629, 0.225900, 0.295236, 0.514309, 0.096120],
            ),
            (
                [-0.2, 0.0],
                [0.269442, 0.321098, 0.396316, 0.655497, 0.144316],
            ),
            (
                [0.2, 0.0],
                [0.161903, 0.193613, 0.241272, 0.411995, 0.069002],
            ),
        ];
        for (eps, want) in cases {
            for (alpha, w) in [0.0, 0.2, 0.5, 0.9, -0.5].iter().zip(want) {
                let got = t.rho(&s, &eps, *alpha);
                assert!(
                    (got - w).abs() < 5e-7,
                    "ρ_{alpha}({s:?}, {eps:?}) = {got}, want {w}"
                );
            }
        }
        let mut min = f64::INFINITY;
        for i in 0..9 {
            for j in 0..21 {
                let eps = [-0.4 + 0.1 * f64::from(i), -1.0 + 0.1 * f64::from(j)];
                min = min.min(t.rho(&s, &eps, 0.0));
            }
        }
        assert!(rel(min, 0.15985317160765) < 1e-9, "slice min {min}");
        for (state, want) in [
            ([0.0, 0.0], 0.108322),
            ([0.4, -1.0], 0.127062),
            ([-0.3, 0.5], 0.158382),
            ([0.6, 1.5], std::f64::consts::FRAC_PI_4),
        ] {
            let got = t.rho(&state, &[0.0, 0.0], 0.0);
            assert!(
                (got - want).abs() < 5e-7,
                "ρ_0({state:?}, 0) = {got}, want {want}"
            );
        }
    }
}
