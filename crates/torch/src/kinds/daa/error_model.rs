//! The run of `daa.error_model` (declared in `pipe::stages::daa::error_model`).

use pipe::engine::StageContext;
use pipe::report::table::write_table;
use pipe::stages::daa::artifacts::{MODEL_FILE, ModelRef};
use pipe::stages::daa::dataset::{ImageSet, Sampler};
use pipe::stages::daa::error_model::{
    DATA, ErrorModelFit, FittedErrorModel, MODEL, WORLD, write_comparison,
};
use pipe::stages::daa::world::WorldStage;
use pipe::stages::json_file::JsonArtifact;
use pipe::systems::daa::detection::ErrorModel;
use pipe::systems::daa::detections::{CONFIDENCE, OutputGrid, decode};
use pipe::systems::daa::geometry::h_tau;
use pipe::systems::daa::sensor::Noise;
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::learn::detector::{Detector, STRIDE};
use crate::learn::error_model_fit::{ErrorFitOptions, fit_error_model};
use crate::learn::threads::use_threads;

pub(crate) fn run(stage: &ErrorModelFit, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
    let world = WorldStage::build(ctx.input(WORLD.name)?)?;
    let set = ImageSet::read(ctx.input(DATA.name)?)?;
    anyhow::ensure!(
        set.sampler == Sampler::State,
        "input `data` was drawn by sampler `{}`; the error model is fitted on state-uniform images (sampler `state`, §4.3), which put intruders out of view too",
        set.sampler.name()
    );
    let bound = ctx.input_artifact(MODEL.name)?;
    let detector_ref = ModelRef::of(bound)?;
    let detector = Detector::load(&bound.dir.join(MODEL_FILE), tch::Device::Cpu)?;
    let p = &world.params;
    let seed = stage.seed;
    let frames: Vec<Vec<f32>> = ctx.parallel(|| {
        set.images
            .par_iter()
            .enumerate()
            .map(|(i, im)| world.frame(&im.view(), Noise::image(seed, i)))
            .collect()
    })?;
    use_threads(ctx.threads());
    let maps = detector.output_maps(&frames, p.height as i64, p.width as i64)?;
    let grid = OutputGrid::of_frame(p.width, p.height, STRIDE as usize);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = Vec::new();
    let mut labels = Vec::new();
    for (im, map) in set.images.iter().zip(&maps) {
        let (h, tau) = h_tau(&im.geometry, &mut rng);
        if tau.is_finite() {
            rows.push([h.abs(), tau]);
            labels.push(!decode(map, &grid, CONFIDENCE).is_empty());
        }
    }
    let fit = fit_error_model(
        &rows,
        &labels,
        &ErrorFitOptions {
            epochs: stage.epochs,
            batch_size: stage.batch_size,
            lr: stage.lr,
            seed,
        },
    )?;
    write_detections(ctx.out_dir(), &rows, &labels, &fit.model)?;
    write_comparison(ctx.out_dir(), &fit.model)?;
    let detected = labels.iter().filter(|&&d| d).count() as f64 / labels.len().max(1) as f64;
    ctx.log(&format!(
        "{} rows, {:.1} % detected; final MSE {:.4}",
        rows.len(),
        100.0 * detected,
        fit.losses.last().copied().unwrap_or(f64::NAN)
    ))?;
    FittedErrorModel {
        model: fit.model,
        detector: detector_ref,
        data: set.info(),
        rows: rows.len(),
        detected,
        losses: fit.losses,
    }
    .write(ctx.out_dir())
}

/// `detections.{csv,parquet}`: each fitted row (|h|, τ), whether the detector found the
/// intruder, and p(detect) under the refit and the authors' model.
fn write_detections(
    out: &std::path::Path,
    rows: &[[f64; 2]],
    labels: &[bool],
    refit: &ErrorModel,
) -> anyhow::Result<()> {
    let authors = ErrorModel::authors();
    write_table(
        out,
        "detections",
        vec![
            ("abs_h", rows.iter().map(|r| r[0]).collect()),
            ("tau", rows.iter().map(|r| r[1]).collect()),
            (
                "detected",
                labels.iter().map(|&d| f64::from(u8::from(d))).collect(),
            ),
            (
                "p_refit",
                rows.iter().map(|r| refit.p(r[0], r[1])).collect(),
            ),
            (
                "p_authors",
                rows.iter().map(|r| authors.p(r[0], r[1])).collect(),
            ),
        ],
    )
}
