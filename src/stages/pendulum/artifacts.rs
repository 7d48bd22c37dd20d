//! What the pendulum's design stages write about their results, and read from their
//! inputs: each artifact carries the description of everything upstream of it, so an
//! evaluation knows its model, the model its data and risk term, and a report can say how
//! every number was produced.

use serde::{Deserialize, Serialize};

use crate::risk::weight::WeightRule;
use crate::stages::json_file::JsonArtifact;
use crate::systems::pendulum::epoch_loss::EpochLoss;

/// `dataset.json`: how a training set was drawn.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DataInfo {
    /// Uniform, or rejection sampling by risk weight.
    pub sampler: Sampler,
    /// Samples in the set.
    pub samples: usize,
    /// σ of the frozen pixel noise.
    pub pixel_noise: f64,
    /// Proposal range of ω (θ spans ±π/4).
    pub omega_max: f64,
    /// The set's seed.
    pub seed: u64,
}

/// How the states of a set were chosen.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Sampler {
    /// θ, ω uniform.
    Uniform,
    /// Uniform proposals accepted when u < w_α(s) + baseline.
    Risk {
        /// CVaR level of the weight.
        alpha: f64,
        /// Acceptance floor.
        baseline: f64,
        /// Which difference the weight takes.
        weight_rule: WeightRule,
        /// Proposals drawn for the set.
        proposals: usize,
    },
}

impl Sampler {
    /// α of a risk-driven sampler.
    pub(crate) fn alpha(&self) -> Option<f64> {
        match self {
            Sampler::Uniform => None,
            Sampler::Risk { alpha, .. } => Some(*alpha),
        }
    }
}

/// `risk_term.json`: a differentiable risk function for the loss.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RiskTermInfo {
    /// `table` (multilinear lookup in `rho.f64`) or `surrogate` (`surrogate.safetensors`).
    pub source: RiskSource,
    /// CVaR level.
    pub alpha: f64,
    /// Cuts of the (θ, ω, εθ, εω) grid of the table it came from.
    pub cuts: Vec<Vec<f64>>,
    /// The surrogate's final training MSE.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surrogate_mse: Option<f64>,
}

/// Where a risk term's values come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RiskSource {
    /// Lookup in the table of ρ_α at grid vertices.
    Table,
    /// The NN surrogate fitted to that table.
    Surrogate,
}

/// `model.json`: how a perception network was trained.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelInfo {
    /// The training set.
    pub data: DataInfo,
    /// The risk term of the loss; `None` for plain MSE.
    pub risk: Option<RiskTermInfo>,
    /// λ of the risk term.
    pub lambda: f64,
    /// Passes over the data.
    pub epochs: usize,
    /// Batch size.
    pub batch_size: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Seed of the initial weights.
    pub seed: u64,
    /// The last epoch's mean losses.
    pub final_loss: EpochLoss,
}

/// `evaluation.json`: closed-loop episodes of one network.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Evaluation {
    /// The network evaluated.
    pub model: ModelInfo,
    /// Episodes run.
    pub episodes: usize,
    /// Step limit of an episode.
    pub max_steps: usize,
    /// σ of the fresh pixel noise at every step.
    pub pixel_noise: f64,
    /// Seed of the initial states and noise (shared by every design).
    pub episode_seed: u64,
    /// Each episode's time to failure in steps.
    pub returns: Vec<usize>,
    /// Their mean.
    pub mean_time_to_failure: f64,
}

impl JsonArtifact for DataInfo {
    const FILE: &'static str = "dataset.json";
}

impl JsonArtifact for RiskTermInfo {
    const FILE: &'static str = "risk_term.json";
}

impl JsonArtifact for ModelInfo {
    const FILE: &'static str = "model.json";
}

impl JsonArtifact for Evaluation {
    const FILE: &'static str = "evaluation.json";
}
