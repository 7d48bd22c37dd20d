//! The synthetic world the DAA camera looks at, standing in for X-Plane's scenery (spec
//! Part II.1; the design of `daa-perception.md` §2): a terrain texture anchored to the ground
//! (relief, field patchwork, grain and sparse blobs, mip-mapped), sky brightness by
//! elevation, haze with range, and clouds anchored to direction. Everything is a function of
//! the typed [`WorldParams`] and a world seed, so the same frame renders to the same bytes.

use rand::{Rng, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::systems::daa::camera::{PixelRay, pixel_rays};
use crate::systems::daa::render::{SkyRay, sky_rays};
use crate::systems::daa::sensor::Sensor;
pub(crate) use crate::systems::daa::texture::floor;
use crate::systems::daa::texture::{MIP_SHRINK, fbm, log2_approx};
pub use crate::systems::daa::texture::{TERRAIN_LEVELS, TERRAIN_SIZE, Texture};

/// The knobs of the world and its camera: the prototype's defaults, with the intruder's side
/// shade calibrated once on the baseline (README, "Calibration").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct WorldParams {
    /// Rendered width, pixels (full resolution is 1920).
    pub width: usize,
    /// Rendered height, pixels (full resolution is 1056).
    pub height: usize,
    /// Sky brightness at the horizon.
    pub sky_horizon: f64,
    /// Sky brightness at +25° elevation (and above).
    pub sky_zenith: f64,
    /// What distant terrain fades to.
    pub haze: f64,
    /// Haze e-folding range, m.
    pub haze_range: f64,
    /// Ground size of one terrain texel, m.
    pub texel: f64,
    /// Terrain mean brightness.
    pub terrain_mean: f64,
    /// Amplitude of the large-scale relief.
    pub relief: f64,
    /// Amplitude of the sharpened field patchwork.
    pub fields: f64,
    /// Amplitude of the fine grain.
    pub grain: f64,
    /// Fraction of texels that hold a dark or bright blob.
    pub blob_density: f64,
    /// Brightness offset of a blob.
    pub blob_contrast: f64,
    /// Fraction of the sky covered by cloud.
    pub cloud_cover: f64,
    /// Width of a cloud's soft edge, in units of the cloud field's spread.
    pub cloud_softness: f64,
    /// Cloud brightness.
    pub cloud_brightness: f64,
    /// Amplitude of the pixel-scale cloud detail (the main source of false positives).
    pub cloud_detail: f64,
    /// Brightness of the intruder's top faces.
    pub shade_top: f64,
    /// Its bottom faces.
    pub shade_bottom: f64,
    /// Its side faces: 0.40, calibrated (the prototype's 0.55 gave recall 0.22 and 830
    /// NMAC/1000 here; README, "Calibration").
    pub shade_side: f64,
    /// Per-image (per-encounter) jitter of each shade, ± uniform.
    pub shade_jitter: f64,
    /// Height of the ENU origin above the terrain, m (the camera is at this plus u).
    pub origin_height: f64,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            width: 320,
            height: 176,
            sky_horizon: 0.86,
            sky_zenith: 0.70,
            haze: 0.80,
            haze_range: 14_000.0,
            texel: 20.0,
            terrain_mean: 0.45,
            relief: 0.12,
            fields: 0.08,
            grain: 0.04,
            blob_density: 0.01,
            blob_contrast: 0.25,
            cloud_cover: 0.25,
            cloud_softness: 0.15,
            cloud_brightness: 0.93,
            cloud_detail: 0.05,
            shade_top: 0.78,
            shade_bottom: 0.22,
            shade_side: 0.40,
            shade_jitter: 0.08,
            origin_height: 1578.9,
        }
    }
}

impl WorldParams {
    /// The intruder's top, bottom and side shades for one image (or encounter): each default
    /// ± U(shade_jitter), clamped to [0, 1].
    pub fn jittered_shades<R: Rng>(&self, rng: &mut R) -> [f64; 3] {
        let j = self.shade_jitter;
        [self.shade_top, self.shade_bottom, self.shade_side].map(|s| {
            let d = if j > 0.0 {
                rng.random_range(-j..j)
            } else {
                0.0
            };
            (s + d).clamp(0.0, 1.0)
        })
    }

