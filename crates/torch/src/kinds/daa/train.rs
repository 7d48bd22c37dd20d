//! The run of `daa.train` (declared in `pipe::stages::daa::train`).

use anyhow::{Context as _, bail};
use pipe::engine::StageContext;
use pipe::stages::daa::artifacts::{MODEL_FILE, ModelInfo};
use pipe::stages::daa::dataset::{Image, ImageSet};
use pipe::stages::daa::risk_labels::RiskLabelSet;
use pipe::stages::daa::train::{self, DATA, RISK, Train, WORLD};
use pipe::stages::daa::world::WorldStage;
use pipe::stages::json_file::JsonArtifact as _;
use pipe::systems::daa::camera;
use pipe::systems::daa::render::render;
use pipe::systems::daa::world::World;
use rayon::prelude::*;
use tch::Device;

use crate::learn::detector::{Detector, DetectorRisk, STRIDE, Target, TrainOptions, TrainingSet};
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

/// The torch device for the `device` param, or why it cannot be had.
pub(crate) fn device(asked: train::Device) -> anyhow::Result<Device> {
    match asked {
        train::Device::Cpu => Ok(Device::Cpu),
        train::Device::Cuda if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
        train::Device::Cuda => {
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
    // Validation holds that λ > 0 binds `risk` (`Train::required_inputs`); with λ = 0 a
    // bound `risk` is not read.
    let risk = if stage.lambda > 0.0 {
        let labels = RiskLabelSet::read(ctx.input(RISK.name)?)?;
        anyhow::ensure!(
            labels.data == set.info() && labels.labels.len() == set.images.len(),
            "input `risk` labels the data set {:?}, but input `data` is {:?}: bind the `daa.risk_labels` of this data set",
            labels.data,
            set.info()
        );
        Some(labels)
    } else {
        None
    };
    let pairs = risk.as_ref().map(RiskLabelSet::pairs);
    use_threads(ctx.threads());
    let mut model = Detector::new(stage.seed, device);
    let data = TrainingSet {
        frames: &frames,
        height: i64::try_from(world.params.height).context("height")?,
        width: i64::try_from(world.params.width).context("width")?,
        targets: &targets,
        risk: pairs.as_deref().map(|risks| DetectorRisk {
            lambda: stage.lambda,
            risks,
        }),
    };
    let options = TrainOptions {
        epochs: stage.epochs,
        batch_size: stage.batch_size,
        max_lr: stage.max_lr,
        shuffle_seed: stage.seed,
        noise_seed: stage.seed.wrapping_add(1),
        sensor: world.sensor,
    };
    let epochs = stage.epochs as u64;
    let losses = model.train(&data, &options, |e, _| ctx.progress(e as u64, epochs))?;
    model.save(&ctx.out_dir().join(MODEL_FILE))?;
    ModelInfo {
        params: stage.clone(),
        data: set.info(),
        with_target: targets.iter().filter(|t| t.is_some()).count(),
        risk_labels: risk.map(|r| r.latent),
        parameters: model.parameters(),
        losses,
    }
    .write(ctx.out_dir())
}
