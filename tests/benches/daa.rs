//! DAA perception-side costs on one machine, release build:
//! - building the world's textures (once per stage);
//! - rendering one 320×176 frame with an intruder (goal ≤ 1 ms on one thread), and adding
//!   its sensor noise;
//! - one closed loop of 1000 encounters × 50 steps with the i.i.d. Bernoulli reference (the
//!   controller and bookkeeping without rendering; the model's loop adds one render and one
//!   forward per perceived frame).
//!
//! Run: `cargo bench --bench daa`.

use std::time::Instant;

#[path = "clock.rs"]
mod clock;
use clock::cpu_seconds;

use nalgebra::Vector3;
use pipe::systems::daa::closed_loop::{Bernoulli, simulate};
use pipe::systems::daa::controller::Policy;
use pipe::systems::daa::encounter::sample_encounters;
use pipe::systems::daa::render::{Intruder, View, render, with_noise};
use pipe::systems::daa::world::{World, WorldParams};
use rand::SeedableRng as _;

fn timed<T>(label: &str, per: usize, f: impl FnOnce() -> T) -> T {
    let (w, c) = (Instant::now(), cpu_seconds());
    let out = f();
    let wall = w.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - c;
    #[expect(clippy::cast_precision_loss, reason = "small counts")]
    let per_ms = wall * 1e3 / per as f64;
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!("{label:<40} {wall:>8.3} s wall {cpu:>8.3} s CPU   {per_ms:.4} ms each");
    }
    out
}

fn main() {
    let world = timed("world textures (1024² terrain, clouds)", 1, || {
        World::new(&WorldParams::default(), 1)
    });
    let frames = 200;
    let views: Vec<View> = (0..frames)
        .map(|k| {
            let h = f64::from(k) * 1.7;
            let own = Vector3::new(
                f64::from(k) * 37.0,
                -f64::from(k) * 11.0,
                f64::from(k % 9) * 50.0 - 200.0,
            );
            let range = 300.0 + f64::from(k) * 9.0;
            View {
                own,
                heading_deg: h,
                intruder: Some(Intruder {
                    position: own
                        + Vector3::new(
                            h.to_radians().sin() * range,
                            h.to_radians().cos() * range,
                            f64::from(k % 7) * 20.0 - 60.0,
                        ),
                    heading_deg: f64::from(k) * 13.0,
                    shades: [0.78, 0.22, 0.55],
                }),
            }
        })
        .collect();
    let clean = timed(
        "render 320×176 frame (one thread)",
        frames as usize,
        || views.iter().map(|v| render(&world, v)).collect::<Vec<_>>(),
    );
    timed("sensor noise per frame", frames as usize, || {
        clean
            .iter()
            .enumerate()
            .map(|(k, c)| with_noise(c, world.params.sigma, 1, k as u64))
            .collect::<Vec<_>>()
    });
    let policy = Policy::solve(500.0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    let encounters = sample_encounters(&mut rng, 1000);
    timed("closed loop, 1000 encounters (Bernoulli)", 1000, || {
        simulate(&encounters, 0, &policy, &mut Bernoulli { seed: 1 }, 1)
    });
}
