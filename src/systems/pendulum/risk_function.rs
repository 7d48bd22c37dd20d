//! The pendulum's risk function ρ_α(s, ε) at the start of the 20-step horizon (§2.11),
//! read from solved tables: point queries, the risk weight w_α(s) of §2.14, and the table of
//! ρ_α at every (θ, ω, εθ, εω) grid vertex that the risk-sensitive loss looks up (§2.12).

use crate::risk::atoms::CostAtoms;
use crate::risk::cvar::cvar;
use crate::risk::dp::{Keep, Solution, solve};
use crate::risk::grid::RectangleGrid;
use crate::risk::solution_io::SavedTables;
use crate::risk::tables::RiskTable;
use crate::risk::weight::{WeightRule, risk_weight};
use crate::systems::pendulum::dynamics::State;
use crate::systems::pendulum::risk_mdp::{HORIZON, PendulumRiskMdp};

/// Solved pendulum tables and their grids.
pub struct PendulumRisk {
    solution: Solution,
    states: RectangleGrid,
    errors: RectangleGrid,
    error_points: Vec<[f64; 2]>,
}

impl PendulumRisk {
    /// From a saved solution (`pendulum.risk_solve`'s `tables`).
    pub fn new(meta: &SavedTables, solution: Solution) -> anyhow::Result<PendulumRisk> {
        let states = RectangleGrid::new(meta.state_cuts.clone())?;
        let errors = RectangleGrid::new(meta.error_cuts.clone())?;
        PendulumRisk::from_parts(solution, states, errors)
    }

    /// Solves `mdp` (keeping its top layer).
    pub fn solve(mdp: &PendulumRiskMdp) -> PendulumRisk {
        let solution = solve(mdp, &CostAtoms::pendulum(), Keep::Top);
        PendulumRisk::from_parts(solution, mdp.grid.clone(), mdp.errors.grid.clone())
            .expect("the MDP's grids are 2-D")
    }

    fn from_parts(
        solution: Solution,
        states: RectangleGrid,
        errors: RectangleGrid,
    ) -> anyhow::Result<PendulumRisk> {
        anyhow::ensure!(
            states.dims() == 2 && errors.dims() == 2,
            "pendulum tables have 2-D state and error grids"
        );
        let mut e = [0.0; 4];
        let error_points = (0..errors.len())
            .map(|m| {
                errors.vertex(m, &mut e);
                [e[0], e[1]]
            })
            .collect();
        Ok(PendulumRisk {
            solution,
            states,
            errors,
            error_points,
        })
    }

    /// The top layer as a [`RiskTable`].
    pub fn table(&self) -> RiskTable<'_> {
        RiskTable {
            solution: &self.solution,
            layer: HORIZON,
            states: &self.states,
            errors: &self.errors,
        }
    }

    /// ρ_α(s, ε).
    pub fn rho(&self, s: State, eps: [f64; 2], alpha: f64) -> f64 {
        self.table().rho(&s, &eps, alpha)
    }

    /// ρ_α(s, ε) at every error grid point, in the grid's order.
    pub fn rho_at_error_points(&self, s: State, alpha: f64) -> Vec<f64> {
        let table = self.table();
        self.error_points
            .iter()
            .map(|e| table.rho(&s, e, alpha))
            .collect()
    }

    /// w_α(s) by `rule`, the max taken over the error grid points.
    pub fn weight(&self, s: State, alpha: f64, rule: WeightRule) -> f64 {
        risk_weight(
            rule,
            &self.rho_at_error_points(s, alpha),
            self.rho(s, [0.0, 0.0], alpha),
        )
    }

    /// The cuts of the 4-D (θ, ω, εθ, εω) grid of [`PendulumRisk::vertex_table`].
    pub fn vertex_cuts(&self) -> Vec<Vec<f64>> {
        (0..2)
            .map(|d| self.states.cuts(d).to_vec())
            .chain((0..2).map(|d| self.errors.cuts(d).to_vec()))
            .collect()
    }

    /// ρ_α at every vertex of the 4-D grid, θ fastest then ω, εθ, εω: exact CVaRs of the
    /// solved distributions, no interpolation.
    pub fn vertex_table(&self, alpha: f64) -> Vec<f64> {
        let (s, m) = (self.states.len(), self.errors.len());
        (0..s * m)
            .map(|i| {
                cvar(
                    &self.solution.atoms,
                    self.solution.dist(HORIZON, i % s, i / s),
                    alpha,
                )
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::systems::pendulum::error_model::ErrorModel;

    /// A coarse solve (7 × 7 states) keeps the test fast; the properties do not need the
    /// authors' grid.
    fn coarse() -> PendulumRisk {
        let errors =
            ErrorModel::from_points(vec![-0.4, 0.0, 0.4], vec![-1.0, 0.0, 1.0], 0.2, 0.5).unwrap();
        PendulumRisk::solve(&PendulumRiskMdp::with_grid(errors, 4))
    }

    #[test]
    fn vertex_table_equals_point_queries_at_vertices() {
        let r = coarse();
        let cuts = r.vertex_cuts();
        let values = r.vertex_table(0.5);
        let grid = RectangleGrid::new(cuts).unwrap();
        let mut v = [0.0; 4];
        for i in (0..grid.len()).step_by(37) {
            grid.vertex(i, &mut v);
            let want = r.rho([v[0], v[1]], [v[2], v[3]], 0.5);
            assert!((values[i] - want).abs() < 1e-12, "vertex {i}");
        }
    }

    #[test]
    fn weights_are_non_negative_and_max_minus_min_dominates() {
        let r = coarse();
        for s in [[0.0, 0.0], [0.3, -0.5], [-0.6, 1.0]] {
            let w = r.weight(s, 0.0, WeightRule::MaxMinusZero);
            let wm = r.weight(s, 0.0, WeightRule::MaxMinusMin);
            assert!(w >= -1e-12 && wm >= w - 1e-12, "{s:?}: {w} {wm}");
        }
    }

    /// Spec §2.14 (default tables): w_0(0, 0) = 0.0271 and w_0 peaks at about 0.437 on a
    /// 41 × 41 grid over [−π/4, π/4] × [−2, 2], so acceptance stays below about 0.49.
    #[test]
    fn risk_weight_golden_values() {
        use crate::risk::grid::linspace;
        use crate::systems::pendulum::error_model::ErrorGrid;
        let r = PendulumRisk::solve(&PendulumRiskMdp::new(ErrorModel::paper(ErrorGrid::Default)));
        let at_zero = r.weight([0.0, 0.0], 0.0, WeightRule::MaxMinusZero);
        assert!((at_zero - 0.0271).abs() < 5e-4, "w_0(0, 0) = {at_zero}");
        let th = linspace(
            -std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_4,
            41,
        );
        let om = linspace(-2.0, 2.0, 41);
        let max = om
            .iter()
            .flat_map(|&w| th.iter().map(move |&t| [t, w]))
            .map(|s| r.weight(s, 0.0, WeightRule::MaxMinusZero))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((max - 0.437).abs() < 2e-3, "max w_0 = {max}");
    }
}
