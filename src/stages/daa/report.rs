//! Stage kind `daa.report`: the DAA results of a pipeline run. Each trained model's
//! precision/recall and closed loop are paired by the model's fingerprint; models are
//! grouped into designs, and each design gets NMACs per 1000 encounters, precision and
//! recall as mean ± standard error over its trials beside the paper's values, with how its
//! detections depended on range and on the step before. The reference perceptions are
//! listed with the spec's values. Writes `designs`, `trials`, `references` and
//! `detection_range` tables (CSV + Parquet), `detection_range.{png,svg}`, `examples.png`
//! (validation frames, true boxes white, the detector's boxes black), `README.md` and
//! `index.html`; the text is in `report_document.rs`.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Stage, StageContext};
use crate::report::bars::Bar;
use crate::report::bars::{BarFigure, BarPanel, write_bars};
use crate::report::image::{GrayPanel, outline_box, write_gray};
use crate::report::lines::{LineFigure, Series, write_lines};
use crate::report::paired::Discordant;
use crate::report::table::{Values, write_columns};
use crate::stages::daa::artifacts::{
    Design as DesignKey, Looker, LoopSummary, MODEL_FILE, ModelRef, Scores,
};
use crate::stages::daa::dataset::{ImageSet, box_corners};
use crate::stages::daa::error_model::{FittedErrorModel, write_comparison};
use crate::stages::daa::inference::Models;
use crate::stages::daa::report_document::{Contents, document};
use crate::stages::daa::simulate::{RANGE_BIN, Reference};
use crate::stages::daa::train::Where;
use crate::stages::daa::world::WorldStage;
use crate::stages::json_file::JsonArtifact as _;
use crate::stages::params;
use crate::systems::daa::detection_stats::{DetectionStats, RangeBin};
use crate::systems::daa::detections::{CONFIDENCE, OutputGrid, STRIDE, decode};
use crate::systems::daa::render::{render, with_noise};
use crate::systems::daa::step_risk::{CDF_MAX, RiskCdf};

/// Params of `daa.report`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Report {
    /// Validation frames shown in `examples.png`.
    #[serde(default = "six")]
    pub examples: usize,
    /// The range band, m, over which misses' correlation in time is summarised.
    #[serde(default = "band")]
    pub persistence_band: [f64; 2],
}

fn six() -> usize {
    6
}
fn band() -> [f64; 2] {
    [400.0, 1200.0]
}

/// One trained model: its scores and its closed loop.
pub(crate) struct Trial {
    pub(crate) model: ModelRef,
    pub(crate) scores: Option<(String, Scores)>,
    /// The closed loop, its blocks pooled, and the instances that flew them.
    pub(crate) closed_loop: Option<(Vec<String>, LoopSummary)>,
    /// The encounters its blocks flew, as (first, count).
    pub(crate) flown: Vec<(usize, usize)>,
}

impl Trial {
    pub(crate) fn nmac_rate(&self) -> Option<f64> {
        self.closed_loop.as_ref().map(|(_, l)| per_1000(l))
    }
}

/// NMACs per 1000 encounters.
pub(crate) fn per_1000(l: &LoopSummary) -> f64 {
    if l.encounters == 0 {
        f64::NAN
    } else {
        1000.0 * l.nmacs as f64 / l.encounters as f64
    }
}

/// The paper's values of a design (§5.8): NMAC/1000, precision, recall, each mean ± s.e.
pub(crate) fn paper(design: &str) -> Option<[Bar; 3]> {
    let b = |mean, se| Bar { mean, se };
    match design {
        "baseline" => Some([b(504.0, 9.6), b(0.78, 0.04), b(0.38, 0.03)]),
        "risk loss" => Some([b(443.0, 6.2), b(0.82, 0.03), b(0.37, 0.02)]),
        "risk data" => Some([b(337.0, 17.0), b(0.77, 0.01), b(0.39, 0.01)]),
        "both" => Some([b(317.0, 8.3), b(0.79, 0.01), b(0.39, 0.01)]),
        _ => None,
    }
}

