//! The perception error model π_e (§2.8): εθ ~ N(0, 0.2), εω ~ N(0, 0.5) (standard
//! deviations), discretised on a grid of log-spaced half-points mirrored around 0, with
//! weights ∝ the product of the Gaussian densities at the points, normalised.

use serde::{Deserialize, Serialize};

use crate::risk::grid::{GridError, RectangleGrid, linspace};

/// Which discretisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ErrorGrid {
    /// 11 × 21 (θ ±0.04..0.4 in 5, ω ±0.1..1.0 in 10): the risk-data experiment and figures.
    Default,
    /// 17 × 17 (θ ±0.04..0.8, ω ±0.1..2.0, 8 each): the "nominal noise assumption".
    Nominal,
}

/// The error grid and its weights.
#[derive(Clone, Debug)]
pub struct ErrorModel {
    /// (εθ, εω), εθ fastest.
    pub grid: RectangleGrid,
    /// p_m for each vertex of `grid`.
    pub probs: Vec<f64>,
}

/// −half reversed, 0, half: 10^linspace(log10 lo, log10 hi, n) mirrored.
fn mirrored_log(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let half: Vec<f64> = linspace(lo.log10(), hi.log10(), n)
        .into_iter()
        .map(|e| 10f64.powf(e))
        .collect();
    let mut v: Vec<f64> = half.iter().rev().map(|x| -x).collect();
    v.push(0.0);
    v.extend(half);
    v
}

fn normal_pdf(x: f64, sigma: f64) -> f64 {
    (-0.5 * (x / sigma).powi(2)).exp() / (sigma * (2.0 * std::f64::consts::PI).sqrt())
}

impl ErrorModel {
    /// The model with standard deviations (σθ, σω) on grid `which`.
    pub fn new(
        which: ErrorGrid,
        sigma_theta: f64,
        sigma_omega: f64,
    ) -> Result<ErrorModel, GridError> {
        let (th, om) = match which {
            ErrorGrid::Default => (mirrored_log(0.04, 0.4, 5), mirrored_log(0.1, 1.0, 10)),
            ErrorGrid::Nominal => (mirrored_log(0.04, 0.8, 8), mirrored_log(0.1, 2.0, 8)),
        };
        ErrorModel::from_points(th, om, sigma_theta, sigma_omega)
    }

    /// The model on explicit εθ and εω points.
    pub fn from_points(
        th: Vec<f64>,
        om: Vec<f64>,
        sigma_theta: f64,
        sigma_omega: f64,
    ) -> Result<ErrorModel, GridError> {
        let mut probs = Vec::with_capacity(th.len() * om.len());
        for &w in &om {
            for &t in &th {
                probs.push(normal_pdf(t, sigma_theta) * normal_pdf(w, sigma_omega));
            }
        }
        let total: f64 = probs.iter().sum();
        probs.iter_mut().for_each(|p| *p /= total);
        Ok(ErrorModel {
            grid: RectangleGrid::new(vec![th, om])?,
            probs,
        })
    }

    /// The paper's model: σ = (0.2, 0.5).
    pub fn paper(which: ErrorGrid) -> ErrorModel {
        ErrorModel::new(which, 0.2, 0.5).expect("valid grid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_grid_points_and_marginals_match_the_spec() {
        let m = ErrorModel::paper(ErrorGrid::Default);
        let th = m.grid.cuts(0);
        assert_eq!(th.len(), 11);
        assert_eq!(m.grid.cuts(1).len(), 21);
        assert!((th[7] - 0.071131).abs() < 5e-7);
        let marg_th: Vec<f64> = (0..11)
            .map(|i| (0..21).map(|j| m.probs[i + 11 * j]).sum())
            .collect();
        assert!((marg_th[0] - 0.017332).abs() < 5e-7);
        assert!((marg_th[5] - 0.128065).abs() < 5e-7);
        assert!((m.probs[5 + 11 * 10] - 0.008529).abs() < 5e-7);
        let n = ErrorModel::paper(ErrorGrid::Nominal);
        assert_eq!(n.grid.len(), 17 * 17);
        assert!((n.grid.cuts(0)[9] - 0.04).abs() < 1e-12);
        assert!((n.grid.cuts(1)[16] - 2.0).abs() < 1e-12);
    }
}
