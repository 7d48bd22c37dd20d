//! Stage kind `pendulum.evaluate`: closed-loop episodes of a trained network (§2.3): every
//! step renders the true state (with fresh pixel noise), the network perceives, the
//! rule-based controller acts. Episodes run in lockstep so inference is batched across
//! them; the seed fixes the initial states and the noise stream of each episode, so every
//! design evaluated with one seed meets the same episodes. Writes `evaluation.json` and
//! `returns.{csv,parquet}`.

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage};
use crate::stages::params;

fn default_episodes() -> usize {
    100
}
fn default_max_steps() -> usize {
    500
}

/// Params of `pendulum.evaluate`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Evaluate {
    /// Episodes (100 in the paper).
    #[serde(default = "default_episodes")]
    pub episodes: usize,
    /// Step limit (500).
    #[serde(default = "default_max_steps")]
    pub max_steps: usize,
    /// σ of the pixel noise rendered at every step (0 for clean images).
    #[serde(default)]
    pub pixel_noise: f64,
    /// Seeds the initial states and noise; keep it equal across the designs compared.
    pub episode_seed: u64,
}

/// Input `model`.
pub const MODEL: InputDecl =
    InputDecl::one("model", "a `pendulum.train` result").from(&["pendulum.train"]);

impl Stage for Evaluate {
    const KIND: &'static str = "pendulum.evaluate";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "mean time to failure of a pendulum perception network in closed loop";
    const INPUTS: &'static [InputDecl] = &[MODEL];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("episodes", self.episodes, 1),
            params::at_least("max_steps", self.max_steps, 1),
            params::non_negative("pixel_noise", self.pixel_noise),
        ])
    }
}
