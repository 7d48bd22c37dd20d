//! The text of `daa.report`'s `README.md` / `index.html`: what each number is, how it was
//! produced (data, training, validation, encounters, seeds) and which cache entries hold it,
//! one function per section. Designs appear in one order everywhere (the designs table's).

use super::provenance::provenance_section;
use std::collections::BTreeSet;

use crate::report::bars::Bar;
use crate::report::document::{Block, Document, Table};
use crate::stages::daa::error_model::FittedErrorModel;
use crate::stages::daa::report::model::{
    Design, Pairing, ReferenceRun, Trial, expected, per_1000, reference_name,
};
use crate::systems::daa::detection::ErrorModel;
use crate::systems::daa::detection_stats::DetectionStats;

/// What the document is written from.
pub(crate) struct Contents<'a> {
    pub(crate) trials: &'a [Trial],
    pub(crate) designs: &'a [Design],
    pub(crate) pairs: &'a [Pairing],
    pub(crate) references: &'a [ReferenceRun],
    pub(crate) bernoulli: Option<&'a DetectionStats>,
    pub(crate) band: [f64; 2],
    pub(crate) examples: Option<String>,
    /// The refit error model and its instance.
    pub(crate) refit: Option<&'a (String, FittedErrorModel)>,
}

fn p_value(p: f64) -> String {
    if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

fn bar(b: Bar, digits: usize) -> String {
    if b.mean.is_finite() {
        format!("{:.digits$} ± {:.digits$}", b.mean, b.se)
    } else {
        "–".into()
    }
}

fn prob(p: f64) -> String {
    if p.is_finite() {
        format!("{p:.2}")
    } else {
        "–".into()
    }
}

pub(super) fn seeds(xs: impl Iterator<Item = u64>) -> String {
    xs.collect::<BTreeSet<_>>()
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The budget the paper's models had: images per training set, encounters per model.
const PAPER_BUDGET: (usize, usize) = (10_000, 1000);

fn strings<const N: usize>(xs: [&str; N]) -> Vec<String> {
    xs.map(String::from).to_vec()
}

/// The opening paragraphs, with a warning when the budget is below the paper's.
fn introduction(c: &Contents<'_>) -> Vec<Block> {
    let mut blocks = vec![Block::Paragraph(
        "Vision-based detect-and-avoid with the synthetic camera and the small fully convolutional detector that stand in for X-Plane and YOLOv5. NMACs are counted per 1000 encounters (horizontal separation < 100 m and vertical < 50 m at any step); precision and recall are on the FOV-uniform validation set. Each value is the mean ± standard error over a design's trained models; the paper's values (§5.8 of the spec) are beside them.".into(),
    )];
    let images = c.trials.iter().map(|t| t.model.info.data.size).max();
    let encounters = c
        .trials
        .iter()
        .filter_map(|t| t.closed_loop.as_ref().map(|(_, l)| l.encounters))
        .max();
    let (paper_images, paper_encounters) = PAPER_BUDGET;
    if let (Some(i), Some(e)) = (images, encounters)
        && (i < paper_images || e < paper_encounters)
    {
        blocks.push(Block::Paragraph(format!(
            "A small-budget run: {i} training images and {e} encounters per model, against the paper's {paper_images} and {paper_encounters}. Its numbers show that the pipeline runs end to end; they do not test the paper's claims."
        )));
    }
    blocks
}

fn designs_section(c: &Contents<'_>) -> Vec<Block> {
    let paper = |d: &Design, k: usize| {
        d.paper
            .map_or_else(|| "–".into(), |p| bar(p[k], if k == 0 { 1 } else { 2 }))
    };
    let header = strings([
        "Design",
        "Models",
        "Encounters per model",
        "this run",
        "paper",
        "this run",
        "paper",
        "this run",
        "paper",
        "saved / lost (p)",
    ]);
    let rows = c
        .designs
        .iter()
        .map(|d| {
            vec![
                d.name.clone(),
                d.trials.len().to_string(),
                (d.encounters / d.trials.len().max(1)).to_string(),
                bar(d.nmacs, 1),
                paper(d, 0),
                bar(d.precision, 3),
                paper(d, 1),
                bar(d.recall, 3),
                paper(d, 2),
                d.paired.as_ref().map_or("–".into(), |(pooled, test)| {
                    format!(
                        "{} / {} ({})",
                        pooled.saved,
                        pooled.lost,
                        p_value(test.p_value())
                    )
                }),
            ]
        })
        .collect();
    let groups = vec![
        (String::new(), 3),
        ("NMAC / 1000".into(), 2),
        ("Precision".into(), 2),
        ("Recall".into(), 2),
        ("vs baseline".into(), 1),
    ];
    vec![
        Block::Heading("Designs".into()),
        Block::Table(Table::new(header, rows).grouped(groups)),
        Block::Paragraph(
            "The s.e. is over a design's trained models (its spread across training seeds and data sets); each model's NMAC rate itself rests on the encounters in the third column, whose binomial s.e. is about √(p(1 − p)/n) (≈ 16 per 1000 at p = 0.5 and n = 1000). Saved / lost add up each model's discordant encounters against its baseline; p is the encounter sign-flip test of the next section. The paper's models were YOLOv5s trained on X-Plane images, ours a 30 k-parameter network on synthetic frames, so the comparison is of directions and rough sizes.".into(),
        ),
        Block::Image {
            path: "nmacs.png".into(),
            alt: "NMACs per 1000 encounters per design, beside the paper's".into(),
        },
        Block::Image {
            path: "precision_recall.png".into(),
            alt: "Precision and recall per design, beside the paper's".into(),
        },
    ]
}

fn paired_section(c: &Contents<'_>) -> Vec<Block> {
    if c.pairs.is_empty() {
        return Vec::new();
    }
    let header = strings([
        "Design",
        "Model",
        "Baseline model",
        "Encounters",
        "Saved",
        "Lost",
        "Sign test p",
    ]);
    let rows = c
        .pairs
        .iter()
        .map(|p| {
            let d = p.discordant();
            vec![
                c.designs[p.design].name.clone(),
                format!("`{}`", c.trials[p.trial].model.instance),
                format!("`{}`", c.trials[p.baseline].model.instance),
                d.common.to_string(),
                d.saved.to_string(),
                d.lost.to_string(),
                p_value(d.p_value()),
            ]
        })
        .collect();
    let pooled: Vec<String> = c
        .designs
        .iter()
        .filter_map(|d| {
            let (_, t) = d.paired.as_ref()?;
            Some(format!(
                "{}: statistic {:+} over {} informative encounters from {} model pairs, p = {}.",
                d.name,
                t.statistic(),
                t.informative(),
                t.pairs,
                p_value(t.p_value())
            ))
        })
        .collect();
    vec![
        Block::Heading("Paired comparison with the baseline".into()),
        Block::Paragraph(
            "Every design meets the same encounters with the same vertical noise, intruder shades and sensor noise, so each of its models is compared encounter by encounter with the baseline model of the same init seed: saved = NMAC under the baseline but not under the design, lost = the reverse. Per model pair, the exact sign test asks whether saved and lost are equally likely (rows in `paired.csv` / `.parquet`):".into(),
        ),
        Block::Table(Table::new(header, rows)),
        Block::Paragraph(
            "A design's models all fly the same encounters, so their discordant pairs are not independent: adding them up and testing the sum would count an encounter once per model. The pooled test takes the encounter as the unit — per encounter, the sum over model pairs of (baseline NMAC − design NMAC) — and compares the total with its exact null distribution when each encounter's sum is equally likely to have either sign (an encounter-stratified sign-flip test). Like the per-pair tests, it covers the randomness of encounters and noise, not the spread across training seeds (the s.e. above does).".into(),
        ),
        Block::List(pooled),
    ]
}

fn risk_section(c: &Contents<'_>) -> Vec<Block> {
    if c.designs.iter().all(|d| d.risk_cdf.is_none()) {
        return Vec::new();
    }
    let lines = c
        .designs
        .iter()
        .filter_map(|d| {
            d.risk_cdf.as_ref().map(|r| {
                let f = r.fractions();
                format!(
                    "{}: {} steps; fraction with risk below 10: {:.3}, below 50: {:.3}, below 100: {:.3}.",
                    d.name, r.values, f[10], f[50], f[100]
                )
            })
        })
        .collect();
    vec![
        Block::Heading("Risk of each perception error".into()),
        Block::Paragraph(
            "At every step of every encounter flown by a design's models, ρ_0(s_t, x_t): the expected cost under the hmax = 500 risk tables of the state s_t (ḣ and a_prev as flown) given the detection x_t, taken as the paper's proxy x_t := (a_t ≠ 0), so a detection followed by clear of conflict counts as a miss. (The detection flags the loop records give the same curve: a frame is rendered and detected only where the true-state advisory alerts, which is where the proxy can differ, so only the proxy is drawn.) The thin lines with crosses are the references. A curve further up and to the left means the errors a design made were less risky (spec §5.7). Values in `risk_cdf.csv` / `.parquet`.".into(),
        ),
        Block::List(lines),
        Block::Image {
            path: "risk_cdf.png".into(),
            alt: "CDF of the risk of each perception error per design".into(),
        },
    ]
}

fn refit_section(c: &Contents<'_>) -> Vec<Block> {
    let Some((instance, f)) = c.refit else {
        return Vec::new();
    };
    let authors = ErrorModel::authors();
    let rows = [0.0, 50.0, 100.0, 200.0]
        .iter()
        .map(|&h| {
            let mut row = vec![format!("{h:.0}")];
            for tau in [0.0, 5.0, 10.0, 20.0, 30.0] {
                row.push(format!(
                    "{:.2} ({:.2})",
                    f.model.p(h, tau),
                    authors.p(h, tau)
                ));
            }
            row
        })
        .collect();
    vec![
        Block::Heading("The error model refit to our detector".into()),
        Block::Paragraph(format!(
            "The 2-10-1 network of §3.7 fitted (MSE, Adam 10⁻³, batch 512, {} epochs; final MSE {:.4}) to the detections of `{}` on {} state-uniform images (`{}` sampler, seed {}; detected = at least one box at confidence 0.25 anywhere, the authors' rule; (|h|, τ) from the design-time map, {:.1} % detected). Instance `{instance}`. The risk tables and everything above use the authors' weights; bind this model as `error_model` of a `daa.risk_solve` to solve with it instead.",
            f.losses.len(),
            f.losses.last().copied().unwrap_or(f64::NAN),
            f.detector.instance,
            f.rows,
            f.data.sampler.name(),
            f.data.seed,
            100.0 * f.detected
        )),
        Block::Table(Table::new(
            strings(["|h| (m)", "τ = 0 s", "5 s", "10 s", "20 s", "30 s"]),
            rows,
        )),
        Block::Paragraph("Refit (authors') probability of detection.".into()),
        Block::Image {
            path: "p_detect.png".into(),
            alt: "p_detect refit beside the authors'".into(),
        },
    ]
}

fn persistence_section(c: &Contents<'_>) -> Vec<Block> {
    let [lo, hi] = c.band;
    let mut lines: Vec<String> = c
        .designs
        .iter()
        .map(|d| {
            let p = &d.persistence;
            format!(
                "{}: of {} frames perceived at {lo:.0}–{hi:.0} m, {} detected; P(detected at t | detected at t − 1) = {}, P(detected at t | missed at t − 1) = {} (pooled over its models, {} encounters).",
                d.name,
                p.frames,
                prob(p.rate()),
                prob(p.after_detection()),
                prob(p.after_miss()),
                d.encounters
            )
        })
        .collect();
    if let Some(b) = c.bernoulli {
        let p = b.within(lo, hi);
        lines.push(format!(
            "{}, for comparison: detected {} of frames at {lo:.0}–{hi:.0} m, P(d | d) = {}, P(d | m) = {} (its draws are independent given the state; what dependence there is comes from the state changing slowly).",
            reference_name(crate::stages::daa::simulate::Reference::Bernoulli),
            prob(p.rate()),
            prob(p.after_detection()),
            prob(p.after_miss())
        ));
    }
    vec![
        Block::Heading("Misses in time".into()),
        Block::Paragraph(
            "A camera misses the way i.i.d. draws do not: the same hard geometry and background persist over consecutive frames. Counted over the frames the closed loop rendered (consecutive pairs where both were perceived):".into(),
        ),
        Block::List(lines),
        Block::Image {
            path: "detection_range.png".into(),
            alt: "Closed-loop detection rate by range".into(),
        },
        Block::Paragraph(
            "Per 100 m bin (bins with fewer than 5 frames are not drawn); the rows are in `detection_range.csv` / `.parquet`.".into(),
        ),
    ]
}

fn references_section(c: &Contents<'_>) -> Vec<Block> {
    if c.references.is_empty() {
        return Vec::new();
    }
    let header = strings([
        "Reference",
        "Detect seed",
        "NMACs",
        "per 1000",
        "spec (per 1000)",
        "Instances",
    ]);
    let rows = c
        .references
        .iter()
        .map(|r| {
            vec![
                reference_name(r.reference).into(),
                r.summary.detect_seed.to_string(),
                format!("{} / {}", r.summary.nmacs, r.summary.encounters),
                format!("{:.0}", per_1000(&r.summary)),
                expected(r.reference).0.into(),
                format!("`{}`", r.instances.join("`, `")),
            ]
        })
        .collect();
    vec![
        Block::Heading("Reference perceptions".into()),
        Block::Paragraph(
            "The same encounters and vertical noise with no alerts, perfect perception, and detections drawn i.i.d. per frame from the §3.7 error model p_detect(|h|, min(τ, 40)). The spec's values are from an independent reproduction on 1000 encounters (§5.9).".into(),
        ),
        Block::Table(Table::new(header, rows)),
    ]
}

fn models_section(c: &Contents<'_>) -> Vec<Block> {
    let header = strings([
        "Design",
        "Model",
        "Data seed",
        "Init seed",
        "Precision",
        "Recall",
        "NMAC / 1000",
        "Median first detection (m)",
        "Fingerprint",
    ]);
    // In the designs' order (the table above), then by init seed.
    let rows = c
        .designs
        .iter()
        .flat_map(|d| d.trials.iter().map(|&i| &c.trials[i]))
        .map(|t| {
            let l = t.closed_loop.as_ref().map(|(_, l)| l);
            vec![
                t.model.info.design().name(),
                format!("`{}`", t.model.instance),
                t.model.info.data.seed.to_string(),
                t.model.info.params.seed.to_string(),
                t.scores
                    .as_ref()
                    .map_or("–".into(), |(_, s)| format!("{:.3}", s.precision)),
                t.scores
                    .as_ref()
                    .map_or("–".into(), |(_, s)| format!("{:.3}", s.recall)),
                t.nmac_rate().map_or("–".into(), |r| format!("{r:.0}")),
                l.and_then(|l| l.median_first_detection)
                    .map_or("–".into(), |r| format!("{r:.0}")),
                format!("`{}`", t.model.fingerprint),
            ]
        })
        .collect();
    vec![
        Block::Heading("Models".into()),
        Block::Table(Table::new(header, rows)),
    ]
}

fn examples_section(c: &Contents<'_>) -> Vec<Block> {
    let Some(text) = &c.examples else {
        return Vec::new();
    };
    vec![
        Block::Heading("What the detector sees".into()),
        Block::Paragraph(text.clone()),
        Block::Image {
            path: "examples.png".into(),
            alt: "Validation frames with true and detected boxes".into(),
        },
    ]
}

pub(crate) fn document(c: &Contents<'_>) -> Document {
    let sections: [fn(&Contents<'_>) -> Vec<Block>; 10] = [
        introduction,
        designs_section,
        paired_section,
        risk_section,
        refit_section,
        persistence_section,
        references_section,
        provenance_section,
        models_section,
        examples_section,
    ];
    Document {
        title: "Detect and avoid: perception in the loop".into(),
        blocks: sections.iter().flat_map(|s| s(c)).collect(),
    }
}
