//! Stage kind `demo.fit`: fits an MLP (libtorch) to `samples.csv`; writes `loss.csv` (the
//! training curve) and `metrics.json` (final MSE, against the noiseless sine too).

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage};
use crate::stages::params;

/// Params of `demo.fit`.
#[derive(Clone, Debug, Serialize, Deserialize)]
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

impl Stage for Fit {
    const KIND: &'static str = "demo.fit";
    const VERSION: u32 = 1;
    const DOC: &'static str = "fits a tanh MLP to samples.csv with Adam (loss.csv, metrics.json)";
    const INPUTS: &'static [InputDecl] = &[InputDecl::one("samples", "a `demo.samples` result")];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("hidden", self.hidden, 1),
            params::at_least("epochs", self.epochs, 1),
            params::positive("lr", self.lr),
        ])
    }
}
