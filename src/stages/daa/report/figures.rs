//! The report's figures: outcomes per design, detection by range, the risk CDF, example frames.

use super::model::*;
use super::tables::*;
use super::*;
use crate::engine::StageContext;
use crate::report::bars::Bar;
use crate::report::bars::{BarFigure, BarPanel, write_bars};
use crate::report::image::{GrayPanel, outline_box, write_gray};
use crate::report::lines::{Legend, LineFigure, Series, write_lines};
use crate::report::table::{Values, write_columns};
use crate::stages::daa::artifacts::MODEL_FILE;
use crate::stages::daa::dataset::{Image, ImageSet, box_corners};
use crate::stages::daa::inference::Models;
use crate::stages::daa::simulate::{RANGE_BIN, Reference};
use crate::stages::daa::train::Device;
use crate::stages::daa::world::WorldStage;
use crate::stages::json_file::JsonArtifact as _;
use crate::systems::daa::detection_stats::{DetectionStats, RangeBin};
use crate::systems::daa::detections::{CONFIDENCE, Detection, OutputGrid, STRIDE, decode};
use crate::systems::daa::sensor::Noise;
use crate::systems::daa::step_risk::{CDF_MAX, RiskCdf};
use crate::systems::daa::world::World;
use rayon::prelude::*;

/// The detection rate of every design (and the Bernoulli reference) per range bin.
pub(super) fn write_detection_range(
    out: &std::path::Path,
    designs: &[Design],
    bernoulli: Option<&DetectionStats>,
) -> anyhow::Result<()> {
    let named: Vec<(String, &DetectionStats)> = designs
        .iter()
        .filter_map(|d| d.detection.as_ref().map(|s| (d.name.clone(), s)))
        .chain(bernoulli.map(|b| (reference_name(Reference::Bernoulli).to_string(), b)))
        .collect();
    write_detection_range_table(out, &named)?;
    let points: Vec<Vec<(f64, f64)>> = named
        .iter()
        .map(|(_, s)| {
            s.bins
                .iter()
                .enumerate()
                .map(|(i, b)| {
                    (
                        (i as f64 + 0.5) * s.bin_width,
                        if b.frames >= 5 { b.rate() } else { f64::NAN },
                    )
                })
                .collect()
        })
        .collect();
    let series: Vec<Series<'_>> = named
        .iter()
        .zip(&points)
        .enumerate()
        .map(|(i, ((name, _), p))| Series {
            name,
            points: p,
            reference: bernoulli.is_some() && i == named.len() - 1,
            color: None,
        })
        .collect();
    let far = named
        .iter()
        .map(|(_, s)| s.bins.len() as f64 * s.bin_width)
        .fold(RANGE_BIN, f64::max)
        .min(4000.0);
    write_lines(
        out,
        "detection_range",
        &LineFigure {
            title: "Closed-loop detection rate by range",
            x_label: "range to the intruder (m)",
            y_label: "frames detected / frames perceived",
            x_range: (0.0, far),
            y_range: (0.0, 1.0),
            series: &series,
            legend: Legend::UpperRight,
        },
    )
}

/// `detection_range.{csv,parquet}`: a row per series and range bin with frames in it.
fn write_detection_range_table(
    out: &std::path::Path,
    named: &[(String, &DetectionStats)],
) -> anyhow::Result<()> {
    let mut rows: Vec<(String, f64, RangeBin)> = Vec::new();
    for (name, s) in named {
        for (i, b) in s.bins.iter().enumerate() {
            if b.frames > 0 {
                rows.push((name.clone(), i as f64 * s.bin_width, *b));
            }
        }
    }
    write_columns(
        out,
        "detection_range",
        vec![
            ("series", text(rows.iter().map(|r| r.0.clone()))),
            ("range_from_m", num(rows.iter().map(|r| r.1))),
            ("range_to_m", num(rows.iter().map(|r| r.1 + RANGE_BIN))),
            ("frames", num(rows.iter().map(|r| r.2.frames as f64))),
            ("detection_rate", num(rows.iter().map(|r| r.2.rate()))),
            (
                "p_detected_after_detected",
                num(rows.iter().map(|r| r.2.after_detection())),
            ),
            (
                "p_detected_after_missed",
                num(rows.iter().map(|r| r.2.after_miss())),
            ),
        ],
    )
}

