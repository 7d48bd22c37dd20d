//! The camera's sensor: what turns a rendered frame into the pixels a detector sees. A
//! frame is the clean render plus fresh Gaussian noise σ per pixel, clipped to [0, 1]
//! ([`World::frame`]); the noise of each frame is one ChaCha8 stream of one seed
//! ([`Noise`]), so every consumer that draws the same frame draws the same pixels, and two
//! frames never share noise.
//!
//! Which frame is which (the one stream rule, for every consumer):
//!
//! - image `i` of an image set — scoring, the error-model fit, the report's examples —
//!   is stream `i` of the consumer's noise seed ([`Noise::image`]);
//! - image `i` of a training set of `n` images in epoch `e` is stream `e·n + i`
//!   ([`Noise::epoch_image`]): every epoch sees fresh noise;
//! - step `t` of encounter `k` of the closed loop is stream `k·STEPS + t` of seed `seed + 1`
//!   ([`Noise::loop_step`]: the loop's encounter seed shifted by one, so its frames never
//!   share a stream with the images of a set drawn with the same seed).

use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, Normal};
use serde::{Deserialize, Serialize};

use crate::systems::daa::render::{View, render};
use crate::systems::daa::world::World;

/// The sensor's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Sensor {
    /// Standard deviation of the per-pixel Gaussian noise, in units of full brightness.
    pub sigma: f64,
}

impl Default for Sensor {
    fn default() -> Self {
        Sensor { sigma: 0.01 }
    }
}

/// Which noise one frame gets: stream `stream` of `seed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Noise {
    seed: u64,
    stream: u64,
}

impl Noise {
    /// Image `index` of a set drawn with `seed`.
    pub fn image(seed: u64, index: usize) -> Noise {
        Noise {
            seed,
            stream: index as u64,
        }
    }

    /// Image `index` of a training set of `len` images, in epoch `epoch`.
    pub fn epoch_image(seed: u64, epoch: usize, len: usize, index: usize) -> Noise {
        Noise::image(seed, epoch * len + index)
    }

    /// Step `step` of encounter `encounter` of a closed loop flown with `seed`, each
    /// encounter `steps` long.
    pub fn loop_step(seed: u64, encounter: usize, step: usize, steps: usize) -> Noise {
        Noise::image(seed.wrapping_add(1), encounter * steps + step)
    }
}

impl Sensor {
    /// `clean` (one byte per pixel) as [0, 1] values with this sensor's noise drawn from
    /// `noise`, clipped to [0, 1].
    pub fn expose(&self, clean: &[u8], noise: Noise) -> Vec<f32> {
        let mut out = Vec::with_capacity(clean.len());
        self.expose_into(clean, noise, &mut out);
        out
    }

    /// [`Sensor::expose`], appending to `out` (a training batch is built without a copy
    /// per image).
    pub fn expose_into(&self, clean: &[u8], noise: Noise, out: &mut Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(noise.seed);
        rng.set_stream(noise.stream);
        let normal = Normal::new(0.0, self.sigma.max(0.0)).expect("σ ≥ 0");
        out.extend(clean.iter().map(|&b| {
            let v = f64::from(b) / 255.0 + normal.sample(&mut rng);
            #[expect(clippy::cast_possible_truncation, reason = "pixel precision")]
            let v = v.clamp(0.0, 1.0) as f32;
            v
        }));
    }

    /// Each param that is out of range: (name, why).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        if self.sigma.is_finite() && self.sigma >= 0.0 {
            Vec::new()
        } else {
            vec![(
                "sigma",
                format!("must be a finite number ≥ 0, got {}", self.sigma),
            )]
        }
    }
}

impl World {
    /// The frame the camera's sensor gives of `view`: its render, exposed with `noise`.
    pub fn frame(&self, view: &View, noise: Noise) -> Vec<f32> {
        self.sensor.expose(&render(self, view), noise)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::systems::daa::world::WorldParams;

    #[test]
    fn the_same_frame_draws_the_same_noise_and_another_frame_other_noise() {
        let clean = vec![128u8; 64];
        let s = Sensor::default();
        assert_eq!(
            s.expose(&clean, Noise::image(3, 0)),
            s.expose(&clean, Noise::image(3, 0))
        );
        assert_ne!(
            s.expose(&clean, Noise::image(3, 0)),
            s.expose(&clean, Noise::image(4, 0))
        );
        assert_ne!(
            s.expose(&clean, Noise::image(3, 0)),
            s.expose(&clean, Noise::image(3, 1))
        );
        assert_eq!(Noise::epoch_image(3, 2, 10, 4), Noise::image(3, 24));
        assert_eq!(Noise::loop_step(3, 2, 5, 41), Noise::image(4, 87));
    }

    #[test]
    fn noise_has_its_sigma_and_stays_in_the_unit_interval() {
        let clean = vec![128u8; 20_000];
        let s = Sensor { sigma: 0.05 };
        let px = s.expose(&clean, Noise::image(1, 0));
        let mean = px.iter().map(|&v| f64::from(v)).sum::<f64>() / px.len() as f64;
        let var = px
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / px.len() as f64;
        assert!((mean - 128.0 / 255.0).abs() < 2e-3, "{mean}");
        assert!((var.sqrt() - 0.05).abs() < 2e-3, "{}", var.sqrt());
        let white = Sensor { sigma: 0.5 }.expose(&[255; 100], Noise::image(1, 0));
        assert!(white.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(
            Sensor { sigma: 0.0 }.expose(&[0, 255], Noise::image(1, 0)),
            [0.0, 1.0]
        );
        assert!(Sensor { sigma: -1.0 }.problems().len() == 1);
        let _ = WorldParams::default();
    }
}