    /// Each param that is out of range: (name, why).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        for (name, n) in [("width", self.width), ("height", self.height)] {
            if !(8..=4096).contains(&n) {
                out.push((name, format!("must be between 8 and 4096 pixels, got {n}")));
            }
        }
        let p = self;
        let checks: [(&'static str, f64, Range); 20] = [
            ("sky_horizon", p.sky_horizon, Range::Unit),
            ("sky_zenith", p.sky_zenith, Range::Unit),
            ("haze", p.haze, Range::Unit),
            ("terrain_mean", p.terrain_mean, Range::Unit),
            ("blob_density", p.blob_density, Range::Unit),
            ("cloud_cover", p.cloud_cover, Range::Unit),
            ("cloud_brightness", p.cloud_brightness, Range::Unit),
            ("shade_top", p.shade_top, Range::Unit),
            ("shade_bottom", p.shade_bottom, Range::Unit),
            ("shade_side", p.shade_side, Range::Unit),
            ("relief", p.relief, Range::NonNegative),
            ("fields", p.fields, Range::NonNegative),
            ("grain", p.grain, Range::NonNegative),
            ("blob_contrast", p.blob_contrast, Range::NonNegative),
            ("cloud_detail", p.cloud_detail, Range::NonNegative),
            ("shade_jitter", p.shade_jitter, Range::NonNegative),
            ("haze_range", p.haze_range, Range::Positive),
            ("texel", p.texel, Range::Positive),
            ("cloud_softness", p.cloud_softness, Range::Positive),
            ("origin_height", p.origin_height, Range::Positive),
        ];
        for (name, x, range) in checks {
            let (ok, want) = match range {
                Range::Unit => ((0.0..=1.0).contains(&x), "in [0, 1]"),
                Range::NonNegative => (x.is_finite() && x >= 0.0, "a finite number ≥ 0"),
                Range::Positive => (x.is_finite() && x > 0.0, "a finite number > 0"),
            };
            if !ok {
                out.push((name, format!("must be {want}, got {x}")));
            }
        }
        out
    }
}

/// What a world param may be.
#[derive(Clone, Copy)]
enum Range {
    Unit,
    NonNegative,
    Positive,
}

/// Cloud field: azimuth samples over 360°.
pub const CLOUD_AZ: usize = 2048;
/// Cloud field: elevation samples over [`CLOUD_EL_DEG`].
pub const CLOUD_EL: usize = 256;
/// Elevations the cloud field covers, degrees above the horizontal.
pub const CLOUD_EL_DEG: f64 = 32.0;

/// `deg.rem_euclid(360.0)` bit for bit, without `fmod` for the azimuths a camera sees
/// (−360 … 720, −360 excluded: its remainder is −0): there `fmod` is exact and returns
/// `deg` or `deg − 360` (exact by Sterbenz), and `rem_euclid` adds 360 to a negative
/// remainder, as this does.
fn wrap_degrees(deg: f64) -> f64 {
    if (0.0..360.0).contains(&deg) {
        deg
    } else if deg > -360.0 && deg < 0.0 {
        deg + 360.0
    } else if (360.0..720.0).contains(&deg) {
        deg - 360.0
    } else {
        deg.rem_euclid(360.0)
    }
}

/// The world's textures, built from its params and seed.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    /// What it was built from.
    pub params: WorldParams,
    /// The terrain, finest level first.
    pub terrain: Vec<Texture>,
    /// Cloud density in [0, 1] by (azimuth, elevation), row-major, elevation rows.
    pub clouds: Vec<f32>,
    /// Pixel-scale cloud detail, zero mean.
    pub cloud_detail: Vec<f32>,
    /// The camera's ray through each pixel (row-major), at the world's resolution.
    pub rays: Vec<PixelRay>,
    /// The clear sky behind each ray and where its clouds lie (same order as `rays`).
    pub sky: Vec<SkyRay>,
    /// What turns a render into the pixels a detector sees ([`World::frame`]).
    pub sensor: Sensor,
}