impl Report {
    /// `examples.png` from the bound validation set: frames with sensor noise as the
    /// scores saw them, true boxes white, the bound model's boxes black. Returns the
    /// description of what was drawn, or `None` when no examples were bound.
    pub(super) fn write_examples(
        &self,
        ctx: &StageContext<'_>,
        models: &dyn Models,
    ) -> anyhow::Result<Option<String>> {
        let (Some(world), Some(data)) = (
            ctx.optional_input(WORLD.name)?,
            ctx.optional_input(EXAMPLES.name)?,
        ) else {
            return Ok(None);
        };
        let world = WorldStage::build(world)?;
        let set = ImageSet::read(data)?;
        let p = &world.params;
        let shown: Vec<_> = set.images.iter().take(self.examples).collect();
        if shown.is_empty() {
            return Ok(None);
        }
        // The noise of `daa.precision_recall` at its default seed, so the boxes are the scored ones.
        let frames: Vec<Vec<f32>> = ctx.parallel(|| {
            shown
                .par_iter()
                .enumerate()
                .map(|(i, im)| world.frame(&im.view(), Noise::image(1, i)))
                .collect()
        })?;
        let model = if ctx.input_names().any(|n| n == MODEL.name) {
            ctx.inputs(MODEL.name)?.first()
        } else {
            None
        };
        let boxes = match model {
            Some(m) => Some(detected_boxes(ctx, models, &m.dir, &world, &frames)?),
            None => None,
        };
        let (panels_px, titles) = outlined(&world, &shown, &frames, boxes.as_deref());
        let panels: Vec<GrayPanel<'_>> = panels_px
            .iter()
            .zip(&titles)
            .map(|(v, t)| GrayPanel {
                title: t,
                rows: p.height,
                cols: p.width,
                values: v,
            })
            .collect();
        write_gray(ctx.out_dir(), "examples", &panels, 1)?;
        Ok(Some(format!(
            "The first {} images of the validation set `{}` (seed {}), rendered at {}×{} with sensor noise σ = {} as the scores saw them; the true box is outlined in white{}.",
            shown.len(),
            ctx.input_artifact(EXAMPLES.name)?.instance,
            set.seed,
            p.width,
            p.height,
            world.sensor.sigma,
            match (
                model,
                boxes.as_ref().map_or(0, |b| b.iter().map(Vec::len).sum())
            ) {
                (Some(m), 0) => format!(
                    "; model `{}` finds no box at confidence {CONFIDENCE} in these frames",
                    m.instance
                ),
                (Some(m), n) => format!(
                    ", the {n} boxes of model `{}` at confidence {CONFIDENCE} in black",
                    m.instance
                ),
                (None, _) => String::new(),
            }
        )))
    }
}

/// `nmacs.{png,svg}` and `precision_recall.{png,svg}`: ours beside the paper's, per design.
pub(super) fn write_outcome_figures(
    out: &std::path::Path,
    designs: &[Design],
) -> anyhow::Result<()> {
    if designs.is_empty() {
        return Ok(());
    }
    let labels: Vec<String> = designs.iter().map(|d| d.name.clone()).collect();
    let nan = Bar {
        mean: f64::NAN,
        se: f64::NAN,
    };
    let paper = |k: usize| -> Vec<Bar> {
        designs
            .iter()
            .map(|d| d.paper.map_or(nan, |p| p[k]))
            .collect()
    };
    let nmacs: Vec<Bar> = designs.iter().map(|d| d.nmacs).collect();
    write_bars(
        out,
        "nmacs",
        &BarFigure {
            y_label: "NMACs per 1000 encounters",
            y_range: (0.0, 1000.0),
            y_digits: 0,
            series: ("this run (mean ± s.e. over models)", "paper"),
            value_digits: 0,
            limit: None,
            panels: &[BarPanel {
                title: "Near mid-air collisions",
                labels: &labels,
                ours: &nmacs,
                reference: &paper(0),
            }],
        },
    )?;
    let precision: Vec<Bar> = designs.iter().map(|d| d.precision).collect();
    let recall: Vec<Bar> = designs.iter().map(|d| d.recall).collect();
    write_bars(
        out,
        "precision_recall",
        &BarFigure {
            y_label: "on the validation set",
            y_range: (0.0, 1.0),
            y_digits: 1,
            series: ("this run (mean ± s.e. over models)", "paper"),
            value_digits: 2,
            limit: None,
            panels: &[
                BarPanel {
                    title: "Precision",
                    labels: &labels,
                    ours: &precision,
                    reference: &paper(1),
                },
                BarPanel {
                    title: "Recall",
                    labels: &labels,
                    ours: &recall,
                    reference: &paper(2),
                },
            ],
        },
    )
}

