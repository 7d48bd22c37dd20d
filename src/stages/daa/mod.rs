//! Detect-and-avoid stage kinds. Stage files: `controller.rs` (`daa.controller`),
//! `risk_solve.rs` (`daa.risk_solve`), `detection_map.rs` (`daa.detection_map`),
//! `risk_weights.rs` (`daa.risk_weights`), `encounters.rs` (`daa.encounters`),
//! `simulate.rs` (`daa.simulate`), `world.rs` (`daa.world`), `dataset.rs` (`daa.dataset`), `train.rs` (`daa.train`),
//! `risk_labels.rs` (`daa.risk_labels`), `error_model.rs` (`daa.error_model`),
//! `precision_recall.rs` (`daa.precision_recall`), `report/` (`daa.report`: its model,
//! reading, tables, figures and document); `artifacts.rs` holds the files they hand each other,
//! `design_risk.rs` the design tables the risk-driven stages share and `inference.rs` the
//! detector's forward pass as the stages that run it see it. The kinds that need libtorch
//! (`daa.train`, `daa.error_model`, `daa.precision_recall`, `daa.simulate`, `daa.report`)
//! are declared here and run by `pipe-worker`.

pub mod artifacts;
pub mod controller;
pub mod dataset;
mod design_risk;
pub mod detection_map;
pub mod encounters;
pub mod error_model;
pub mod inference;
pub mod model_perception;
pub mod precision_recall;
pub mod report;
pub mod risk_labels;
pub mod risk_solve;
pub mod risk_weights;
pub mod simulate;
pub mod train;
pub mod world;

use std::path::Path;

use anyhow::Context as _;

use serde::{Deserialize, Serialize};

use crate::risk::dp::Solution;
use crate::risk::solution_io::{load, read_f64s, write_f64s};
use crate::stages::json_file::JsonArtifact;
use crate::systems::daa::controller::Policy;

/// Loads a `daa.risk_solve`'s tables and the hmax their grid was solved for.
pub(crate) fn load_tables(dir: &Path) -> anyhow::Result<(Solution, f64)> {
    let (saved, solution) = load(dir, "tables")?;
    let hmax = saved
        .state_cuts
        .first()
        .and_then(|c| c.last())
        .copied()
        .unwrap_or(f64::NAN);
    Ok((solution, hmax))
}

/// `policy.json`: the hmax a controller was solved for (its Q tables are `policy.f64`).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicyInfo {
    hmax: f64,
}

impl JsonArtifact for PolicyInfo {
    const FILE: &'static str = "policy.json";

    fn encode(&self) -> anyhow::Result<Vec<u8>> {
        // Compact, as controllers have always been written (their cached bytes stand).
        Ok(serde_json::to_vec(self)?)
    }
}

/// Saves a policy as `policy.json` (its hmax) and `policy.f64` (Q, one table per action).
pub(crate) fn save_policy(dir: &Path, hmax: f64, policy: &Policy) -> anyhow::Result<()> {
    PolicyInfo { hmax }.write(dir)?;
    let all: Vec<f64> = policy.q.iter().flatten().copied().collect();
    write_f64s(&dir.join("policy.f64"), &all)
}

/// Loads what [`save_policy`] wrote.
pub(crate) fn load_policy(dir: &Path) -> anyhow::Result<Policy> {
    let hmax = PolicyInfo::read(dir)?.hmax;
    let all = read_f64s(&dir.join("policy.f64"))?;
    let n = all.len() / 3;
    let q = [
        all[..n].to_vec(),
        all[n..2 * n].to_vec(),
        all[2 * n..].to_vec(),
    ];
    Policy::from_tables(hmax, q).context("policy.f64 does not fit the grid of its hmax")
}
