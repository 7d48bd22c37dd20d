//! Stage kind `daa.train` (run by `pipe-worker`): trains the detector (`learn::detector`) on a `daa.dataset`
//! rendered in memory from its `daa.world`: Adam on the one-cycle schedule, batch 32, 5
//! epochs by default, fresh sensor noise of the world's σ per image and epoch. Seeded and
//! deterministic on CPU; threads from the stage's reservation; `device: cuda` trains the same
//! model on a GPU. With `lambda` > 0 and a `daa.risk_labels` of the same data set bound as
//! `risk`, the objectness loss gains the risk term λ·(p̂·ρ(detected) + (1 − p̂)·ρ(missed)) at
//! each image's target cell (§3.11). Writes `model.safetensors` and `training.json` (losses
//! per epoch).

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage};
use crate::stages::params;

/// Where to train.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Device {
    /// The CPU.
    #[default]
    Cpu,
    /// The first CUDA device.
    Cuda,
}

/// Params of `daa.train`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Train {
    /// Passes over the data.
    #[serde(default = "five")]
    pub epochs: usize,
    /// Images per batch.
    #[serde(default = "thirty_two")]
    pub batch_size: usize,
    /// Peak learning rate.
    #[serde(default = "max_lr")]
    pub max_lr: f64,
    /// Seeds the initial weights, the shuffles and the sensor noise.
    pub seed: u64,
    /// `cpu` or `cuda`.
    #[serde(default)]
    pub device: Device,
    /// λ of the risk-sensitive loss (0: the plain loss).
    #[serde(default, skip_serializing_if = "params::is_default")]
    pub lambda: f64,
}

fn five() -> usize {
    5
}
fn thirty_two() -> usize {
    32
}
fn max_lr() -> f64 {
    2e-3
}

/// Input `data`.
pub const DATA: InputDecl = InputDecl::one("data", "a `daa.dataset`").from(&["daa.dataset"]);
/// Input `risk`.
pub const RISK: InputDecl = InputDecl::one(
    "risk",
    "the `daa.risk_labels` of `data`, for the risk loss (`lambda` > 0)",
)
.optional()
.from(&["daa.risk_labels"]);
/// Input `world`.
pub const WORLD: InputDecl =
    InputDecl::one("world", "the `daa.world` the data set is rendered in").from(&["daa.world"]);

impl Stage for Train {
    const KIND: &'static str = "daa.train";
    const VERSION: u32 = 2;
    const DOC: &'static str =
        "trains the DAA detector on a data set rendered from its world (risk loss with `lambda`)";
    const INPUTS: &'static [InputDecl] = &[WORLD, DATA, RISK];

    fn required_inputs(&self) -> Vec<(&'static str, String)> {
        if self.lambda > 0.0 {
            vec![(
                RISK.name,
                format!(
                    "`lambda` is {}, and the risk loss needs the `daa.risk_labels` of the data set",
                    self.lambda
                ),
            )]
        } else {
            Vec::new()
        }
    }

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("epochs", self.epochs, 1),
            params::at_least("batch_size", self.batch_size, 1),
            params::positive("max_lr", self.max_lr),
            params::non_negative("lambda", self.lambda),
        ])
    }
}
