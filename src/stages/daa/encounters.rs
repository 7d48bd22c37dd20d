//! Stage kind `daa.encounters`: one block of the closed loop's encounter set (§5.1–5.3):
//! `count` encounters drawn from stream `block` of one seed, numbered from `block · count`.
//! Block b is always the same encounters, so a matrix over `block` makes the Monte Carlo
//! incremental: more blocks add encounters and leave the flown ones cached. The file
//! `encounters.json` holds each encounter's features and placement (consumers rebuild the
//! tracks); `encounters.{csv,parquet}` list them.

use anyhow::Context as _;
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::engine::{ParamIssue, Run, Stage, StageContext};
use crate::report::table::write_table;
use crate::stages::json_file::JsonArtifact;
use crate::stages::params;
use crate::systems::daa::encounter::{Encounter, Features, Placement, placed, sample_draws};

/// Params of `daa.encounters`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Encounters {
    /// How many encounters (in this block).
    pub count: usize,
    /// The seed they are drawn from.
    pub seed: u64,
    /// Which block (stream of the seed) of `count` encounters.
    #[serde(default, skip_serializing_if = "params::is_default")]
    pub block: u64,
}

/// The artifact: what was drawn, and from what.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct EncounterSet {
    pub(crate) seed: u64,
    /// The number of the first encounter (its noise and perception streams).
    #[serde(default)]
    pub(crate) first: usize,
    pub(crate) draws: Vec<(Features, Placement)>,
}

impl JsonArtifact for EncounterSet {
    const FILE: &'static str = "encounters.json";
}

impl EncounterSet {
    /// The placed encounters.
    pub(crate) fn encounters(&self) -> Vec<Encounter> {
        placed(&self.draws)
    }
}

impl Stage for Encounters {
    const KIND: &'static str = "daa.encounters";
    const VERSION: u32 = 1;
    const DOC: &'static str = "draws one block of the closed loop's straight-line encounters";

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([params::at_least("count", self.count, 1)])
    }
}

impl Run for Encounters {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.block);
        let first = usize::try_from(self.block)
            .ok()
            .and_then(|b| b.checked_mul(self.count))
            .filter(|f| f.checked_add(self.count).is_some())
            .context("param `block` times `count` overflows the encounter numbers")?;
        let set = EncounterSet {
            seed: self.seed,
            first,
            draws: sample_draws(&mut rng, self.count),
        };
        set.write(ctx.out_dir())?;
        let col = |f: fn(&(Features, Placement)) -> f64| set.draws.iter().map(f).collect();
        write_table(
            ctx.out_dir(),
            "encounters",
            vec![
                ("v0", col(|d| d.0.v0)),
                ("v1", col(|d| d.0.v1)),
                ("hmd", col(|d| d.0.hmd)),
                ("vmd", col(|d| d.0.vmd)),
                ("theta_cpa", col(|d| d.0.theta_cpa)),
                ("psi", col(|d| d.1.psi)),
                ("e", col(|d| d.1.e)),
                ("n", col(|d| d.1.n)),
                ("u", col(|d| d.1.u)),
            ],
        )
    }
}
