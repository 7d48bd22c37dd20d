//! What the DAA perception stages write about their results and read back from their
//! inputs, each file's name and shape defined once here: a model says what it was trained
//! on, a score or a closed loop says which model (instance and fingerprint) it measured, so
//! the report can pair them and say how every number was produced.

use serde::{Deserialize, Serialize};

use crate::engine::InputArtifact;
use crate::stages::daa::dataset::Sampler;
use crate::stages::daa::simulate::Reference;
use crate::stages::daa::train::Train;
use crate::stages::json_file::JsonArtifact;
use crate::systems::daa::detection_stats::DetectionStats;

/// The trained detector's weights, beside `training.json`.
pub(crate) const MODEL_FILE: &str = "model.safetensors";

/// How a data set was drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct DataInfo {
    pub(crate) sampler: Sampler,
    pub(crate) size: usize,
    pub(crate) seed: u64,
}

/// `training.json` of `daa.train`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct ModelInfo {
    pub(crate) params: Train,
    pub(crate) data: DataInfo,
    /// Images whose intruder centre is on the output grid (the rest teach "nothing here").
    pub(crate) with_target: usize,
    pub(crate) parameters: i64,
    /// Mean loss of each epoch.
    pub(crate) losses: Vec<f64>,
}

impl JsonArtifact for ModelInfo {
    const FILE: &'static str = "training.json";
}

impl ModelInfo {
    /// The design this model belongs to.
    pub(crate) fn design(&self) -> &'static str {
        match self.data.sampler {
            Sampler::Fov => "baseline",
            Sampler::State => "state-uniform data",
        }
    }
}

/// A model as its consumers cite it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct ModelRef {
    pub(crate) instance: String,
    pub(crate) fingerprint: String,
    pub(crate) info: ModelInfo,
}

impl ModelRef {
    /// The model bound as `a`.
    pub(crate) fn of(a: &InputArtifact) -> anyhow::Result<ModelRef> {
        Ok(ModelRef {
            instance: a.instance.clone(),
            fingerprint: a.fingerprint.clone(),
            info: ModelInfo::read(&a.dir)?,
        })
    }
}

/// `summary.json` of `daa.precision_recall`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Scores {
    pub(crate) model: ModelRef,
    pub(crate) precision: f64,
    pub(crate) recall: f64,
    pub(crate) images: usize,
    pub(crate) images_with_target: usize,
    pub(crate) boxes: usize,
    pub(crate) true_positives: usize,
    pub(crate) confidence: f64,
    pub(crate) noise_seed: u64,
    pub(crate) data: DataInfo,
}

impl JsonArtifact for Scores {
    const FILE: &'static str = "summary.json";
}

/// What looked at the encounters.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub(crate) enum Looker {
    /// A reference perception.
    Reference { reference: Reference },
    /// A trained detector.
    Model(ModelRef),
}

/// `summary.json` of `daa.simulate`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct LoopSummary {
    pub(crate) perception: Looker,
    pub(crate) encounters: usize,
    pub(crate) nmacs: usize,
    pub(crate) perceived_frames: usize,
    /// Median range of each encounter's first detection, m (NaN → null when none).
    pub(crate) median_first_detection: Option<f64>,
    pub(crate) noise_seed: u64,
    pub(crate) detect_seed: u64,
    pub(crate) encounter_seed: u64,
    pub(crate) detection: DetectionStats,
}

impl JsonArtifact for LoopSummary {
    const FILE: &'static str = "summary.json";
}
