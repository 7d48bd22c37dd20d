//! Stage kind `pendulum.report`: the paper's Table 1 from closed-loop evaluations. Each
//! input gathers the `pendulum.evaluate` instances of one column and design family (the
//! baselines, the risk-driven designs); trials are aggregated as mean ± standard error of
//! the time to failure, beside the paper's values. Writes `table1.{csv,parquet}`,
//! `trials.{csv,parquet}`, `table1.{png,svg}`, `observation.png`, `README.md` and
//! `index.html`, which say how every number was produced.

mod document;
mod model;
mod read;
mod tables;

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::stages::params;
use document::*;
use model::*;
use read::*;
use serde::{Deserialize, Serialize};
use tables::*;

fn default_example_noise() -> f64 {
    0.5
}

/// Params of `pendulum.report`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Report {
    /// σ of the noisy example observation.
    #[serde(default = "default_example_noise")]
    pub example_noise: f64,
}

/// The inputs: (name, column, whether it holds baselines).
const BINDINGS: [(&str, Experiment, bool); 4] = [
    ("risk_loss_baseline", Experiment::RiskLoss, true),
    ("risk_loss", Experiment::RiskLoss, false),
    ("risk_data_baseline", Experiment::RiskData, true),
    ("risk_data", Experiment::RiskData, false),
];

/// Input `risk_data`.
pub const RISK_DATA: InputDecl =
    InputDecl::many("risk_data", "`pendulum.evaluate` of the risk-data designs")
        .optional()
        .from(&["pendulum.evaluate"]);
/// Input `risk_data_baseline`.
pub const RISK_DATA_BASELINE: InputDecl = InputDecl::many(
    "risk_data_baseline",
    "`pendulum.evaluate` of the uniform-data baselines",
)
.optional()
.from(&["pendulum.evaluate"]);
/// Input `risk_loss`.
pub const RISK_LOSS: InputDecl =
    InputDecl::many("risk_loss", "`pendulum.evaluate` of the risk-loss designs")
        .optional()
        .from(&["pendulum.evaluate"]);
/// Input `risk_loss_baseline`.
pub const RISK_LOSS_BASELINE: InputDecl = InputDecl::many(
    "risk_loss_baseline",
    "`pendulum.evaluate` of the MSE baselines",
)
.optional()
.from(&["pendulum.evaluate"]);

impl Stage for Report {
    const KIND: &'static str = "pendulum.report";
    const VERSION: u32 = 3;
    const DOC: &'static str = "Table 1 (mean time to failure per design) from pendulum evaluations, with the paper's values";
    const INPUTS: &'static [InputDecl] =
        &[RISK_LOSS_BASELINE, RISK_LOSS, RISK_DATA_BASELINE, RISK_DATA];
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        params::non_negative("example_noise", self.example_noise)
            .into_iter()
            .collect()
    }
}

impl Run for Report {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let trials = read_trials(ctx)?;
        anyhow::ensure!(
            !trials.is_empty(),
            "bind at least one of the inputs {:?}",
            BINDINGS.map(|b| b.0)
        );
        let out = ctx.out_dir().to_path_buf();

        // Designs: the baseline first, then α ascending.
        let mut alphas: Vec<f64> = trials.iter().filter_map(|t| t.alpha).collect();
        alphas.sort_by(f64::total_cmp);
        alphas.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let designs: Vec<Option<f64>> = std::iter::once(None)
            .chain(alphas.into_iter().map(Some))
            .collect();
        let columns: Vec<(Experiment, Vec<Cell>)> = Experiment::ALL
            .into_iter()
            .map(|x| {
                (
                    x,
                    designs.iter().map(|a| Cell::of(&trials, x, *a)).collect(),
                )
            })
            .collect();

        write_table1(&out, &designs, &columns)?;
        write_trials(&out, &trials)?;

        // Only the columns this report has trials for are drawn and described.
        let present: Vec<&(Experiment, Vec<Cell>)> = columns
            .iter()
            .filter(|(_, c)| c.iter().any(|c| c.trials > 0))
            .collect();
        write_figure(&out, &trials, &designs, &present)?;
        write_example(&out, self.example_noise)?;

        let doc = document(&trials, &designs, &present, self.example_noise);
        std::fs::write(out.join("README.md"), doc.markdown())?;
        std::fs::write(out.join("index.html"), doc.html())?;
        ctx.log(&format!(
            "{} trials over {} designs",
            trials.len(),
            designs.len()
        ))
    }
}
