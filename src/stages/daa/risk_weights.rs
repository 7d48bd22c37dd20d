//! Stage kind `daa.risk_weights`: the latent weights of ḣ and a_prev from simulation
//! (§3.8), the marginal risk given missed / detected and the weight map over (τ, h)
//! (§3.9, paper fig. `daa_rw`).

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::report::heatmap::{Heatmap, write_heatmap};
use crate::report::table::write_table;
use crate::risk::grid::linspace;
use crate::risk::solution_io::load;
use crate::risk::weight::WeightRule;
use crate::stages::daa::load_policy;
use crate::stages::json_file::JsonArtifact;
use crate::stages::params;
use crate::systems::daa::marginal::{LatentWeights, MarginalRisk, latent_weights};

impl JsonArtifact for LatentWeights {
    const FILE: &'static str = "latent_weights.json";
}

fn default_rule() -> WeightRule {
    WeightRule::MaxMinusMin
}

/// Params of `daa.risk_weights`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RiskWeights {
    /// Simulated episodes for the latent weights.
    pub episodes: usize,
    /// Seeds the simulation.
    pub seed: u64,
    /// CVaR level (the authors use 0).
    #[serde(default)]
    pub alpha: f64,
    /// `max_minus_min` (the code) or `max_minus_zero` (the paper).
    #[serde(default = "default_rule")]
    pub weight_rule: WeightRule,
}

/// Input `controller`.
pub const CONTROLLER: InputDecl = InputDecl::one(
    "controller",
    "the `daa.controller` the tables were solved with",
)
.from(&["daa.controller"]);
/// Input `tables`.
pub const TABLES: InputDecl =
    InputDecl::one("tables", "a `daa.risk_solve` result").from(&["daa.risk_solve"]);

impl Stage for RiskWeights {
    const KIND: &'static str = "daa.risk_weights";
    const VERSION: u32 = 1;
    const DOC: &'static str = "latent ḣ/a_prev weights, marginal risk and the DAA weight map";
    const INPUTS: &'static [InputDecl] = &[CONTROLLER, TABLES];
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::alpha("alpha", self.alpha),
            params::at_least("episodes", self.episodes, 1),
        ])
    }
}

impl Run for RiskWeights {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let policy = load_policy(ctx.input(CONTROLLER.name)?)?;
        let (_, solution) = load(ctx.input(TABLES.name)?, "tables")?;
        let latent = latent_weights(&policy, self.episodes, self.seed);
        latent.write(ctx.out_dir())?;
        let marginal = MarginalRisk {
            solution: &solution,
            policy: &policy,
            latent: &latent,
        };
        let taus = linspace(0.0, 40.0, 81);
        let hmax = policy.hmax();
        let hs = linspace(-hmax, hmax, 121);
        let mut cols: [Vec<f64>; 5] = Default::default();
        for &h in &hs {
            for &t in &taus {
                let missed = marginal.rho(h, t, 0.0, self.alpha);
                let detected = marginal.rho(h, t, 1.0, self.alpha);
                let w = crate::risk::weight::risk_weight(
                    self.weight_rule,
                    &[missed, detected],
                    detected,
                );
                for (c, x) in cols.iter_mut().zip([t, h, missed, detected, w]) {
                    c.push(x);
                }
            }
        }
        let max_w = cols[4].iter().copied().fold(0.0, f64::max);
        write_heatmap(
            ctx.out_dir(),
            "weight",
            &Heatmap {
                title: &format!("DAA risk weight (max {max_w:.3})"),
                x_label: "τ (s)",
                y_label: "h (m)",
                xs: &taus,
                ys: &hs,
                values: &cols[4],
                range: (0.0, max_w.max(1e-9)),
            },
        )?;
        let [tau, h, missed, detected, weight] = cols;
        write_table(
            ctx.out_dir(),
            "marginal_risk",
            vec![
                ("tau", tau),
                ("h", h),
                ("missed", missed),
                ("detected", detected),
                ("weight", weight),
            ],
        )?;
        ctx.log(&format!(
            "latent ḣ(0) {:.3}, a_prev {:?}; max weight {max_w:.3}",
            latent.dh[10], latent.a_prev
        ))
    }
}
