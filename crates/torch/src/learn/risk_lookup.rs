//! A differentiable lookup in a tabulated risk function: multilinear interpolation of values
//! on a rectangle grid (up to 4-D, e.g. ρ_α over (θ, ω, εθ, εω)) as a libtorch operation,
//! so a loss L + λ·ρ_α(s, ŝ − s) backpropagates into the network's prediction ŝ (§2.13).
//!
//! Queries outside the grid clamp to its edge, as [`pipe::risk::grid::RectangleGrid`]
//! does, so their gradient along that axis is 0. The cuts may be unevenly spaced.

use anyhow::ensure;
use tch::{Kind, Tensor};

/// The table and its grid, as tensors: the cuts padded with +∞ to one length, so that every
/// dimension is located by one `searchsorted` and the 2^D corners are gathered and weighted
/// by broadcasting (a few dozen operations per query batch, whatever D).
pub struct RiskLookup {
    /// `[D, L]`: each dimension's cuts, padded with +∞ to the longest.
    cuts: Tensor,
    /// `[D, 1]`: each dimension's first and last cut.
    first: Tensor,
    last: Tensor,
    /// `[D, 1]`: each dimension's stride in the table.
    strides: Tensor,
    dims: usize,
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
        let longest = cuts.iter().map(Vec::len).max().expect("one dimension");
        let mut padded = Vec::with_capacity(cuts.len() * longest);
        let mut strides = Vec::with_capacity(cuts.len());
        let mut s = 1i64;
        for c in cuts {
            padded.extend(c.iter().copied());
            padded.extend(std::iter::repeat_n(f64::INFINITY, longest - c.len()));
            strides.push(s);
            s *= i64::try_from(c.len()).expect("small grid");
        }
        let dims = cuts.len();
        let d = i64::try_from(dims).expect("small");
        let column = |v: Vec<f64>| Tensor::from_slice(&v).to_kind(Kind::Float).reshape([d, 1]);
        Ok(RiskLookup {
            cuts: Tensor::from_slice(&padded)
                .to_kind(Kind::Float)
                .reshape([d, -1]),
            first: column(cuts.iter().map(|c| c[0]).collect()),
            last: column(cuts.iter().map(|c| c[c.len() - 1]).collect()),
            strides: Tensor::from_slice(&strides).reshape([d, 1]),
            dims,
            table: Tensor::from_slice(values).to_kind(Kind::Float),
        })
    }

    /// The interpolated values at queries `[B, D]` (differentiable in the queries).
    pub fn forward(&self, q: &Tensor) -> Tensor {
        // [D, B], clamped to the grid (zero gradient outside it).
        let x = q.tr().clamp_tensor(Some(&self.first), Some(&self.last));
        // The cut at or above each query; the +∞ padding is never reached.
        let hi = x
            .detach()
            .contiguous()
            .searchsorted(&self.cuts, false, false, "left", None::<&Tensor>)
            .clamp_min(1);
        let lo = &hi - 1;
        let (c_lo, c_hi) = (
            self.cuts.gather(1, &lo, false),
            self.cuts.gather(1, &hi, false),
        );
        let t = (&x - &c_lo) / (c_hi - c_lo);
        // [D, 2, B]: per dimension, the (lower, upper) corner's weight and table offset.
        let weights = Tensor::stack(&[1.0 - &t, t], 1);
        let offsets = Tensor::stack(&[lo, hi], 1) * self.strides.unsqueeze(2);
        let (mut w, mut at) = (weights.get(0), offsets.get(0));
        let b = q.size()[0];
        for d in 1..self.dims {
            let d = i64::try_from(d).expect("small");
            w = (w.unsqueeze(1) * weights.get(d).unsqueeze(0)).reshape([-1, b]);
            at = (at.unsqueeze(1) + offsets.get(d).unsqueeze(0)).reshape([-1, b]);
        }
        (self.table.take(&at) * w).sum_dim_intlist(0, false, Kind::Float)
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
