//! Stage kind `pendulum.report`: the paper's Table 1 from closed-loop evaluations. Each
//! input gathers the `pendulum.evaluate` instances of one column and design family (the
//! baselines, the risk-driven designs); trials are aggregated as mean ± standard error of
//! the time to failure, beside the paper's values. Writes `table1.{csv,parquet}`,
//! `trials.{csv,parquet}`, `table1.{png,svg}`, `observation.png`, `README.md` and
//! `index.html`, which say how every number was produced.

use std::collections::BTreeSet;

use rand::SeedableRng as _;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::report::bars::{Bar, BarFigure, BarPanel, write_bars};
use crate::report::document::{Block, Document};
use crate::report::image::{GrayPanel, write_gray};
use crate::report::table::{Values, write_columns};
use crate::risk::weight::WeightRule;
use crate::stages::json_file::JsonArtifact as _;
use crate::stages::params;
use crate::stages::pendulum::artifacts::{Evaluation, RiskSource, Sampler};
use crate::systems::pendulum::render::{COLS, ROWS, observe};

fn default_example_noise() -> f64 {
    0.5
}

/// Params of `pendulum.report`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Report {
    /// σ of the noisy example observation.
    #[serde(default = "default_example_noise")]
    pub example_noise: f64,
}

/// The two columns of Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Experiment {
    RiskLoss,
    RiskData,
}

impl Experiment {
    const ALL: [Experiment; 2] = [Experiment::RiskLoss, Experiment::RiskData];

    fn key(self) -> &'static str {
        match self {
            Experiment::RiskLoss => "risk_loss",
            Experiment::RiskData => "risk_data",
        }
    }

    fn title(self) -> &'static str {
        match self {
            Experiment::RiskLoss => "Risk loss",
            Experiment::RiskData => "Risk data",
        }
    }

    /// The design's α: of the loss's risk term, or of the data's sampler.
    fn alpha(self, e: &Evaluation) -> Option<f64> {
        match self {
            Experiment::RiskLoss => e.model.risk.as_ref().map(|r| r.alpha),
            Experiment::RiskData => e.model.data.sampler.alpha(),
        }
    }
}

/// The inputs: (name, column, whether it holds baselines).
const BINDINGS: [(&str, Experiment, bool); 4] = [
    ("risk_loss_baseline", Experiment::RiskLoss, true),
    ("risk_loss", Experiment::RiskLoss, false),
    ("risk_data_baseline", Experiment::RiskData, true),
    ("risk_data", Experiment::RiskData, false),
];

/// Table 1 of the paper (§2.15–2.16): (α, risk-loss mean, s.e., risk-data mean, s.e.);
/// α = None is the baseline.
const PAPER: [(Option<f64>, f64, f64, f64, f64); 6] = [
    (None, 234.0, 62.0, 152.0, 89.0),
    (Some(0.0), 492.0, 6.0, 334.0, 102.0),
    (Some(0.2), 473.0, 18.0, 500.0, 0.0),
    (Some(0.5), 486.0, 12.0, 404.0, 86.0),
    (Some(0.8), 489.0, 8.0, 438.0, 59.0),
    (Some(0.99), 391.0, 59.0, 273.0, 65.0),
];

/// The paper's value, NaN where the paper has none.
fn paper(experiment: Experiment, alpha: Option<f64>) -> Bar {
    PAPER.iter().find(|p| same(p.0, alpha)).map_or(
        Bar {
            mean: f64::NAN,
            se: f64::NAN,
        },
        |p| match experiment {
            Experiment::RiskLoss => Bar { mean: p.1, se: p.2 },
            Experiment::RiskData => Bar { mean: p.3, se: p.4 },
        },
    )
}

/// One design in one column: our trials aggregated, and the paper's value.
#[derive(Clone, Copy)]
struct Cell {
    ours: Bar,
    trials: usize,
    paper: Bar,
}

impl Cell {
    fn of(trials: &[Trial], x: Experiment, alpha: Option<f64>) -> Cell {
        let m: Vec<f64> = trials
            .iter()
            .filter(|t| t.experiment == x && same(t.alpha, alpha))
            .map(|t| t.eval.mean_time_to_failure)
            .collect();
        Cell {
            ours: Bar::of_samples(&m),
            trials: m.len(),
            paper: paper(x, alpha),
        }
    }
}

fn same(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => (x - y).abs() < 1e-9,
        _ => false,
    }
}

fn design_label(alpha: Option<f64>) -> String {
    alpha.map_or_else(|| "baseline".to_string(), |a| format!("α = {a}"))
}

/// One evaluated trial.
struct Trial {
    experiment: Experiment,
    alpha: Option<f64>,
    eval: Evaluation,
    instance: String,
    fingerprint: String,
}

