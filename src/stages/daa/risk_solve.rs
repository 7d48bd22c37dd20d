//! Stage kind `daa.risk_solve`: the distributional DP of the DAA risk MDP (§3.5–3.6) under
//! a solved controller, with the authors' error model π_e or a `daa.error_model` refit bound
//! as `error_model`. Writes the distributions of every τ layer (`tables.json` +
//! `tables.f64`) and the expected cost given missed / detected at every grid state.

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, Run, Stage, StageContext};
use crate::report::table::write_table;
use crate::risk::atoms::CostAtoms;
use crate::risk::cvar::expectation;
use crate::risk::dp::{Keep, RiskMdp as _, solve};
use crate::risk::solution_io::save;
use crate::stages::daa::error_model::FittedErrorModel;
use crate::stages::daa::load_policy;
use crate::stages::json_file::JsonArtifact as _;
use crate::systems::daa::detection::ErrorModel;
use crate::systems::daa::risk_mdp::DaaRiskMdp;

/// Params of `daa.risk_solve` (none: the grid is the controller's).
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RiskSolve {}

/// Input `controller`.
pub const CONTROLLER: InputDecl =
    InputDecl::one("controller", "a `daa.controller` result").from(&["daa.controller"]);
/// Input `error_model`.
pub const ERROR_MODEL: InputDecl = InputDecl::one(
    "error_model",
    "a `daa.error_model` refit to use as π_e (default: the authors' weights)",
)
.optional()
.from(&["daa.error_model"]);

impl Stage for RiskSolve {
    const KIND: &'static str = "daa.risk_solve";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "solves the DAA risk MDP for detection errors (tables.f64, expected_cost)";
    const INPUTS: &'static [InputDecl] = &[CONTROLLER, ERROR_MODEL];
}

impl Run for RiskSolve {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let policy = load_policy(ctx.input(CONTROLLER.name)?)?;
        let errors = match ctx.optional_input(ERROR_MODEL.name)? {
            Some(dir) => FittedErrorModel::read(dir)?.model,
            None => ErrorModel::authors(),
        };
        let mdp = DaaRiskMdp::with_errors(&policy, errors);
        let solution = ctx.parallel(|| solve(&mdp, &CostAtoms::daa(), Keep::All))?;
        let g = mdp.grid();
        let cuts = (0..g.dims()).map(|d| g.cuts(d).to_vec()).collect();
        save(
            ctx.out_dir(),
            "tables",
            &solution,
            cuts,
            vec![vec![0.0, 1.0]],
        )?;
        let mut cols: [Vec<f64>; 6] = Default::default();
        let mut s = [0.0; 4];
        for layer in 0..mdp.layers() {
            for v in 0..g.len() {
                g.vertex(v, &mut s);
                #[expect(clippy::cast_precision_loss, reason = "small layer index")]
                let tau = layer as f64;
                for (c, x) in cols.iter_mut().zip([s[0], s[1], s[2], tau]) {
                    c.push(x);
                }
                cols[4].push(expectation(&solution.atoms, solution.dist(layer, v, 0)));
                cols[5].push(expectation(&solution.atoms, solution.dist(layer, v, 1)));
            }
        }
        let [h, dh, a, tau, missed, detected] = cols;
        write_table(
            ctx.out_dir(),
            "expected_cost",
            vec![
                ("h", h),
                ("dh", dh),
                ("a_prev", a),
                ("tau", tau),
                ("missed", missed),
                ("detected", detected),
            ],
        )
    }
}
