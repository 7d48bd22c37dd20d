//! Stage kind `demo.fit`: fits an MLP (libtorch) to `samples.csv`; writes `loss.csv` (the
//! training curve) and `metrics.json` (final MSE, against the noiseless sine too).

use std::fmt::Write as _;

use anyhow::{Context as _, ensure};
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage, StageContext};
use crate::learn::mlp::{FitOptions, fit};
use crate::learn::threads::use_threads;
use crate::stages::params;

/// Params of `demo.fit`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fit {
    /// Width of each of the two hidden layers.
    pub hidden: usize,
    /// Full-batch epochs.
    pub epochs: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Seeds the initial weights.
    pub seed: u64,
}

impl Stage for Fit {
    const KIND: &'static str = "demo.fit";
    const VERSION: u32 = 1;
    const DOC: &'static str = "fits a tanh MLP to samples.csv with Adam (loss.csv, metrics.json)";
    const INPUTS: &'static [InputDecl] = &[InputDecl::one("samples", "a `demo.samples` result")];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("hidden", self.hidden, 1),
            params::at_least("epochs", self.epochs, 1),
            params::positive("lr", self.lr),
        ])
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        use_threads(ctx.threads());
        let path = ctx.input("samples")?.join("samples.csv");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("failed to read {}", path.display()))?;
        let mut x = Vec::new();
        let mut y = Vec::new();
        for (i, line) in text.lines().enumerate().skip(1) {
            let (a, b) = line
                .split_once(',')
                .with_context(|| format!("line {} of samples.csv is not `x,y`", i + 1))?;
            x.push(vec![a.parse::<f64>()?]);
            y.push(b.parse::<f64>()?);
        }
        ensure!(!x.is_empty(), "samples.csv has no rows");
        let options = FitOptions {
            hidden: vec![self.hidden, self.hidden],
            epochs: self.epochs,
            lr: self.lr,
            seed: self.seed,
        };
        let result = fit(&x, &y, &options)?;
        ctx.progress(self.epochs as u64, self.epochs as u64);
        let mut curve = String::from("epoch,mse\n");
        for (e, l) in result.losses.iter().enumerate() {
            writeln!(curve, "{},{l}", e + 1).expect("writing to a string");
        }
        std::fs::write(ctx.out_dir().join("loss.csv"), curve)
            .context("failed to write loss.csv")?;
        #[expect(clippy::cast_precision_loss, reason = "sample counts are small")]
        let n = x.len() as f64;
        let true_mse = x
            .iter()
            .zip(&result.predictions)
            .map(|(r, p)| (p - r[0].sin()).powi(2))
            .sum::<f64>()
            / n;
        let metrics = serde_json::json!({
            "train_mse": result.losses.last(),
            "true_mse": true_mse,
            "samples": x.len(),
        });
        std::fs::write(
            ctx.out_dir().join("metrics.json"),
            serde_json::to_vec_pretty(&metrics)?,
        )
        .context("failed to write metrics.json")?;
        ctx.log(&format!(
            "final train mse {:?}, true mse {true_mse}",
            result.losses.last()
        ))
    }
}
