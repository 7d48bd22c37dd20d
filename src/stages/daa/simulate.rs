//! Stage kind `daa.simulate`: flies an encounter set in closed loop (§5.4) under the
//! evaluation controller, with a trained detector looking through the world's camera when a
//! `model` (and its `world`) is bound, else with a reference perception: `none` (no alerts),
//! `perfect`, or `bernoulli` (i.i.d. detections from the §3.7 error model). Writes the NMAC
//! count, which encounters were NMACs and the detections by range (`summary.json`), one row
//! per encounter (`outcomes.{csv,parquet}`) and one per perceived frame
//! (`frames.{csv,parquet}`). With the evaluation risk tables bound as `tables`, every step's
//! risk (§5.7) too: `steps.{csv,parquet}` and its CDF in the summary. Encounters are numbered
//! as their block numbers them, so a block flies the same noise in any split.

use anyhow::Context as _;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, Stage, StageContext};
use crate::report::table::write_table;
use crate::stages::daa::artifacts::{LoopSummary, MODEL_FILE, ModelRef, PerceptionRef};
use crate::stages::daa::encounters::EncounterSet;
use crate::stages::daa::inference::Models;
use crate::stages::daa::model_perception::ModelPerception;
use crate::stages::daa::train::Device;
use crate::stages::daa::world::WorldStage;
use crate::stages::daa::{load_policy, load_tables};
use crate::stages::json_file::JsonArtifact as _;
use crate::systems::daa::closed_loop::{
    Bernoulli, NoAlerts, Outcome, Perception, Perfect, simulate,
};
use crate::systems::daa::controller::Policy;
use crate::systems::daa::detection_stats::{
    DetectionStats, first_detections, median_first_detection, range_at,
};
use crate::systems::daa::step_risk::{RiskCdf, StepRisk, step_risks};

/// Which reference perception.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Simulate {
    /// The reference perception; leave it out when a `model` is bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<Reference>,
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

/// Input `controller`.
pub const CONTROLLER: InputDecl =
    InputDecl::one("controller", "the evaluation `daa.controller` (hmax 500)")
        .from(&["daa.controller"]);
/// Input `encounters`.
pub const ENCOUNTERS: InputDecl =
    InputDecl::one("encounters", "a `daa.encounters` set").from(&["daa.encounters"]);
/// Input `model`.
pub const MODEL: InputDecl =
    InputDecl::one("model", "a `daa.train` detector: replaces the reference")
        .optional()
        .from(&["daa.train"]);
/// Input `tables`.
pub const TABLES: InputDecl = InputDecl::one(
    "tables",
    "the `daa.risk_solve` of the evaluation controller: each step's risk (§5.7)",
)
.optional()
.from(&["daa.risk_solve"]);
/// Input `world`.
pub const WORLD: InputDecl = InputDecl::one(
    "world",
    "the `daa.world` the detector looks through (with `model`)",
)
.optional()
.from(&["daa.world"]);

impl Stage for Simulate {
    const KIND: &'static str = "daa.simulate";
    const VERSION: u32 = 3;
    const DOC: &'static str = "flies a block of encounters in closed loop with a trained detector or a reference perception";
    const INPUTS: &'static [InputDecl] = &[ENCOUNTERS, CONTROLLER, MODEL, WORLD, TABLES];
}

impl Simulate {
    /// Runs it with the detector `models` loads (`pipe-worker` gives libtorch's).
    pub fn run_with(&self, ctx: &mut StageContext<'_>, models: &dyn Models) -> anyhow::Result<()> {
        let set = EncounterSet::read(ctx.input(ENCOUNTERS.name)?)?;
        let policy =
            load_policy(ctx.input(CONTROLLER.name)?).context("failed to read the controller")?;
        let model = ctx.optional_input_artifact(MODEL.name)?;
        let outcomes = self.fly(ctx, models, &set, &policy)?;
        write_outcomes(ctx.out_dir(), set.first, &outcomes)?;
        write_frames(ctx.out_dir(), set.first, &outcomes)?;
        let risk_cdf = step_risk_cdf(ctx, &policy, set.first, &outcomes)?;
        LoopSummary {
            perception: match model {
                Some(m) => PerceptionRef::Model(ModelRef::of(m)?),
                None => PerceptionRef::Reference {
                    reference: self.reference.unwrap_or(Reference::None),
                },
            },
            encounters: outcomes.len(),
            first_encounter: set.first,
            nmacs: outcomes.iter().filter(|o| o.nmac).count(),
            nmac_encounters: (0..outcomes.len())
                .filter(|&e| outcomes[e].nmac)
                .map(|e| set.first + e)
                .collect(),
            perceived_frames: outcomes
                .iter()
                .map(|o| o.perceived.iter().filter(|&&p| p).count())
                .sum(),
            median_first_detection: Some(median_first_detection(&outcomes))
                .filter(|r| r.is_finite()),
            first_detections: first_detections(&outcomes),
            risk_cdf,
            noise_seed: self.noise_seed,
            detect_seed: self.detect_seed,
            encounter_seed: set.seed,
            detection: DetectionStats::of(&outcomes, RANGE_BIN),
        }
        .write(ctx.out_dir())
    }