/// `mean ± se`, with the trial count when given; "–" where there is no value.
fn fmt_bar(b: Bar, trials: Option<usize>) -> String {
    match trials {
        _ if !b.mean.is_finite() => "–".to_string(),
        Some(n) => format!("{:.0} ± {:.0} (n = {n})", b.mean, b.se),
        None => format!("{:.0} ± {:.0}", b.mean, b.se),
    }
}

/// Input `risk_data`.
pub const RISK_DATA: InputDecl =
    InputDecl::many("risk_data", "`pendulum.evaluate` of the risk-data designs")
        .optional()
        .from(&["pendulum.evaluate"]);
/// Input `risk_data_baseline`.
pub const RISK_DATA_BASELINE: InputDecl = InputDecl::many(
    "risk_data_baseline",
    "`pendulum.evaluate` of the uniform-data baselines",
)
.optional()
.from(&["pendulum.evaluate"]);
/// Input `risk_loss`.
pub const RISK_LOSS: InputDecl =
    InputDecl::many("risk_loss", "`pendulum.evaluate` of the risk-loss designs")
        .optional()
        .from(&["pendulum.evaluate"]);
/// Input `risk_loss_baseline`.
pub const RISK_LOSS_BASELINE: InputDecl = InputDecl::many(
    "risk_loss_baseline",
    "`pendulum.evaluate` of the MSE baselines",
)
.optional()
.from(&["pendulum.evaluate"]);

impl Stage for Report {
    const KIND: &'static str = "pendulum.report";
    const VERSION: u32 = 1;
    const DOC: &'static str = "Table 1 (mean time to failure per design) from pendulum evaluations, with the paper's values";
    const INPUTS: &'static [InputDecl] =
        &[RISK_LOSS_BASELINE, RISK_LOSS, RISK_DATA_BASELINE, RISK_DATA];
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        params::non_negative("example_noise", self.example_noise)
            .into_iter()
            .collect()
    }
}

impl Run for Report {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let trials = read_trials(ctx)?;
        anyhow::ensure!(
            !trials.is_empty(),
            "bind at least one of the inputs {:?}",
            BINDINGS.map(|b| b.0)
        );
        let out = ctx.out_dir().to_path_buf();

        // Designs: the baseline first, then α ascending.
        let mut alphas: Vec<f64> = trials.iter().filter_map(|t| t.alpha).collect();
        alphas.sort_by(f64::total_cmp);
        alphas.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let designs: Vec<Option<f64>> = std::iter::once(None)
            .chain(alphas.into_iter().map(Some))
            .collect();
        let columns: Vec<(Experiment, Vec<Cell>)> = Experiment::ALL
            .into_iter()
            .map(|x| {
                (
                    x,
                    designs.iter().map(|a| Cell::of(&trials, x, *a)).collect(),
                )
            })
            .collect();

        // table1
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
        for (x, cells) in &columns {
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
        write_columns(&out, "table1", cols)?;
        write_trials(&out, &trials)?;

        // The figure.
        let labels: Vec<String> = designs.iter().map(|a| design_label(*a)).collect();
        // Only the columns this report has trials for are drawn and described.
        let present: Vec<&(Experiment, Vec<Cell>)> = columns
            .iter()
            .filter(|(_, c)| c.iter().any(|c| c.trials > 0))
            .collect();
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
        write_bars(
            &out,
            "table1",
            &BarFigure {
                y_label: "mean time to failure (steps)",
                y_range: (0.0, 640.0),
                y_digits: 0,
                series: ("this run", "paper"),
                panels: &panels,
            },
        )?;
        write_example(&out, self.example_noise)?;

        let doc = document(&trials, &designs, &present, self.example_noise);
        std::fs::write(out.join("README.md"), doc.markdown())?;
        std::fs::write(out.join("index.html"), doc.html())?;
        ctx.log(&format!(
            "{} trials over {} designs",
            trials.len(),
            designs.len()
        ))
    }
}

fn read_trials(ctx: &StageContext<'_>) -> anyhow::Result<Vec<Trial>> {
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

fn write_trials(out: &std::path::Path, trials: &[Trial]) -> anyhow::Result<()> {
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
fn write_example(out: &std::path::Path, noise: f64) -> anyhow::Result<()> {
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

fn distinct<T: Ord>(xs: impl Iterator<Item = T>) -> Vec<T> {
    xs.collect::<BTreeSet<_>>().into_iter().collect()
}

fn join<T: std::fmt::Display>(xs: &[T]) -> String {
    xs.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

fn describe(trials: &[&Trial]) -> String {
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

fn document(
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
