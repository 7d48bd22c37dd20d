//! What `pendulum.report` is written from: experiments, trials, the paper's Table 1, cells.

use crate::report::bars::Bar;
use crate::stages::pendulum::artifacts::Evaluation;

/// The two columns of Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Experiment {
    RiskLoss,
    RiskData,
}

impl Experiment {
    pub(super) const ALL: [Experiment; 2] = [Experiment::RiskLoss, Experiment::RiskData];

    pub(super) fn key(self) -> &'static str {
        match self {
            Experiment::RiskLoss => "risk_loss",
            Experiment::RiskData => "risk_data",
        }
    }

    pub(super) fn title(self) -> &'static str {
        match self {
            Experiment::RiskLoss => "Risk loss",
            Experiment::RiskData => "Risk data",
        }
    }

    /// The design's α: of the loss's risk term, or of the data's sampler.
    pub(super) fn alpha(self, e: &Evaluation) -> Option<f64> {
        match self {
            Experiment::RiskLoss => e.model.risk.as_ref().map(|r| r.alpha),
            Experiment::RiskData => e.model.data.sampler.alpha(),
        }
    }
}

/// Table 1 of the paper (§2.15–2.16): (α, risk-loss mean, s.e., risk-data mean, s.e.);
/// α = None is the baseline.
pub(super) const PAPER: [(Option<f64>, f64, f64, f64, f64); 6] = [
    (None, 234.0, 62.0, 152.0, 89.0),
    (Some(0.0), 492.0, 6.0, 334.0, 102.0),
    (Some(0.2), 473.0, 18.0, 500.0, 0.0),
    (Some(0.5), 486.0, 12.0, 404.0, 86.0),
    (Some(0.8), 489.0, 8.0, 438.0, 59.0),
    (Some(0.99), 391.0, 59.0, 273.0, 65.0),
];

/// The paper's value, NaN where the paper has none.
pub(super) fn paper(experiment: Experiment, alpha: Option<f64>) -> Bar {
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
pub(super) struct Cell {
    pub(super) ours: Bar,
    pub(super) trials: usize,
    pub(super) paper: Bar,
}

impl Cell {
    pub(super) fn of(trials: &[Trial], x: Experiment, alpha: Option<f64>) -> Cell {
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

pub(super) fn same(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => (x - y).abs() < 1e-9,
        _ => false,
    }
}

pub(super) fn design_label(alpha: Option<f64>) -> String {
    alpha.map_or_else(|| "baseline".to_string(), |a| format!("α = {a}"))
}

/// One evaluated trial.
pub(super) struct Trial {
    pub(super) experiment: Experiment,
    pub(super) alpha: Option<f64>,
    pub(super) eval: Evaluation,
    pub(super) instance: String,
    pub(super) fingerprint: String,
}

/// `mean ± se`, with the trial count when given; "–" where there is no value.
pub(super) fn fmt_bar(b: Bar, trials: Option<usize>) -> String {
    match trials {
        _ if !b.mean.is_finite() => "–".to_string(),
        Some(n) => format!("{:.0} ± {:.0} (n = {n})", b.mean, b.se),
        None => format!("{:.0} ± {:.0}", b.mean, b.se),
    }
}
