//! The run of `pendulum.evaluate` (declared in `pipe::stages::pendulum::evaluate`).

use pipe::engine::StageContext;
use pipe::report::table::write_table;
use pipe::stages::json_file::JsonArtifact as _;
use pipe::stages::pendulum::artifacts::{Evaluation, ModelInfo};
use pipe::stages::pendulum::evaluate::{Evaluate, MODEL};
use pipe::systems::pendulum::episode::{
    episode_rngs, initial_states, mean_time_to_failure, run_episodes,
};

use crate::learn::perception::Perception;
use crate::learn::threads::use_threads;

pub(crate) fn run(stage: &Evaluate, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
    use_threads(ctx.threads());
    let dir = ctx.input(MODEL.name)?;
    let model = ModelInfo::read(dir)?;
    let net = Perception::load(&dir.join("model.safetensors"))?;
    let mut rngs = episode_rngs(stage.episode_seed, stage.episodes);
    let starts = initial_states(&mut rngs);
    let mut failure = None;
    let mut step = 0u64;
    let total = stage.max_steps as u64;
    let returns = run_episodes(
        &starts,
        stage.max_steps,
        stage.pixel_noise,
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
    Evaluation {
        model,
        episodes: stage.episodes,
        max_steps: stage.max_steps,
        pixel_noise: stage.pixel_noise,
        episode_seed: stage.episode_seed,
        returns,
        mean_time_to_failure: mean,
    }
    .write(&out)?;
    ctx.log(&format!(
        "mean time to failure {mean:.2} over {} episodes",
        stage.episodes
    ))
}
