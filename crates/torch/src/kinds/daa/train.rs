//! The run of `daa.train` (declared in `pipe::stages::daa::train`).

use anyhow::{Context as _, bail};
use pipe::engine::StageContext;
use pipe::stages::daa::artifacts::{MODEL_FILE, ModelInfo};
use pipe::stages::daa::dataset::{Image, ImageSet};
use pipe::stages::daa::risk_labels::RiskLabelSet;
use pipe::stages::daa::train::{DATA, RISK, Train, WORLD, Where};
use pipe::stages::daa::world::WorldStage;
use pipe::stages::json_file::JsonArtifact as _;
use pipe::systems::daa::camera;
use pipe::systems::daa::render::render;
use pipe::systems::daa::world::World;
use rayon::prelude::*;
use tch::Device;

use crate::learn::detector::{Detector, STRIDE, Target, TrainOptions, TrainingSet};
use crate::learn::threads::use_threads;

/// The training target of one image at the world's resolution: the cell holding the true
/// centre, when that centre is in view and on the grid.
pub(crate) fn target(world: &World, image: &Image) -> Option<Target> {
    let l = image.label();
    if !l.in_view() {
        return None;
    }
    let scale = world.params.width as f64 / camera::WIDTH;
    let stride = STRIDE as f64;
    let (x, y) = (l.xc * scale / stride, l.yc * scale / stride);
    let (cols, rows) = (
        (world.params.width as i64) / STRIDE,
        (world.params.height as i64) / STRIDE,
    );
    #[expect(clippy::cast_possible_truncation, reason = "grid cells")]
    let (col, row) = (x.floor() as i64, y.floor() as i64);
    if !(0..cols).contains(&col) || !(0..rows).contains(&row) {
        return None;
    }
    #[expect(clippy::cast_possible_truncation, reason = "targets are f32")]
    Some(Target {
        row,
        col,
        dx: (x - col as f64 - 0.5) as f32,
        dy: (y - row as f64 - 0.5) as f32,
        log_width: l.width.ln() as f32,
    })
}

/// The torch device for `w`, or why it cannot be had.
pub(crate) fn device(w: Where) -> anyhow::Result<Device> {
    match w {
        Where::Cpu => Ok(Device::Cpu),
        Where::Cuda if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
        Where::Cuda => {
            bail!("param `device`: `cuda` was asked for but no CUDA device is available here")
        }
    }
}

pub(crate) fn run(stage: &Train, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
    let device = device(stage.device)?;
    let world = WorldStage::build(ctx.input(WORLD.name)?)?;
    let set = ImageSet::read(ctx.input(DATA.name)?)?;
    let frames: Vec<Vec<u8>> = ctx.parallel(|| {
        set.images
            .par_iter()
            .map(|im| render(&world, &im.view()))
            .collect()
    })?;
    let targets: Vec<Option<Target>> = set.images.iter().map(|im| target(&world, im)).collect();
    let risk = match ctx.optional_input(RISK.name)? {
        Some(dir) => {
            let labels = RiskLabelSet::read(dir)?;
            anyhow::ensure!(
                labels.data == set.info() && labels.labels.len() == set.images.len(),
                "input `risk` labels the data set {:?}, but input `data` is {:?}: bind the `daa.risk_labels` of this data set",
                labels.data,
                set.info()
            );
            Some(labels)
        }
        None if stage.lambda > 0.0 => bail!(
            "param `lambda` is {}, but input `risk` is not bound: the risk loss needs the `daa.risk_labels` of the data set",
            stage.lambda
        ),
        None => None,
    };
    let pairs = risk.as_ref().map(RiskLabelSet::pairs);
    use_threads(ctx.threads());
    let mut model = Detector::new(stage.seed, device);
    let data = TrainingSet {
        frames: &frames,
        height: i64::try_from(world.params.height).context("height")?,
        width: i64::try_from(world.params.width).context("width")?,
        targets: &targets,
        risks: pairs.as_deref(),
    };
    let options = TrainOptions {
        epochs: stage.epochs,
        batch_size: stage.batch_size,
        max_lr: stage.max_lr,
        shuffle_seed: stage.seed,
        noise_seed: stage.seed.wrapping_add(1),
        sigma: world.params.sigma,
        lambda: stage.lambda,
    };
    let epochs = stage.epochs as u64;
    let losses = model.train(&data, &options, |e, _| ctx.progress(e as u64, epochs))?;
    model.save(&ctx.out_dir().join(MODEL_FILE))?;
    ModelInfo {
        params: stage.clone(),
        data: set.info(),
        with_target: targets.iter().filter(|t| t.is_some()).count(),
        risk_labels: risk.filter(|_| stage.lambda > 0.0).map(|r| r.latent),
        parameters: model.parameters(),
        losses,
    }
    .write(ctx.out_dir())
}
