//! Stage kind `demo.samples`: `n` points `(x, sin(x) + noise)` with `x` uniform in
//! `[-π, π]`, written to `samples.csv`.

use std::fmt::Write as _;

use anyhow::Context as _;
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, Normal};
use serde::{Deserialize, Serialize};

use crate::engine::{ParamIssue, Run, Stage, StageContext};
use crate::stages::params;

/// Params of `demo.samples`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Samples {
    /// How many points.
    pub n: usize,
    /// Standard deviation of the Gaussian noise on `y`.
    #[serde(default)]
    pub noise: f64,
    /// Seeds the draw.
    pub seed: u64,
}

impl Stage for Samples {
    const KIND: &'static str = "demo.samples";
    const VERSION: u32 = 1;
    const DOC: &'static str = "noisy samples of sin(x) on [-π, π] (samples.csv)";

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("n", self.n, 1),
            params::non_negative("noise", self.noise),
        ])
    }
}

impl Run for Samples {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let noise = Normal::new(0.0, self.noise).context("invalid noise")?;
        let mut csv = String::from("x,y\n");
        for _ in 0..self.n {
            let x: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let y = x.sin() + noise.sample(&mut rng);
            writeln!(csv, "{x},{y}").expect("writing to a string");
        }
        let path = ctx.out_dir().join("samples.csv");
        std::fs::write(&path, csv).with_context(|| format!("failed to write {}", path.display()))
    }
}
