//! The DAA camera on one thread: a 320×176 frame rendered (goal ≤ 1 ms), the same views
//! without the intruder (the background alone), and the sensor's noise added to a frame.
//! Median of a few runs of 200 frames; wall and CPU seconds per run.
//!
//! Run: `cargo bench --bench render`.

#[path = "clock.rs"]
mod clock;
use clock::bench;
#[path = "daa_views.rs"]
mod daa_views;
use daa_views::views;

use pipe::systems::daa::render::{View, render};
use pipe::systems::daa::sensor::Noise;
use pipe::systems::daa::world::{World, WorldParams};

fn main() {
    let world = World::new(&WorldParams::default(), 1);
    let views = views(200);
    let empty: Vec<View> = views
        .iter()
        .map(|v| View {
            intruder: None,
            ..*v
        })
        .collect();
    bench("render 200 frames", 5, || {
        views.iter().map(|v| render(&world, v)).collect::<Vec<_>>()
    });
    bench("render 200 backgrounds", 5, || {
        empty.iter().map(|v| render(&world, v)).collect::<Vec<_>>()
    });
    bench("TMP same background x200", 5, || {
        (0..200)
            .map(|_| render(&world, &empty[57]))
            .collect::<Vec<_>>()
    });
    let clean: Vec<Vec<u8>> = views.iter().map(|v| render(&world, v)).collect();
    bench("sensor noise on 200 frames", 5, || {
        clean
            .iter()
            .enumerate()
            .map(|(k, c)| world.sensor.expose(c, Noise::image(1, k)))
            .collect::<Vec<_>>()
    });
}
