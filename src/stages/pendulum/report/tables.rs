//! The report's files besides the document: the trials table and the example figure.

use super::model::*;
use crate::report::image::{GrayPanel, write_gray};
use crate::report::table::{Values, write_columns};
use crate::systems::pendulum::render::{COLS, ROWS, observe};
use rand::SeedableRng as _;

pub(super) fn write_trials(out: &std::path::Path, trials: &[Trial]) -> anyhow::Result<()> {
    let num = |f: &dyn Fn(&Trial) -> f64| Values::Num(trials.iter().map(f).collect());
    let text = |f: &dyn Fn(&Trial) -> String| Values::Text(trials.iter().map(f).collect());
    #[expect(clippy::cast_precision_loss, reason = "seeds and counts are small")]
    let cols = vec![
        ("experiment", text(&|t| t.experiment.key().to_string())),
        ("design", text(&|t| design_label(t.alpha))),
        ("alpha", num(&|t| t.alpha.unwrap_or(f64::NAN))),
        ("data_seed", num(&|t| t.eval.model.data.seed as f64)),
        ("train_seed", num(&|t| t.eval.model.seed as f64)),
        ("eval_seed", num(&|t| t.eval.episode_seed as f64)),
        ("samples", num(&|t| t.eval.model.data.samples as f64)),
        ("epochs", num(&|t| t.eval.model.epochs as f64)),
        ("episodes", num(&|t| t.eval.episodes as f64)),
        (
            "mean_time_to_failure",
            num(&|t| t.eval.mean_time_to_failure),
        ),
        ("instance", text(&|t| t.instance.clone())),
        ("fingerprint", text(&|t| t.fingerprint.clone())),
    ];
    write_columns(out, "trials", cols)
}

/// The example observation: both channels, clean and noisy, at θ = 0.2, ω = 1.
pub(super) fn write_example(out: &std::path::Path, noise: f64) -> anyhow::Result<()> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let clean = observe(0.2, 1.0, 0.0, &mut rng);
    let noisy = observe(0.2, 1.0, noise, &mut rng);
    // Observations are column-major per channel; panels are row-major.
    let channel = |o: &[f32], ch: usize| -> Vec<f64> {
        let mut v = vec![0.0; ROWS * COLS];
        for c in 0..COLS {
            for r in 0..ROWS {
                v[r * COLS + c] = f64::from(o[ch * ROWS * COLS + c * ROWS + r]);
            }
        }
        v
    };
    let images = [
        channel(&clean, 0),
        channel(&clean, 1),
        channel(&noisy, 0),
        channel(&noisy, 1),
    ];
    let t_noisy = format!("σ = {noise}, now");
    let t_noisy_prev = format!("σ = {noise}, previous");
    let titles = [
        "clean, now",
        "clean, previous",
        t_noisy.as_str(),
        t_noisy_prev.as_str(),
    ];
    let panels: Vec<GrayPanel<'_>> = titles
        .iter()
        .zip(&images)
        .map(|(t, v)| GrayPanel {
            title: t,
            rows: ROWS,
            cols: COLS,
            values: v,
        })
        .collect();
    write_gray(out, "observation", &panels, 14)
}
