//! Reading the report's inputs into trials.

use super::model::*;
use super::*;
use crate::engine::StageContext;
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
    Ok(trials)
}
