//! Reading the report's inputs into trials.

use super::model::*;
use super::*;
use crate::engine::StageContext;
use crate::report::grouping::{differing_setting, is_seed};
use crate::stages::json_file::JsonArtifact as _;
use crate::stages::pendulum::artifacts::Evaluation;

pub(super) fn read_trials(ctx: &StageContext<'_>) -> anyhow::Result<Vec<Trial>> {
    let mut trials = Vec::new();
    for (name, experiment, baseline) in BINDINGS {
        if !ctx.input_names().any(|n| n == name) {
            continue;
        }
        for a in ctx.inputs(name)? {
            let eval = Evaluation::read(&a.dir)?;
            let alpha = experiment.alpha(&eval);
            anyhow::ensure!(
                alpha.is_none() == baseline,
                "input `{name}` gathers `{}`, which is {} design",
                a.instance,
                if baseline {
                    "a risk-driven"
                } else {
                    "a baseline"
                }
            );
            trials.push(Trial {
                experiment,
                alpha,
                eval,
                instance: a.instance.clone(),
                fingerprint: a.fingerprint.clone(),
            });
        }
    }
    refuse_hidden_axes(&trials)?;
    Ok(trials)
}

/// A cell of Table 1 pools its trials over their seeds only: a setting that differs among
/// them (a `lambda` axis beside `alpha`, say) would be averaged into one cell unseen.
fn refuse_hidden_axes(trials: &[Trial]) -> anyhow::Result<()> {
    // What a trial measured or drew rather than was set to.
    let outcome = |p: &str| {
        [
            "returns",
            "mean_time_to_failure",
            "model.final_loss",
            "model.data.sampler.proposals",
        ]
        .iter()
        .any(|o| p == *o || p.starts_with(&format!("{o}.")))
    };
    for (i, t) in trials.iter().enumerate() {
        if trials[..i]
            .iter()
            .any(|u| u.experiment == t.experiment && same(u.alpha, t.alpha))
        {
            continue;
        }
        let cell: Vec<serde_json::Value> = trials
            .iter()
            .filter(|u| u.experiment == t.experiment && same(u.alpha, t.alpha))
            .map(|u| serde_json::to_value(&u.eval))
            .collect::<Result<_, _>>()?;
        if let Some((path, values)) = differing_setting(&cell, |p| !is_seed(p) && !outcome(p)) {
            anyhow::bail!(
                "the trials of {} {} differ in `{path}` ({}): Table 1 pools a cell's trials over their seeds only; give each value its own report",
                t.experiment.title(),
                design_label(t.alpha),
                values.into_iter().collect::<Vec<_>>().join(", ")
            );
        }
    }
    Ok(())
}
