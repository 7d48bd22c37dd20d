//! Stage kind `daa.report`: the DAA results of a pipeline run. Each trained model's
//! precision/recall and closed loop are paired by the model's fingerprint; models are
//! grouped into designs, and each design gets NMACs per 1000 encounters, precision and
//! recall as mean ± standard error over its trials beside the paper's values, with how its
//! detections depended on range and on the step before. The reference perceptions are
//! listed with the spec's values. Writes `designs`, `trials`, `references` and
//! `detection_range` tables (CSV + Parquet), `detection_range.{png,svg}`, `examples.png`
//! (validation frames, true boxes white, the detector's boxes black), `README.md` and
//! `index.html`; the text is in `report_document.rs`.

mod document;
mod figures;
mod model;
mod provenance;
mod read;
mod tables;

use crate::engine::{InputDecl, ParamIssue, Stage, StageContext};
use crate::stages::daa::error_model::{FittedErrorModel, write_comparison};
use crate::stages::daa::inference::Models;
use crate::stages::daa::report::document::{Contents, document};
use crate::stages::daa::simulate::Reference;
use crate::stages::json_file::JsonArtifact as _;
use crate::stages::params;
use figures::*;
use read::*;
use serde::{Deserialize, Serialize};
use tables::*;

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
    const VERSION: u32 = 4;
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
            let (pooled, test) = designs[p.design]
                .paired
                .get_or_insert_with(Default::default);
            pooled.add(p.discordant());
            test.add(&p.encounters, &p.baseline_nmac, &p.design_nmac);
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
