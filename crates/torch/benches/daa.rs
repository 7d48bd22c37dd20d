//! DAA perception-side costs on one machine, release build:
//! - building the world's textures (once per stage);
//! - rendering one 320×176 frame with an intruder (goal ≤ 1 ms on one thread; the render
//!   bench times it alone, and the background apart), and adding its sensor noise;
//! - the detector's forward pass per frame in batches of 256, on one and two threads, as one
//!   tensor and as `output_maps` runs it (chunks of `FORWARD_CHUNK`);
//! - one training epoch (forward, backward, Adam) on `PIPE_BENCH_EPOCH_IMAGES` images
//!   (default 10 000; the PyTorch prototype took ≈ 100 CPU-s), on two threads;
//! - one closed loop of 1000 encounters × 50 steps with the i.i.d. Bernoulli reference (the
//!   controller and bookkeeping without rendering), and with an (untrained) detector on
//!   `PIPE_BENCH_LOOP_ENCOUNTERS` encounters (default 100; scale the time by 10 for 1000):
//!   `daa.simulate`'s own perception (render, noise, forward, decode and corner test per
//!   perceived frame), on two threads.
//!
//! Run: `cargo bench --bench daa`.

use std::time::Instant;

#[path = "../../../tests/benches/clock.rs"]
mod clock;
use clock::cpu_seconds;
#[path = "../../../tests/benches/daa_views.rs"]
mod daa_views;
use daa_views::views;

use pipe::stages::daa::model_perception::ModelPerception;
use pipe::systems::daa::closed_loop::{Bernoulli, simulate};
use pipe::systems::daa::controller::Policy;
use pipe::systems::daa::encounter::sample_encounters;
use pipe::systems::daa::render::render;
use pipe::systems::daa::sensor::Noise;
use pipe::systems::daa::world::{World, WorldParams};
use pipe_torch::learn::detector::{Detector, FORWARD_CHUNK, TrainOptions, TrainingSet};
use pipe_torch::learn::threads::use_threads;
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

fn env_count(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let world = timed("world textures (1024² terrain, clouds)", 1, || {
        World::new(&WorldParams::default(), 1)
    });
    let frames = 200;
    let views = views(frames);
    let clean = timed(
        "render 320×176 frame (one thread)",
        frames as usize,
        || views.iter().map(|v| render(&world, v)).collect::<Vec<_>>(),
    );
    timed("sensor noise per frame", frames as usize, || {
        clean
            .iter()
            .enumerate()
            .map(|(k, c)| world.sensor.expose(c, Noise::image(1, k)))
            .collect::<Vec<_>>()
    });
    let model = Detector::new(1, tch::Device::Cpu);
    forward(&world, &model, &clean);
    training_epoch(&world, &clean);
    closed_loops(&world, &model);
}

/// The forward pass on 256 noisy frames, one and two threads.
fn forward(world: &World, model: &Detector, clean: &[Vec<u8>]) {
    let noisy: Vec<Vec<f32>> = (0..256)
        .map(|k| {
            world
                .sensor
                .expose(&clean[k % clean.len()], Noise::image(1, k))
        })
        .collect();
    for threads in [1, 2] {
        use_threads(threads);
        let _ = model.output_maps(&noisy, 176, 320).expect("warm-up");
        let flat: Vec<f32> = noisy.iter().flatten().copied().collect();
        let x = tch::Tensor::from_slice(&flat).reshape([256, 1, 176, 320]);
        timed(
            &format!("forward, one batch of 256, {threads} thread(s)"),
            256 * 2,
            || {
                for _ in 0..2 {
                    let _ = tch::no_grad(|| model.forward(&x));
                }
            },
        );
        timed(
            &format!("output_maps, 256 in chunks of {FORWARD_CHUNK}, {threads} thr."),
            256 * 4,
            || {
                for _ in 0..4 {
                    let _ = model.output_maps(&noisy, 176, 320).expect("forward");
                }
            },
        );
    }
}

/// One training epoch of `PIPE_BENCH_EPOCH_IMAGES` images (default 10,000), two threads.
fn training_epoch(world: &World, clean: &[Vec<u8>]) {
    let n = env_count("PIPE_BENCH_EPOCH_IMAGES", 10_000);
    let bytes: Vec<Vec<u8>> = (0..n).map(|k| clean[k % clean.len()].clone()).collect();
    let targets = vec![None; n];
    let mut trained = Detector::new(2, tch::Device::Cpu);
    use_threads(2);
    timed(&format!("training epoch, {n} images, 2 threads"), n, || {
        trained
            .train(
                &TrainingSet {
                    frames: &bytes,
                    height: 176,
                    width: 320,
                    targets: &targets,
                    risk: None,
                },
                &TrainOptions {
                    epochs: 1,
                    batch_size: 32,
                    max_lr: 2e-3,
                    shuffle_seed: 1,
                    noise_seed: 2,
                    sensor: world.sensor,
                },
                |_, _| {},
            )
            .expect("an epoch")
    });
}

/// The closed loop: 1000 encounters with Bernoulli detections, and
/// `PIPE_BENCH_LOOP_ENCOUNTERS` (default 100) with the detector.
fn closed_loops(world: &World, model: &Detector) {
    let policy = Policy::solve(500.0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    let encounters = sample_encounters(&mut rng, 1000);
    timed("closed loop, 1000 encounters (Bernoulli)", 1000, || {
        simulate(&encounters, 0, &policy, &mut Bernoulli { seed: 1 }, 1)
    });
    let m = env_count("PIPE_BENCH_LOOP_ENCOUNTERS", 100).min(encounters.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("two threads");
    let mut looking = ModelPerception {
        world,
        model,
        seed: 1,
        pool: &pool,
    };
    let out = timed(
        &format!("closed loop, {m} encounters (detector, 2 threads)"),
        m,
        || simulate(&encounters[..m], 0, &policy, &mut looking, 1),
    );
    let perceived: usize = out
        .iter()
        .map(|o| o.perceived.iter().filter(|&&p| p).count())
        .sum();
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!("  ({perceived} frames perceived)");
    }
}