/// One design: its trials aggregated.
pub(crate) struct Design {
    pub(crate) key: DesignKey,
    pub(crate) name: String,
    pub(crate) trials: Vec<usize>,
    pub(crate) nmacs: Bar,
    pub(crate) precision: Bar,
    pub(crate) recall: Bar,
    pub(crate) encounters: usize,
    pub(crate) detection: Option<DetectionStats>,
    pub(crate) persistence: RangeBin,
    pub(crate) paper: Option<[Bar; 3]>,
    /// Against the baseline on the same encounters, pooled over paired trials.
    pub(crate) paired: Option<Discordant>,
    /// Every step's risk of its models, pooled.
    pub(crate) risk_cdf: Option<RiskCdf>,
}

/// A reference perception's closed loop.
pub(crate) struct ReferenceRun {
    /// The instances that flew its blocks.
    pub(crate) instances: Vec<String>,
    pub(crate) reference: Reference,
    pub(crate) summary: LoopSummary,
}

/// The spec's value for a reference (§5.9) and the band a 1000-encounter run should hit.
pub(crate) fn expected(r: Reference) -> (&'static str, (f64, f64)) {
    match r {
        Reference::None => ("985", (975.0, 995.0)),
        Reference::Perfect => ("0", (0.0, 0.0)),
        Reference::Bernoulli => ("260, 255, 279 (3 seeds)", (245.0, 295.0)),
    }
}

/// Input `error_model`.
pub const ERROR_MODEL: InputDecl = InputDecl::one(
    "error_model",
    "a `daa.error_model` refit, drawn beside the authors' p_detect",
)
.optional()
.from(&["daa.error_model"]);
/// Input `examples`.
pub const EXAMPLES: InputDecl =
    InputDecl::one("examples", "a `daa.dataset` to draw example frames from")
        .optional()
        .from(&["daa.dataset"]);
/// Input `loops`.
pub const LOOPS: InputDecl = InputDecl::many("loops", "`daa.simulate` of every model")
    .optional()
    .from(&["daa.simulate"]);
/// Input `model`.
pub const MODEL: InputDecl = InputDecl::many(
    "model",
    "`daa.train` results: the first one's boxes are drawn on the examples",
)
.optional()
.from(&["daa.train"]);
/// Input `references`.
pub const REFERENCES: InputDecl =
    InputDecl::many("references", "`daa.simulate` with reference perceptions")
        .optional()
        .from(&["daa.simulate"]);
/// Input `scores`.
pub const SCORES: InputDecl = InputDecl::many("scores", "`daa.precision_recall` of every model")
    .optional()
    .from(&["daa.precision_recall"]);
/// Input `world`.
pub const WORLD: InputDecl = InputDecl::one("world", "the `daa.world` of the example frames")
    .optional()
    .from(&["daa.world"]);

impl Stage for Report {
    const KIND: &'static str = "daa.report";
    const VERSION: u32 = 2;
    const DOC: &'static str =
        "NMACs, precision/recall and detection by range per DAA design, with the paper's values";
    const INPUTS: &'static [InputDecl] = &[
        SCORES,
        LOOPS,
        REFERENCES,
        WORLD,
        EXAMPLES,
        MODEL,
        ERROR_MODEL,
    ];
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        let [lo, hi] = self.persistence_band;
        let mut out: Vec<ParamIssue> = params::non_negative("persistence_band", lo)
            .into_iter()
            .collect();
        if hi <= lo {
            out.push(ParamIssue::new(
                "persistence_band",
                format!("must be [low, high] with low < high, got [{lo}, {hi}]"),
            ));
        }
        out
    }
}

