//! The text of `pendulum.report`'s `README.md` / `index.html`.

use super::model::*;
use crate::report::document::{Block, Document};
use crate::risk::weight::WeightRule;
use crate::stages::pendulum::artifacts::{RiskSource, Sampler};
use std::collections::BTreeSet;

pub(super) fn distinct<T: Ord>(xs: impl Iterator<Item = T>) -> Vec<T> {
    xs.collect::<BTreeSet<_>>().into_iter().collect()
}

pub(super) fn join<T: std::fmt::Display>(xs: &[T]) -> String {
    xs.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

pub(super) fn describe(trials: &[&Trial]) -> String {
    let Some(t) = trials.first() else {
        return String::new();
    };
    let m = &t.eval.model;
    let data = match &m.data.sampler {
        Sampler::Uniform => "uniform states".to_string(),
        Sampler::Risk {
            baseline,
            weight_rule,
            ..
        } => {
            let rule = match weight_rule {
                WeightRule::MaxMinusZero => "max_ε ρ − ρ(s, 0)",
                WeightRule::MaxMinusMin => "max_ε ρ − min_ε ρ",
            };
            format!("rejection-sampled by w_α = {rule} (accept if u < w_α(s) + {baseline})")
        }
    };
    let loss = match &m.risk {
        None => "MSE".to_string(),
        Some(r) => format!(
            "MSE + {}·ρ_α(s, ŝ − s), ρ from {} on a {}×{} error grid",
            m.lambda,
            match r.source {
                RiskSource::Table => "multilinear lookup in the solved table",
                RiskSource::Surrogate => "the NN surrogate",
            },
            r.cuts.get(2).map_or(0, Vec::len),
            r.cuts.get(3).map_or(0, Vec::len)
        ),
    };
    let data_seeds = distinct(trials.iter().map(|t| t.eval.model.data.seed));
    let train_seeds = distinct(trials.iter().map(|t| t.eval.model.seed));
    let eval_seeds = distinct(trials.iter().map(|t| t.eval.episode_seed));
    format!(
        "{} samples, {data}, pixel noise σ = {} (data seeds {}); trained {} epochs, batch {}, Adam lr {}, loss {loss} (init seeds {}); evaluated on {} episodes × {} steps, pixel noise σ = {} (seed {}).",
        m.data.samples,
        m.data.pixel_noise,
        join(&data_seeds),
        m.epochs,
        m.batch_size,
        m.lr,
        join(&train_seeds),
        t.eval.episodes,
        t.eval.max_steps,
        t.eval.pixel_noise,
        join(&eval_seeds)
    )
}

pub(super) fn document(
    trials: &[Trial],
    designs: &[Option<f64>],
    present: &[&(Experiment, Vec<Cell>)],
    example_noise: f64,
) -> Document {
    let mut header = vec!["Design".to_string()];
    for (x, _) in present {
        header.push(format!("{} (this run)", x.title()));
        header.push(format!("{} (paper)", x.title()));
    }
    let rows = designs
        .iter()
        .enumerate()
        .map(|(d, a)| {
            let mut r = vec![design_label(*a)];
            for (_, cells) in present {
                r.push(fmt_bar(cells[d].ours, Some(cells[d].trials)));
                r.push(fmt_bar(cells[d].paper, None));
            }
            r
        })
        .collect();
    let mut blocks = vec![
        Block::Paragraph(
            "Mean time to failure of the inverted pendulum under image-based perception (steps of 0.05 s; an episode ends when |θ| > π/4 or after its step limit), mean ± standard error over trials. Each trial draws its own training set and initial weights; every design is evaluated on the same episodes (one seed for initial states and pixel noise). The paper's Table 1 is beside ours.".into(),
        ),
        Block::Table { header, rows },
        Block::Image { path: "table1.png".into(), alt: "Mean time to failure per design".into() },
    ];
    let mut findings = Vec::new();
    for (x, cells) in present {
        // designs[0] is the baseline.
        let base = cells[0].ours;
        let better: Vec<String> = designs
            .iter()
            .zip(cells)
            .filter_map(|(a, c)| Some(((*a)?, c.ours)))
            .filter(|(a, _)| *x == Experiment::RiskData || *a <= 0.8 + 1e-9)
            .map(|(a, b)| {
                format!(
                    "α = {a}: {:.0} vs {:.0} ({})",
                    b.mean,
                    base.mean,
                    if b.mean > base.mean {
                        "better"
                    } else {
                        "not better"
                    }
                )
            })
            .collect();
        let scope = if *x == Experiment::RiskLoss {
            "α ∈ [0, 0.8]"
        } else {
            "every α"
        };
        findings.push(format!(
            "{} designs against the baseline ({scope}): {}.",
            x.title(),
            if better.is_empty() {
                "no risk-driven designs".into()
            } else {
                better.join("; ")
            }
        ));
    }
    blocks.push(Block::Heading("Direction of the result".into()));
    blocks.push(Block::List(findings));
    blocks.push(Block::Heading("How these numbers were produced".into()));
    let mut how = Vec::new();
    for (x, _) in present {
        for (baseline, what) in [(true, "baseline"), (false, "risk-driven designs")] {
            let g: Vec<&Trial> = trials
                .iter()
                .filter(|t| t.experiment == *x && t.alpha.is_none() == baseline)
                .collect();
            if !g.is_empty() {
                how.push(format!("{}, {what}: {}", x.title(), describe(&g)));
            }
        }
    }
    blocks.push(Block::List(how));
    blocks.push(Block::Paragraph(
        "Every trial below names the evaluation instance that produced it and its fingerprint (its key in the cache, `cache/v1/ac/<fingerprint>`); `pipe show <pipeline> '<instance>'` prints that instance's record, inputs and log, and `pipe report <pipeline>` rebuilds this report from the cache alone. The rows are also in `trials.csv` / `trials.parquet`, the table in `table1.csv` / `table1.parquet`.".into(),
    ));
    blocks.push(Block::Heading("Trials".into()));
    blocks.push(Block::Table {
        header: [
            "Column",
            "Design",
            "Data seed",
            "Init seed",
            "Time to failure",
            "Instance",
            "Fingerprint",
        ]
        .map(String::from)
        .to_vec(),
        rows: trials
            .iter()
            .map(|t| {
                vec![
                    t.experiment.title().to_string(),
                    design_label(t.alpha),
                    t.eval.model.data.seed.to_string(),
                    t.eval.model.seed.to_string(),
                    format!("{:.2}", t.eval.mean_time_to_failure),
                    format!("`{}`", t.instance),
                    format!("`{}`", t.fingerprint),
                ]
            })
            .collect(),
    });
    blocks.push(Block::Heading("Example observation".into()));
    blocks.push(Block::Paragraph(format!(
        "What the network sees at θ = 0.2 rad, ω = 1 rad/s: the 18 × 10 frame now and one step (0.05 s) before, clean and with pixel noise σ = {example_noise}."
    )));
    blocks.push(Block::Image {
        path: "observation.png".into(),
        alt: "Example observation".into(),
    });
    Document {
        title: "Inverted pendulum: risk-driven perception (Table 1)".into(),
        blocks,
    }
}