impl World {
    /// Builds the world's textures (deterministic in `params` and `seed`).
    pub fn new(params: &WorldParams, seed: u64) -> World {
        let stream = |k: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(k);
            r
        };
        let n = TERRAIN_SIZE;
        let relief = fbm(n, n, 4, 6, 0.55, &mut stream(1));
        let fields = fbm(n, n, 48, 1, 0.5, &mut stream(2));
        let grain = fbm(n, n, 256, 2, 0.6, &mut stream(3));
        let mut blobs = stream(4);
        let p = params;
        let mut data: Vec<f32> = (0..n * n)
            .map(|i| {
                let sharp = (3.0 * fields[i]).tanh();
                let v = p.terrain_mean
                    + p.relief * relief[i] / 3.0
                    + p.fields * sharp
                    + p.grain * grain[i] / 3.0;
                #[expect(clippy::cast_possible_truncation, reason = "texture precision")]
                let v = v.clamp(0.0, 1.0) as f32;
                v
            })
            .collect();
        for v in &mut data {
            if blobs.random::<f64>() < p.blob_density {
                let sign = if blobs.random_bool(0.5) { 1.0 } else { -1.0 };
                #[expect(clippy::cast_possible_truncation, reason = "texture precision")]
                let b = (f64::from(*v) + sign * p.blob_contrast).clamp(0.0, 1.0) as f32;
                *v = b;
            }
        }
        let mut terrain = vec![Texture { size: n, data }];
        while terrain.len() < TERRAIN_LEVELS {
            let next = terrain[terrain.len() - 1].half();
            terrain.push(next);
        }
        let field = fbm(CLOUD_AZ, CLOUD_EL, 24, 5, 0.55, &mut stream(5));
        let mut sorted = field.clone();
        sorted.sort_by(f64::total_cmp);
        let idx = ((1.0 - p.cloud_cover) * (sorted.len() - 1) as f64).round();
        #[expect(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "an index"
        )]
        let threshold = sorted[idx as usize];
        #[expect(clippy::cast_possible_truncation, reason = "texture precision")]
        let clouds = field
            .iter()
            .map(|&f| {
                let t = ((f - threshold) / p.cloud_softness + 0.5).clamp(0.0, 1.0);
                (t * t * (3.0 - 2.0 * t)) as f32
            })
            .collect();
        #[expect(clippy::cast_possible_truncation, reason = "texture precision")]
        let cloud_detail = fbm(CLOUD_AZ, CLOUD_EL, 512, 2, 0.7, &mut stream(6))
            .into_iter()
            .map(|v| v as f32)
            .collect();
        let rays = pixel_rays(p.width, p.height);
        World {
            params: params.clone(),
            terrain,
            clouds,
            cloud_detail,
            sky: sky_rays(p, &rays),
            rays,
            sensor: Sensor::default(),
        }
    }

    /// The same world seen through `sensor`.
    pub fn with_sensor(mut self, sensor: Sensor) -> World {
        self.sensor = sensor;
        self
    }

    /// Terrain brightness at ground point (east, north) for a pixel footprint of `footprint`
    /// metres: trilinear between the two nearest mip levels.
    pub fn terrain(&self, east: f64, north: f64, footprint: f64) -> f64 {
        let level = log2_approx((footprint / self.params.texel).max(1.0));
        let top = (TERRAIN_LEVELS - 1) as f64;
        let level = level.min(top);
        let l0 = floor(level);
        let f = level - l0;
        #[expect(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "a level"
        )]
        let l0 = l0 as usize;
        // In level-0 texels; a level l texel is 2^l of them. Scaling by a power of two is
        // exact, so this is bit for bit east / (2^l · texel), with two divisions a pixel
        // instead of four.
        let (e, n) = (east / self.params.texel, north / self.params.texel);
        let a = self.terrain_level(l0, e, n);
        if f == 0.0 || l0 + 1 >= TERRAIN_LEVELS {
            a
        } else {
            a * (1.0 - f) + self.terrain_level(l0 + 1, e, n) * f
        }
    }

    /// Mip level `l` at (e, n) level-0 texels.
    #[inline(always)]
    fn terrain_level(&self, l: usize, e: f64, n: f64) -> f64 {
        let shrink = MIP_SHRINK[l];
        self.terrain[l].bilinear(e * shrink - 0.5, n * shrink - 0.5)
    }

    /// Cloud density and detail at `azimuth` (degrees, clockwise from north) in the texture
    /// row that starts at `row` ([`cloud_row`] of the elevation).
    pub fn cloud_in_row(&self, row: usize, azimuth: f64) -> (f64, f64) {
        let u = wrap_degrees(azimuth) / 360.0 * CLOUD_AZ as f64;
        #[expect(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "in range"
        )]
        let i = row + u as usize % CLOUD_AZ;
        (f64::from(self.clouds[i]), f64::from(self.cloud_detail[i]))
    }
}

/// Where the cloud texture's row for `elevation` (degrees) starts, if the clouds reach it.
pub fn cloud_row(elevation: f64) -> Option<usize> {
    if !(0.0..CLOUD_EL_DEG).contains(&elevation) {
        return None;
    }
    let v = elevation / CLOUD_EL_DEG * (CLOUD_EL - 1) as f64;
    #[expect(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "in range"
    )]
    let y = (v as usize).min(CLOUD_EL - 1);
    Some(y * CLOUD_AZ)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_degrees_is_rem_euclid_bit_for_bit() {
        let mut x = -1000.0f64;
        while x < 1500.0 {
            for d in [x, x.next_up(), x.next_down(), -x * 1e-17] {
                assert_eq!(
                    wrap_degrees(d).to_bits(),
                    d.rem_euclid(360.0).to_bits(),
                    "{d}"
                );
            }
            x += 0.173;
        }
        for d in [
            -360.0,
            -0.0,
            0.0,
            360.0,
            720.0,
            -1e-300,
            359.999_999_999_999_94,
        ] {
            assert_eq!(
                wrap_degrees(d).to_bits(),
                d.rem_euclid(360.0).to_bits(),
                "{d}"
            );
        }
    }

    #[test]
    fn terrain_is_periodic_and_mip_levels_keep_the_mean() {
        let w = World::new(&WorldParams::default(), 3);
        let period = TERRAIN_SIZE as f64 * w.params.texel;
        for (e, n) in [(0.0, 0.0), (1234.5, -987.0), (-5000.0, 4000.0)] {
            let a = w.terrain(e, n, 10.0);
            assert!((a - w.terrain(e + period, n - period, 10.0)).abs() < 1e-9);
        }
        let mean =
            |t: &Texture| t.data.iter().map(|&v| f64::from(v)).sum::<f64>() / t.data.len() as f64;
        let m0 = mean(&w.terrain[0]);
        for t in &w.terrain[1..] {
            assert!((mean(t) - m0).abs() < 1e-4);
        }
    }
}
