//! Rectangle grids and multilinear interpolation with the exact semantics of
//! GridInterpolations.jl's `interpolants` (spec §1.1), and the symmetric power-spaced cut
//! points used for the pendulum and DAA state grids (§1.2).
//!
//! Per dimension, a query at or below the first cut uses that cut alone (weight 1), at or
//! above the last uses the last alone, exactly on a cut uses that cut alone, and otherwise
//! the bracketing pair with linear weights. Vertices are the product of the per-dimension
//! index sets, weights the product of their weights, and linear indices column-major with
//! the first dimension fastest. Only 2^k vertices come out, k being the number of
//! dimensions strictly between two cuts.

use std::fmt;

/// The most dimensions a grid may have (the DAA grid has 4).
pub const MAX_DIMS: usize = 4;
const MAX_VERTICES: usize = 1 << MAX_DIMS;

/// Why cut points do not make a grid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GridError {
    /// No dimensions, or more than [`MAX_DIMS`].
    Dimensions(usize),
    /// A dimension with no cut points.
    Empty(usize),
    /// Cut points that are not finite and strictly increasing.
    NotIncreasing(usize),
}

impl fmt::Display for GridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GridError::Dimensions(n) => write!(f, "a grid has 1 to {MAX_DIMS} dimensions, got {n}"),
            GridError::Empty(d) => write!(f, "dimension {d} has no cut points"),
            GridError::NotIncreasing(d) => {
                write!(
                    f,
                    "cut points of dimension {d} are not finite and strictly increasing"
                )
            }
        }
    }
}

impl std::error::Error for GridError {}

/// A rectangular grid: one strictly increasing list of cut points per dimension.
#[derive(Clone, Debug, PartialEq)]
pub struct RectangleGrid {
    cuts: Vec<Vec<f64>>,
    strides: Vec<usize>,
    len: usize,
}

/// The interpolation vertices of one query: linear indices and weights.
#[derive(Clone, Copy, Debug)]
pub struct Interpolants {
    index: [usize; MAX_VERTICES],
    weight: [f64; MAX_VERTICES],
    len: usize,
}

impl Interpolants {
    /// (linear index, weight) pairs.
    pub fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.index[..self.len]
            .iter()
            .copied()
            .zip(self.weight[..self.len].iter().copied())
    }

    /// How many vertices.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none (never, for a valid query).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl RectangleGrid {
    /// A grid from its cut points.
    pub fn new(cuts: Vec<Vec<f64>>) -> Result<RectangleGrid, GridError> {
        if cuts.is_empty() || cuts.len() > MAX_DIMS {
            return Err(GridError::Dimensions(cuts.len()));
        }
        for (d, c) in cuts.iter().enumerate() {
            if c.is_empty() {
                return Err(GridError::Empty(d));
            }
            if c.iter().any(|x| !x.is_finite()) || c.windows(2).any(|w| w[0] >= w[1]) {
                return Err(GridError::NotIncreasing(d));
            }
        }
        let mut strides = Vec::with_capacity(cuts.len());
        let mut len = 1;
        for c in &cuts {
            strides.push(len);
            len *= c.len();
        }
        Ok(RectangleGrid { cuts, strides, len })
    }

    /// Number of dimensions.
    pub fn dims(&self) -> usize {
        self.cuts.len()
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the grid has no vertices (never: every dimension has a cut).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Cut points of dimension `d`.
    pub fn cuts(&self, d: usize) -> &[f64] {
        &self.cuts[d]
    }

    /// The coordinates of vertex `index` (column-major, first dimension fastest).
    pub fn vertex(&self, mut index: usize, out: &mut [f64]) {
        for (d, c) in self.cuts.iter().enumerate() {
            out[d] = c[index % c.len()];
            index /= c.len();
        }
    }

    /// The interpolation vertices of `x` (§1.1).
    ///
    /// # Panics
    /// If `x` has the wrong length or holds a NaN (infinities clamp).
    pub fn interpolants(&self, x: &[f64]) -> Interpolants {
        assert_eq!(
            x.len(),
            self.dims(),
            "query has the wrong number of dimensions"
        );
        let mut out = Interpolants {
            index: [0; MAX_VERTICES],
            weight: [0.0; MAX_VERTICES],
            len: 1,
        };
        out.weight[0] = 1.0;
        for (d, (&xd, c)) in x.iter().zip(&self.cuts).enumerate() {
            assert!(!xd.is_nan(), "NaN in an interpolation query");
            let stride = self.strides[d];
            let n = c.len();
            let (lo, w_lo, hi) = if xd <= c[0] {
                (0, 1.0, None)
            } else if xd >= c[n - 1] {
                (n - 1, 1.0, None)
            } else {
                // Smallest i with c[i] >= x.
                let i = c.partition_point(|&v| v < xd);
                if c[i] == xd {
                    (i, 1.0, None)
                } else {
                    let w_lo = 1.0 - (xd - c[i - 1]) / (c[i] - c[i - 1]);
                    (i - 1, w_lo, Some(i))
                }
            };
            match hi {
                None => {
                    for k in 0..out.len {
                        out.index[k] += lo * stride;
                    }
                }
                Some(hi) => {
                    let len = out.len;
                    for k in 0..len {
                        out.index[len + k] = out.index[k] + hi * stride;
                        out.weight[len + k] = out.weight[k] * (1.0 - w_lo);
                        out.index[k] += lo * stride;
                        out.weight[k] *= w_lo;
                    }
                    out.len = 2 * len;
                }
            }
        }
        out
    }

    /// Σ w_v · data[v] over the interpolants of `x`.
    pub fn interpolate(&self, data: &[f64], x: &[f64]) -> f64 {
        self.interpolants(x).iter().map(|(i, w)| w * data[i]).sum()
    }
}

