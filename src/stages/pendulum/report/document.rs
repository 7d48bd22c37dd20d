//! The text of `pendulum.report`'s `README.md` / `index.html`.

use super::model::*;
use crate::report::document::{Block, Document, Table};
use crate::report::provenance::{Provenance, Setting};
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

/// The data, loss and evaluation of a group of trials, as settings of one provenance row.
fn group_settings(groups: &[Vec<&Trial>]) -> Vec<Setting> {
    let per = |f: &dyn Fn(&Trial) -> String| groups.iter().map(|g| f(g[0])).collect();
    let seeds = |f: &dyn Fn(&Trial) -> u64| {
        groups
            .iter()
            .map(|g| join(&distinct(g.iter().map(|t| f(t)))))
            .collect()
    };
    let data = |t: &Trial| match &t.eval.model.data.sampler {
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
    let loss = |t: &Trial| {
        let m = &t.eval.model;
        match &m.risk {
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
        }
    };
    vec![
        Setting::new(
            "trials",
            groups.iter().map(|g| g.len().to_string()).collect(),
        ),
        Setting::new(
            "training samples",
            per(&|t| t.eval.model.data.samples.to_string()),
        ),
        Setting::new("data", per(&data)),
        Setting::new(
            "pixel noise σ of the data",
            per(&|t| t.eval.model.data.pixel_noise.to_string()),
        ),
        Setting::new("data seeds", seeds(&|t| t.eval.model.data.seed)),
        Setting::new("loss", per(&loss)),
        Setting::new("epochs", per(&|t| t.eval.model.epochs.to_string())),
        Setting::new("batch", per(&|t| t.eval.model.batch_size.to_string())),
        Setting::new("Adam learning rate", per(&|t| t.eval.model.lr.to_string())),
        Setting::new("init seeds", seeds(&|t| t.eval.model.seed)),
        Setting::new(
            "evaluated on",
            per(&|t| {
                format!(
                    "{} episodes × {} steps, pixel noise σ = {}",
                    t.eval.episodes, t.eval.max_steps, t.eval.pixel_noise
                )
            }),
        ),
        Setting::new("episode seeds", seeds(&|t| t.eval.episode_seed)),
    ]
}

fn table1(designs: &[Option<f64>], present: &[&(Experiment, Vec<Cell>)]) -> Vec<Block> {
    let mut header = vec!["Design".to_string()];
    let mut groups = vec![(String::new(), 1)];
    for (x, _) in present {
        header.push("this run".into());
        header.push("paper".into());
        groups.push((format!("{} (steps)", x.title()), 2));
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
    vec![
        Block::Paragraph(
            "Mean time to failure of the inverted pendulum under image-based perception (steps of 0.05 s; an episode ends when |θ| > π/4 or after its step limit), mean ± standard error over trials. Each trial draws its own training set and initial weights; every design is evaluated on the same episodes (one seed for initial states and pixel noise). The paper's Table 1 is beside ours.".into(),
        ),
        Block::Table(Table::new(header, rows).grouped(groups)),
        Block::Image {
            path: "table1.png".into(),
            alt: "Mean time to failure per design".into(),
        },
    ]
}

fn findings(designs: &[Option<f64>], present: &[&(Experiment, Vec<Cell>)]) -> Vec<Block> {
    let mut lines = Vec::new();
    for (x, cells) in present {
        // designs[0] is the baseline.
        let base = cells[0].ours;
        let better: Vec<String> = designs
            .iter()
            .zip(cells)
            .filter_map(|(a, c)| Some(((*a)?, c.ours)))
            .filter(|(a, _)| *x == Experiment::RiskData || *a <= 0.8 + 1e-9)
            .map(|(a, b)| {
                let verdict = if b.mean > base.mean {
                    "better"
                } else {
                    "not better"
                };
                format!(
                    "α = {a}: {:.0} vs {:.0} steps ({verdict})",
                    b.mean, base.mean
                )
            })
            .collect();
        let scope = if *x == Experiment::RiskLoss {
            "α ∈ [0, 0.8]"
        } else {
            "every α"
        };
        lines.push(format!(
            "{} designs against the baseline ({scope}): {}.",
            x.title(),
            if better.is_empty() {
                "no risk-driven designs".into()
            } else {
                better.join("; ")
            }
        ));
    }
    vec![
        Block::Heading("Direction of the result".into()),
        Block::List(lines),
    ]
}

fn provenance(trials: &[Trial], present: &[&(Experiment, Vec<Cell>)]) -> Vec<Block> {
    let mut names = Vec::new();
    let mut groups = Vec::new();
    for (x, _) in present {
        for (baseline, what) in [(true, "baseline"), (false, "risk-driven designs")] {
            let g: Vec<&Trial> = trials
                .iter()
                .filter(|t| t.experiment == *x && t.alpha.is_none() == baseline)
                .collect();
            if !g.is_empty() {
                names.push(format!("{}, {what}", x.title()));
                groups.push(g);
            }
        }
    }
    Provenance {
        row: "Column",
        rows: names,
        settings: group_settings(&groups),
        instance: "trial",
        files: vec![("the trials", "trials"), ("the table", "table1")],
    }
    .blocks()
}

fn trials_table(trials: &[Trial]) -> Vec<Block> {
    let header = [
        "Column",
        "Design",
        "Data seed",
        "Init seed",
        "Time to failure (steps)",
        "Instance",
        "Fingerprint",
    ]
    .map(String::from)
    .to_vec();
    let rows = trials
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
        .collect();
    vec![
        Block::Heading("Trials".into()),
        Block::Table(Table::new(header, rows)),
    ]
}

pub(super) fn document(
    trials: &[Trial],
    designs: &[Option<f64>],
    present: &[&(Experiment, Vec<Cell>)],
    example_noise: f64,
) -> Document {
    let mut blocks = table1(designs, present);
    blocks.extend(findings(designs, present));
    blocks.extend(provenance(trials, present));
    blocks.extend(trials_table(trials));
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
