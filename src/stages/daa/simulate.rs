//! Stage kind `daa.simulate`: flies an encounter set in closed loop (§5.4) under the
//! evaluation controller, with a trained detector looking through the world's camera when a
//! `model` (and its `world`) is bound, else with a reference perception: `none` (no alerts),
//! `perfect`, or `bernoulli` (i.i.d. detections from the §3.7 error model). Writes the NMAC
//! count (`summary.json`) and one row per encounter (`outcomes.{csv,parquet}`).

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, Stage, StageContext};
use crate::learn::detector::Detector;
use crate::learn::threads::use_threads;
use crate::report::table::write_table;
use crate::stages::daa::encounters::EncounterSet;
use crate::stages::daa::load_policy;
use crate::stages::daa::model_perception::ModelPerception;
use crate::stages::daa::world::WorldStage;
use crate::stages::json_file::write_json;
use crate::systems::daa::closed_loop::{Bernoulli, NoAlerts, Perception, Perfect, simulate};

/// Which reference perception.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reference {
    /// The controller never alerts.
    None,
    /// Always detected.
    Perfect,
    /// Bernoulli(p_detect(|h|, min(τ, 40))) per frame.
    Bernoulli,
}

/// Params of `daa.simulate`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulate {
    /// The reference perception (used when no `model` is bound).
    pub reference: Reference,
    /// Seed of the vertical noise (stream e for encounter e), common to every perception.
    #[serde(default = "one")]
    pub noise_seed: u64,
    /// Seed of the Bernoulli detections, or of a model's per-encounter shades and per-frame
    /// sensor noise (streams per encounter and step).
    #[serde(default = "one")]
    pub detect_seed: u64,
}

fn one() -> u64 {
    1
}

/// What the run found.
#[derive(Debug, Serialize)]
struct Summary {
    reference: Reference,
    encounters: usize,
    nmacs: usize,
    perceived_frames: usize,
    noise_seed: u64,
    detect_seed: u64,
    encounter_seed: u64,
}

impl Stage for Simulate {
    const KIND: &'static str = "daa.simulate";
    const VERSION: u32 = 1;
    const DOC: &'static str = "flies the encounters in closed loop with a reference perception";
    const INPUTS: &'static [InputDecl] = &[
        InputDecl::one("encounters", "a `daa.encounters` set"),
        InputDecl::one("controller", "the evaluation `daa.controller` (hmax 500)"),
        InputDecl::one("model", "a `daa.train` detector: replaces the reference").optional(),
        InputDecl::one(
            "world",
            "the `daa.world` the detector looks through (with `model`)",
        )
        .optional(),
    ];

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let set = EncounterSet::read(ctx.input("encounters")?)?;
        let policy =
            load_policy(ctx.input("controller")?).context("failed to read the controller")?;
        let encounters = set.encounters();
        let outcomes = match ctx.optional_input("model")? {
            Some(dir) => {
                let world_dir = ctx
                    .optional_input("world")?
                    .context("input `world` must be bound with `model`")?;
                let world = WorldStage::build(world_dir)?;
                let model = Detector::load(&dir.join("model.safetensors"), tch::Device::Cpu)?;
                use_threads(ctx.threads());
                let pool = ctx.pool()?;
                let mut perception = ModelPerception {
                    world: &world,
                    model: &model,
                    seed: self.detect_seed,
                    pool: &pool,
                };
                simulate(&encounters, 0, &policy, &mut perception, self.noise_seed)
            }
            None => {
                let mut perception: Box<dyn Perception> = match self.reference {
                    Reference::None => Box::new(NoAlerts),
                    Reference::Perfect => Box::new(Perfect),
                    Reference::Bernoulli => Box::new(Bernoulli {
                        seed: self.detect_seed,
                    }),
                };
                simulate(
                    &encounters,
                    0,
                    &policy,
                    perception.as_mut(),
                    self.noise_seed,
                )
            }
        };
        let count = |f: fn(&bool) -> bool, v: &[bool]| v.iter().filter(|b| f(b)).count() as f64;
        write_table(
            ctx.out_dir(),
            "outcomes",
            vec![
                ("encounter", (0..outcomes.len()).map(|e| e as f64).collect()),
                (
                    "nmac",
                    outcomes
                        .iter()
                        .map(|o| f64::from(u8::from(o.nmac)))
                        .collect(),
                ),
                (
                    "alerts",
                    outcomes
                        .iter()
                        .map(|o| o.actions.iter().filter(|&&a| a != 0.0).count() as f64)
                        .collect(),
                ),
                (
                    "perceived",
                    outcomes
                        .iter()
                        .map(|o| count(|b| *b, &o.perceived))
                        .collect(),
                ),
                (
                    "detected",
                    outcomes
                        .iter()
                        .map(|o| count(|b| *b, &o.detected))
                        .collect(),
                ),
            ],
        )?;
        write_json(
            ctx.out_dir(),
            "summary.json",
            &Summary {
                reference: self.reference,
                encounters: outcomes.len(),
                nmacs: outcomes.iter().filter(|o| o.nmac).count(),
                perceived_frames: outcomes
                    .iter()
                    .map(|o| o.perceived.iter().filter(|&&p| p).count())
                    .sum(),
                noise_seed: self.noise_seed,
                detect_seed: self.detect_seed,
                encounter_seed: set.seed,
            },
        )
    }
}
