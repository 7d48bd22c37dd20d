//! The run of `demo.fit` (declared in `pipe::stages::demo::fit`): an MLP fitted to the samples.

use std::fmt::Write as _;

use anyhow::{Context as _, ensure};
use pipe::engine::StageContext;
use pipe::stages::demo::fit::{Fit, FitMetrics, SAMPLES};
use pipe::stages::json_file::JsonArtifact as _;

use crate::learn::mlp::{FitOptions, fit};
use crate::learn::threads::use_threads;

pub(crate) fn run(stage: &Fit, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
    use_threads(ctx.threads());
    let path = ctx.input(SAMPLES.name)?.join("samples.csv");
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
        hidden: vec![stage.hidden, stage.hidden],
        epochs: stage.epochs,
        lr: stage.lr,
        seed: stage.seed,
    };
    let result = fit(&x, &y, &options)?;
    ctx.progress(stage.epochs as u64, stage.epochs as u64);
    let mut curve = String::from("epoch,mse\n");
    for (e, l) in result.losses.iter().enumerate() {
        writeln!(curve, "{},{l}", e + 1).expect("writing to a string");
    }
    std::fs::write(ctx.out_dir().join("loss.csv"), curve).context("failed to write loss.csv")?;
    #[expect(clippy::cast_precision_loss, reason = "sample counts are small")]
    let n = x.len() as f64;
    let true_mse = x
        .iter()
        .zip(&result.predictions)
        .map(|(r, p)| (p - r[0].sin()).powi(2))
        .sum::<f64>()
        / n;
    FitMetrics {
        samples: x.len(),
        train_mse: result.losses.last().copied(),
        true_mse,
    }
    .write(ctx.out_dir())?;
    ctx.log(&format!(
        "final train mse {:?}, true mse {true_mse}",
        result.losses.last()
    ))
}
