//! Stage kind `pendulum.train`: the perception network of §2.6 trained on a dataset, with
//! the MSE (the baseline) or, when a risk term is bound, the risk-sensitive loss
//! MSE + λ·ρ_α(s, ŝ − s) of §2.13. Seeded and deterministic on CPU; libtorch runs on the
//! instance's thread reservation. Writes `model.safetensors`, `model.json` and
//! `loss.{csv,parquet}` (per epoch).

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage};
use crate::stages::params;

fn default_lr() -> f64 {
    1e-3
}
fn default_lambda() -> f64 {
    1.0
}

/// Params of `pendulum.train`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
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

/// Input `data`.
pub const DATA: InputDecl = InputDecl::one(
    "data",
    "a `pendulum.dataset` or `pendulum.risk_dataset` result",
)
.from(&["pendulum.dataset", "pendulum.risk_dataset"]);
/// Input `risk`.
pub const RISK: InputDecl = InputDecl::one(
    "risk",
    "a `pendulum.risk_function` or `pendulum.risk_surrogate` result: adds the risk term",
)
.optional()
.from(&["pendulum.risk_function", "pendulum.risk_surrogate"]);

impl Stage for Train {
    const KIND: &'static str = "pendulum.train";
    // 3: the risk term's table lookup and its gradient worked out per query in f64 (other
    // float sums than libtorch's f32 graph, the same interpolation).
    const VERSION: u32 = 3;
    const DOC: &'static str =
        "trains the pendulum perception network (MSE, or MSE + λ·ρ_α when `risk` is bound)";
    const INPUTS: &'static [InputDecl] = &[DATA, RISK];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("epochs", self.epochs, 1),
            params::at_least("batch_size", self.batch_size, 1),
            params::positive("lr", self.lr),
            params::non_negative("lambda", self.lambda),
        ])
    }
}