impl Report {
    /// Builds it with the detector `models` loads (`pipe-worker` gives libtorch's).
    pub fn run_with(&self, ctx: &mut StageContext<'_>, models: &dyn Models) -> anyhow::Result<()> {
        let trials = read_trials(ctx)?;
        let references = read_references(ctx)?;
        anyhow::ensure!(
            !trials.is_empty() || !references.is_empty(),
            "bind at least one of the inputs `scores`, `loops`, `references`"
        );
        let mut designs = designs(&trials, self.persistence_band)?;
        let pairs = pairings(&trials, &designs);
        for p in &pairs {
            designs[p.design]
                .paired
                .get_or_insert_with(Discordant::default)
                .add(p.discordant);
        }
        let out = ctx.out_dir().to_path_buf();
        write_designs(&out, &designs)?;
        write_paired(&out, &trials, &designs, &pairs)?;
        write_outcome_figures(&out, &designs)?;
        write_risk_cdf(&out, &designs, &references)?;
        let refit = match ctx.optional_input(ERROR_MODEL.name)? {
            Some(dir) => {
                let f = FittedErrorModel::read(dir)?;
                write_comparison(&out, &f.model)?;
                Some((ctx.input_artifact(ERROR_MODEL.name)?.instance.clone(), f))
            }
            None => None,
        };
        write_trials(&out, &trials)?;
        write_references(&out, &references)?;
        let bernoulli = pooled(
            references
                .iter()
                .filter(|r| r.reference == Reference::Bernoulli)
                .map(|r| &r.summary.detection),
        )?;
        write_detection_range(&out, &designs, bernoulli.as_ref())?;
        let examples = self.write_examples(ctx, models)?;
        let doc = document(&Contents {
            trials: &trials,
            designs: &designs,
            pairs: &pairs,
            references: &references,
            bernoulli: bernoulli.as_ref(),
            band: self.persistence_band,
            examples,
            refit: refit.as_ref(),
        });
        std::fs::write(out.join("README.md"), doc.markdown())?;
        std::fs::write(out.join("index.html"), doc.html())?;
        ctx.log(&format!(
            "{} models in {} designs, {} reference runs",
            trials.len(),
            designs.len(),
            references.len()
        ))
    }
}

fn read_trials(ctx: &StageContext<'_>) -> anyhow::Result<Vec<Trial>> {
    let mut by_model: BTreeMap<String, Trial> = BTreeMap::new();
    let bound = |n: &str| ctx.input_names().any(|b| b == n);
    if bound("scores") {
        for a in ctx.inputs(SCORES.name)? {
            let s = Scores::read(&a.dir)?;
            let t = by_model
                .entry(s.model.fingerprint.clone())
                .or_insert_with(|| Trial {
                    model: s.model.clone(),
                    scores: None,
                    closed_loop: None,
                    flown: Vec::new(),
                });
            anyhow::ensure!(
                t.scores.is_none(),
                "input `scores` holds two scores of model `{}`",
                s.model.instance
            );
            t.scores = Some((a.instance.clone(), s));
        }
    }
    if bound("loops") {
        for a in ctx.inputs(LOOPS.name)? {
            let l = LoopSummary::read(&a.dir)?;
            let Looker::Model(m) = &l.perception else {
                anyhow::bail!(
                    "input `loops` gathers `{}`, which flew a reference perception: bind it as `references`",
                    a.instance
                );
            };
            let t = by_model
                .entry(m.fingerprint.clone())
                .or_insert_with(|| Trial {
                    model: m.clone(),
                    scores: None,
                    closed_loop: None,
                    flown: Vec::new(),
                });
            t.flown.push((l.first_encounter, l.encounters));
            match &mut t.closed_loop {
                None => t.closed_loop = Some((vec![a.instance.clone()], l)),
                Some((names, pooled)) => {
                    pooled.merge(&l).map_err(|e| {
                        anyhow::anyhow!(
                            "input `loops`: `{}` of model `{}`: {e}",
                            a.instance,
                            m.instance
                        )
                    })?;
                    names.push(a.instance.clone());
                }
            }
        }
    }
    let mut trials: Vec<Trial> = by_model.into_values().collect();
    trials.sort_by(|a, b| a.model.instance.cmp(&b.model.instance));
    Ok(trials)
}

fn read_references(ctx: &StageContext<'_>) -> anyhow::Result<Vec<ReferenceRun>> {
    if !ctx.input_names().any(|n| n == REFERENCES.name) {
        return Ok(Vec::new());
    }
    let mut runs: Vec<ReferenceRun> = Vec::new();
    for a in ctx.inputs(REFERENCES.name)? {
        let summary = LoopSummary::read(&a.dir)?;
        let Looker::Reference { reference } = summary.perception else {
            anyhow::bail!(
                "input `references` gathers `{}`, which flew a trained model: bind it as `loops`",
                a.instance
            );
        };
        match runs
            .iter_mut()
            .find(|r| r.summary.flyer() == summary.flyer())
        {
            Some(r) => {
                r.summary
                    .merge(&summary)
                    .map_err(|e| anyhow::anyhow!("input `references`: `{}`: {e}", a.instance))?;
                r.instances.push(a.instance.clone());
            }
            None => runs.push(ReferenceRun {
                instances: vec![a.instance.clone()],
                reference,
                summary,
            }),
        }
    }
    runs.sort_by_key(|r| (r.reference as u8, r.summary.detect_seed));
    Ok(runs)
}

