//! Stage kind `daa.error_model`: refits the detection error model p_detect(|h|, τ) (§3.7,
//! Part II.3) to a trained detector. Each image of a state-uniform `daa.dataset` is rendered
//! with sensor noise and labelled detected when the detector returns at least one box
//! anywhere at confidence 0.25 (the authors' rule: no location check); (|h|, τ) comes from
//! the design-time map with fresh speeds and heading (rows with τ = ∞ are dropped). The
//! 2-10-1 network is fitted by `learn::error_model_fit`. Writes `error_model.json` (the
//! weights, which `daa.risk_solve` takes as its optional input `error_model`),
//! `detections.{csv,parquet}` and `p_detect.{png,svg}`: the refit beside the authors' model.

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage};
use crate::report::lines::{Legend, LineFigure, Series, write_lines};
use crate::risk::grid::linspace;
use crate::stages::daa::artifacts::{DataInfo, ModelRef};
use crate::stages::json_file::JsonArtifact;
use crate::stages::params;
use crate::systems::daa::detection::{ErrorModel, FIT_BATCH, FIT_EPOCHS, FIT_LR};

/// Params of `daa.error_model`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ErrorModelFit {
    /// Seeds the sensor noise, the design-time draws, the weights and the shuffles.
    #[serde(default = "one")]
    pub seed: u64,
    /// Passes over the data.
    #[serde(default = "epochs")]
    pub epochs: usize,
    /// Rows per batch.
    #[serde(default = "batch")]
    pub batch_size: usize,
    /// Adam's learning rate.
    #[serde(default = "lr")]
    pub lr: f64,
}

fn one() -> u64 {
    1
}
fn epochs() -> usize {
    FIT_EPOCHS
}
fn batch() -> usize {
    FIT_BATCH
}
fn lr() -> f64 {
    FIT_LR
}

/// `error_model.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FittedErrorModel {
    pub model: ErrorModel,
    pub detector: ModelRef,
    pub data: DataInfo,
    /// Rows fitted (finite τ).
    pub rows: usize,
    /// Fraction of them detected.
    pub detected: f64,
    pub losses: Vec<f64>,
}

impl JsonArtifact for FittedErrorModel {
    const FILE: &'static str = "error_model.json";
}

/// |h| values of the comparison figure, m.
pub(crate) const FIGURE_H: [f64; 4] = [0.0, 50.0, 100.0, 200.0];

/// The refit and the authors' p_detect against τ at each of [`FIGURE_H`].
pub fn write_comparison(dir: &std::path::Path, fitted: &ErrorModel) -> anyhow::Result<()> {
    let taus = linspace(0.0, 40.0, 81);
    let authors = ErrorModel::authors();
    let mut names = Vec::new();
    let mut points = Vec::new();
    for h in FIGURE_H {
        for (who, m) in [("refit", fitted), ("authors", &authors)] {
            names.push(format!("{who}, |h| = {h} m"));
            points.push(taus.iter().map(|&t| (t, m.p(h, t))).collect::<Vec<_>>());
        }
    }
    let series: Vec<Series<'_>> = names
        .iter()
        .zip(&points)
        .enumerate()
        .map(|(i, (name, p))| Series {
            name,
            points: p,
            reference: i % 2 == 1,
            color: Some(i / 2),
        })
        .collect();
    write_lines(
        dir,
        "p_detect",
        &LineFigure {
            title: "p_detect(|h|, τ): refit to our detector (lines) and the authors' (crosses)",
            x_label: "τ (s)",
            y_label: "probability of detection",
            x_range: (0.0, 40.0),
            y_range: (0.0, 1.0),
            series: &series,
            legend: Legend::UpperRight,
        },
    )
}

/// Input `data`.
pub const DATA: InputDecl =
    InputDecl::one("data", "a state-uniform `daa.dataset` (sampler `state`)")
        .from(&["daa.dataset"]);
/// Input `model`.
pub const MODEL: InputDecl =
    InputDecl::one("model", "the `daa.train` detector to fit").from(&["daa.train"]);
/// Input `world`.
pub const WORLD: InputDecl =
    InputDecl::one("world", "the `daa.world` the images are rendered in").from(&["daa.world"]);

impl Stage for ErrorModelFit {
    const KIND: &'static str = "daa.error_model";
    const VERSION: u32 = 2;
    const DOC: &'static str =
        "refits the 2-10-1 detection error model p_detect(|h|, τ) to a trained DAA detector";
    const INPUTS: &'static [InputDecl] = &[WORLD, MODEL, DATA];
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("epochs", self.epochs, 1),
            params::at_least("batch_size", self.batch_size, 1),
            params::positive("lr", self.lr),
        ])
    }
}
