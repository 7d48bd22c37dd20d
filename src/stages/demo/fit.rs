//! Stage kind `demo.fit`: fits an MLP (libtorch) to `samples.csv`; writes `loss.csv` (the
//! training curve) and `metrics.json` (final MSE, against the noiseless sine too).

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage};
use crate::stages::json_file::JsonArtifact;
use crate::stages::params;

/// `metrics.json`: how well a fit did (fields in this order: the file's bytes).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitMetrics {
    /// Training points.
    pub samples: usize,
    /// The last epoch's training MSE.
    pub train_mse: Option<f64>,
    /// MSE against the noiseless sine.
    pub true_mse: f64,
}

impl JsonArtifact for FitMetrics {
    const FILE: &'static str = "metrics.json";
}

/// Params of `demo.fit`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Fit {
    /// Width of each of the two hidden layers.
    pub hidden: usize,
    /// Full-batch epochs.
    pub epochs: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Seeds the initial weights.
    pub seed: u64,
}

/// Input `samples`.
pub const SAMPLES: InputDecl =
    InputDecl::one("samples", "a `demo.samples` result").from(&["demo.samples"]);

impl Stage for Fit {
    const KIND: &'static str = "demo.fit";
    const VERSION: u32 = 1;
    const DOC: &'static str = "fits a tanh MLP to samples.csv with Adam (loss.csv, metrics.json)";
    const INPUTS: &'static [InputDecl] = &[SAMPLES];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("hidden", self.hidden, 1),
            params::at_least("epochs", self.epochs, 1),
            params::positive("lr", self.lr),
        ])
    }
}