    /// Flies the encounters of `set` with the bound model, or the reference perception.
    fn fly(
        &self,
        ctx: &StageContext<'_>,
        models: &dyn Models,
        set: &EncounterSet,
        policy: &Policy,
    ) -> anyhow::Result<Vec<Outcome>> {
        let encounters = set.encounters();
        let model = ctx.optional_input_artifact(MODEL.name)?;
        Ok(match model {
            Some(m) => {
                if let Some(r) = self.reference {
                    anyhow::bail!(
                        "param `reference` ({r:?}) cannot be used with a bound `model`: the model is the perception"
                    );
                }
                let world_dir = ctx
                    .optional_input(WORLD.name)?
                    .context("input `world` must be bound with `model`")?;
                let world = WorldStage::build(world_dir)?;
                let model = models.load(&m.dir.join(MODEL_FILE), Device::Cpu, ctx.threads())?;
                let pool = ctx.pool()?;
                let mut perception = ModelPerception {
                    world: &world,
                    model: model.as_ref(),
                    seed: self.detect_seed,
                    pool: &pool,
                };
                simulate(
                    &encounters,
                    set.first,
                    policy,
                    &mut perception,
                    self.noise_seed,
                )
            }
            None => {
                let reference = self.reference.context(
                    "param `reference` is missing: name a reference perception (none | perfect | bernoulli) or bind a `model`",
                )?;
                let mut perception: Box<dyn Perception> = match reference {
                    Reference::None => Box::new(NoAlerts),
                    Reference::Perfect => Box::new(Perfect),
                    Reference::Bernoulli => Box::new(Bernoulli {
                        seed: self.detect_seed,
                    }),
                };
                simulate(
                    &encounters,
                    set.first,
                    policy,
                    perception.as_mut(),
                    self.noise_seed,
                )
            }
        })
    }
}

/// Width of the range bins of the detection statistics, m.
pub(crate) const RANGE_BIN: f64 = 100.0;

/// One row per encounter: NMAC, alerts, frames perceived and detected.
fn write_outcomes(dir: &std::path::Path, first: usize, outcomes: &[Outcome]) -> anyhow::Result<()> {
    let col = |f: &dyn Fn(&Outcome) -> f64| outcomes.iter().map(f).collect::<Vec<f64>>();
    let flags = |v: &[bool]| v.iter().filter(|&&b| b).count() as f64;
    write_table(
        dir,
        "outcomes",
        vec![
            (
                "encounter",
                (0..outcomes.len()).map(|e| (first + e) as f64).collect(),
            ),
            ("nmac", col(&|o| f64::from(u8::from(o.nmac)))),
            (
                "alerts",
                col(&|o| o.actions.iter().filter(|&&a| a != 0.0).count() as f64),
            ),
            ("perceived", col(&|o| flags(&o.perceived))),
            ("detected", col(&|o| flags(&o.detected))),
        ],
    )
}

/// One row per perceived (rendered) frame: encounter, step, range and the answer.
fn write_frames(dir: &std::path::Path, first: usize, outcomes: &[Outcome]) -> anyhow::Result<()> {
    let mut cols: [Vec<f64>; 4] = Default::default();
    for (e, o) in outcomes.iter().enumerate() {
        for t in (0..o.perceived.len()).filter(|&t| o.perceived[t]) {
            for (c, v) in cols.iter_mut().zip([
                (first + e) as f64,
                t as f64,
                range_at(o, t),
                f64::from(u8::from(o.detected[t])),
            ]) {
                c.push(v);
            }
        }
    }
    let [encounter, step, range, detected] = cols;
    write_table(
        dir,
        "frames",
        vec![
            ("encounter", encounter),
            ("step", step),
            ("range", range),
            ("detected", detected),
        ],
    )
}

/// One row per step: the controller state, the action, the answer and both risks (§5.7).
fn write_steps(
    dir: &std::path::Path,
    first: usize,
    outcomes: &[Outcome],
    risks: &[Vec<StepRisk>],
) -> anyhow::Result<()> {
    let mut cols: [Vec<f64>; 11] = Default::default();
    for (e, (o, rs)) in outcomes.iter().zip(risks).enumerate() {
        for (t, r) in rs.iter().enumerate() {
            let [h, dh, a_prev, tau] = r.state;
            for (c, v) in cols.iter_mut().zip([
                (first + e) as f64,
                t as f64,
                h,
                dh,
                a_prev,
                tau,
                o.actions[t],
                f64::from(u8::from(o.perceived[t])),
                f64::from(u8::from(o.detected[t])),
                r.proxy,
                r.flagged,
            ]) {
                c.push(v);
            }
        }
    }
    let names = [
        "encounter",
        "step",
        "h",
        "dh",
        "a_prev",
        "tau",
        "action",
        "perceived",
        "detected",
        "risk_proxy",
        "risk_detected",
    ];
    write_table(dir, "steps", names.into_iter().zip(cols).collect())
}

/// With `tables` bound, each step's risk (written as `steps.csv`), pooled into the CDF.
fn step_risk_cdf(
    ctx: &StageContext<'_>,
    policy: &Policy,
    first: usize,
    outcomes: &[Outcome],
) -> anyhow::Result<Option<RiskCdf>> {
    Ok(match ctx.optional_input(TABLES.name)? {
        Some(dir) => {
            let (solution, tables_hmax) =
                load_tables(dir).context("failed to read input `tables`")?;
            let hmax = policy.hmax();
            anyhow::ensure!(
                tables_hmax == hmax,
                "input `tables` was solved for hmax {tables_hmax}, but input `controller` has hmax {hmax}: bind the risk tables of the evaluation controller"
            );
            let risks: Vec<Vec<StepRisk>> = ctx.parallel(|| {
                outcomes
                    .par_iter()
                    .map(|o| step_risks(&solution, policy, o))
                    .collect()
            })?;
            write_steps(ctx.out_dir(), first, outcomes, &risks)?;
            Some(RiskCdf::of(&risks.concat()))
        }
        None => None,
    })
}
