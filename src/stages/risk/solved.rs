//! What `risk.mdp_solve` leaves for the kinds that read it: the tables with their grids and
//! the MDP's header (names, units, what the cost means).

use std::path::Path;

use anyhow::Context as _;

use crate::risk::dp::Solution;
use crate::risk::grid::{MAX_DIMS, RectangleGrid};
use crate::risk::mdp_files::{MdpSpec, SPEC_FILE, read_spec};
use crate::risk::solution_io::load;
use crate::risk::tables::RiskTable;
use crate::risk::weight::{WeightRule, risk_weight};

/// The stem of the saved tables.
pub const TABLES: &str = "tables";

/// A solved MDP of the user's, read back.
pub struct Solved {
    /// Its header.
    pub spec: MdpSpec,
    /// The distributions.
    pub solution: Solution,
    /// The state grid of one layer.
    pub grid: RectangleGrid,
    /// The error grid.
    pub errors: RectangleGrid,
}

impl Solved {
    /// Reads what `risk.mdp_solve` wrote in `dir`.
    pub fn read(dir: &Path) -> anyhow::Result<Solved> {
        let path = dir.join(SPEC_FILE);
        let spec: MdpSpec = read_spec(
            &std::fs::read(&path).with_context(|| format!("failed to read {}", path.display()))?,
        )
        .map_err(|e| anyhow::anyhow!("{} is not an MDP header: {e}", path.display()))?;
        let (_, solution) = load(dir, TABLES)?;
        let grid = spec.state_grid().map_err(anyhow::Error::msg)?;
        let errors = spec.error_grid().map_err(anyhow::Error::msg)?;
        Ok(Solved {
            spec,
            solution,
            grid,
            errors,
        })
    }

    /// The table of `layer` (the top kept layer when `None`).
    pub fn table(&self, layer: Option<usize>) -> anyhow::Result<RiskTable<'_>> {
        let top = *self.solution.kept.last().expect("a solve keeps a layer");
        let layer = layer.unwrap_or(top);
        anyhow::ensure!(
            self.solution.kept.contains(&layer),
            "layer {layer} was not kept by the solve (kept: {:?}); solve with `keep: all`",
            self.solution.kept
        );
        Ok(RiskTable {
            solution: &self.solution,
            layer,
            states: &self.grid,
            errors: &self.errors,
        })
    }
}

/// The weight rule a risk kind uses unless told: the paper's, max_ε ρ − ρ(s, 0).
pub fn paper_rule() -> WeightRule {
    WeightRule::MaxMinusZero
}

/// Whether `r` is [`paper_rule`] (left out of keys).
pub fn is_paper_rule(r: &WeightRule) -> bool {
    *r == paper_rule()
}

/// ρ at `s` for every vertex of `errors` (in its order), and the weight by `rule`.
pub fn risk_at(
    table: &RiskTable<'_>,
    errors: &RectangleGrid,
    s: &[f64],
    alpha: f64,
    rule: WeightRule,
) -> (Vec<f64>, f64) {
    let mut e = [0.0; MAX_DIMS];
    let at_errors: Vec<f64> = (0..errors.len())
        .map(|m| {
            errors.vertex(m, &mut e);
            table.rho(s, &e[..errors.dims()], alpha)
        })
        .collect();
    let zero = vec![0.0; errors.dims()];
    let w = risk_weight(rule, &at_errors, table.rho(s, &zero, alpha));
    (at_errors, w)
}
