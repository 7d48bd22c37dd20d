//! Stage kind `pendulum.train`: the perception network of §2.6 trained on a dataset, with
//! the MSE (the baseline) or, when a risk term is bound, the risk-sensitive loss
//! MSE + λ·ρ_α(s, ŝ − s) of §2.13. Seeded and deterministic on CPU; libtorch runs on the
//! instance's thread reservation. Writes `model.safetensors`, `model.json` and
//! `loss.{csv,parquet}` (per epoch).

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage, StageContext};
use crate::learn::perception::{Perception, RiskLoss, TrainOptions};
use crate::learn::threads::use_threads;
use crate::report::table::write_table;
use crate::stages::json_file::{read_json, write_json};
use crate::stages::params;
use crate::stages::pendulum::artifacts::{DataInfo, ModelInfo};
use crate::stages::pendulum::risk_function::load_risk_term;
use crate::systems::pendulum::dataset;

fn default_lr() -> f64 {
    1e-3
}
fn default_lambda() -> f64 {
    1.0
}

/// Params of `pendulum.train`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Train {
    /// Passes over the data.
    pub epochs: usize,
    /// Unshuffled batch size (the last batch may be partial).
    pub batch_size: usize,
    /// Adam's learning rate.
    #[serde(default = "default_lr")]
    pub lr: f64,
    /// λ of the risk term (used only when `risk` is bound).
    #[serde(default = "default_lambda")]
    pub lambda: f64,
    /// Seeds the initial weights.
    pub seed: u64,
}

impl Stage for Train {
    const KIND: &'static str = "pendulum.train";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "trains the pendulum perception network (MSE, or MSE + λ·ρ_α when `risk` is bound)";
    const INPUTS: &'static [InputDecl] = &[
        InputDecl::one(
            "data",
            "a `pendulum.dataset` or `pendulum.risk_dataset` result",
        ),
        InputDecl::one(
            "risk",
            "a `pendulum.risk_function` or `pendulum.risk_surrogate` result: adds the risk term",
        )
        .optional(),
    ];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("epochs", self.epochs, 1),
            params::at_least("batch_size", self.batch_size, 1),
            params::positive("lr", self.lr),
            params::non_negative("lambda", self.lambda),
        ])
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        use_threads(ctx.threads());
        let data_dir = ctx.input("data")?;
        let data = dataset::load(data_dir)?;
        let data_info: DataInfo = read_json(data_dir, "dataset.json")?;
        let risk = ctx
            .optional_input("risk")?
            .map(load_risk_term)
            .transpose()?;
        let options = TrainOptions {
            epochs: self.epochs,
            batch_size: self.batch_size,
            lr: self.lr,
        };
        let risk_loss = risk.as_ref().map(|(_, term)| RiskLoss {
            term: term.as_ref(),
            lambda: self.lambda,
        });
        let mut net = Perception::new(self.seed);
        let total = self.epochs as u64;
        let epochs = net.train(
            &data.observations,
            &data.states,
            &options,
            risk_loss.as_ref(),
            |e, _| ctx.progress(e as u64, total),
        )?;
        let out = ctx.out_dir().to_path_buf();
        net.save(&out.join("model.safetensors"))?;
        #[expect(clippy::cast_precision_loss, reason = "epoch counts are small")]
        let index: Vec<f64> = (1..=epochs.len()).map(|e| e as f64).collect();
        write_table(
            &out,
            "loss",
            vec![
                ("epoch", index),
                ("loss", epochs.iter().map(|e| e.loss).collect()),
                ("mse", epochs.iter().map(|e| e.mse).collect()),
                ("risk", epochs.iter().map(|e| e.risk).collect()),
            ],
        )?;
        let last = *epochs.last().expect("at least one epoch");
        let info = ModelInfo {
            data: data_info,
            risk: risk.map(|(info, _)| info),
            lambda: self.lambda,
            epochs: self.epochs,
            batch_size: self.batch_size,
            lr: self.lr,
            seed: self.seed,
            final_loss: last,
        };
        write_json(&out, "model.json", &info)?;
        ctx.log(&format!(
            "{} samples, {} epochs: loss {:.5} (MSE {:.5}, risk {:.5})",
            data.states.len(),
            self.epochs,
            last.loss,
            last.mse,
            last.risk
        ))
    }
}
