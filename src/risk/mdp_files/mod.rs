//! An MDP as files, the way a user's script writes it from numpy, solved by the same DP as
//! the built-in systems. A folder holds:
//!
//! - `mdp.json` ([`MdpSpec`]): the state grid of one layer and the error grid (cut points
//!   per named dimension; a vertex's index runs first dimension fastest), `layers`
//!   (time-to-go 0..layers), the cost atoms, what the cost means, and what a successor
//!   outside the grid means;
//! - `error_model.npy`: p(ε_m | s), float64 of shape (layers, S, M), or (S, M) when it does
//!   not depend on the layer;
//! - `transitions/`: one `.npy` column each, a row per successor of a (layer, state, error):
//!   `layer`, `state`, `error` (integers), `prob` (float64), `terminal` (bool or 0/1), `cost`
//!   (float64, read on terminal rows) and `x0 … x{d−1}` (float64: the successor's point on
//!   the layer below, read on other rows).
//!
//! Loading checks every row and names the first that is wrong: probabilities in [0, 1]
//! summing to 1 within 1e-9 for each (layer, state, error) and each error-model row,
//! successors inside the grid (or `outside: clamp`) or terminal, finite costs, no missing
//! (layer, state, error), and the table's layers agreeing with `layers`.

mod columns;
mod format;
mod table;
mod write;

use std::path::Path;

use anyhow::Context as _;

pub use columns::read_floats as read_float_array;
pub use format::{AtomsSpec, Axis, FORMAT, MdpSpec, Outside};
pub use table::SUM_TOLERANCE;
pub use write::{SystemNames, write_mdp, write_npy};

use crate::risk::atoms::CostAtoms;
use crate::risk::dp::{RiskMdp, Successor};
use crate::risk::grid::RectangleGrid;
use table::{Columns, Shape};

/// The file that describes the MDP.
pub const SPEC_FILE: &str = "mdp.json";
/// The error model's file.
pub const ERROR_MODEL_FILE: &str = "error_model.npy";
/// The folder of the transition columns.
pub const TRANSITIONS_DIR: &str = "transitions";

/// An MDP read from files.
pub struct FileMdp {
    /// What `mdp.json` said.
    pub spec: MdpSpec,
    grid: RectangleGrid,
    error_grid: RectangleGrid,
    atoms: CostAtoms,
    error_probs: Vec<f64>,
    stationary: bool,
    offsets: Vec<usize>,
    succ: Vec<Successor>,
}

impl FileMdp {
    /// Reads and checks the MDP in `dir`.
    ///
    /// # Errors
    /// A file missing or unreadable, or the first problem with its contents, located.
    pub fn load(dir: &Path) -> anyhow::Result<FileMdp> {
        let spec_path = dir.join(SPEC_FILE);
        let text = std::fs::read(&spec_path)
            .with_context(|| format!("failed to read {}", spec_path.display()))?;
        let spec: MdpSpec =
            serde_json::from_slice(&text).map_err(|e| anyhow::anyhow!("{SPEC_FILE}: {e}"))?;
        if let Some(p) = spec.problems().first() {
            anyhow::bail!("{SPEC_FILE}: {p}");
        }
        let grid = spec.state_grid().map_err(anyhow::Error::msg)?;
        let error_grid = spec.error_grid().map_err(anyhow::Error::msg)?;
        let atoms = spec.cost_atoms().map_err(anyhow::Error::msg)?;
        let shape = Shape {
            spec: &spec,
            grid: &grid,
            errors: &error_grid,
        };
        let (error_probs, dims) =
            columns::read_floats(&dir.join(ERROR_MODEL_FILE), ERROR_MODEL_FILE)?;
        let stationary =
            table::check_error_model(&shape, &error_probs, &dims).map_err(anyhow::Error::msg)?;
        let columns = read_columns(&dir.join(TRANSITIONS_DIR), grid.dims())?;
        let laid = table::lay_out(&shape, &columns).map_err(anyhow::Error::msg)?;
        drop(columns);
        Ok(FileMdp {
            spec,
            grid,
            error_grid,
            atoms,
            error_probs,
            stationary,
            offsets: laid.offsets,
            succ: laid.succ,
        })
    }

