//! Stage kind `pendulum.evaluate`: closed-loop episodes of a trained network (§2.3): every
//! step renders the true state (with fresh pixel noise), the network perceives, the
//! rule-based controller acts. Episodes run in lockstep so inference is batched across
//! them; the seed fixes the initial states and the noise stream of each episode, so every
//! design evaluated with one seed meets the same episodes. Writes `evaluation.json` and
//! `returns.{csv,parquet}`.

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage, StageContext};
use crate::learn::perception::Perception;
use crate::learn::threads::use_threads;
use crate::report::table::write_table;
use crate::stages::json_file::{read_json, write_json};
use crate::stages::params;
use crate::stages::pendulum::artifacts::{Evaluation, ModelInfo};
use crate::systems::pendulum::episode::{
    episode_rngs, initial_states, mean_time_to_failure, run_episodes,
};

fn default_episodes() -> usize {
    100
}
fn default_max_steps() -> usize {
    500
}

/// Params of `pendulum.evaluate`.
#[derive(Clone, Debug, Serialize, Deserialize)]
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

impl Stage for Evaluate {
    const KIND: &'static str = "pendulum.evaluate";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "mean time to failure of a pendulum perception network in closed loop";
    const INPUTS: &'static [InputDecl] = &[InputDecl::one("model", "a `pendulum.train` result")];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("episodes", self.episodes, 1),
            params::at_least("max_steps", self.max_steps, 1),
            params::non_negative("pixel_noise", self.pixel_noise),
        ])
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        use_threads(ctx.threads());
        let dir = ctx.input("model")?;
        let model: ModelInfo = read_json(dir, "model.json")?;
        let net = Perception::load(&dir.join("model.safetensors"))?;
        let mut rngs = episode_rngs(self.episode_seed, self.episodes);
        let starts = initial_states(&mut rngs);
        let mut failure = None;
        let mut step = 0u64;
        let total = self.max_steps as u64;
        let returns = run_episodes(
            &starts,
            self.max_steps,
            self.pixel_noise,
            &mut rngs,
            |obs| {
                step += 1;
                if step.is_multiple_of(25) {
                    ctx.progress(step, total);
                }
                net.predict(obs).unwrap_or_else(|e| {
                    failure.get_or_insert(e);
                    vec![(0.0, 0.0); obs.len()]
                })
            },
        );
        if let Some(e) = failure {
            return Err(e.context("inference failed"));
        }
        let mean = mean_time_to_failure(&returns);
        let out = ctx.out_dir().to_path_buf();
        #[expect(clippy::cast_precision_loss, reason = "returns are at most max_steps")]
        write_table(
            &out,
            "returns",
            vec![
                ("episode", (0..returns.len()).map(|e| e as f64).collect()),
                (
                    "time_to_failure",
                    returns.iter().map(|&r| r as f64).collect(),
                ),
            ],
        )?;
        write_json(
            &out,
            "evaluation.json",
            &Evaluation {
                model,
                episodes: self.episodes,
                max_steps: self.max_steps,
                pixel_noise: self.pixel_noise,
                episode_seed: self.episode_seed,
                returns,
                mean_time_to_failure: mean,
            },
        )?;
        ctx.log(&format!(
            "mean time to failure {mean:.2} over {} episodes",
            self.episodes
        ))
    }
}
