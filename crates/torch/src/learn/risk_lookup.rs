//! A differentiable lookup in a tabulated risk function: multilinear interpolation of values
//! on a rectangle grid (up to 4-D, e.g. ρ_α over (θ, ω, εθ, εω)) as a libtorch operation,
//! so a loss L + λ·ρ_α(s, ŝ − s) backpropagates into the network's prediction ŝ (§2.13).
//!
//! Queries outside the grid clamp to its edge, as [`pipe::risk::grid::RectangleGrid`]
//! does, so their gradient along that axis is 0. The cuts may be unevenly spaced.
//!
//! The interpolation and its exact gradient are worked out per query in plain code (2^D
//! corners each) and handed to libtorch as `ρ + ((q − q̄)·∇ρ).sum()`, q̄ the detached
//! queries: the value is ρ to the bit and the gradient ∇ρ, with a handful of tensor
//! operations per batch instead of a graph of hundreds of small ones.

use anyhow::ensure;
use tch::{Kind, Tensor};

/// The table and its grid.
pub struct RiskLookup {
    cuts: Vec<Vec<f64>>,
    strides: Vec<usize>,
    /// Each corner's table offset from its cell's lowest vertex (bit k of the corner's
    /// number set: the upper cut of axis k).
    corners: Vec<usize>,
    /// f32, as the network's values are: half the bytes of f64 to pull through the cache for
    /// each query's corners.
    values: Vec<f32>,
}

/// Dimensions at most.
const MAX_DIMS: usize = 4;

impl RiskLookup {
    /// `values` at the vertices of the grid with `cuts` (column-major, first dimension
    /// fastest, as the grid orders them).
    pub fn new(cuts: &[Vec<f64>], values: &[f64]) -> anyhow::Result<RiskLookup> {
        ensure!(
            !cuts.is_empty() && cuts.len() <= MAX_DIMS,
            "1 to {MAX_DIMS} dimensions"
        );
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
        let mut strides = Vec::with_capacity(cuts.len());
        let mut s = 1;
        for c in cuts {
            strides.push(s);
            s *= c.len();
        }
        let corners = (0..1usize << cuts.len())
            .map(|c| {
                (0..cuts.len())
                    .filter(|&k| c >> k & 1 == 1)
                    .map(|k| strides[k])
                    .sum()
            })
            .collect();
        Ok(RiskLookup {
            cuts: cuts.to_vec(),
            strides,
            corners,
            #[expect(
                clippy::cast_possible_truncation,
                reason = "risks to f32, as libtorch takes them"
            )]
            values: values.iter().map(|&v| v as f32).collect(),
        })
    }

    /// The interpolated values at queries `[B, D]` (differentiable in the queries).
    pub fn forward(&self, q: &Tensor) -> Tensor {
        let size = q.size();
        let dims = self.cuts.len();
        assert_eq!(size.len(), 2, "queries are [B, D]");
        assert_eq!(
            usize::try_from(size[1]).ok(),
            Some(dims),
            "queries of {dims} dimensions"
        );
        let fixed = q.detach();
        let flat =
            Vec::<f32>::try_from(fixed.to_kind(Kind::Float).reshape([-1])).expect("float queries");
        let mut values = Vec::with_capacity(flat.len() / dims);
        let mut grads = vec![0.0f32; flat.len()];
        for (x, g) in flat.chunks(dims).zip(grads.chunks_mut(dims)) {
            values.push(self.at(x, g));
        }
        let device = q.device();
        let value = Tensor::from_slice(&values).to_device(device);
        let grad = Tensor::from_slice(&grads).reshape(size).to_device(device);
        value + ((q - fixed) * grad).sum_dim_intlist(1, false, Kind::Float)
    }

    /// ρ at one query, its gradient written to `grad`.
    fn at(&self, x: &[f32], grad: &mut [f32]) -> f32 {
        let dims = self.cuts.len();
        let mut base = 0;
        let (mut t, mut slope) = ([0.0f64; MAX_DIMS], [0.0f64; MAX_DIMS]);
        for (k, c) in self.cuts.iter().enumerate() {
            let (first, last) = (c[0], c[c.len() - 1]);
            let xk = f64::from(x[k]);
            let xc = xk.clamp(first, last);
            // The cut at or above the query, the interval below it.
            let hi = c.partition_point(|&v| v < xc).clamp(1, c.len() - 1);
            let width = c[hi] - c[hi - 1];
            t[k] = (xc - c[hi - 1]) / width;
            // Clamped queries do not move ρ along this axis.
            slope[k] = if (first..=last).contains(&xk) {
                1.0 / width
            } else {
                0.0
            };
            base += (hi - 1) * self.strides[k];
        }
        // The 2^D corner values, bit k of a corner's number set for the upper cut of axis k
        // (all loaded before any is used: the table is larger than the caches).
        let mut v = [0.0f64; 1 << MAX_DIMS];
        for (vc, &offset) in v.iter_mut().zip(&self.corners) {
            *vc = f64::from(self.values[base + offset]);
        }
        // ∂ρ/∂x_k: the upper minus the lower face along k, blended over the other axes.
        for k in 0..dims {
            let mut d = [0.0f64; 1 << (MAX_DIMS - 1)];
            for (rest, dc) in d.iter_mut().enumerate().take(self.corners.len() / 2) {
                let lower = ((rest >> k) << (k + 1)) | (rest & ((1 << k) - 1));
                *dc = v[lower | 1 << k] - v[lower];
            }
            let mut others = [0.0f64; MAX_DIMS - 1];
            for (o, e) in others.iter_mut().zip((0..dims).filter(|&e| e != k)) {
                *o = t[e];
            }
            #[expect(clippy::cast_possible_truncation, reason = "gradients go back as f32")]
            let g = (blend(&mut d, &others[..dims - 1]) * slope[k]) as f32;
            grad[k] = g;
        }
        #[expect(clippy::cast_possible_truncation, reason = "values go back as f32")]
        let value = blend(&mut v, &t[..dims]) as f32;
        value
    }
}

/// The multilinear blend of corner values `v` (bit k of an index: the upper end of axis k)
/// at fractions `t` (axis 0 first), collapsing `v` in place one axis at a time.
fn blend(v: &mut [f64], t: &[f64]) -> f64 {
    let mut len = 1 << t.len();
    for &tk in t {
        len /= 2;
        for i in 0..len {
            v[i] = v[2 * i] + (v[2 * i + 1] - v[2 * i]) * tk;
        }
    }
    v[0]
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
