//! Stage kind `daa.error_model`: refits the detection error model p_detect(|h|, τ) (§3.7,
//! Part II.3) to a trained detector. Each image of a state-uniform `daa.dataset` is rendered
//! with sensor noise and labelled detected when the detector returns at least one box
//! anywhere at confidence 0.25 (the authors' rule: no location check); (|h|, τ) comes from
//! the design-time map with fresh speeds and heading (rows with τ = ∞ are dropped). The
//! 2-10-1 network is fitted by `learn::error_model_fit`. Writes `error_model.json` (the
//! weights, which `daa.risk_solve` takes as its optional input `error_model`),
//! `detections.{csv,parquet}` and `p_detect.{png,svg}`: the refit beside the authors' model.

use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage, StageContext};
use crate::learn::detector::{Detector, STRIDE};
use crate::learn::error_model_fit::{ErrorFitOptions, fit_error_model};
use crate::learn::threads::use_threads;
use crate::report::lines::{LineFigure, Series, write_lines};
use crate::report::table::write_table;
use crate::risk::grid::linspace;
use crate::stages::daa::artifacts::{DataInfo, MODEL_FILE, ModelRef};
use crate::stages::daa::dataset::{ImageSet, Sampler};
use crate::stages::daa::world::WorldStage;
use crate::stages::json_file::JsonArtifact;
use crate::stages::params;
use crate::systems::daa::detection::ErrorModel;
use crate::systems::daa::detections::{CONFIDENCE, OutputGrid, decode};
use crate::systems::daa::geometry::h_tau;
use crate::systems::daa::render::{render, with_noise};

/// Params of `daa.error_model`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorModelFit {
    /// Seeds the sensor noise, the design-time draws, the weights and the shuffles.
    #[serde(default = "one")]
    pub seed: u64,
    /// Passes over the data.
    #[serde(default = "epochs")]
    pub epochs: usize,
    /// Rows per batch.
    #[serde(default = "batch")]
    pub batch_size: usize,
    /// Adam's learning rate.
    #[serde(default = "lr")]
    pub lr: f64,
}

fn one() -> u64 {
    1
}
fn epochs() -> usize {
    ErrorFitOptions::default().epochs
}
fn batch() -> usize {
    ErrorFitOptions::default().batch_size
}
fn lr() -> f64 {
    ErrorFitOptions::default().lr
}

/// `error_model.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct FittedErrorModel {
    pub(crate) model: ErrorModel,
    pub(crate) detector: ModelRef,
    pub(crate) data: DataInfo,
    /// Rows fitted (finite τ).
    pub(crate) rows: usize,
    /// Fraction of them detected.
    pub(crate) detected: f64,
    pub(crate) losses: Vec<f64>,
}

impl JsonArtifact for FittedErrorModel {
    const FILE: &'static str = "error_model.json";
}

/// |h| values of the comparison figure, m.
pub(crate) const FIGURE_H: [f64; 4] = [0.0, 50.0, 100.0, 200.0];

/// The refit and the authors' p_detect against τ at each of [`FIGURE_H`].
pub(crate) fn write_comparison(dir: &std::path::Path, fitted: &ErrorModel) -> anyhow::Result<()> {
    let taus = linspace(0.0, 40.0, 81);
    let authors = ErrorModel::authors();
    let mut names = Vec::new();
    let mut points = Vec::new();
    for h in FIGURE_H {
        for (who, m) in [("refit", fitted), ("authors", &authors)] {
            names.push(format!("{who}, |h| = {h} m"));
            points.push(taus.iter().map(|&t| (t, m.p(h, t))).collect::<Vec<_>>());
        }
    }
    let series: Vec<Series<'_>> = names
        .iter()
        .zip(&points)
        .enumerate()
        .map(|(i, (name, p))| Series {
            name,
            points: p,
            reference: i % 2 == 1,
            color: Some(i / 2),
        })
        .collect();
    write_lines(
        dir,
        "p_detect",
        &LineFigure {
            title: "p_detect(|h|, τ): refit to our detector (lines) and the authors' (crosses)",
            x_label: "τ (s)",
            y_label: "probability of detection",
            x_range: (0.0, 40.0),
            y_range: (0.0, 1.0),
            series: &series,
            legend_below: false,
        },
    )
}

impl Stage for ErrorModelFit {
    const KIND: &'static str = "daa.error_model";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "refits the 2-10-1 detection error model p_detect(|h|, τ) to a trained DAA detector";
    const INPUTS: &'static [InputDecl] = &[
        InputDecl::one("world", "the `daa.world` the images are rendered in"),
        InputDecl::one("model", "the `daa.train` detector to fit"),
        InputDecl::one("data", "a state-uniform `daa.dataset` (sampler `state`)"),
    ];
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("epochs", self.epochs, 1),
            params::at_least("batch_size", self.batch_size, 1),
            params::positive("lr", self.lr),
        ])
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let world = WorldStage::build(ctx.input("world")?)?;
        let set = ImageSet::read(ctx.input("data")?)?;
        anyhow::ensure!(
            set.sampler == Sampler::State,
            "input `data` was drawn by sampler `{}`; the error model is fitted on state-uniform images (sampler `state`, §4.3), which put intruders out of view too",
            set.sampler.name()
        );
        let bound = ctx.input_artifact("model")?;
        let detector_ref = ModelRef::of(bound)?;
        let detector = Detector::load(&bound.dir.join(MODEL_FILE), tch::Device::Cpu)?;
        let p = &world.params;
        let seed = self.seed;
        let frames: Vec<Vec<f32>> = ctx.parallel(|| {
            set.images
                .par_iter()
                .enumerate()
                .map(|(i, im)| with_noise(&render(&world, &im.view()), p.sigma, seed, i as u64))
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
                epochs: self.epochs,
                batch_size: self.batch_size,
                lr: self.lr,
                seed,
            },
        )?;
        let authors = ErrorModel::authors();
        write_table(
            ctx.out_dir(),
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
                    rows.iter().map(|r| fit.model.p(r[0], r[1])).collect(),
                ),
                (
                    "p_authors",
                    rows.iter().map(|r| authors.p(r[0], r[1])).collect(),
                ),
            ],
        )?;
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
}
