//! The run of `pendulum.risk_surrogate` (declared in `pipe::stages::pendulum::risk_function`), and
//! the risk term a `pendulum.train` reads from either kind of risk input.

use std::path::Path;

use anyhow::Context as _;
use pipe::engine::StageContext;
use pipe::report::table::write_table;
use pipe::risk::grid::RectangleGrid;
use pipe::risk::solution_io::read_f64s;
use pipe::stages::json_file::JsonArtifact as _;
use pipe::stages::pendulum::artifacts::{RiskSource, RiskTermInfo};
use pipe::stages::pendulum::risk_function::{RISK, RiskSurrogate};

use crate::learn::risk_fn::RiskFn;
use crate::learn::risk_lookup::RiskLookup;
use crate::learn::risk_surrogate::{Surrogate, SurrogateOptions};
use crate::learn::threads::use_threads;

pub(crate) fn run(stage: &RiskSurrogate, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
    use_threads(ctx.threads());
    let dir = ctx.input(RISK.name)?.to_path_buf();
    let info = RiskTermInfo::read(&dir)?;
    anyhow::ensure!(
        info.source == RiskSource::Table,
        "input `risk` must be a `pendulum.risk_function` table"
    );
    let values = read_f64s(&dir.join("rho.f64"))?;
    let grid = RectangleGrid::new(info.cuts.clone())?;
    anyhow::ensure!(values.len() == grid.len(), "rho.f64 does not fit its grid");
    let mut v = [0.0; 4];
    let inputs: Vec<[f64; 4]> = (0..grid.len())
        .map(|i| {
            grid.vertex(i, &mut v);
            v
        })
        .collect();
    let options = SurrogateOptions {
        epochs: stage.epochs,
        batch_size: stage.batch_size,
        lr: stage.lr,
        seed: stage.seed,
    };
    let total = stage.epochs as u64;
    let (net, losses) = Surrogate::fit(&inputs, &values, &options, |e, _| {
        ctx.progress(e as u64, total)
    })?;
    let out = ctx.out_dir().to_path_buf();
    net.save(&out.join("surrogate.safetensors"))?;
    #[expect(clippy::cast_precision_loss, reason = "epoch counts are small")]
    let epochs: Vec<f64> = (1..=losses.len()).map(|e| e as f64).collect();
    write_table(
        &out,
        "loss",
        vec![("epoch", epochs), ("mse", losses.clone())],
    )?;
    let mse = losses.last().copied();
    RiskTermInfo {
        source: RiskSource::Surrogate,
        surrogate_mse: mse,
        ..info
    }
    .write(&out)?;
    ctx.log(&format!(
        "{} samples, final MSE {:.3e}",
        inputs.len(),
        mse.unwrap_or(f64::NAN)
    ))
}

/// The risk term a `pendulum.risk_function` or `pendulum.risk_surrogate` result holds.
pub(crate) fn load_risk_term(dir: &Path) -> anyhow::Result<(RiskTermInfo, Box<dyn RiskFn>)> {
    let info = RiskTermInfo::read(dir)?;
    let term: Box<dyn RiskFn> = match info.source {
        RiskSource::Table => {
            let values = read_f64s(&dir.join("rho.f64"))?;
            Box::new(RiskLookup::new(&info.cuts, &values).context("rho.f64 does not fit its grid")?)
        }
        RiskSource::Surrogate => Box::new(Surrogate::load(&dir.join("surrogate.safetensors"))?),
    };
    Ok((info, term))
}
