//! The report's tables as CSV and Parquet: designs, trials, references, pairings.

use super::model::*;
use crate::report::bars::Bar;
use crate::report::paired::{Discordant, EncounterSignFlip};
use crate::report::table::{Values, write_columns};
use crate::stages::daa::artifacts::LoopSummary;

pub(super) fn num(v: impl Iterator<Item = f64>) -> Values {
    Values::Num(v.collect())
}

pub(super) fn text(v: impl Iterator<Item = String>) -> Values {
    Values::Text(v.collect())
}

pub(super) fn write_designs(out: &std::path::Path, designs: &[Design]) -> anyhow::Result<()> {
    let nan = Bar {
        mean: f64::NAN,
        se: f64::NAN,
    };
    let paper = |d: &Design, k: usize| d.paper.map_or(nan, |p| p[k]);
    let mut cols: Vec<(String, Values)> = vec![
        (
            "design".into(),
            text(designs.iter().map(|d| d.name.clone())),
        ),
        (
            "kind".into(),
            text(designs.iter().map(|d| d.key.kind.to_string())),
        ),
        ("lambda".into(), num(designs.iter().map(|d| d.key.lambda))),
        (
            "trials".into(),
            num(designs.iter().map(|d| d.trials.len() as f64)),
        ),
        (
            "encounters".into(),
            num(designs.iter().map(|d| d.encounters as f64)),
        ),
    ];
    for (k, name, f) in [
        (
            0,
            "nmac_per_1000",
            (|d: &Design| d.nmacs) as fn(&Design) -> Bar,
        ),
        (1, "precision", |d| d.precision),
        (2, "recall", |d| d.recall),
    ] {
        cols.push((
            format!("{name}_mean"),
            num(designs.iter().map(|d| f(d).mean)),
        ));
        cols.push((format!("{name}_se"), num(designs.iter().map(|d| f(d).se))));
        cols.push((
            format!("{name}_paper_mean"),
            num(designs.iter().map(|d| paper(d, k).mean)),
        ));
        cols.push((
            format!("{name}_paper_se"),
            num(designs.iter().map(|d| paper(d, k).se)),
        ));
    }
    cols.push((
        "p_detected_after_detected".into(),
        num(designs.iter().map(|d| d.persistence.after_detection())),
    ));
    cols.push((
        "p_detected_after_missed".into(),
        num(designs.iter().map(|d| d.persistence.after_miss())),
    ));
    cols.push((
        "detection_rate_in_band".into(),
        num(designs.iter().map(|d| d.persistence.rate())),
    ));
    let paired = |f: fn(&(Discordant, EncounterSignFlip)) -> f64| {
        num(designs
            .iter()
            .map(move |d| d.paired.as_ref().map_or(f64::NAN, f)))
    };
    cols.push(("paired_encounters".into(), paired(|p| p.0.common as f64)));
    cols.push(("saved_vs_baseline".into(), paired(|p| p.0.saved as f64)));
    cols.push(("lost_vs_baseline".into(), paired(|p| p.0.lost as f64)));
    cols.push(("encounter_sign_flip_p".into(), paired(|p| p.1.p_value())));
    write_columns(out, "designs", cols)
}

