//! Stage kind `daa.controller`: solves the DAA controller by dynamic programming (§3.4).
//! Writes the Q tables (`policy.json` + `policy.f64`) and the policy slice at ḣ = 0,
//! a_prev = COC over (τ, h) (paper fig. `daa_pol`) as a table and heatmap.

use serde::{Deserialize, Serialize};

use crate::engine::{ParamIssue, Run, Stage, StageContext};
use crate::report::heatmap::{Heatmap, write_heatmap};
use crate::report::table::write_table;
use crate::risk::grid::linspace;
use crate::stages::daa::save_policy;
use crate::stages::params;
use crate::systems::daa::controller::Policy;

/// Params of `daa.controller`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Largest |h| of the grid: 300 for design, 500 for evaluation.
    pub hmax: f64,
}

impl Stage for Controller {
    const KIND: &'static str = "daa.controller";
    const VERSION: u32 = 1;
    const DOC: &'static str = "solves the DAA controller (Q tables, policy slice)";
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        params::positive("hmax", self.hmax).into_iter().collect()
    }
}

impl Run for Controller {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let policy = ctx.parallel(|| Policy::solve(self.hmax))?;
        save_policy(ctx.out_dir(), self.hmax, &policy)?;
        let taus: Vec<f64> = (0..=40).map(|t| t as f64).collect();
        let hs = linspace(-200.0, 200.0, 81);
        let (mut ct, mut ch, mut act) = (vec![], vec![], vec![]);
        for &h in &hs {
            for &t in &taus {
                ct.push(t);
                ch.push(h);
                act.push(policy.action([h, 0.0, 0.0, t]));
            }
        }
        write_table(
            ctx.out_dir(),
            "policy_slice",
            vec![("tau", ct), ("h", ch), ("action", act.clone())],
        )?;
        write_heatmap(
            ctx.out_dir(),
            "policy_slice",
            &Heatmap {
                title: "advisory at ḣ = 0, a_prev = COC (−8 descend, 0 COC, +8 climb)",
                x_label: "τ (s)",
                y_label: "h (m)",
                xs: &taus,
                ys: &hs,
                values: &act,
                range: (-8.0, 8.0),
            },
        )
    }
}
