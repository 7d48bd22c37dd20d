//! Stage kind `daa.world`: the synthetic camera's world — what it renders (`scene`), its
//! sensor (`sensor`) and the world seed — one typed set with defaults, so every knob is
//! visible and swept in the YAML of the stage that owns it. Writes `world.json`; consumers
//! build the textures from it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::engine::{ParamIssue, Run, Stage, StageContext};
use crate::stages::json_file::JsonArtifact;
use crate::systems::daa::sensor::Sensor;
use crate::systems::daa::world::{World, WorldParams};

/// Params of `daa.world`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorldStage {
    /// The seed of the terrain and cloud textures.
    pub seed: u64,
    /// What the camera renders: image size, sky, terrain, clouds, the intruder's shades
    /// (every field has a default).
    #[serde(default)]
    pub scene: WorldParams,
    /// The camera's sensor (its noise σ; default 0.01).
    #[serde(default)]
    pub sensor: Sensor,
}

impl JsonArtifact for WorldStage {
    const FILE: &'static str = "world.json";
}

impl WorldStage {
    /// Reads what a `daa.world` stage wrote and builds its textures.
    pub fn build(dir: &Path) -> anyhow::Result<World> {
        let w = WorldStage::read(dir)?;
        Ok(World::new(&w.scene, w.seed).with_sensor(w.sensor))
    }
}

impl Stage for WorldStage {
    const KIND: &'static str = "daa.world";
    const VERSION: u32 = 2;
    const DOC: &'static str = "the synthetic camera's world: renderer parameters and seed";

    fn validate(&self) -> Vec<ParamIssue> {
        let scene = self.scene.problems().into_iter();
        let scene = scene.map(|(name, why)| ParamIssue::new(format!("scene.{name}"), why));
        let sensor = self.sensor.problems().into_iter();
        let sensor = sensor.map(|(name, why)| ParamIssue::new(format!("sensor.{name}"), why));
        scene.chain(sensor).collect()
    }
}

impl Run for WorldStage {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        self.write(ctx.out_dir())
    }
}