pub(super) fn write_trials(out: &std::path::Path, trials: &[Trial]) -> anyhow::Result<()> {
    let opt = |v: Option<f64>| v.unwrap_or(f64::NAN);
    fn loop_of(t: &Trial) -> Option<&LoopSummary> {
        t.closed_loop.as_ref().map(|(_, l)| l)
    }
    let n = |f: &dyn Fn(&Trial) -> f64| num(trials.iter().map(f));
    let s = |f: &dyn Fn(&Trial) -> String| text(trials.iter().map(f));
    let cols: Vec<(&str, Values)> = vec![
        ("design", s(&|t| t.model.info.design().name())),
        ("model", s(&|t| t.model.instance.clone())),
        ("model_fingerprint", s(&|t| t.model.fingerprint.clone())),
        ("data_seed", n(&|t| t.model.info.data.seed as f64)),
        ("data_size", n(&|t| t.model.info.data.size as f64)),
        (
            "data_sampler",
            s(&|t| t.model.info.data.sampler.name().to_string()),
        ),
        ("train_seed", n(&|t| t.model.info.params.seed as f64)),
        ("lambda", n(&|t| t.model.info.params.lambda)),
        (
            "precision",
            n(&|t| opt(t.scores.as_ref().map(|(_, s)| s.precision))),
        ),
        (
            "recall",
            n(&|t| opt(t.scores.as_ref().map(|(_, s)| s.recall))),
        ),
        ("nmac_per_1000", n(&|t| opt(t.nmac_rate()))),
        (
            "encounters",
            n(&|t| opt(loop_of(t).map(|l| l.encounters as f64))),
        ),
        (
            "median_first_detection_m",
            n(&|t| opt(loop_of(t).and_then(|l| l.median_first_detection))),
        ),
        (
            "scores_instance",
            s(&|t| {
                t.scores
                    .as_ref()
                    .map(|(i, _)| i.clone())
                    .unwrap_or_default()
            }),
        ),
        (
            "loop_instance",
            s(&|t| {
                t.closed_loop
                    .as_ref()
                    .map(|(i, _)| i.join(" "))
                    .unwrap_or_default()
            }),
        ),
    ];
    write_columns(out, "trials", cols)
}

pub(super) fn write_references(out: &std::path::Path, refs: &[ReferenceRun]) -> anyhow::Result<()> {
    let cols: Vec<(&str, Values)> = vec![
        (
            "reference",
            text(refs.iter().map(|r| reference_name(r.reference).to_string())),
        ),
        (
            "detect_seed",
            num(refs.iter().map(|r| r.summary.detect_seed as f64)),
        ),
        ("nmacs", num(refs.iter().map(|r| r.summary.nmacs as f64))),
        (
            "encounters",
            num(refs.iter().map(|r| r.summary.encounters as f64)),
        ),
        (
            "nmac_per_1000",
            num(refs.iter().map(|r| per_1000(&r.summary))),
        ),
        (
            "spec",
            text(refs.iter().map(|r| expected(r.reference).0.to_string())),
        ),
        (
            "instances",
            text(refs.iter().map(|r| r.instances.join(" "))),
        ),
    ];
    write_columns(out, "references", cols)
}

/// `paired.{csv,parquet}`: one row per paired trial, then one pooled row per design.
pub(super) fn write_paired(
    out: &std::path::Path,
    trials: &[Trial],
    designs: &[Design],
    pairs: &[Pairing],
) -> anyhow::Result<()> {
    // Per pair: its exact sign test; pooled per design: the encounter sign-flip test.
    let mut rows: Vec<(String, String, String, Discordant, f64, &str)> = pairs
        .iter()
        .map(|p| {
            let d = p.discordant();
            (
                designs[p.design].name.clone(),
                trials[p.trial].model.instance.clone(),
                trials[p.baseline].model.instance.clone(),
                d,
                d.p_value(),
                "sign test",
            )
        })
        .collect();
    for d in designs {
        if let Some((pooled, test)) = &d.paired {
            let (name, all) = (d.name.clone(), "all".to_string());
            rows.push((
                name,
                all.clone(),
                all,
                *pooled,
                test.p_value(),
                "encounter sign-flip",
            ));
        }
    }
    write_columns(
        out,
        "paired",
        vec![
            ("design", text(rows.iter().map(|r| r.0.clone()))),
            ("model", text(rows.iter().map(|r| r.1.clone()))),
            ("baseline_model", text(rows.iter().map(|r| r.2.clone()))),
            ("encounters", num(rows.iter().map(|r| r.3.common as f64))),
            ("saved", num(rows.iter().map(|r| r.3.saved as f64))),
            ("lost", num(rows.iter().map(|r| r.3.lost as f64))),
            ("p", num(rows.iter().map(|r| r.4))),
            ("test", text(rows.iter().map(|r| r.5.to_string()))),
        ],
    )
}
