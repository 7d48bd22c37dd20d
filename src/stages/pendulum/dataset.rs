//! Stage kinds `pendulum.dataset` (uniform states, the baselines' data) and
//! `pendulum.risk_dataset` (risk-driven rejection sampling by w_α, §2.14): labelled states,
//! each rendered once with frozen pixel noise (§2.5). Both write `states.f64`,
//! `observations.f32`, `dataset.json` and `states.{csv,parquet}`.

use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::report::table::write_table;
use crate::risk::rejection::rejection_sample;
use crate::risk::solution_io::load;
use crate::risk::weight::WeightRule;
use crate::stages::json_file::JsonArtifact as _;
use crate::stages::params;
use crate::stages::pendulum::artifacts::{DataInfo, Sampler};
use crate::systems::pendulum::dataset::{self, render, uniform_state};
use crate::systems::pendulum::dynamics::State;
use crate::systems::pendulum::risk_function::PendulumRisk;

fn default_omega_max() -> f64 {
    1.0
}
fn default_baseline() -> f64 {
    0.05
}
fn default_rule() -> WeightRule {
    WeightRule::MaxMinusZero
}

/// Params of `pendulum.dataset`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Dataset {
    /// States in the set.
    pub samples: usize,
    /// σ of the Gaussian pixel noise (0 for clean images).
    #[serde(default)]
    pub pixel_noise: f64,
    /// ω is drawn from ±omega_max (1 in the authors' runs).
    #[serde(default = "default_omega_max")]
    pub omega_max: f64,
    /// Seeds the states and the noise.
    pub seed: u64,
}

/// Params of `pendulum.risk_dataset`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RiskDataset {
    /// CVaR level of the weight w_α.
    pub alpha: f64,
    /// States in the set.
    pub samples: usize,
    /// Acceptance floor: accept when u < w_α(s) + baseline.
    #[serde(default = "default_baseline")]
    pub baseline: f64,
    /// `max_minus_zero` (the authors' data generation) or `max_minus_min`.
    #[serde(default = "default_rule")]
    pub weight_rule: WeightRule,
    /// σ of the Gaussian pixel noise.
    #[serde(default)]
    pub pixel_noise: f64,
    /// Proposals draw ω from ±omega_max.
    #[serde(default = "default_omega_max")]
    pub omega_max: f64,
    /// Seeds the proposals, the acceptance draws and the noise.
    pub seed: u64,
}

fn common_issues(samples: usize, pixel_noise: f64, omega_max: f64) -> Vec<ParamIssue> {
    params::issues([
        params::at_least("samples", samples, 1),
        params::non_negative("pixel_noise", pixel_noise),
        params::positive("omega_max", omega_max),
    ])
}

fn write(
    ctx: &mut StageContext<'_>,
    states: Vec<State>,
    info: &DataInfo,
    rng: &mut ChaCha8Rng,
) -> anyhow::Result<()> {
    let data = render(states, info.pixel_noise, rng);
    let out = ctx.out_dir().to_path_buf();
    dataset::save(&out, &data)?;
    write_table(
        &out,
        "states",
        vec![
            ("theta", data.states.iter().map(|s| s[0]).collect()),
            ("omega", data.states.iter().map(|s| s[1]).collect()),
        ],
    )?;
    info.write(&out)?;
    ctx.log(&format!(
        "{} states rendered with pixel noise σ = {}",
        data.states.len(),
        info.pixel_noise
    ))
}

/// Input `tables`.
pub const TABLES: InputDecl =
    InputDecl::one("tables", "a `pendulum.risk_solve` result").from(&["pendulum.risk_solve"]);

impl Stage for Dataset {
    const KIND: &'static str = "pendulum.dataset";
    const VERSION: u32 = 1;
    const DOC: &'static str = "uniform pendulum states rendered once into observations";

    fn validate(&self) -> Vec<ParamIssue> {
        common_issues(self.samples, self.pixel_noise, self.omega_max)
    }
}

impl Run for Dataset {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let states = (0..self.samples)
            .map(|_| uniform_state(&mut rng, self.omega_max))
            .collect();
        let info = DataInfo {
            sampler: Sampler::Uniform,
            samples: self.samples,
            pixel_noise: self.pixel_noise,
            omega_max: self.omega_max,
            seed: self.seed,
        };
        write(ctx, states, &info, &mut rng)
    }
}

impl Stage for RiskDataset {
    const KIND: &'static str = "pendulum.risk_dataset";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "pendulum states drawn by risk-weight rejection sampling, rendered into observations";
    const INPUTS: &'static [InputDecl] = &[TABLES];

    fn validate(&self) -> Vec<ParamIssue> {
        let mut issues = common_issues(self.samples, self.pixel_noise, self.omega_max);
        issues.extend(params::alpha("alpha", self.alpha));
        issues.extend(params::positive("baseline", self.baseline));
        issues
    }
}

impl Run for RiskDataset {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let (meta, solution) = load(ctx.input(TABLES.name)?, "tables")?;
        let risk = PendulumRisk::new(&meta, solution)?;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let accepted = rejection_sample(
            &mut rng,
            self.samples,
            1.0,
            self.baseline,
            |r| uniform_state(r, self.omega_max),
            |s| risk.weight(*s, self.alpha, self.weight_rule),
        );
        #[expect(clippy::cast_precision_loss, reason = "counts are small")]
        let rate = accepted.samples.len() as f64 / accepted.proposals as f64;
        ctx.log(&format!(
            "accepted {} of {} proposals ({:.1} %)",
            accepted.samples.len(),
            accepted.proposals,
            100.0 * rate
        ))?;
        let info = DataInfo {
            sampler: Sampler::Risk {
                alpha: self.alpha,
                baseline: self.baseline,
                weight_rule: self.weight_rule,
                proposals: accepted.proposals,
            },
            samples: self.samples,
            pixel_noise: self.pixel_noise,
            omega_max: self.omega_max,
            seed: self.seed,
        };
        write(ctx, accepted.samples, &info, &mut rng)
    }
}
