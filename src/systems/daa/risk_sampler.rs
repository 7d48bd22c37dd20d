//! Risk-driven DAA data (§3.9): FOV-uniform geometries accepted by their marginal risk
//! weight, u < w(h, τ)/15 + 0.01, with (h, τ) drawn by the design-time map of each.
//!
//! At α = 0 the weight is tabulated on the controller's (h, τ) cuts first: the marginal
//! risks are then multilinear in (h, τ) between cuts, so interpolating the tabulated risks
//! and then taking the weight is exact, and far cheaper than mixing distributions for each of
//! the ~10⁵ proposals. CVaR at α ≠ 0 is not linear in the mixture, so [`Weigher::Exact`]
//! mixes and takes the CVaR at every proposal.

use rand::Rng;

use crate::risk::grid::RectangleGrid;
use crate::risk::rejection::{Accepted, rejection_sample};
use crate::risk::weight::{WeightRule, risk_weight};
use crate::systems::daa::geometry::{Geometry, h_tau, sample_fov_to};
use crate::systems::daa::marginal::MarginalRisk;

/// Acceptance scale and baseline of the authors' sampler.
pub const SCALE: f64 = 1.0 / 15.0;
/// Baseline acceptance.
pub const BASELINE: f64 = 0.01;

/// Marginal risks (missed, detected) tabulated on the (h, τ) cuts of the controller grid.
pub struct WeightMap {
    grid: RectangleGrid,
    missed: Vec<f64>,
    detected: Vec<f64>,
    rule: WeightRule,
}

impl WeightMap {
    /// Tabulates the expected marginal risk (α = 0).
    pub fn new(marginal: &MarginalRisk<'_>, rule: WeightRule) -> WeightMap {
        let g = &marginal.policy.grid;
        let grid =
            RectangleGrid::new(vec![g.cuts(0).to_vec(), g.cuts(3).to_vec()]).expect("valid grid");
        let mut missed = Vec::with_capacity(grid.len());
        let mut detected = Vec::with_capacity(grid.len());
        let mut p = [0.0; 4];
        for v in 0..grid.len() {
            grid.vertex(v, &mut p);
            missed.push(marginal.rho(p[0], p[1], 0.0, 0.0));
            detected.push(marginal.rho(p[0], p[1], 1.0, 0.0));
        }
        WeightMap {
            grid,
            missed,
            detected,
            rule,
        }
    }

    /// w(h, τ) (τ beyond the grid, or infinite, clamps to its last cut).
    pub fn weight(&self, h: f64, tau: f64) -> f64 {
        let m = self.grid.interpolate(&self.missed, &[h, tau]);
        let d = self.grid.interpolate(&self.detected, &[h, tau]);
        risk_weight(self.rule, &[m, d], d)
    }
}

/// How a proposal's weight is computed.
pub enum Weigher<'a> {
    /// Tabulated expected risks (exact at α = 0).
    Table(WeightMap),
    /// The marginal CVaR at `alpha`, mixed at each (h, τ).
    Exact {
        /// The marginal risk.
        marginal: &'a MarginalRisk<'a>,
        /// CVaR level.
        alpha: f64,
        /// Which weight.
        rule: WeightRule,
    },
}

impl Weigher<'_> {
    /// w(h, τ), τ clamped to the grid's last cut.
    pub fn weight(&self, h: f64, tau: f64) -> f64 {
        match self {
            Weigher::Table(map) => map.weight(h, tau),
            Weigher::Exact {
                marginal,
                alpha,
                rule,
            } => {
                let last = marginal.policy.grid.cuts(3).last().copied().unwrap_or(40.0);
                marginal.weight(h, tau.min(last), *alpha, *rule)
            }
        }
    }
}

/// An accepted state: its geometry and the (h, τ) it was weighed at.
#[derive(Clone, Copy, Debug)]
pub struct RiskState {
    /// The geometry.
    pub geometry: Geometry,
    /// Relative altitude.
    pub h: f64,
    /// Time to loss of separation.
    pub tau: f64,
}

/// Draws until `n` states are accepted, proposing FOV-uniform geometries with the intruder
/// at most `max_depth` ahead ([`FOV_MAX_DEPTH`](crate::systems::daa::geometry::FOV_MAX_DEPTH)
/// as the paper).
pub fn sample_risk_states<R: Rng>(
    rng: &mut R,
    n: usize,
    weights: &Weigher<'_>,
    max_depth: f64,
) -> Accepted<RiskState> {
    rejection_sample(
        rng,
        n,
        SCALE,
        BASELINE,
        |rng| {
            let geometry = sample_fov_to(rng, max_depth);
            let (h, tau) = h_tau(&geometry, rng);
            RiskState { geometry, h, tau }
        },
        |s| weights.weight(s.h, s.tau),
    )
}