/// Sums detection statistics; `None` when there are none.
fn pooled<'a>(
    stats: impl Iterator<Item = &'a DetectionStats>,
) -> anyhow::Result<Option<DetectionStats>> {
    let mut sum: Option<DetectionStats> = None;
    for s in stats {
        match &mut sum {
            None => sum = Some(s.clone()),
            Some(acc) => acc.add(s)?,
        }
    }
    Ok(sum)
}

fn designs(trials: &[Trial], band: [f64; 2]) -> anyhow::Result<Vec<Design>> {
    let mut names: Vec<DesignKey> = trials.iter().map(|t| t.model.info.design()).collect();
    names.sort_by_key(DesignKey::order);
    names.dedup();
    names
        .into_iter()
        .map(|key| {
            let ids: Vec<usize> = (0..trials.len())
                .filter(|&i| trials[i].model.info.design() == key)
                .collect();
            let of = |f: &dyn Fn(&Trial) -> Option<f64>| {
                Bar::of_samples(
                    &ids.iter()
                        .filter_map(|&i| f(&trials[i]))
                        .collect::<Vec<_>>(),
                )
            };
            let detection = pooled(
                ids.iter()
                    .filter_map(|&i| trials[i].closed_loop.as_ref().map(|(_, l)| &l.detection)),
            )?;
            let mut risk_cdf: Option<RiskCdf> = None;
            for &i in &ids {
                if let Some((_, l)) = &trials[i].closed_loop
                    && let Some(c) = &l.risk_cdf
                {
                    risk_cdf.get_or_insert_with(RiskCdf::default).add(c);
                }
            }
            Ok(Design {
                key,
                name: key.name(),
                paired: None,
                risk_cdf,
                nmacs: of(&Trial::nmac_rate),
                precision: of(&|t| t.scores.as_ref().map(|(_, s)| s.precision)),
                recall: of(&|t| t.scores.as_ref().map(|(_, s)| s.recall)),
                encounters: ids
                    .iter()
                    .filter_map(|&i| trials[i].closed_loop.as_ref().map(|(_, l)| l.encounters))
                    .sum(),
                persistence: detection
                    .as_ref()
                    .map(|d| d.within(band[0], band[1]))
                    .unwrap_or_default(),
                detection,
                paper: paper(key.kind),
                trials: ids,
            })
        })
        .collect()
}

fn num(v: impl Iterator<Item = f64>) -> Values {
    Values::Num(v.collect())
}

fn text(v: impl Iterator<Item = String>) -> Values {
    Values::Text(v.collect())
}

