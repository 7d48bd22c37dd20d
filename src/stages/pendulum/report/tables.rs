//! The report's files besides the document: the trials table and the example figure.

use super::model::*;
use crate::report::bars::{Bar, BarFigure, BarPanel, write_bars};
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

/// `table1.{csv,parquet}`: per design, each column's mean ± s.e., trials and the paper's.
pub(super) fn write_table1(
    out: &std::path::Path,
    designs: &[Option<f64>],
    columns: &[(Experiment, Vec<Cell>)],
) -> anyhow::Result<()> {
    let mut cols: Vec<(String, Values)> = vec![
        (
            "design".into(),
            Values::Text(designs.iter().map(|a| design_label(*a)).collect()),
        ),
        (
            "alpha".into(),
            Values::Num(designs.iter().map(|a| a.unwrap_or(f64::NAN)).collect()),
        ),
    ];
    for (x, cells) in columns {
        let k = x.key();
        let num = |f: fn(&Cell) -> f64| Values::Num(cells.iter().map(f).collect());
        #[expect(clippy::cast_precision_loss, reason = "a handful of trials")]
        let trials = num(|c| c.trials as f64);
        cols.push((format!("{k}_mean"), num(|c| c.ours.mean)));
        cols.push((format!("{k}_se"), num(|c| c.ours.se)));
        cols.push((format!("{k}_trials"), trials));
        cols.push((format!("{k}_paper_mean"), num(|c| c.paper.mean)));
        cols.push((format!("{k}_paper_se"), num(|c| c.paper.se)));
    }
    write_columns(out, "table1", cols)
}

/// `table1.{png,svg}`: ours beside the paper's per design, for the columns with trials, with
/// the episodes' step limit drawn.
pub(super) fn write_figure(
    out: &std::path::Path,
    trials: &[Trial],
    designs: &[Option<f64>],
    present: &[&(Experiment, Vec<Cell>)],
) -> anyhow::Result<()> {
    let labels: Vec<String> = designs.iter().map(|a| design_label(*a)).collect();
    let bars: Vec<(Vec<Bar>, Vec<Bar>)> = present
        .iter()
        .map(|(_, cells)| {
            (
                cells.iter().map(|c| c.ours).collect(),
                cells.iter().map(|c| c.paper).collect(),
            )
        })
        .collect();
    let panels: Vec<BarPanel<'_>> = present
        .iter()
        .zip(&bars)
        .map(|((x, _), (o, p))| BarPanel {
            title: x.title(),
            labels: &labels,
            ours: o,
            reference: p,
        })
        .collect();
    let step_limit = trials.iter().map(|t| t.eval.max_steps).max().unwrap_or(0);
    let limit_label = format!("step limit of an episode ({step_limit})");
    write_bars(
        out,
        "table1",
        &BarFigure {
            y_label: "mean time to failure (steps)",
            y_range: (0.0, 640.0),
            y_digits: 0,
            series: ("this run (mean ± s.e. over trials)", "paper"),
            value_digits: 0,
            limit: (step_limit > 0).then_some((step_limit as f64, limit_label.as_str())),
            panels: &panels,
        },
    )
}