    /// The error grid.
    pub fn error_grid(&self) -> &RectangleGrid {
        &self.error_grid
    }

    /// The cost atoms.
    pub fn atoms(&self) -> &CostAtoms {
        &self.atoms
    }

    /// Rows of the transition table.
    pub fn transitions(&self) -> usize {
        self.succ.len()
    }
}

/// Parses `mdp.json`, its cuts and atoms correctly rounded (see [`format`]'s `exact`).
///
/// # Errors
/// Text that is not an MDP header, with where.
pub fn read_spec(text: &[u8]) -> Result<MdpSpec, String> {
    serde_json::from_slice(text).map_err(|e| e.to_string())
}

/// The transition columns, all of one length.
fn read_columns(dir: &Path, dims: usize) -> anyhow::Result<Columns> {
    let file = |name: &str| {
        (
            dir.join(format!("{name}.npy")),
            format!("{TRANSITIONS_DIR}/{name}.npy"),
        )
    };
    let one_d = |name: &str, shape: &[u64]| -> anyhow::Result<usize> {
        match shape {
            [n] => Ok(*n as usize),
            _ => anyhow::bail!("{name} has shape {shape:?}; a column is one-dimensional"),
        }
    };
    let mut len = None;
    let mut agree = |name: &str, n: usize| -> anyhow::Result<()> {
        match len {
            None => len = Some((name.to_string(), n)),
            Some((ref first, m)) if m != n => {
                anyhow::bail!("{name} has {n} rows, but {first} has {m}")
            }
            Some(_) => {}
        }
        Ok(())
    };
    let mut index = |name: &str| -> anyhow::Result<Vec<u64>> {
        let (path, shown) = file(name);
        let (v, shape) = columns::read_indices(&path, &shown)?;
        agree(&shown, one_d(&shown, &shape)?)?;
        Ok(v)
    };
    let (layer, state, error) = (index("layer")?, index("state")?, index("error")?);
    let mut floats = |name: &str| -> anyhow::Result<Vec<f64>> {
        let (path, shown) = file(name);
        let (v, shape) = columns::read_floats(&path, &shown)?;
        agree(&shown, one_d(&shown, &shape)?)?;
        Ok(v)
    };
    let prob = floats("prob")?;
    let cost = floats("cost")?;
    let x = (0..dims)
        .map(|d| floats(&format!("x{d}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let (path, shown) = file("terminal");
    let (terminal, shape) = columns::read_flags(&path, &shown)?;
    agree(&shown, one_d(&shown, &shape)?)?;
    Ok(Columns {
        layer,
        state,
        error,
        prob,
        terminal,
        cost,
        x,
    })
}

impl RiskMdp for FileMdp {
    fn grid(&self) -> &RectangleGrid {
        &self.grid
    }

    fn layers(&self) -> usize {
        self.spec.layers
    }

    fn errors(&self) -> usize {
        self.error_grid.len()
    }

    fn error_probs(&self, layer: usize, state: usize, _point: &[f64], out: &mut [f64]) {
        let m = out.len();
        let row = if self.stationary {
            state
        } else {
            layer * self.grid.len() + state
        };
        out.copy_from_slice(&self.error_probs[row * m..(row + 1) * m]);
    }

    fn successors(
        &self,
        layer: usize,
        state: usize,
        _point: &[f64],
        error: usize,
        out: &mut Vec<Successor>,
    ) {
        let g = (layer * self.grid.len() + state) * self.error_grid.len() + error;
        out.extend_from_slice(&self.succ[self.offsets[g]..self.offsets[g + 1]]);
    }
}

#[cfg(test)]
mod tests;
