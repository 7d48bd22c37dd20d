//! ρ_α(s, ε) from solved tables (§1.6): the CVaR of the *mixture* of the distributions at
//! the interpolation vertices of s on the state grid and of ε on the error grid. CVaR is
//! applied after mixing; CVaR values are never interpolated.

use crate::risk::cvar::cvar;
use crate::risk::dp::Solution;
use crate::risk::grid::RectangleGrid;

/// One layer of a solution, with the grids that index it.
pub struct RiskTable<'a> {
    /// The solved distributions.
    pub solution: &'a Solution,
    /// The layer queried (the pendulum's top layer; a DAA τ layer when τ is in `states`).
    pub layer: usize,
    /// The grid of states in that layer.
    pub states: &'a RectangleGrid,
    /// The grid of error values (its vertex order is the solution's error order).
    pub errors: &'a RectangleGrid,
}

impl RiskTable<'_> {
    /// The mixture distribution over atoms at state `s` and error `eps`.
    pub fn mixture(&self, s: &[f64], eps: &[f64]) -> Vec<f64> {
        let mut w = vec![0.0; self.solution.atoms.len()];
        let si = self.states.interpolants(s);
        let ei = self.errors.interpolants(eps);
        for (v, a) in si.iter() {
            for (m, b) in ei.iter() {
                let ab = a * b;
                for (dst, x) in w.iter_mut().zip(self.solution.dist(self.layer, v, m)) {
                    *dst += ab * x;
                }
            }
        }
        w
    }

    /// ρ_α(s, ε).
    pub fn rho(&self, s: &[f64], eps: &[f64], alpha: f64) -> f64 {
        cvar(&self.solution.atoms, &self.mixture(s, eps), alpha)
    }
}

/// ρ_α at `s` over a whole-solution 4-D state grid whose last dimension is the layer
/// (time-to-go) coordinate, e.g. the DAA's (h, ḣ, a_prev, τ): interpolates across layers
/// too. `layer_of` maps a cut of the last dimension to its layer index.
pub fn rho_across_layers(
    solution: &Solution,
    full_grid: &RectangleGrid,
    errors: &RectangleGrid,
    s: &[f64],
    eps: &[f64],
    alpha: f64,
) -> f64 {
    cvar(
        &solution.atoms,
        &mixture_across_layers(solution, full_grid, errors, s, eps),
        alpha,
    )
}

/// The mixture behind [`rho_across_layers`]. A vertex of `full_grid` splits into a layer
/// (its index along the last dimension) and a state within the layer.
pub fn mixture_across_layers(
    solution: &Solution,
    full_grid: &RectangleGrid,
    errors: &RectangleGrid,
    s: &[f64],
    eps: &[f64],
) -> Vec<f64> {
    let mut w = vec![0.0; solution.atoms.len()];
    let per_layer = solution.states;
    for (v, a) in full_grid.interpolants(s).iter() {
        let (layer, state) = (v / per_layer, v % per_layer);
        for (m, b) in errors.interpolants(eps).iter() {
            let ab = a * b;
            for (dst, x) in w.iter_mut().zip(solution.dist(layer, state, m)) {
                *dst += ab * x;
            }
        }
    }
    w
}
