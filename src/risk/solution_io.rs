//! Saving and loading solved tables: `<name>.json` (shape and grids) beside `<name>.f64`
//! (every probability, little-endian f64, in [`Solution`]'s layout).

use std::path::Path;

use anyhow::{Context as _, ensure};
use serde::{Deserialize, Serialize};

use crate::risk::dp::Solution;

/// What `<name>.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedTables {
    /// Cut points of the state grid of one layer.
    pub state_cuts: Vec<Vec<f64>>,
    /// Cut points of the error grid.
    pub error_cuts: Vec<Vec<f64>>,
    /// The atoms.
    pub atoms: Vec<f64>,
    /// Errors M.
    pub errors: usize,
    /// States per layer.
    pub states: usize,
    /// Kept layers.
    pub kept: Vec<usize>,
}

/// Writes `values` as little-endian f64.
pub fn write_f64s(path: &Path, values: &[f64]) -> anyhow::Result<()> {
    let mut bytes = Vec::with_capacity(values.len() * 8);
    for v in values {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, bytes).with_context(|| format!("failed to write {}", path.display()))
}

/// Reads little-endian f64s.
pub fn read_f64s(path: &Path) -> anyhow::Result<Vec<f64>> {
    let bytes =
        std::fs::read(path).with_context(|| format!("failed to read {}", path.display()))?;
    ensure!(
        bytes.len() % 8 == 0,
        "{} is not a list of f64",
        path.display()
    );
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect())
}

/// Saves `solution` with its grids as `dir/<name>.{json,f64}`.
pub fn save(
    dir: &Path,
    name: &str,
    solution: &Solution,
    state_cuts: Vec<Vec<f64>>,
    error_cuts: Vec<Vec<f64>>,
) -> anyhow::Result<()> {
    let meta = SavedTables {
        state_cuts,
        error_cuts,
        atoms: solution.atoms.clone(),
        errors: solution.errors,
        states: solution.states,
        kept: solution.kept.clone(),
    };
    let json = dir.join(format!("{name}.json"));
    std::fs::write(&json, serde_json::to_vec_pretty(&meta)?)
        .with_context(|| format!("failed to write {}", json.display()))?;
    let all: Vec<f64> = solution.q.iter().flatten().copied().collect();
    write_f64s(&dir.join(format!("{name}.f64")), &all)
}

/// Loads what [`save`] wrote.
pub fn load(dir: &Path, name: &str) -> anyhow::Result<(SavedTables, Solution)> {
    let json = dir.join(format!("{name}.json"));
    let meta: SavedTables = serde_json::from_slice(
        &std::fs::read(&json).with_context(|| format!("failed to read {}", json.display()))?,
    )
    .with_context(|| format!("failed to parse {}", json.display()))?;
    let all = read_f64s(&dir.join(format!("{name}.f64")))?;
    let per = meta.states * meta.errors * meta.atoms.len();
    ensure!(
        all.len() == per * meta.kept.len(),
        "{name}.f64 has {} values, expected {}",
        all.len(),
        per * meta.kept.len()
    );
    let q = all.chunks(per).map(<[f64]>::to_vec).collect();
    let solution = Solution {
        atoms: meta.atoms.clone(),
        errors: meta.errors,
        states: meta.states,
        kept: meta.kept.clone(),
        q,
    };
    Ok((meta, solution))
}
