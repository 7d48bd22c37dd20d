//! Stage kind `daa.precision_recall`: a trained detector on a validation `daa.dataset`
//! (the paper's 1000 FOV-uniform images, one seed shared by every model), each frame with
//! sensor noise from a fixed seed, decoded at confidence 0.25. A box is a true positive when
//! its top-left corner lies within 100 full-resolution px of the true centre (the §5.4 test;
//! at most one per image); precision = true positives / boxes, recall = images with a true
//! positive / images whose intruder centre is in view. Writes `summary.json` and one row per
//! image (`images.{csv,parquet}`).

use anyhow::Context as _;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, Stage, StageContext};
use crate::report::table::write_table;
use crate::stages::daa::artifacts::{MODEL_FILE, ModelRef, Scores};
use crate::stages::daa::dataset::ImageSet;
use crate::stages::daa::inference::Models;
use crate::stages::daa::train::Device;
use crate::stages::daa::world::WorldStage;
use crate::stages::json_file::JsonArtifact as _;
use crate::systems::daa::detections::{CONFIDENCE, OutputGrid, STRIDE, accepted, decode};
use crate::systems::daa::sensor::Noise;

/// Params of `daa.precision_recall`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PrecisionRecall {
    /// Seed of the validation frames' sensor noise.
    #[serde(default = "one")]
    pub noise_seed: u64,
    /// `cpu` or `cuda`.
    #[serde(default)]
    pub device: Device,
}

fn one() -> u64 {
    1
}

/// Input `data`.
pub const DATA: InputDecl =
    InputDecl::one("data", "the validation `daa.dataset`").from(&["daa.dataset"]);
/// Input `model`.
pub const MODEL: InputDecl = InputDecl::one("model", "a `daa.train` result").from(&["daa.train"]);
/// Input `world`.
pub const WORLD: InputDecl = InputDecl::one("world", "the `daa.world`").from(&["daa.world"]);

impl Stage for PrecisionRecall {
    const KIND: &'static str = "daa.precision_recall";
    const VERSION: u32 = 2;
    const DOC: &'static str = "precision and recall of a trained detector on a validation set";
    const INPUTS: &'static [InputDecl] = &[WORLD, MODEL, DATA];
}

impl PrecisionRecall {
    /// Runs it with the detector `models` loads (`pipe-worker` gives libtorch's).
    pub fn run_with(&self, ctx: &mut StageContext<'_>, models: &dyn Models) -> anyhow::Result<()> {
        let world = WorldStage::build(ctx.input(WORLD.name)?)?;
        let set = ImageSet::read(ctx.input(DATA.name)?)?;
        let model_input = ctx.input_artifact(MODEL.name)?;
        let model = models.load(
            &model_input.dir.join(MODEL_FILE),
            self.device,
            ctx.threads(),
        )?;
        let (w, h) = (world.params.width, world.params.height);
        let frames: Vec<Vec<f32>> = ctx.parallel(|| {
            set.images
                .par_iter()
                .enumerate()
                .map(|(i, im)| world.frame(&im.view(), Noise::image(self.noise_seed, i)))
                .collect()
        })?;
        let grid = OutputGrid::of_frame(w, h, STRIDE as usize);
        let (hi, wi) = (
            i64::try_from(h).context("height")?,
            i64::try_from(w).context("width")?,
        );
        let mut rows: [Vec<f64>; 4] = Default::default();
        let (mut boxes, mut tp, mut with_target) = (0, 0, 0);
        let maps = model.output_maps(&frames, hi, wi)?;
        for (map, im) in maps.iter().zip(&set.images) {
            let found = decode(map, &grid, CONFIDENCE);
            let l = im.label();
            let hit = l.in_view() && accepted(&found, (l.xc, l.yc));
            boxes += found.len();
            tp += usize::from(hit);
            with_target += usize::from(l.in_view());
            for (c, v) in rows.iter_mut().zip([
                l.range,
                f64::from(u8::from(l.in_view())),
                found.len() as f64,
                f64::from(u8::from(hit)),
            ]) {
                c.push(v);
            }
        }
        let [range, in_view, found, hit] = rows;
        write_table(
            ctx.out_dir(),
            "images",
            vec![
                ("range", range),
                ("in_view", in_view),
                ("boxes", found),
                ("detected", hit),
            ],
        )?;
        let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        Scores {
            model: ModelRef::of(model_input)?,
            data: set.info(),
            precision: ratio(tp, boxes),
            recall: ratio(tp, with_target),
            images: set.images.len(),
            images_with_target: with_target,
            boxes,
            true_positives: tp,
            confidence: CONFIDENCE,
            noise_seed: self.noise_seed,
        }
        .write(ctx.out_dir())
    }
}
