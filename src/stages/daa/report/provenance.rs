//! The DAA report's "How these numbers were produced": each design's training, scoring and
//! closed-loop settings, what they share said once and what differs tabled.

use super::document::{Contents, seeds};
use super::model::Trial;
use crate::report::document::Block;
use crate::report::provenance::{Provenance, Setting};

/// How each design's models were made and measured: what they share said once, what
/// differs in a table.
pub(super) fn provenance_section(c: &Contents<'_>) -> Vec<Block> {
    let firsts: Vec<&Trial> = c
        .designs
        .iter()
        .filter_map(|d| d.trials.first().map(|&i| &c.trials[i]))
        .collect();
    let per = |f: &dyn Fn(&Trial) -> String| firsts.iter().map(|t| f(t)).collect::<Vec<_>>();
    let across = |f: &dyn Fn(&Trial) -> u64| {
        c.designs
            .iter()
            .map(|d| seeds(d.trials.iter().map(|&i| f(&c.trials[i]))))
            .collect::<Vec<_>>()
    };
    let settings = vec![
        Setting::new(
            "models",
            c.designs
                .iter()
                .map(|d| d.trials.len().to_string())
                .collect(),
        ),
        Setting::new(
            "training images",
            per(&|t| t.model.info.data.size.to_string()),
        ),
        Setting::new(
            "sampler",
            per(&|t| format!("`{}`", t.model.info.data.sampler.name())),
        ),
        Setting::new("data seeds", across(&|t| t.model.info.data.seed)),
        Setting::new("loss", per(&loss)),
        Setting::new("epochs", per(&|t| t.model.info.params.epochs.to_string())),
        Setting::new(
            "batch",
            per(&|t| t.model.info.params.batch_size.to_string()),
        ),
        Setting::new(
            "peak learning rate (Adam, one-cycle)",
            per(&|t| t.model.info.params.max_lr.to_string()),
        ),
        Setting::new("init seeds", across(&|t| t.model.info.params.seed)),
        Setting::new("parameters", per(&|t| t.model.info.parameters.to_string())),
        Setting::new("scored on", per(&scoring)),
        Setting::new("flown on", per(&flying)),
        Setting::new(
            "detector seeds",
            c.designs
                .iter()
                .map(|d| {
                    seeds(d.trials.iter().filter_map(|&i| {
                        c.trials[i].closed_loop.as_ref().map(|(_, l)| l.detect_seed)
                    }))
                })
                .collect(),
        ),
    ];
    Provenance {
        row: "Design",
        rows: c.designs.iter().map(|d| d.name.clone()).collect(),
        settings,
        instance: "model",
        files: vec![
            ("the models", "trials"),
            ("the designs", "designs"),
            ("the references", "references"),
            ("the pairs", "paired"),
        ],
    }
    .blocks()
}

/// `t`'s loss, in words.
fn loss(t: &Trial) -> String {
    let m = &t.model.info;
    if m.params.lambda > 0.0 {
        let latent = match m.risk_labels {
            Some(crate::systems::daa::risk_labels::Latent::Marginal) => "marginal over",
            _ => "one draw of",
        };
        format!(
            "risk-sensitive, λ = {} (risk labels {latent} (ḣ, a_prev), hmax 300 tables)",
            m.params.lambda
        )
    } else {
        "plain".into()
    }
}

/// `t`'s scoring on the validation set, in words.
fn scoring(t: &Trial) -> String {
    t.scores.as_ref().map_or("–".into(), |(_, sc)| {
        format!(
            "{} validation images (`{}` sampler, seed {}, {} with the intruder's centre in view), sensor-noise seed {}, confidence {}, a box counting when its top-left corner is within 100 full-resolution px of the true centre",
            sc.images, sc.data.sampler.name(), sc.data.seed, sc.images_with_target, sc.noise_seed, sc.confidence
        )
    })
}

/// `t`'s closed loop, in words.
fn flying(t: &Trial) -> String {
    t.closed_loop.as_ref().map_or("–".into(), |(blocks, l)| {
        format!(
            "{} encounters in {} blocks (encounter seed {}, vertical-noise seed {}) under the hmax = 500 controller, frames rendered and detected only where the controller, given the true state, would alert",
            l.encounters, blocks.len(), l.encounter_seed, l.noise_seed
        )
    })
}
