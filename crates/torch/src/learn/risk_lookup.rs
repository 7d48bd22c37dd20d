//! A differentiable lookup in a tabulated risk function: multilinear interpolation of values
//! on a rectangle grid (up to 4-D, e.g. ρ_α over (θ, ω, εθ, εω)) as a libtorch operation,
//! so a loss L + λ·ρ_α(s, ŝ − s) backpropagates into the network's prediction ŝ (§2.13).
//!
//! Queries outside the grid clamp to its edge, as [`pipe::risk::grid::RectangleGrid`]
//! does, so their gradient along that axis is 0. The cuts may be unevenly spaced.

use anyhow::ensure;
use tch::{Kind, Tensor};

/// The table and its grid, as tensors.
pub struct RiskLookup {
    cuts: Vec<Tensor>,
    lens: Vec<i64>,
    strides: Vec<i64>,
    table: Tensor,
}

impl RiskLookup {
    /// `values` at the vertices of the grid with `cuts` (column-major, first dimension
    /// fastest, as the grid orders them).
    pub fn new(cuts: &[Vec<f64>], values: &[f64]) -> anyhow::Result<RiskLookup> {
        ensure!(!cuts.is_empty() && cuts.len() <= 4, "1 to 4 dimensions");
        ensure!(
            cuts.iter().all(|c| c.len() >= 2),
            "each dimension needs 2 or more cuts"
        );
        let total: usize = cuts.iter().map(Vec::len).product();
        ensure!(
            values.len() == total,
            "{} values for {total} vertices",
            values.len()
        );
        let mut strides = Vec::new();
        let mut s = 1i64;
        for c in cuts {
            strides.push(s);
            s *= i64::try_from(c.len()).expect("small grid");
        }
        Ok(RiskLookup {
            cuts: cuts
                .iter()
                .map(|c| Tensor::from_slice(c).to_kind(Kind::Float))
                .collect(),
            lens: cuts
                .iter()
                .map(|c| i64::try_from(c.len()).expect("small grid"))
                .collect(),
            strides,
            table: Tensor::from_slice(values).to_kind(Kind::Float),
        })
    }

    /// The interpolated values at queries `[B, D]` (differentiable in the queries).
    pub fn forward(&self, q: &Tensor) -> Tensor {
        let mut corners: Vec<(Tensor, Tensor)> = Vec::new(); // (linear index, weight) per corner set
        for (d, cuts) in self.cuts.iter().enumerate() {
            let n = self.lens[d];
            let lo_v = cuts.get(0);
            let hi_v = cuts.get(n - 1);
            let x = q
                .select(1, i64::try_from(d).expect("small"))
                .clamp_tensor(Some(&lo_v), Some(&hi_v));
            let hi = x
                .detach()
                .contiguous()
                .searchsorted(cuts, false, false, "left", None::<&Tensor>)
                .clamp(1, n - 1);
            let lo = &hi - 1;
            let c_lo = cuts.index_select(0, &lo);
            let c_hi = cuts.index_select(0, &hi);
            let t = (&x - &c_lo) / (&c_hi - &c_lo);
            let w_hi = t;
            let w_lo = 1.0 - &w_hi;
            let stride = self.strides[d];
            let axis = [(lo * stride, w_lo), (hi * stride, w_hi)];
            corners = if corners.is_empty() {
                axis.into_iter().collect()
            } else {
                corners
                    .iter()
                    .flat_map(|(i, w)| axis.iter().map(move |(ai, aw)| (i + ai, w * aw)))
                    .collect()
            };
        }
        corners
            .into_iter()
            .map(|(i, w)| self.table.index_select(0, &i) * w)
            .reduce(|a, b| a + b)
            .expect("at least one dimension")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pipe::risk::grid::{RectangleGrid, power_spaced};

    fn setup() -> (RectangleGrid, Vec<f64>, RiskLookup) {
        let cuts = vec![
            power_spaced(std::f64::consts::FRAC_PI_4, 5, 0.8),
            power_spaced(2.0, 4, 0.8),
            vec![-0.4, -0.1, 0.0, 0.1, 0.4],
            vec![-1.0, 0.0, 1.0],
        ];
        let grid = RectangleGrid::new(cuts.clone()).unwrap();
        let mut v = [0.0; 4];
        let values: Vec<f64> = (0..grid.len())
            .map(|i| {
                grid.vertex(i, &mut v);
                (v[0] + 0.3 * v[1]).sin() + v[2] * v[3] + 0.5 * v[2].powi(2)
            })
            .collect();
        let lookup = RiskLookup::new(&cuts, &values).unwrap();
        (grid, values, lookup)
    }

    #[test]
    fn values_and_gradients_match_the_table_interpolation() {
        crate::learn::threads::use_threads(1);
        let (grid, values, lookup) = setup();
        let points = [
            [0.13, -0.7, 0.05, 0.3],
            [-0.5, 1.3, -0.27, -0.6],
            [0.7, 0.2, 0.33, 0.9],
            [2.0, -5.0, 0.2, 0.5], // outside in θ and ω: clamped
        ];
        #[expect(clippy::cast_possible_truncation, reason = "queries go in as f32")]
        let flat: Vec<f32> = points.iter().flatten().map(|&x| x as f32).collect();
        let q = Tensor::from_slice(&flat)
            .reshape([4, 4])
            .set_requires_grad(true);
        let out = lookup.forward(&q);
        out.sum(Kind::Float).backward();
        let got = Vec::<f32>::try_from(&out).unwrap();
        let grad = Vec::<f32>::try_from(q.grad().reshape([-1])).unwrap();
        for (k, p) in points.iter().enumerate() {
            let want = grid.interpolate(&values, p);
            assert!(
                (f64::from(got[k]) - want).abs() < 1e-5,
                "value at {p:?}: {} vs {want}",
                got[k]
            );
            for d in 0..4 {
                let h = 1e-4;
                let (mut a, mut b) = (*p, *p);
                a[d] += h;
                b[d] -= h;
                let fd =
                    (grid.interpolate(&values, &a) - grid.interpolate(&values, &b)) / (2.0 * h);
                let g = f64::from(grad[k * 4 + d]);
                assert!(
                    (g - fd).abs() < 2e-3 * fd.abs().max(1.0),
                    "∂/∂x{d} at {p:?}: {g} vs {fd}"
                );
            }
        }
    }
}
