//! Stage kind `daa.world`: the synthetic camera's world (renderer parameters and the world
//! seed), one typed set with defaults, so every knob is visible and swept in the YAML of the
//! stage that owns it. Writes `world.json`; consumers build the textures from it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::engine::{ParamIssue, Run, Stage, StageContext};
use crate::stages::json_file::JsonArtifact;
use crate::systems::daa::world::{World, WorldParams};

/// Params of `daa.world`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorldStage {
    /// The seed of the terrain and cloud textures.
    pub seed: u64,
    /// The renderer's parameters (every field has a default).
    #[serde(default)]
    pub params: WorldParams,
}

impl JsonArtifact for WorldStage {
    const FILE: &'static str = "world.json";
}

impl WorldStage {
    /// Reads what a `daa.world` stage wrote and builds its textures.
    pub fn build(dir: &Path) -> anyhow::Result<World> {
        let w = WorldStage::read(dir)?;
        Ok(World::new(&w.params, w.seed))
    }
}

impl Stage for WorldStage {
    const KIND: &'static str = "daa.world";
    const VERSION: u32 = 1;
    const DOC: &'static str = "the synthetic camera's world: renderer parameters and seed";

    fn validate(&self) -> Vec<ParamIssue> {
        self.params
            .problems()
            .into_iter()
            .map(|(name, why)| ParamIssue::new(format!("params.{name}"), why))
            .collect()
    }
}

impl Run for WorldStage {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        self.write(ctx.out_dir())
    }
}
