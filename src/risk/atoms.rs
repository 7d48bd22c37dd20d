//! Cost atoms: the support of every cost distribution, and the projection of a scalar cost
//! onto them (§1.3): the 1-D interpolation of §1.1, so a cost below the first atom lands on
//! it whole, above the last on the last, and otherwise splits linearly between neighbours.

use crate::risk::grid::{GridError, Interpolants, RectangleGrid, linspace};

/// The atoms c_0 < … < c_{N−1}.
#[derive(Clone, Debug, PartialEq)]
pub struct CostAtoms {
    grid: RectangleGrid,
}

impl CostAtoms {
    /// Atoms at `values` (strictly increasing).
    pub fn new(values: Vec<f64>) -> Result<CostAtoms, GridError> {
        Ok(CostAtoms {
            grid: RectangleGrid::new(vec![values])?,
        })
    }

    /// The pendulum's: 50 atoms on [0, π/4] with power-0.8 spacing,
    /// c_k = (π/4)·(1 − ((49−k)/49)^0.8).
    pub fn pendulum() -> CostAtoms {
        let m = std::f64::consts::FRAC_PI_4;
        let top = m.powf(1.0 / 0.8);
        let mut v: Vec<f64> = linspace(0.0, top, 50)
            .into_iter()
            .map(|x| m - x.powf(0.8))
            .collect();
        v.reverse();
        CostAtoms::new(v).expect("increasing atoms")
    }

    /// The DAA's: 50 uniform atoms on [0, 150].
    pub fn daa() -> CostAtoms {
        CostAtoms::new(linspace(0.0, 150.0, 50)).expect("increasing atoms")
    }

    /// The atom values.
    pub fn values(&self) -> &[f64] {
        self.grid.cuts(0)
    }

    /// How many atoms.
    pub fn len(&self) -> usize {
        self.values().len()
    }

    /// Whether there are none (never).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The atoms a cost `r` projects onto, with their masses.
    pub fn project(&self, r: f64) -> Interpolants {
        self.grid.interpolants(&[r])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atom_values_match_the_spec() {
        let p = CostAtoms::pendulum();
        let v = p.values();
        assert_eq!(v.len(), 50);
        assert!(v[0].abs() < 1e-15);
        assert!((v[1] - 0.012849).abs() < 5e-7);
        assert!((v[48] - 0.750490).abs() < 5e-7);
        assert!((v[49] - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        let d = CostAtoms::daa();
        assert!((d.values()[1] - 3.061224).abs() < 5e-7);
    }

    #[test]
    fn projection_splits_and_clamps() {
        let d = CostAtoms::daa();
        let below: Vec<_> = d.project(-30.0).iter().collect();
        assert_eq!(below, [(0, 1.0)]);
        let split: Vec<_> = d.project(150.0 * 1.5 / 49.0).iter().collect();
        assert_eq!(split.len(), 2);
        assert!((split[0].1 - 0.5).abs() < 1e-12);
    }
}
