//! Stage kind `pendulum.risk_solve`: the distributional DP of the pendulum's risk MDP
//! (spec §2.7–2.11). Writes the top-layer cost distributions (`tables.json` + `tables.f64`,
//! read by `pendulum.risk_maps`) and the expected cost at every (state, error) grid point
//! (`expected_cost.{csv,parquet}`).

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use crate::engine::{ParamIssue, Resources, Run, Stage, StageContext};
use crate::report::table::write_table;
use crate::risk::atoms::CostAtoms;
use crate::risk::cvar::expectation;
use crate::risk::dp::{Keep, solve};
use crate::risk::grid::RectangleGrid;
use crate::risk::solution_io::save;
use crate::stages::params;
use crate::systems::pendulum::error_model::{ErrorGrid, ErrorModel};
use crate::systems::pendulum::risk_mdp::{HORIZON, PendulumRiskMdp};

fn default_sigma_theta() -> f64 {
    0.2
}
fn default_sigma_omega() -> f64 {
    0.5
}
fn default_half_points() -> usize {
    20
}

/// Params of `pendulum.risk_solve`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RiskSolve {
    /// `default` (11 × 21 errors) or `nominal` (17 × 17).
    #[serde(default = "default_grid")]
    pub error_grid: ErrorGrid,
    /// Explicit εθ points, replacing the grid's (must be increasing).
    #[serde(default)]
    pub theta_errors: Option<Vec<f64>>,
    /// Explicit εω points, replacing the grid's.
    #[serde(default)]
    pub omega_errors: Option<Vec<f64>>,
    /// Standard deviation of εθ.
    #[serde(default = "default_sigma_theta")]
    pub sigma_theta: f64,
    /// Standard deviation of εω.
    #[serde(default = "default_sigma_omega")]
    pub sigma_omega: f64,
    /// Points per half of the θ and ω grids (20 gives the authors' 39 × 39).
    #[serde(default = "default_half_points")]
    pub half_points: usize,
}

fn default_grid() -> ErrorGrid {
    ErrorGrid::Default
}

impl RiskSolve {
    fn error_model(&self) -> anyhow::Result<ErrorModel> {
        let mut m = ErrorModel::new(self.error_grid, self.sigma_theta, self.sigma_omega)?;
        if self.theta_errors.is_some() || self.omega_errors.is_some() {
            let th = self
                .theta_errors
                .clone()
                .unwrap_or_else(|| m.grid.cuts(0).to_vec());
            let om = self
                .omega_errors
                .clone()
                .unwrap_or_else(|| m.grid.cuts(1).to_vec());
            m = ErrorModel::from_points(th, om, self.sigma_theta, self.sigma_omega)?;
        }
        Ok(m)
    }
}

impl Stage for RiskSolve {
    const KIND: &'static str = "pendulum.risk_solve";
    const RESOURCES: Resources = Resources {
        threads: 2,
        ..Resources::DEFAULT
    };
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "solves the pendulum's risk MDP for cost distributions (tables.f64, expected_cost)";

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::positive("sigma_theta", self.sigma_theta),
            params::positive("sigma_omega", self.sigma_omega),
            params::at_least("half_points", self.half_points, 2),
            self.theta_errors
                .as_deref()
                .and_then(|p| params::increasing("theta_errors", p)),
            self.omega_errors
                .as_deref()
                .and_then(|p| params::increasing("omega_errors", p)),
        ])
    }
}

impl Run for RiskSolve {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let mdp = PendulumRiskMdp::with_grid(self.error_model()?, self.half_points);
        let solution = ctx.parallel(|| solve(&mdp, &CostAtoms::pendulum(), Keep::Top))?;
        let cuts = |g: &RectangleGrid| {
            (0..g.dims())
                .map(|d| g.cuts(d).to_vec())
                .collect::<Vec<_>>()
        };
        save(
            ctx.out_dir(),
            "tables",
            &solution,
            cuts(&mdp.grid),
            cuts(&mdp.errors.grid),
        )
        .context("failed to save the tables")?;
        let (mut th, mut om, mut et, mut eo, mut cost) = (vec![], vec![], vec![], vec![], vec![]);
        let (mut s, mut e) = ([0.0; 4], [0.0; 4]);
        for v in 0..mdp.grid.len() {
            mdp.grid.vertex(v, &mut s);
            for m in 0..mdp.errors.grid.len() {
                mdp.errors.grid.vertex(m, &mut e);
                th.push(s[0]);
                om.push(s[1]);
                et.push(e[0]);
                eo.push(e[1]);
                cost.push(expectation(&solution.atoms, solution.dist(HORIZON, v, m)));
            }
        }
        write_table(
            ctx.out_dir(),
            "expected_cost",
            vec![
                ("theta", th),
                ("omega", om),
                ("eps_theta", et),
                ("eps_omega", eo),
                ("expected_cost", cost),
            ],
        )?;
        ctx.log(&format!(
            "{} states × {} errors × {} atoms",
            mdp.grid.len(),
            mdp.errors.grid.len(),
            solution.atoms.len()
        ))
    }
}
