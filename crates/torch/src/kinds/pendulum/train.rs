//! The run of `pendulum.train` (declared in `pipe::stages::pendulum::train`).

use pipe::engine::StageContext;
use pipe::report::table::write_table;
use pipe::stages::json_file::JsonArtifact as _;
use pipe::stages::pendulum::artifacts::{DataInfo, ModelInfo};
use pipe::stages::pendulum::train::{DATA, RISK, Train};
use pipe::systems::pendulum::dataset;

use crate::kinds::pendulum::risk_surrogate::load_risk_term;
use crate::learn::perception::{Perception, RiskLoss, TrainOptions};
use crate::learn::threads::use_threads;

pub(crate) fn run(stage: &Train, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
    use_threads(ctx.threads());
    let data_dir = ctx.input(DATA.name)?;
    let data = dataset::load(data_dir)?;
    let data_info = DataInfo::read(data_dir)?;
    let risk = ctx
        .optional_input(RISK.name)?
        .map(load_risk_term)
        .transpose()?;
    let options = TrainOptions {
        epochs: stage.epochs,
        batch_size: stage.batch_size,
        lr: stage.lr,
    };
    let risk_loss = risk.as_ref().map(|(_, term)| RiskLoss {
        term: term.as_ref(),
        lambda: stage.lambda,
    });
    let mut net = Perception::new(stage.seed);
    let total = stage.epochs as u64;
    let epochs = net.train(
        &data.observations,
        &data.states,
        &options,
        risk_loss.as_ref(),
        |e, _| ctx.progress(e as u64, total),
    )?;
    let out = ctx.out_dir().to_path_buf();
    net.save(&out.join("model.safetensors"))?;
    #[expect(clippy::cast_precision_loss, reason = "epoch counts are small")]
    let index: Vec<f64> = (1..=epochs.len()).map(|e| e as f64).collect();
    write_table(
        &out,
        "loss",
        vec![
            ("epoch", index),
            ("loss", epochs.iter().map(|e| e.loss).collect()),
            ("mse", epochs.iter().map(|e| e.mse).collect()),
            ("risk", epochs.iter().map(|e| e.risk).collect()),
        ],
    )?;
    let last = *epochs.last().expect("at least one epoch");
    let info = ModelInfo {
        data: data_info,
        risk: risk.map(|(info, _)| info),
        lambda: stage.lambda,
        epochs: stage.epochs,
        batch_size: stage.batch_size,
        lr: stage.lr,
        seed: stage.seed,
        final_loss: last,
    };
    info.write(&out)?;
    ctx.log(&format!(
        "{} samples, {} epochs: loss {:.5} (MSE {:.5}, risk {:.5})",
        data.states.len(),
        stage.epochs,
        last.loss,
        last.mse,
        last.risk
    ))
}
