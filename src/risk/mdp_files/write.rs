//! Writes any [`RiskMdp`] in the file format: how the built-in systems are shown to solve
//! the same through files, and a start for a user who has an MDP in Rust.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use anyhow::Context as _;
use npyz::WriterBuilder as _;

use crate::risk::atoms::CostAtoms;
use crate::risk::dp::{RiskMdp, Successor};
use crate::risk::grid::{MAX_DIMS, RectangleGrid};
use crate::risk::mdp_files::format::{AtomsSpec, Axis, FORMAT, MdpSpec, Outside};
use crate::risk::mdp_files::{ERROR_MODEL_FILE, SPEC_FILE, TRANSITIONS_DIR};

/// What the dimensions and the cost of a system mean.
pub struct SystemNames {
    /// A (name, unit) per state dimension.
    pub state: Vec<(String, String)>,
    /// A (name, unit) per error dimension.
    pub error: Vec<(String, String)>,
    /// What the cost means.
    pub cost: String,
}

fn axes(grid: &RectangleGrid, names: &[(String, String)]) -> Vec<Axis> {
    (0..grid.dims())
        .map(|d| Axis {
            name: names[d].0.clone(),
            unit: names[d].1.clone(),
            cuts: grid.cuts(d).to_vec(),
        })
        .collect()
}

/// Writes `values` as a `.npy` array of `shape` (C order).
///
/// # Errors
/// The file cannot be written.
pub fn write_npy<T: npyz::AutoSerialize + Copy>(
    path: &Path,
    shape: &[u64],
    values: &[T],
) -> anyhow::Result<()> {
    let file =
        File::create(path).with_context(|| format!("failed to create {}", path.display()))?;
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(BufWriter::new(file))
        .begin_nd()?;
    w.extend(values.iter().copied())?;
    w.finish()
        .with_context(|| format!("failed to write {}", path.display()))
}

/// Writes `mdp` (errors on `error_grid`, costs on `atoms`) into `dir`; returns the rows of
/// its transition table.
///
/// # Errors
/// A file that cannot be written.
pub fn write_mdp(
    dir: &Path,
    mdp: &dyn RiskMdp,
    error_grid: &RectangleGrid,
    atoms: &CostAtoms,
    names: &SystemNames,
    outside: Outside,
) -> anyhow::Result<usize> {
    let grid = mdp.grid();
    let (layers, states, errors) = (mdp.layers(), grid.len(), mdp.errors());
    let spec = MdpSpec {
        format: FORMAT,
        state: axes(grid, &names.state),
        error: axes(error_grid, &names.error),
        layers,
        atoms: AtomsSpec::Values(atoms.values().to_vec()),
        cost: names.cost.clone(),
        outside,
    };
    std::fs::create_dir_all(dir.join(TRANSITIONS_DIR))
        .with_context(|| format!("failed to create {}", dir.display()))?;
    std::fs::write(dir.join(SPEC_FILE), serde_json::to_vec_pretty(&spec)?)?;
    let mut probs = vec![0.0; layers * states * errors];
    let (mut layer, mut state, mut error) = (Vec::new(), Vec::new(), Vec::new());
    let (mut prob, mut terminal, mut cost) = (Vec::new(), Vec::new(), Vec::new());
    let mut x: Vec<Vec<f64>> = vec![Vec::new(); grid.dims()];
    let mut point = [0.0; MAX_DIMS];
    let mut succ = Vec::new();
    for l in 0..layers {
        for s in 0..states {
            grid.vertex(s, &mut point);
            let at = &point[..grid.dims()];
            let row = (l * states + s) * errors;
            mdp.error_probs(l, s, at, &mut probs[row..row + errors]);
            for m in 0..errors {
                succ.clear();
                mdp.successors(l, s, at, m, &mut succ);
                for next in &succ {
                    layer.push(l as u32);
                    state.push(s as u32);
                    error.push(m as u32);
                    let (p, c, to) = match *next {
                        Successor::Terminal { prob, cost } => (prob, cost, None),
                        Successor::Next { prob, point } => (prob, f64::NAN, Some(point)),
                    };
                    prob.push(p);
                    cost.push(c);
                    terminal.push(to.is_none());
                    for (d, col) in x.iter_mut().enumerate() {
                        col.push(to.map_or(f64::NAN, |pt| pt[d]));
                    }
                }
            }
        }
    }
    write_npy(
        &dir.join(ERROR_MODEL_FILE),
        &[layers as u64, states as u64, errors as u64],
        &probs,
    )?;
    let t = dir.join(TRANSITIONS_DIR);
    let n = [prob.len() as u64];
    write_npy(&t.join("layer.npy"), &n, &layer)?;
    write_npy(&t.join("state.npy"), &n, &state)?;
    write_npy(&t.join("error.npy"), &n, &error)?;
    write_npy(&t.join("prob.npy"), &n, &prob)?;
    write_npy(&t.join("terminal.npy"), &n, &terminal)?;
    write_npy(&t.join("cost.npy"), &n, &cost)?;
    for (d, col) in x.iter().enumerate() {
        write_npy(&t.join(format!("x{d}.npy")), &n, col)?;
    }
    Ok(prob.len())
}