/// The symmetric power-spaced points of §1.2: `half_k = M − (k/(N−1)·M^(1/p))^p` for
/// k = 0..N−1, mirrored around 0 into 2N−1 increasing points, denser near 0 for p < 1.
pub fn power_spaced(max: f64, n: usize, power: f64) -> Vec<f64> {
    assert!(n >= 2, "power-spaced grids need at least 2 points per half");
    let top = max.powf(1.0 / power);
    #[expect(clippy::cast_precision_loss, reason = "grid sizes are small")]
    let half: Vec<f64> = (0..n)
        .map(|k| max - (top * (k as f64) / ((n - 1) as f64)).powf(power))
        .collect();
    let mut grid: Vec<f64> = half.iter().map(|h| -h).collect();
    grid.pop();
    grid.push(0.0);
    grid.extend(half[..n - 1].iter().rev());
    grid
}

/// `n` evenly spaced points from `a` to `b` inclusive (Julia's `range(a, b, length = n)`).
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    #[expect(clippy::cast_precision_loss, reason = "grid sizes are small")]
    match n {
        0 => Vec::new(),
        1 => vec![a],
        _ => (0..n)
            .map(|k| {
                let t = k as f64 / (n - 1) as f64;
                if k == n - 1 { b } else { a + (b - a) * t }
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: &[f64], b: &[f64]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 5e-7, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn power_spaced_grids_match_the_spec() {
        let th = power_spaced(std::f64::consts::FRAC_PI_4, 20, 0.8);
        assert_eq!(th.len(), 39);
        close(
            &th[..4],
            &[
                -std::f64::consts::FRAC_PI_4,
                -0.710910,
                -0.655707,
                -0.606014,
            ],
        );
        assert_eq!(th[19], 0.0);
        assert_eq!(th[38], std::f64::consts::FRAC_PI_4);
        let om = power_spaced(2.0, 20, 0.8);
        close(&om[17..20], &[-0.170273, -0.084663, 0.0]);
        let h = power_spaced(300.0, 21, 0.5);
        assert_eq!(h.len(), 41);
        close(&h[..3], &[-300.0, -232.917961, -205.131670]);
        close(&h[38..], &[205.131670, 232.917961, 300.0]);
        let h5 = power_spaced(500.0, 21, 0.5);
        close(&h5[1..3], &[-388.196601, -341.886117]);
    }

    #[test]
    fn clamping_exact_hits_and_vertex_order() {
        let g = RectangleGrid::new(vec![vec![0.0, 1.0, 2.0], vec![10.0, 20.0]]).unwrap();
        let below: Vec<_> = g.interpolants(&[-5.0, 10.0]).iter().collect();
        assert_eq!(below, [(0, 1.0)]);
        let inf: Vec<_> = g.interpolants(&[f64::INFINITY, 25.0]).iter().collect();
        assert_eq!(inf, [(5, 1.0)]);
        let exact: Vec<_> = g.interpolants(&[1.0, 20.0]).iter().collect();
        assert_eq!(exact, [(4, 1.0)]);
        let mid: Vec<_> = g.interpolants(&[0.25, 15.0]).iter().collect();
        assert_eq!(mid.len(), 4);
        // First dimension fastest: (0,0)=0, (1,0)=1, (0,1)=3, (1,1)=4.
        assert_eq!(mid[0], (0, 0.75 * 0.5));
        assert_eq!(mid[1], (1, 0.25 * 0.5));
        assert_eq!(mid[2], (3, 0.75 * 0.5));
        assert_eq!(mid[3], (4, 0.25 * 0.5));
    }

    #[test]
    fn bad_cut_points_are_rejected() {
        assert!(RectangleGrid::new(vec![vec![0.0, 0.0]]).is_err());
        assert!(RectangleGrid::new(vec![vec![1.0, 0.0]]).is_err());
        assert!(RectangleGrid::new(vec![vec![]]).is_err());
        assert!(RectangleGrid::new(vec![vec![0.0, f64::NAN]]).is_err());
    }

    #[test]
    #[should_panic(expected = "NaN")]
    fn nan_queries_panic() {
        let g = RectangleGrid::new(vec![vec![0.0, 1.0]]).unwrap();
        let _ = g.interpolants(&[f64::NAN]);
    }

    proptest! {
        #[test]
        fn weights_are_a_partition_of_unity_and_reproduce_linear_functions(
            x in -3.0f64..3.0, y in -3.0f64..3.0, z in -1.0f64..4.0,
            a in -2.0f64..2.0, b in -2.0f64..2.0, c in -2.0f64..2.0,
        ) {
            let g = RectangleGrid::new(vec![
                power_spaced(2.5, 5, 0.8),
                vec![-2.0, -0.5, 0.0, 1.0, 2.5],
                vec![0.0, 1.0, 3.0],
            ]).unwrap();
            let ip = g.interpolants(&[x, y, z]);
            let total: f64 = ip.iter().map(|(_, w)| w).sum();
            prop_assert!(ip.iter().all(|(_, w)| w >= 0.0));
            prop_assert!((total - 1.0).abs() < 1e-12);
            let mut v = [0.0; 3];
            let data: Vec<f64> = (0..g.len()).map(|i| { g.vertex(i, &mut v); a * v[0] + b * v[1] + c * v[2] }).collect();
            // Inside the grid a linear function is reproduced exactly; outside, at the clamp.
            let clamp = |t: f64, d: usize| t.clamp(g.cuts(d)[0], *g.cuts(d).last().unwrap());
            let want = a * clamp(x, 0) + b * clamp(y, 1) + c * clamp(z, 2);
            prop_assert!((g.interpolate(&data, &[x, y, z]) - want).abs() < 1e-9);
        }
    }
}
