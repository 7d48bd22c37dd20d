//! Stage kind `daa.risk_labels`: the (ρ(detected), ρ(missed)) pair of every image of a
//! `daa.dataset` (§3.10), from the design tables: one (ḣ, a_prev) draw per image as the
//! authors' code does (`latent: draw`), or the marginal of the paper's text
//! (`latent: marginal`). Writes `risk_labels.json` and `risk_labels.{csv,parquet}`.

use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::report::table::write_table;
use crate::stages::daa::artifacts::DataInfo;
use crate::stages::daa::dataset::ImageSet;
use crate::stages::daa::design_risk::{self, DesignRisk, design_hmax, is_design_hmax};
use crate::stages::json_file::JsonArtifact;
use crate::stages::params;
use crate::systems::daa::risk_labels::{Latent, RiskLabel, label};

/// Params of `daa.risk_labels`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RiskLabels {
    /// Seeds the design-time speeds and heading and the latent draws.
    #[serde(default = "one")]
    pub seed: u64,
    /// `draw` (the code) or `marginal` (the paper).
    #[serde(default)]
    pub latent: Latent,
    /// The hmax the bound tables must be solved for.
    #[serde(default = "design_hmax", skip_serializing_if = "is_design_hmax")]
    pub hmax: f64,
}

fn one() -> u64 {
    1
}

/// `risk_labels.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RiskLabelSet {
    pub data: DataInfo,
    pub latent: Latent,
    pub(crate) hmax: f64,
    pub(crate) seed: u64,
    pub labels: Vec<RiskLabel>,
}

impl JsonArtifact for RiskLabelSet {
    const FILE: &'static str = "risk_labels.json";
}

impl RiskLabelSet {
    /// The (detected, missed) pairs as the detector's loss takes them.
    #[expect(clippy::cast_possible_truncation, reason = "the loss runs in f32")]
    pub fn pairs(&self) -> Vec<[f32; 2]> {
        self.labels
            .iter()
            .map(|l| [l.detected as f32, l.missed as f32])
            .collect()
    }
}

/// Input `data`.
pub const DATA: InputDecl = InputDecl::one("data", "a `daa.dataset`").from(&["daa.dataset"]);

impl Stage for RiskLabels {
    const KIND: &'static str = "daa.risk_labels";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "labels each image of a DAA data set with ρ(detected), ρ(missed) from the design tables";
    const INPUTS: &'static [InputDecl] = &[
        DATA,
        design_risk::CONTROLLER,
        design_risk::TABLES,
        design_risk::WEIGHTS,
    ];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([params::positive("hmax", self.hmax)])
    }
}

impl Run for RiskLabels {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let risk = DesignRisk::load(ctx, self.hmax)?;
        let set = ImageSet::read(ctx.input(DATA.name)?)?;
        let marginal = risk.marginal();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let labels: Vec<RiskLabel> = set
            .images
            .iter()
            .map(|im| label(&marginal, &im.geometry, self.latent, &mut rng))
            .collect();
        let col = |f: fn(&RiskLabel) -> f64| labels.iter().map(f).collect();
        write_table(
            ctx.out_dir(),
            "risk_labels",
            vec![
                ("h", col(|l| l.h)),
                ("tau", col(|l| l.tau)),
                ("dh", col(|l| l.dh)),
                ("a_prev", col(|l| l.a_prev)),
                ("detected", col(|l| l.detected)),
                ("missed", col(|l| l.missed)),
            ],
        )?;
        let risky = labels
            .iter()
            .filter(|l| l.missed - l.detected > 1.0)
            .count();
        ctx.log(&format!(
            "{} labels, {risky} with ρ(missed) − ρ(detected) > 1",
            labels.len()
        ))?;
        RiskLabelSet {
            data: set.info(),
            latent: self.latent,
            hmax: risk.hmax,
            seed: self.seed,
            labels,
        }
        .write(ctx.out_dir())
    }
}