fn write_designs(out: &std::path::Path, designs: &[Design]) -> anyhow::Result<()> {
    let nan = Bar {
        mean: f64::NAN,
        se: f64::NAN,
    };
    let paper = |d: &Design, k: usize| d.paper.map_or(nan, |p| p[k]);
    let mut cols: Vec<(String, Values)> = vec![
        (
            "design".into(),
            text(designs.iter().map(|d| d.name.clone())),
        ),
        (
            "kind".into(),
            text(designs.iter().map(|d| d.key.kind.to_string())),
        ),
        ("lambda".into(), num(designs.iter().map(|d| d.key.lambda))),
        (
            "trials".into(),
            num(designs.iter().map(|d| d.trials.len() as f64)),
        ),
        (
            "encounters".into(),
            num(designs.iter().map(|d| d.encounters as f64)),
        ),
    ];
    for (k, name, f) in [
        (
            0,
            "nmac_per_1000",
            (|d: &Design| d.nmacs) as fn(&Design) -> Bar,
        ),
        (1, "precision", |d| d.precision),
        (2, "recall", |d| d.recall),
    ] {
        cols.push((
            format!("{name}_mean"),
            num(designs.iter().map(|d| f(d).mean)),
        ));
        cols.push((format!("{name}_se"), num(designs.iter().map(|d| f(d).se))));
        cols.push((
            format!("{name}_paper_mean"),
            num(designs.iter().map(|d| paper(d, k).mean)),
        ));
        cols.push((
            format!("{name}_paper_se"),
            num(designs.iter().map(|d| paper(d, k).se)),
        ));
    }
    cols.push((
        "p_detected_after_detected".into(),
        num(designs.iter().map(|d| d.persistence.after_detection())),
    ));
    cols.push((
        "p_detected_after_missed".into(),
        num(designs.iter().map(|d| d.persistence.after_miss())),
    ));
    cols.push((
        "detection_rate_in_band".into(),
        num(designs.iter().map(|d| d.persistence.rate())),
    ));
    let paired = |f: fn(&Discordant) -> f64| {
        num(designs
            .iter()
            .map(move |d| d.paired.as_ref().map_or(f64::NAN, f)))
    };
    cols.push(("paired_encounters".into(), paired(|p| p.common as f64)));
    cols.push(("saved_vs_baseline".into(), paired(|p| p.saved as f64)));
    cols.push(("lost_vs_baseline".into(), paired(|p| p.lost as f64)));
    cols.push(("sign_test_p".into(), paired(Discordant::p_value)));
    write_columns(out, "designs", cols)
}

fn write_trials(out: &std::path::Path, trials: &[Trial]) -> anyhow::Result<()> {
    let opt = |v: Option<f64>| v.unwrap_or(f64::NAN);
    fn loop_of(t: &Trial) -> Option<&LoopSummary> {
        t.closed_loop.as_ref().map(|(_, l)| l)
    }
    let cols: Vec<(&str, Values)> = vec![
        (
            "design",
            text(trials.iter().map(|t| t.model.info.design().name())),
        ),
        (
            "model",
            text(trials.iter().map(|t| t.model.instance.clone())),
        ),
        (
            "model_fingerprint",
            text(trials.iter().map(|t| t.model.fingerprint.clone())),
        ),
        (
            "data_seed",
            num(trials.iter().map(|t| t.model.info.data.seed as f64)),
        ),
        (
            "data_size",
            num(trials.iter().map(|t| t.model.info.data.size as f64)),
        ),
        (
            "data_sampler",
            text(
                trials
                    .iter()
                    .map(|t| t.model.info.data.sampler.name().to_string()),
            ),
        ),
        (
            "train_seed",
            num(trials.iter().map(|t| t.model.info.params.seed as f64)),
        ),
        (
            "lambda",
            num(trials.iter().map(|t| t.model.info.params.lambda)),
        ),
        (
            "precision",
            num(trials
                .iter()
                .map(|t| opt(t.scores.as_ref().map(|(_, s)| s.precision)))),
        ),
        (
            "recall",
            num(trials
                .iter()
                .map(|t| opt(t.scores.as_ref().map(|(_, s)| s.recall)))),
        ),
        (
            "nmac_per_1000",
            num(trials.iter().map(|t| opt(t.nmac_rate()))),
        ),
        (
            "encounters",
            num(trials
                .iter()
                .map(|t| opt(loop_of(t).map(|l| l.encounters as f64)))),
        ),
        (
            "median_first_detection_m",
            num(trials
                .iter()
                .map(|t| opt(loop_of(t).and_then(|l| l.median_first_detection)))),
        ),
        (
            "scores_instance",
            text(trials.iter().map(|t| {
                t.scores
                    .as_ref()
                    .map(|(i, _)| i.clone())
                    .unwrap_or_default()
            })),
        ),
        (
            "loop_instance",
            text(trials.iter().map(|t| {
                t.closed_loop
                    .as_ref()
                    .map(|(i, _)| i.join(" "))
                    .unwrap_or_default()
            })),
        ),
    ];
    write_columns(out, "trials", cols)
}

