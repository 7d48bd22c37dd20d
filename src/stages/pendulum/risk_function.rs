//! Stage kinds `pendulum.risk_function` and `pendulum.risk_surrogate`: the differentiable
//! risk term of the risk-sensitive loss (§2.12–2.13) for one α. The first writes ρ_α at
//! every (θ, ω, εθ, εω) grid vertex (`rho.f64`, looked up multilinearly during training);
//! the second fits the paper's 4 → 64 → 1 surrogate network to that table. Both write
//! `risk_term.json`, which `pendulum.train` reads to pick the lookup.

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::risk::solution_io::{load, write_f64s};
use crate::stages::json_file::JsonArtifact as _;
use crate::stages::params;
use crate::stages::pendulum::artifacts::{RiskSource, RiskTermInfo};
use crate::systems::pendulum::risk_function::PendulumRisk;

/// Params of `pendulum.risk_function`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RiskFunction {
    /// CVaR level in [−1, 1].
    pub alpha: f64,
}

/// Input `risk`.
pub const RISK: InputDecl =
    InputDecl::one("risk", "a `pendulum.risk_function` result").from(&["pendulum.risk_function"]);
/// Input `tables`.
pub const TABLES: InputDecl =
    InputDecl::one("tables", "a `pendulum.risk_solve` result").from(&["pendulum.risk_solve"]);

impl Stage for RiskFunction {
    const KIND: &'static str = "pendulum.risk_function";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "ρ_α at every (θ, ω, εθ, εω) grid vertex, for the risk-sensitive loss";
    const INPUTS: &'static [InputDecl] = &[TABLES];

    fn validate(&self) -> Vec<ParamIssue> {
        params::alpha("alpha", self.alpha).into_iter().collect()
    }
}

impl Run for RiskFunction {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let (meta, solution) = load(ctx.input(TABLES.name)?, "tables")?;
        let risk = PendulumRisk::new(&meta, solution)?;
        let values = ctx.parallel(|| risk.vertex_table(self.alpha))?;
        let out = ctx.out_dir().to_path_buf();
        write_f64s(&out.join("rho.f64"), &values)?;
        let cuts = risk.vertex_cuts();
        let info = RiskTermInfo {
            source: RiskSource::Table,
            alpha: self.alpha,
            cuts,
            surrogate_mse: None,
        };
        info.write(&out)?;
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        ctx.log(&format!(
            "{} vertices, ρ in [{lo:.6}, {hi:.6}]",
            values.len()
        ))
    }
}

fn default_epochs() -> usize {
    200
}
fn default_batch() -> usize {
    1024
}
fn default_lr() -> f64 {
    1e-3
}

/// Params of `pendulum.risk_surrogate`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RiskSurrogate {
    /// Passes over the table (200 in the paper).
    #[serde(default = "default_epochs")]
    pub epochs: usize,
    /// Shuffled batch size.
    #[serde(default = "default_batch")]
    pub batch_size: usize,
    /// Adam's learning rate.
    #[serde(default = "default_lr")]
    pub lr: f64,
    /// Seeds the weights and the shuffling.
    #[serde(default)]
    pub seed: u64,
}

impl Stage for RiskSurrogate {
    const KIND: &'static str = "pendulum.risk_surrogate";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "the paper's NN surrogate of ρ_α, fitted to a `pendulum.risk_function` table";
    const INPUTS: &'static [InputDecl] = &[RISK];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("epochs", self.epochs, 1),
            params::at_least("batch_size", self.batch_size, 1),
            params::positive("lr", self.lr),
        ])
    }
}
