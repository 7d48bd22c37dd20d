//! Stage kinds `pendulum.risk_function` and `pendulum.risk_surrogate`: the differentiable
//! risk term of the risk-sensitive loss (§2.12–2.13) for one α. The first writes ρ_α at
//! every (θ, ω, εθ, εω) grid vertex (`rho.f64`, looked up multilinearly during training);
//! the second fits the paper's 4 → 64 → 1 surrogate network to that table. Both write
//! `risk_term.json`, which `pendulum.train` reads to pick the lookup.

use std::path::Path;

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage, StageContext};
use crate::learn::risk_lookup::RiskLookup;
use crate::learn::risk_surrogate::{Surrogate, SurrogateOptions};
use crate::learn::risk_term::RiskTerm;
use crate::learn::threads::use_threads;
use crate::report::table::write_table;
use crate::risk::grid::RectangleGrid;
use crate::risk::solution_io::{load, read_f64s, write_f64s};
use crate::stages::json_file::{read_json, write_json};
use crate::stages::params;
use crate::stages::pendulum::artifacts::{RiskSource, RiskTermInfo};
use crate::systems::pendulum::risk_function::PendulumRisk;

/// Params of `pendulum.risk_function`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RiskFunction {
    /// CVaR level in [−1, 1].
    pub alpha: f64,
}

impl Stage for RiskFunction {
    const KIND: &'static str = "pendulum.risk_function";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "ρ_α at every (θ, ω, εθ, εω) grid vertex, for the risk-sensitive loss";
    const INPUTS: &'static [InputDecl] =
        &[InputDecl::one("tables", "a `pendulum.risk_solve` result")];

    fn validate(&self) -> Vec<ParamIssue> {
        params::alpha("alpha", self.alpha).into_iter().collect()
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let (meta, solution) = load(ctx.input("tables")?, "tables")?;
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
        write_json(&out, "risk_term.json", &info)?;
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
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    const INPUTS: &'static [InputDecl] =
        &[InputDecl::one("risk", "a `pendulum.risk_function` result")];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("epochs", self.epochs, 1),
            params::at_least("batch_size", self.batch_size, 1),
            params::positive("lr", self.lr),
        ])
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        use_threads(ctx.threads());
        let dir = ctx.input("risk")?.to_path_buf();
        let info: RiskTermInfo = read_json(&dir, "risk_term.json")?;
        anyhow::ensure!(
            info.source == RiskSource::Table,
            "input `risk` must be a `pendulum.risk_function` table"
        );
        let values = read_f64s(&dir.join("rho.f64"))?;
        let grid = RectangleGrid::new(info.cuts.clone())?;
        anyhow::ensure!(values.len() == grid.len(), "rho.f64 does not fit its grid");
        let mut v = [0.0; 4];
        let inputs: Vec<[f64; 4]> = (0..grid.len())
            .map(|i| {
                grid.vertex(i, &mut v);
                v
            })
            .collect();
        let options = SurrogateOptions {
            epochs: self.epochs,
            batch_size: self.batch_size,
            lr: self.lr,
            seed: self.seed,
        };
        let total = self.epochs as u64;
        let (net, losses) = Surrogate::fit(&inputs, &values, &options, |e, _| {
            ctx.progress(e as u64, total)
        })?;
        let out = ctx.out_dir().to_path_buf();
        net.save(&out.join("surrogate.safetensors"))?;
        #[expect(clippy::cast_precision_loss, reason = "epoch counts are small")]
        let epochs: Vec<f64> = (1..=losses.len()).map(|e| e as f64).collect();
        write_table(
            &out,
            "loss",
            vec![("epoch", epochs), ("mse", losses.clone())],
        )?;
        let mse = losses.last().copied();
        write_json(
            &out,
            "risk_term.json",
            &RiskTermInfo {
                source: RiskSource::Surrogate,
                surrogate_mse: mse,
                ..info
            },
        )?;
        ctx.log(&format!(
            "{} samples, final MSE {:.3e}",
            inputs.len(),
            mse.unwrap_or(f64::NAN)
        ))
    }
}

/// The risk term a `pendulum.risk_function` or `pendulum.risk_surrogate` result holds.
pub(crate) fn load_risk_term(dir: &Path) -> anyhow::Result<(RiskTermInfo, Box<dyn RiskTerm>)> {
    let info: RiskTermInfo = read_json(dir, "risk_term.json")?;
    let term: Box<dyn RiskTerm> = match info.source {
        RiskSource::Table => {
            let values = read_f64s(&dir.join("rho.f64"))?;
            Box::new(RiskLookup::new(&info.cuts, &values).context("rho.f64 does not fit its grid")?)
        }
        RiskSource::Surrogate => Box::new(Surrogate::load(&dir.join("surrogate.safetensors"))?),
    };
    Ok((info, term))
}
