//! The text of `daa.report`'s `README.md` / `index.html`: what each number is, how it was
//! produced (data, training, validation, encounters, seeds) and which cache entries hold it.

use std::collections::BTreeSet;

use crate::report::bars::Bar;
use crate::report::document::{Block, Document};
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

fn seeds(xs: impl Iterator<Item = u64>) -> String {
    xs.collect::<BTreeSet<_>>()
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// How the models of one design were made and measured.
fn describe(d: &Design, trials: &[Trial]) -> String {
    let ts: Vec<&Trial> = d.trials.iter().map(|&i| &trials[i]).collect();
    let Some(first) = ts.first() else {
        return String::new();
    };
    let m = &first.model.info;
    let loss = if m.params.lambda > 0.0 {
        format!(
            "the risk-sensitive loss with λ = {} (risk labels: {} (ḣ, a_prev) per image, hmax 300 tables)",
            m.params.lambda,
            match m.risk_labels {
                Some(crate::systems::daa::risk_labels::Latent::Marginal) => "marginal over",
                _ => "one draw of",
            }
        )
    } else {
        "the plain loss".to_string()
    };
    let mut s = format!(
        "{}: {} models, each trained on its own {} images from the `{}` sampler (data seeds {}) with {loss} for {} epochs, batch {}, Adam on the one-cycle schedule peaking at {} (init seeds {}), {} parameters.",
        d.name,
        ts.len(),
        m.data.size,
        m.data.sampler.name(),
        seeds(ts.iter().map(|t| t.model.info.data.seed)),
        m.params.epochs,
        m.params.batch_size,
        m.params.max_lr,
        seeds(ts.iter().map(|t| t.model.info.params.seed)),
        m.parameters,
    );
    if let Some((_, sc)) = ts.iter().find_map(|t| t.scores.as_ref()) {
        s.push_str(&format!(
            " Scored on {} validation images (`{}` sampler, seed {}, {} with the intruder's centre in view; sensor-noise seed {}), confidence {}, a box counting when its top-left corner is within 100 full-resolution px of the true centre.",
            sc.images, sc.data.sampler.name(), sc.data.seed, sc.images_with_target, sc.noise_seed, sc.confidence
        ));
    }
    if let Some((_, l)) = ts.iter().find_map(|t| t.closed_loop.as_ref()) {
        s.push_str(&format!(
            " Flown in closed loop on {} encounters each, in {} blocks (encounter seed {}, vertical-noise seed {}, detector seeds {}) under the hmax = 500 controller; frames were rendered and detected only where the controller, given the true state, would alert.",
            l.encounters,
            ts.iter().find_map(|t| t.closed_loop.as_ref()).map_or(0, |(n, _)| n.len()),
            l.encounter_seed,
            l.noise_seed,
            seeds(ts.iter().filter_map(|t| t.closed_loop.as_ref().map(|(_, l)| l.detect_seed)))
        ));
    }
    s
}

pub(crate) fn document(c: &Contents<'_>) -> Document {
    let (trials, designs, references, bernoulli, band) =
        (c.trials, c.designs, c.references, c.bernoulli, c.band);
    let examples = c.examples.clone();
    let mut blocks = vec![Block::Paragraph(
        "Vision-based detect-and-avoid with the synthetic camera and the small fully convolutional detector that stand in for X-Plane and YOLOv5. NMACs are counted per 1000 encounters (horizontal separation < 100 m and vertical < 50 m at any step); precision and recall are on the FOV-uniform validation set. Each value is the mean ± standard error over a design's trained models; the paper's values (§5.8 of the spec) are beside them.".into(),
    )];
    blocks.push(Block::Heading("Designs".into()));
    let paper = |d: &Design, k: usize| {
        d.paper
            .map_or_else(|| "–".into(), |p| bar(p[k], if k == 0 { 1 } else { 2 }))
    };
    blocks.push(Block::Table {
        header: [
            "Design",
            "Models",
            "Encounters per model",
            "NMAC / 1000",
            "paper",
            "Precision",
            "paper",
            "Recall",
            "paper",
            "vs baseline: saved / lost (sign test p)",
        ]
        .map(String::from)
        .to_vec(),
        rows: designs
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
                    d.paired.map_or("–".into(), |p| {
                        format!("{} / {} ({})", p.saved, p.lost, p_value(p.p_value()))
                    }),
                ]
            })
            .collect(),
    });
    blocks.push(Block::Paragraph(
        "The s.e. is over a design's trained models (its spread across training seeds and data sets); each model's NMAC rate itself rests on the encounters in the third column, whose binomial s.e. is about √(p(1 − p)/n) (≈ 16 per 1000 at p = 0.5 and n = 1000). The paper's models were YOLOv5s trained on X-Plane images, ours a 30 k-parameter network on synthetic frames, so the comparison is of directions and rough sizes.".into(),
    ));
    blocks.push(Block::Image {
        path: "nmacs.png".into(),
        alt: "NMACs per 1000 encounters per design, beside the paper's".into(),
    });
    blocks.push(Block::Image {
        path: "precision_recall.png".into(),
        alt: "Precision and recall per design, beside the paper's".into(),
    });
    if !c.pairs.is_empty() {
        blocks.push(Block::Heading("Paired comparison with the baseline".into()));
        blocks.push(Block::Paragraph(
            "Every design meets the same encounters with the same vertical noise, intruder shades and sensor noise, so each of its models is compared encounter by encounter with the baseline model of the same init seed: saved = NMAC under the baseline but not under the design, lost = the reverse. The sign test asks whether saved and lost are equally likely; it covers the encounter and noise randomness of these models, not the spread across training seeds (the s.e. above does). Rows are in `paired.csv` / `.parquet`.".into(),
        ));
        blocks.push(Block::Table {
            header: [
                "Design",
                "Model",
                "Baseline model",
                "Encounters",
                "Saved",
                "Lost",
                "p",
            ]
            .map(String::from)
            .to_vec(),
            rows: c
                .pairs
                .iter()
                .map(|p| {
                    vec![
                        designs[p.design].name.clone(),
                        format!("`{}`", trials[p.trial].model.instance),
                        format!("`{}`", trials[p.baseline].model.instance),
                        p.discordant.common.to_string(),
                        p.discordant.saved.to_string(),
                        p.discordant.lost.to_string(),
                        p_value(p.discordant.p_value()),
                    ]
                })
                .collect(),
        });
    }
    if designs.iter().any(|d| d.risk_cdf.is_some()) {
        blocks.push(Block::Heading("Risk of each perception error".into()));
        blocks.push(Block::Paragraph(
            "At every step of every encounter flown by a design's models, ρ_0(s_t, x_t): the expected cost under the hmax = 500 risk tables of the state s_t (ḣ and a_prev as flown) given the detection x_t. The solid lines take the paper's proxy x_t := (a_t ≠ 0), so a detection followed by clear of conflict counts as a miss; the lines with crosses take the detection flags the perception actually reported (which differ only where the true-state advisory alerts), and the references. A curve further up and to the left means the errors a design made were less risky (spec §5.7). Values in `risk_cdf.csv` / `.parquet`.".into(),
        ));
        blocks.push(Block::List(
            designs
                .iter()
                .filter_map(|d| {
                    d.risk_cdf.as_ref().map(|r| {
                        let f = r.fractions(false);
                        format!(
                            "{}: {} steps; fraction with risk below 10: {:.3}, below 50: {:.3}, below 100: {:.3}.",
                            d.name, r.values, f[10], f[50], f[100]
                        )
                    })
                })
                .collect(),
        ));
        blocks.push(Block::Image {
            path: "risk_cdf.png".into(),
            alt: "CDF of the risk of each perception error per design".into(),
        });
    }
    if let Some((instance, f)) = c.refit {
        blocks.push(Block::Heading(
            "The error model refit to our detector".into(),
        ));
        blocks.push(Block::Paragraph(format!(
            "The 2-10-1 network of §3.7 fitted (MSE, Adam 10⁻³, batch 512, {} epochs; final MSE {:.4}) to the detections of `{}` on {} state-uniform images (`{}` sampler, seed {}; detected = at least one box at confidence 0.25 anywhere, the authors' rule; (|h|, τ) from the design-time map, {:.1} % detected). Instance `{instance}`. The risk tables and everything above use the authors' weights; bind this model as `error_model` of a `daa.risk_solve` to solve with it instead.",
            f.losses.len(),
            f.losses.last().copied().unwrap_or(f64::NAN),
            f.detector.instance,
            f.rows,
            f.data.sampler.name(),
            f.data.seed,
            100.0 * f.detected
        )));
        let authors = ErrorModel::authors();
        blocks.push(Block::Table {
            header: ["|h| (m)", "τ = 0", "5", "10", "20", "30"]
                .map(String::from)
                .to_vec(),
            rows: [0.0, 50.0, 100.0, 200.0]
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
                .collect(),
        });
        blocks.push(Block::Paragraph(
            "Refit (authors') probability of detection.".into(),
        ));
        blocks.push(Block::Image {
            path: "p_detect.png".into(),
            alt: "p_detect refit beside the authors'".into(),
        });
    }
    let [lo, hi] = band;
    let mut persistence: Vec<String> = designs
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
    if let Some(b) = bernoulli {
        let p = b.within(lo, hi);
        persistence.push(format!(
            "{}, for comparison: detected {} of frames at {lo:.0}–{hi:.0} m, P(d | d) = {}, P(d | m) = {} (its draws are independent given the state; what dependence there is comes from the state changing slowly).",
            reference_name(crate::stages::daa::simulate::Reference::Bernoulli),
            prob(p.rate()),
            prob(p.after_detection()),
            prob(p.after_miss())
        ));
    }
    blocks.push(Block::Heading("Misses in time".into()));
    blocks.push(Block::Paragraph(
        "A camera misses the way i.i.d. draws do not: the same hard geometry and background persist over consecutive frames. Counted over the frames the closed loop rendered (consecutive pairs where both were perceived):".into(),
    ));
    blocks.push(Block::List(persistence));
    blocks.push(Block::Image {
        path: "detection_range.png".into(),
        alt: "Closed-loop detection rate by range".into(),
    });
    blocks.push(Block::Paragraph(
        "Per 100 m bin (bins with fewer than 5 frames are not drawn); the rows are in `detection_range.csv` / `.parquet`.".into(),
    ));
    if !references.is_empty() {
        blocks.push(Block::Heading("Reference perceptions".into()));
        blocks.push(Block::Paragraph(
            "The same encounters and vertical noise with no alerts, perfect perception, and detections drawn i.i.d. per frame from the §3.7 error model p_detect(|h|, min(τ, 40)). The spec's values are from an independent reproduction on 1000 encounters (§5.9).".into(),
        ));
        blocks.push(Block::Table {
            header: [
                "Reference",
                "Detect seed",
                "NMACs",
                "per 1000",
                "spec (per 1000)",
                "instance",
            ]
            .map(String::from)
            .to_vec(),
            rows: references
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
                .collect(),
        });
    }
    blocks.push(Block::Heading("How these numbers were produced".into()));
    blocks.push(Block::List(
        designs.iter().map(|d| describe(d, trials)).collect(),
    ));
    blocks.push(Block::Paragraph(
        "Every model below names its training instance and fingerprint (its key in the cache, `cache/v1/ac/<fingerprint>`); `pipe show <pipeline> '<instance>'` prints an instance's record, inputs and log, and `pipe report <pipeline>` rebuilds this report from the cache alone. The rows are also in `trials.csv` / `.parquet`, the designs in `designs.csv` / `.parquet`, the references in `references.csv` / `.parquet`.".into(),
    ));
    blocks.push(Block::Heading("Models".into()));
    blocks.push(Block::Table {
        header: [
            "Design",
            "Model",
            "Data seed",
            "Init seed",
            "Precision",
            "Recall",
            "NMAC / 1000",
            "Median first detection",
            "Fingerprint",
        ]
        .map(String::from)
        .to_vec(),
        rows: trials
            .iter()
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
                        .map_or("–".into(), |r| format!("{r:.0} m")),
                    format!("`{}`", t.model.fingerprint),
                ]
            })
            .collect(),
    });
    if let Some(text) = examples {
        blocks.push(Block::Heading("What the detector sees".into()));
        blocks.push(Block::Paragraph(text));
        blocks.push(Block::Image {
            path: "examples.png".into(),
            alt: "Validation frames with true and detected boxes".into(),
        });
    }
    Document {
        title: "Detect and avoid: perception in the loop".into(),
        blocks,
    }
}