fn write_references(out: &std::path::Path, refs: &[ReferenceRun]) -> anyhow::Result<()> {
    let cols: Vec<(&str, Values)> = vec![
        (
            "reference",
            text(refs.iter().map(|r| reference_name(r.reference).to_string())),
        ),
        (
            "detect_seed",
            num(refs.iter().map(|r| r.summary.detect_seed as f64)),
        ),
        ("nmacs", num(refs.iter().map(|r| r.summary.nmacs as f64))),
        (
            "encounters",
            num(refs.iter().map(|r| r.summary.encounters as f64)),
        ),
        (
            "nmac_per_1000",
            num(refs.iter().map(|r| per_1000(&r.summary))),
        ),
        (
            "spec",
            text(refs.iter().map(|r| expected(r.reference).0.to_string())),
        ),
        (
            "instances",
            text(refs.iter().map(|r| r.instances.join(" "))),
        ),
    ];
    write_columns(out, "references", cols)
}

pub(crate) fn reference_name(r: Reference) -> &'static str {
    match r {
        Reference::None => "no alerts",
        Reference::Perfect => "perfect perception",
        Reference::Bernoulli => "i.i.d. Bernoulli p_detect",
    }
}

/// The detection rate of every design (and the Bernoulli reference) per range bin.
fn write_detection_range(
    out: &std::path::Path,
    designs: &[Design],
    bernoulli: Option<&DetectionStats>,
) -> anyhow::Result<()> {
    let mut rows: Vec<(String, f64, RangeBin)> = Vec::new();
    let named: Vec<(String, &DetectionStats)> = designs
        .iter()
        .filter_map(|d| d.detection.as_ref().map(|s| (d.name.clone(), s)))
        .chain(bernoulli.map(|b| (reference_name(Reference::Bernoulli).to_string(), b)))
        .collect();
    for (name, s) in &named {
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
    )?;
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
            legend_below: false,
        },
    )
}

impl Report {
    /// `examples.png` from the bound validation set: frames with sensor noise as the
    /// scores saw them, true boxes white, the bound model's boxes black. Returns the
    /// description of what was drawn, or `None` when no examples were bound.
    fn write_examples(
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
                .map(|(i, im)| with_noise(&render(&world, &im.view()), p.sigma, 1, i as u64))
                .collect()
        })?;
        let model = if ctx.input_names().any(|n| n == MODEL.name) {
            ctx.inputs(MODEL.name)?.first()
        } else {
            None
        };
        let boxes = match model {
            Some(m) => {
                let model = models.load(&m.dir.join(MODEL_FILE), Where::Cpu, ctx.threads())?;
                let grid = OutputGrid::of_frame(p.width, p.height, STRIDE as usize);
                let maps = model.output_maps(&frames, p.height as i64, p.width as i64)?;
                Some(
                    maps.iter()
                        .map(|m| decode(m, &grid, CONFIDENCE))
                        .collect::<Vec<_>>(),
                )
            }
            None => None,
        };
        let mut panels_px: Vec<Vec<f64>> = Vec::new();
        let mut titles = Vec::new();
        for (i, (im, f)) in shown.iter().zip(&frames).enumerate() {
            let mut px: Vec<f64> = f.iter().map(|&v| f64::from(v)).collect();
            let l = im.label();
            if l.forward > 0.0 {
                let c = box_corners(&world, (l.xc, l.yc, l.width, l.height), 2.0);
                outline_box(&mut px, p.width, c, 1.0);
            }
            let found = boxes.as_ref().map_or(0, |b| b[i].len());
            if let Some(b) = &boxes {
                for d in &b[i] {
                    let c = box_corners(&world, (d.xc, d.yc, d.width, d.height), 1.0);
                    outline_box(&mut px, p.width, c, 0.0);
                }
            }
            titles.push(if boxes.is_some() {
                format!("{:.0} m, {found} box(es)", l.range)
            } else {
                format!("{:.0} m", l.range)
            });
            panels_px.push(px);
        }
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
            p.sigma,
            match model {
                Some(m) => format!(
                    ", the boxes of model `{}` at confidence {CONFIDENCE} in black",
                    m.instance
                ),
                None => String::new(),
            }
        )))
    }
}

/// One trial of a design beside the baseline trial with the same init seed.
pub(crate) struct Pairing {
    pub(crate) design: usize,
    pub(crate) trial: usize,
    pub(crate) baseline: usize,
    pub(crate) discordant: Discordant,
}