/// `risk_cdf.{csv,parquet,png,svg}`: the fraction of steps whose risk is below x (§5.7), per
/// design (the a ≠ 0 proxy and the detection flags) and for the references.
pub(super) fn write_risk_cdf(
    out: &std::path::Path,
    designs: &[Design],
    references: &[ReferenceRun],
) -> anyhow::Result<()> {
    // (name, drawn as a reference, palette index, fractions). Only the a_t ≠ 0 proxy: the
    // detection flags the loop records equal it by construction (a frame is rendered and
    // detected only where the true-state advisory alerts), so a second series would repeat it.
    let mut named: Vec<(String, bool, usize, Vec<f64>)> = Vec::new();
    for (k, d) in designs.iter().enumerate() {
        if let Some(c) = &d.risk_cdf {
            named.push((d.name.clone(), false, k, c.fractions()));
        }
    }
    for r in [Reference::Perfect, Reference::None] {
        let mut pooled: Option<RiskCdf> = None;
        for run in references.iter().filter(|x| x.reference == r) {
            if let Some(c) = &run.summary.risk_cdf {
                pooled.get_or_insert_with(RiskCdf::default).add(c);
            }
        }
        if let Some(c) = pooled {
            // Grey for no alerts, brown for perfect perception: never a design's colour.
            let k = if r == Reference::None { 7 } else { 5 };
            named.push((reference_name(r).to_string(), true, k, c.fractions()));
        }
    }
    if named.is_empty() {
        return Ok(());
    }
    let xs: Vec<f64> = (0..=CDF_MAX).map(|x| x as f64).collect();
    let mut series_col = Vec::new();
    let mut x_col = Vec::new();
    let mut f_col = Vec::new();
    for (name, _, _, f) in &named {
        for (x, v) in xs.iter().zip(f) {
            series_col.push(name.clone());
            x_col.push(*x);
            f_col.push(*v);
        }
    }
    write_columns(
        out,
        "risk_cdf",
        vec![
            ("series", Values::Text(series_col)),
            ("risk_below", Values::Num(x_col)),
            ("fraction", Values::Num(f_col)),
        ],
    )?;
    let points: Vec<Vec<(f64, f64)>> = named
        .iter()
        .map(|(_, _, _, f)| xs.iter().copied().zip(f.iter().copied()).collect())
        .collect();
    let series: Vec<Series<'_>> = named
        .iter()
        .zip(&points)
        .map(|((name, reference, color, _), p)| Series {
            name,
            points: p,
            reference: *reference,
            color: Some(*color),
        })
        .collect();
    write_lines(
        out,
        "risk_cdf",
        &LineFigure {
            title: "Risk of each perception error (expected cost, hmax 500 tables)",
            x_label: "ρ(s_t, x_t)",
            y_label: "fraction of steps with risk below",
            x_range: (0.0, CDF_MAX as f64),
            y_range: (0.0, 1.0),
            series: &series,
            legend: Legend::Beside,
        },
    )
}

/// The boxes the detector saved in `model_dir` finds in `frames`, at the report's confidence.
fn detected_boxes(
    ctx: &StageContext<'_>,
    models: &dyn Models,
    model_dir: &std::path::Path,
    world: &World,
    frames: &[Vec<f32>],
) -> anyhow::Result<Vec<Vec<Detection>>> {
    let p = &world.params;
    let model = models.load(&model_dir.join(MODEL_FILE), Device::Cpu, ctx.threads())?;
    let grid = OutputGrid::of_frame(p.width, p.height, STRIDE as usize);
    let maps = model.output_maps(frames, p.height as i64, p.width as i64)?;
    Ok(maps.iter().map(|m| decode(m, &grid, CONFIDENCE)).collect())
}

/// Each frame as panel values with its true box outlined in white and the detected ones in
/// black, and its title (range, and how many boxes were found).
fn outlined(
    world: &World,
    shown: &[&Image],
    frames: &[Vec<f32>],
    boxes: Option<&[Vec<Detection>]>,
) -> (Vec<Vec<f64>>, Vec<String>) {
    let p = &world.params;
    let mut panels_px: Vec<Vec<f64>> = Vec::new();
    let mut titles = Vec::new();
    for (i, (im, f)) in shown.iter().zip(frames).enumerate() {
        let mut px: Vec<f64> = f.iter().map(|&v| f64::from(v)).collect();
        let l = im.label();
        if l.forward > 0.0 {
            let c = box_corners(world, (l.xc, l.yc, l.width, l.height), 2.0);
            outline_box(&mut px, p.width, c, 1.0);
        }
        let found = boxes.map_or(0, |b| b[i].len());
        if let Some(b) = boxes {
            for d in &b[i] {
                let c = box_corners(world, (d.xc, d.yc, d.width, d.height), 1.0);
                outline_box(&mut px, p.width, c, 0.0);
            }
        }
        titles.push(if boxes.is_some() {
            let noun = if found == 1 { "box" } else { "boxes" };
            format!("{:.0} m, {found} {noun}", l.range)
        } else {
            format!("{:.0} m", l.range)
        });
        panels_px.push(px);
    }
    (panels_px, titles)
}
