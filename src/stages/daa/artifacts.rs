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
use crate::systems::daa::detection_stats::{DetectionStats, median};
use crate::systems::daa::risk_labels::Latent;
use crate::systems::daa::step_risk::RiskCdf;

/// The trained detector's weights, beside `training.json`.
pub const MODEL_FILE: &str = "model.safetensors";

/// How a data set was drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataInfo {
    pub(crate) sampler: Sampler,
    pub(crate) size: usize,
    pub(crate) seed: u64,
}

/// `training.json` of `daa.train`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelInfo {
    pub params: Train,
    pub data: DataInfo,
    /// Images whose intruder centre is on the output grid (the rest teach "nothing here").
    pub with_target: usize,
    /// How the risk labels of the risk loss were made (none: not bound).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub risk_labels: Option<Latent>,
    pub parameters: i64,
    /// Mean loss of each epoch.
    pub losses: Vec<f64>,
}

impl JsonArtifact for ModelInfo {
    const FILE: &'static str = "training.json";
}

impl ModelInfo {
    /// The design this model belongs to: its data and its loss.
    pub(crate) fn design(&self) -> Design {
        let kind = match (self.data.sampler, self.params.lambda > 0.0) {
            (Sampler::Fov, false) => "baseline",
            (Sampler::Fov, true) => "risk loss",
            (Sampler::Risk, false) => "risk data",
            (Sampler::Risk, true) => "both",
            (Sampler::State, false) => "state-uniform data",
            (Sampler::State, true) => "state-uniform data, risk loss",
        };
        Design {
            kind,
            lambda: self.params.lambda,
        }
    }
}

/// A design: how the data were drawn and whether (with which λ) the loss was risk-sensitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Design {
    /// `baseline`, `risk loss`, `risk data` or `both` (the paper's names).
    pub(crate) kind: &'static str,
    /// λ of the risk loss (0 without).
    pub(crate) lambda: f64,
}

impl Design {
    /// Its name in tables and figures: the kind, with λ where the loss is risk-sensitive.
    pub(crate) fn name(&self) -> String {
        if self.lambda > 0.0 {
            format!("{} (λ = {})", self.kind, self.lambda)
        } else {
            self.kind.to_string()
        }
    }

    /// Order of the paper's designs first, then by λ.
    pub(crate) fn order(&self) -> (usize, u64) {
        let k = ["baseline", "risk loss", "risk data", "both"]
            .iter()
            .position(|p| *p == self.kind)
            .unwrap_or(4);
        (k, self.lambda.to_bits())
    }
}

/// A model as its consumers cite it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelRef {
    pub(crate) instance: String,
    pub(crate) fingerprint: String,
    pub(crate) info: ModelInfo,
}

impl ModelRef {
    /// The model bound as `a`.
    pub fn of(a: &InputArtifact) -> anyhow::Result<ModelRef> {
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
pub(crate) enum PerceptionRef {
    /// A reference perception.
    Reference { reference: Reference },
    /// A trained detector.
    Model(ModelRef),
}

/// `summary.json` of `daa.simulate`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct LoopSummary {
    pub(crate) perception: PerceptionRef,
    pub(crate) encounters: usize,
    /// The number of the first encounter flown (its block's offset).
    pub(crate) first_encounter: usize,
    pub(crate) nmacs: usize,
    /// The numbers of the encounters that ended in an NMAC.
    pub(crate) nmac_encounters: Vec<usize>,
    pub(crate) perceived_frames: usize,
    /// Median range of each encounter's first detection, m (NaN → null when none).
    pub(crate) median_first_detection: Option<f64>,
    /// The range of each encounter's first detection, m (encounters never detected left out).
    pub(crate) first_detections: Vec<f64>,
    /// Every step's risk (§5.7), with the evaluation tables bound.
    pub(crate) risk_cdf: Option<RiskCdf>,
    pub(crate) noise_seed: u64,
    pub(crate) detect_seed: u64,
    pub(crate) encounter_seed: u64,
    pub(crate) detection: DetectionStats,
}

impl JsonArtifact for LoopSummary {
    const FILE: &'static str = "summary.json";
}

impl LoopSummary {
    /// Who flew, as a comparable key (a model's fingerprint, or the reference and its seed).
    pub(crate) fn flyer(&self) -> String {
        match &self.perception {
            PerceptionRef::Model(m) => m.fingerprint.clone(),
            PerceptionRef::Reference { reference } => format!("{reference:?}/{}", self.detect_seed),
        }
    }

    /// Pools another block of encounters flown by the same perception into this one.
    pub(crate) fn merge(&mut self, other: &LoopSummary) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.flyer() == other.flyer(),
            "closed loops of different perceptions cannot be pooled"
        );
        anyhow::ensure!(
            (self.encounter_seed, self.noise_seed) == (other.encounter_seed, other.noise_seed),
            "blocks of encounters from seeds {} and {} (noise {} and {}) cannot be pooled",
            self.encounter_seed,
            other.encounter_seed,
            self.noise_seed,
            other.noise_seed
        );
        let (a, b) = (
            self.first_encounter..self.first_encounter + self.encounters,
            other.first_encounter..other.first_encounter + other.encounters,
        );
        anyhow::ensure!(
            a.end <= b.start || b.end <= a.start || self.encounters == 0,
            "two blocks fly encounters {}..{} and {}..{}: they overlap",
            a.start,
            a.end,
            b.start,
            b.end
        );
        self.encounters += other.encounters;
        self.first_encounter = self.first_encounter.min(other.first_encounter);
        self.nmacs += other.nmacs;
        self.nmac_encounters.extend(&other.nmac_encounters);
        self.nmac_encounters.sort_unstable();
        self.perceived_frames += other.perceived_frames;
        self.first_detections.extend(&other.first_detections);
        self.median_first_detection =
            Some(median(self.first_detections.clone())).filter(|r| r.is_finite());
        self.detection.add(&other.detection)?;
        match (&mut self.risk_cdf, &other.risk_cdf) {
            (Some(a), Some(b)) => a.add(b),
            (a, _) => *a = None,
        }
        Ok(())
    }
}
