//! Stage kind `daa.train`: trains the detector (`learn::detector`) on a `daa.dataset`
//! rendered in memory from its `daa.world`: Adam on the one-cycle schedule, batch 32, 5
//! epochs by default, fresh sensor noise of the world's σ per image and epoch. Seeded and
//! deterministic on CPU; threads from the stage's reservation; `device: cuda` trains the same
//! model on a GPU. With `lambda` > 0 and a `daa.risk_labels` of the same data set bound as
//! `risk`, the objectness loss gains the risk term λ·(p̂·ρ(detected) + (1 − p̂)·ρ(missed)) at
//! each image's target cell (§3.11). Writes `model.safetensors` and `training.json` (losses
//! per epoch).

use anyhow::{Context as _, bail};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tch::Device;

use crate::engine::{InputDecl, ParamIssue, Stage, StageContext};
use crate::learn::detector::{Detector, STRIDE, Target, TrainOptions, TrainingSet};
use crate::learn::threads::use_threads;
use crate::stages::daa::artifacts::{MODEL_FILE, ModelInfo};
use crate::stages::daa::dataset::{Image, ImageSet};
use crate::stages::daa::risk_labels::RiskLabelSet;
use crate::stages::daa::world::WorldStage;
use crate::stages::json_file::JsonArtifact as _;
use crate::stages::params;
use crate::systems::daa::camera;
use crate::systems::daa::render::render;
use crate::systems::daa::world::World;

/// Where to train.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Where {
    /// The CPU.
    #[default]
    Cpu,
    /// The first CUDA device.
    Cuda,
}

/// Params of `daa.train`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Train {
    /// Passes over the data.
    #[serde(default = "five")]
    pub epochs: usize,
    /// Images per batch.
    #[serde(default = "thirty_two")]
    pub batch_size: usize,
    /// Peak learning rate.
    #[serde(default = "max_lr")]
    pub max_lr: f64,
    /// Seeds the initial weights, the shuffles and the sensor noise.
    pub seed: u64,
    /// `cpu` or `cuda`.
    #[serde(default)]
    pub device: Where,
    /// λ of the risk-sensitive loss (0: the plain loss).
    #[serde(default, skip_serializing_if = "params::is_default")]
    pub lambda: f64,
}

fn five() -> usize {
    5
}
fn thirty_two() -> usize {
    32
}
fn max_lr() -> f64 {
    2e-3
}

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

impl Stage for Train {
    const KIND: &'static str = "daa.train";
    const VERSION: u32 = 2;
    const DOC: &'static str =
        "trains the DAA detector on a data set rendered from its world (risk loss with `lambda`)";
    const INPUTS: &'static [InputDecl] = &[
        InputDecl::one("world", "the `daa.world` the data set is rendered in"),
        InputDecl::one("data", "a `daa.dataset`"),
        InputDecl::one(
            "risk",
            "the `daa.risk_labels` of `data`, for the risk loss (`lambda` > 0)",
        )
        .optional(),
    ];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("epochs", self.epochs, 1),
            params::at_least("batch_size", self.batch_size, 1),
            params::positive("max_lr", self.max_lr),
            params::non_negative("lambda", self.lambda),
        ])
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let device = device(self.device)?;
        let world = WorldStage::build(ctx.input("world")?)?;
        let set = ImageSet::read(ctx.input("data")?)?;
        let frames: Vec<Vec<u8>> = ctx.parallel(|| {
            set.images
                .par_iter()
                .map(|im| render(&world, &im.view()))
                .collect()
        })?;
        let targets: Vec<Option<Target>> = set.images.iter().map(|im| target(&world, im)).collect();
        let risk = match ctx.optional_input("risk")? {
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
            None if self.lambda > 0.0 => bail!(
                "param `lambda` is {}, but input `risk` is not bound: the risk loss needs the `daa.risk_labels` of the data set",
                self.lambda
            ),
            None => None,
        };
        let pairs = risk.as_ref().map(RiskLabelSet::pairs);
        use_threads(ctx.threads());
        let mut model = Detector::new(self.seed, device);
        let data = TrainingSet {
            frames: &frames,
            height: i64::try_from(world.params.height).context("height")?,
            width: i64::try_from(world.params.width).context("width")?,
            targets: &targets,
            risks: pairs.as_deref(),
        };
        let options = TrainOptions {
            epochs: self.epochs,
            batch_size: self.batch_size,
            max_lr: self.max_lr,
            shuffle_seed: self.seed,
            noise_seed: self.seed.wrapping_add(1),
            sigma: world.params.sigma,
            lambda: self.lambda,
        };
        let epochs = self.epochs as u64;
        let losses = model.train(&data, &options, |e, _| ctx.progress(e as u64, epochs))?;
        model.save(&ctx.out_dir().join(MODEL_FILE))?;
        ModelInfo {
            params: self.clone(),
            data: set.info(),
            with_target: targets.iter().filter(|t| t.is_some()).count(),
            risk_labels: risk.filter(|_| self.lambda > 0.0).map(|r| r.latent),
            parameters: model.parameters(),
            losses,
        }
        .write(ctx.out_dir())
    }
}
