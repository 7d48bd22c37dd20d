//! The world's textures and the noise they are made of: a square periodic texture with its
//! bilinear lookup and mip halving, value noise and its 1/f sums, and the fast `floor` and
//! `log2` the renderer's per-pixel arithmetic uses. Pure functions of their seeds.

use rand::Rng as _;
use rand_chacha::ChaCha8Rng;

/// Side of the periodic terrain texture, texels.
pub const TERRAIN_SIZE: usize = 1024;
/// Mip levels of the terrain (1024 … 8 texels).
pub const TERRAIN_LEVELS: usize = 8;

/// ⌊x⌋ for the texture coordinates' range, without the libm call `f64::floor` compiles to
/// on baseline x86-64.
#[expect(
    clippy::cast_possible_truncation,
    clippy::cast_precision_loss,
    reason = "|x| < 2⁵³"
)]
pub(crate) fn floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// log₂ x for x ≥ 1, piecewise linear between powers of two (exact at them, within 0.09
/// between): smooth and monotone, which is all a mip-level blend needs.
pub(crate) fn log2_approx(x: f64) -> f64 {
    let bits = x.to_bits();
    let exponent = f64::from(((bits >> 52) & 0x7ff) as u16) - 1023.0;
    let mantissa = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    exponent + (mantissa - 1.0)
}

/// 2^−l for each mip level l: exact, so scaling by it is exact.
pub(crate) const MIP_SHRINK: [f64; TERRAIN_LEVELS] = {
    let mut s = [1.0; TERRAIN_LEVELS];
    let mut l = 1;
    while l < TERRAIN_LEVELS {
        s[l] = s[l - 1] * 0.5;
        l += 1;
    }
    s
};

/// A square periodic texture.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Side, texels.
    pub size: usize,
    /// Row-major values.
    pub data: Vec<f32>,
}

impl Texture {
    fn at(&self, x: usize, y: usize) -> f32 {
        self.data[(y % self.size) * self.size + (x % self.size)]
    }

    /// Bilinear, periodic, at texel coordinates (texel centres at integers). Sides are
    /// powers of two, so wrapping is a mask.
    #[inline(always)]
    pub fn bilinear(&self, u: f64, v: f64) -> f64 {
        let (x0, y0) = (floor(u), floor(v));
        let (fx, fy) = (u - x0, v - y0);
        let mask = self.size as i64 - 1;
        #[expect(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "texel indices, wrapped by the mask"
        )]
        let (x, y) = ((x0 as i64 & mask) as usize, (y0 as i64 & mask) as usize);
        #[expect(clippy::cast_sign_loss, reason = "the mask is non-negative")]
        let m = mask as usize;
        let (x1, y1) = ((x + 1) & m, (y + 1) & m);
        let (r0, r1) = (y * self.size, y1 * self.size);
        let a = f64::from(self.data[r0 + x]);
        let b = f64::from(self.data[r0 + x1]);
        let c = f64::from(self.data[r1 + x]);
        let d = f64::from(self.data[r1 + x1]);
        (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy
    }

    /// The next mip level: half the side, each texel the mean of four.
    pub(crate) fn half(&self) -> Texture {
        let s = self.size / 2;
        let mut data = vec![0.0; s * s];
        for y in 0..s {
            for x in 0..s {
                data[y * s + x] = 0.25
                    * (self.at(2 * x, 2 * y)
                        + self.at(2 * x + 1, 2 * y)
                        + self.at(2 * x, 2 * y + 1)
                        + self.at(2 * x + 1, 2 * y + 1));
            }
        }
        Texture { size: s, data }
    }
}

/// Periodic value noise on a `w × h` grid with `cx × cy` lattice cells (smoothstep).
pub(crate) fn value_noise(
    w: usize,
    h: usize,
    cx: usize,
    cy: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    let lattice: Vec<f64> = (0..cx * cy).map(|_| rng.random::<f64>()).collect();
    let smooth = |t: f64| t * t * (3.0 - 2.0 * t);
    let mut out = vec![0.0; w * h];
    // The lattice cell of grid coordinate g and the smoothed fraction within it.
    let cell = |g: f64| {
        #[expect(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "in range"
        )]
        let i = g.floor() as usize;
        (i, smooth(g - g.floor()))
    };
    for y in 0..h {
        let (y0, fy) = cell(y as f64 * cy as f64 / h as f64);
        for x in 0..w {
            let (x0, fx) = cell(x as f64 * cx as f64 / w as f64);
            let l = |i: usize, j: usize| lattice[(j % cy) * cx + (i % cx)];
            let top = l(x0, y0) * (1.0 - fx) + l(x0 + 1, y0) * fx;
            let bottom = l(x0, y0 + 1) * (1.0 - fx) + l(x0 + 1, y0 + 1) * fx;
            out[y * w + x] = top * (1.0 - fy) + bottom * fy;
        }
    }
    out
}

/// A 1/f-like sum of `octaves` value noises, the first with `cells` lattice cells across,
/// each octave twice as fine and `gain` times as strong; scaled to zero mean, unit spread.
pub(crate) fn fbm(
    w: usize,
    h: usize,
    cells: usize,
    octaves: u32,
    gain: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    let mut sum = vec![0.0; w * h];
    let mut amp = 1.0;
    for k in 0..octaves {
        let c = cells << k;
        let aspect = (h * c / w).max(1);
        let layer = value_noise(w, h, c, aspect, rng);
        for (s, v) in sum.iter_mut().zip(layer) {
            *s += amp * (v - 0.5);
        }
        amp *= gain;
    }
    normalise(&mut sum);
    sum
}

pub(crate) fn normalise(v: &mut [f64]) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n)
        .sqrt()
        .max(1e-12);
    for x in v {
        *x = (*x - mean) / sd;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_floor_and_log2_agree_with_libm() {
        for x in [-3.5, -3.0, -0.2, 0.0, 0.7, 2.0, 1e6 + 0.5, -1e6 - 0.5] {
            assert_eq!(floor(x), x.floor(), "{x}");
        }
        let mut prev = -1.0;
        for k in 0..2000 {
            let x = 1.0 + f64::from(k) * 0.13;
            let a = log2_approx(x);
            assert!((a - x.log2()).abs() < 0.09, "{x}");
            assert!(a >= prev, "monotone at {x}");
            prev = a;
        }
        assert_eq!(log2_approx(8.0), 3.0);
    }
}
