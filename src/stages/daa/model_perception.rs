//! The trained detector as the closed loop's perception (§5.4): each frame the controller
//! asks about is rendered from the encounter's geometry (camera heading −θ_own, intruder
//! heading −θ_intr: the encounters' headings are counter-clockwise), given sensor noise from
//! the (encounter, step) stream of one seed, run through the detector in one batch per step,
//! decoded, and accepted by the corner test against the true centre. The intruder's shades
//! are drawn per encounter, so every design sees the same aircraft in the same encounter.

use nalgebra::Vector3;
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::stages::daa::inference::OutputMaps;
use crate::systems::daa::camera;
use crate::systems::daa::closed_loop::{Frame, Perception};
use crate::systems::daa::detections::{CONFIDENCE, OutputGrid, STRIDE, accepted, decode};
use crate::systems::daa::encounter::{Aircraft, STEPS};
use crate::systems::daa::render::{Intruder, View};
use crate::systems::daa::sensor::Noise;
use crate::systems::daa::world::World;

/// A detector looking through the world's camera.
pub struct ModelPerception<'a> {
    /// The world it looks at.
    pub world: &'a World,
    /// The detector.
    pub model: &'a dyn OutputMaps,
    /// Seeds the per-encounter shades and the per-frame sensor noise.
    pub seed: u64,
    /// Rendering runs on this pool (the stage's reservation).
    pub pool: &'a rayon::ThreadPool,
}

fn enu(a: &Aircraft) -> Vector3<f64> {
    Vector3::new(a.xy.x, a.xy.y, a.z)
}

/// What the camera sees in frame `f`; the shades come from stream `encounter` of `seed`.
fn view(world: &World, seed: u64, f: &Frame) -> View {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(f.encounter as u64);
    View {
        own: enu(&f.own),
        heading_deg: -f.own.heading,
        intruder: Some(Intruder {
            position: enu(&f.intruder),
            heading_deg: -f.intruder.heading,
            shades: world.params.jittered_shades(&mut rng),
        }),
    }
}

impl Perception for ModelPerception<'_> {
    fn detect(&mut self, frames: &[Frame]) -> Vec<bool> {
        if frames.is_empty() {
            return Vec::new();
        }
        let p = &self.world.params;
        let (world, seed) = (self.world, self.seed);
        let pixels: Vec<Vec<f32>> = self.pool.install(|| {
            frames
                .par_iter()
                .map(|f| {
                    let noise = Noise::loop_step(seed, f.encounter, f.step, STEPS);
                    world.frame(&view(world, seed, f), noise)
                })
                .collect()
        });
        let (h, w) = (p.height as i64, p.width as i64);
        let maps = self
            .model
            .output_maps(&pixels, h, w)
            .expect("frames of the world's size");
        let grid = OutputGrid::of_frame(p.width, p.height, STRIDE as usize);
        frames
            .iter()
            .zip(&maps)
            .map(|(f, map)| {
                let truth = camera::project(enu(&f.own), -f.own.heading, enu(&f.intruder));
                truth.forward > 0.0
                    && accepted(&decode(map, &grid, CONFIDENCE), (truth.xc, truth.yc))
            })
            .collect()
    }
}