/// The encounters a trial flew.
fn flown(t: &Trial) -> std::collections::BTreeSet<usize> {
    t.flown.iter().flat_map(|&(a, n)| a..a + n).collect()
}

/// Pairs every non-baseline trial with the baseline trial of its init seed, over the
/// encounters both flew with the same encounter, noise and detector seeds.
fn pairings(trials: &[Trial], designs: &[Design]) -> Vec<Pairing> {
    let Some(base) = designs.iter().find(|d| d.key.kind == "baseline") else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (di, d) in designs.iter().enumerate() {
        if d.key.kind == "baseline" {
            continue;
        }
        for &ti in &d.trials {
            let t = &trials[ti];
            let Some(bi) = base
                .trials
                .iter()
                .copied()
                .find(|&b| trials[b].model.info.params.seed == t.model.info.params.seed)
            else {
                continue;
            };
            let (Some((_, a)), Some((_, b))) = (&trials[bi].closed_loop, &t.closed_loop) else {
                continue;
            };
            if (a.encounter_seed, a.noise_seed, a.detect_seed)
                != (b.encounter_seed, b.noise_seed, b.detect_seed)
            {
                continue;
            }
            let common: Vec<usize> = flown(&trials[bi])
                .intersection(&flown(t))
                .copied()
                .collect();
            let flags = |l: &LoopSummary| {
                let set: std::collections::BTreeSet<usize> =
                    l.nmac_encounters.iter().copied().collect();
                common
                    .iter()
                    .map(|e| set.contains(e))
                    .collect::<Vec<bool>>()
            };
            out.push(Pairing {
                design: di,
                trial: ti,
                baseline: bi,
                discordant: Discordant::of(&flags(a), &flags(b)),
            });
        }
    }
    out
}

/// `paired.{csv,parquet}`: one row per paired trial, then one pooled row per design.
fn write_paired(
    out: &std::path::Path,
    trials: &[Trial],
    designs: &[Design],
    pairs: &[Pairing],
) -> anyhow::Result<()> {
    let mut rows: Vec<(String, String, String, Discordant)> = pairs
        .iter()
        .map(|p| {
            (
                designs[p.design].name.clone(),
                trials[p.trial].model.instance.clone(),
                trials[p.baseline].model.instance.clone(),
                p.discordant,
            )
        })
        .collect();
    for d in designs {
        if let Some(p) = d.paired {
            rows.push((d.name.clone(), "all".into(), "all".into(), p));
        }
    }
    write_columns(
        out,
        "paired",
        vec![
            ("design", text(rows.iter().map(|r| r.0.clone()))),
            ("model", text(rows.iter().map(|r| r.1.clone()))),
            ("baseline_model", text(rows.iter().map(|r| r.2.clone()))),
            ("encounters", num(rows.iter().map(|r| r.3.common as f64))),
            ("saved", num(rows.iter().map(|r| r.3.saved as f64))),
            ("lost", num(rows.iter().map(|r| r.3.lost as f64))),
            ("sign_test_p", num(rows.iter().map(|r| r.3.p_value()))),
        ],
    )
}

/// `nmacs.{png,svg}` and `precision_recall.{png,svg}`: ours beside the paper's, per design.
fn write_outcome_figures(out: &std::path::Path, designs: &[Design]) -> anyhow::Result<()> {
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
            series: ("this run (mean ± s.e. over trials)", "paper"),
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
            series: ("this run", "paper"),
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
fn write_risk_cdf(
    out: &std::path::Path,
    designs: &[Design],
    references: &[ReferenceRun],
) -> anyhow::Result<()> {
    // (name, drawn as a reference, palette index, fractions)
    let mut named: Vec<(String, bool, usize, Vec<f64>)> = Vec::new();
    for (k, d) in designs.iter().enumerate() {
        if let Some(c) = &d.risk_cdf {
            named.push((d.name.clone(), false, k, c.fractions(false)));
            named.push((
                format!("{}: detection flags", d.name),
                true,
                k,
                c.fractions(true),
            ));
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
            let k = designs.len() + named.len();
            named.push((reference_name(r).to_string(), true, k, c.fractions(false)));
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
            legend_below: true,
        },
    )
}
