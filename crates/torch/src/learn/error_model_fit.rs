//! Refitting the DAA detection error model (§3.7) to a detector's own detections: the
//! 2-10-1 network of raw (|h| m, τ s) → ReLU → sigmoid, trained on the mean squared error
//! between its output and the 0/1 label (the authors' choice, not BCE), Adam lr 10⁻³, batches
//! of 512 shuffled each epoch with the partial batch dropped, 250 epochs. Glorot-uniform
//! weights from a seeded stream; on CPU and deterministic.

use anyhow::{Context as _, ensure};
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use tch::nn::{self, Module as _, OptimizerConfig as _};
use tch::{Device, Kind, Tensor};

use crate::learn::{glorot, training};
use pipe::systems::daa::detection::{ErrorModel, FIT_BATCH, FIT_EPOCHS, FIT_LR, HIDDEN};

/// How to fit.
#[derive(Clone, Debug)]
pub struct ErrorFitOptions {
    /// Passes over the data.
    pub epochs: usize,
    /// Rows per batch (the last partial batch of an epoch is dropped).
    pub batch_size: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Seeds the weights and the shuffles.
    pub seed: u64,
}

impl Default for ErrorFitOptions {
    fn default() -> ErrorFitOptions {
        ErrorFitOptions {
            epochs: FIT_EPOCHS,
            batch_size: FIT_BATCH,
            lr: FIT_LR,
            seed: 1,
        }
    }
}

/// The fitted model and its mean squared error after each epoch (over the batches seen).
#[derive(Clone, Debug)]
pub struct ErrorFit {
    /// The weights.
    pub model: ErrorModel,
    /// Mean batch loss per epoch.
    pub losses: Vec<f64>,
}

fn floats(t: &Tensor) -> anyhow::Result<Vec<f32>> {
    Vec::<f32>::try_from(t.reshape([-1])).context("failed to read a weight tensor")
}

/// Fits p(detected | |h|, τ) to `rows` of (|h|, τ) and `labels` (0 or 1).
pub fn fit_error_model(
    rows: &[[f64; 2]],
    labels: &[bool],
    options: &ErrorFitOptions,
) -> anyhow::Result<ErrorFit> {
    let n = rows.len();
    ensure!(n == labels.len(), "one label per row");
    ensure!(
        n >= options.batch_size && options.batch_size > 0,
        "need at least one full batch of {} rows, got {n}",
        options.batch_size
    );
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let vs = nn::VarStore::new(Device::Cpu);
    let root = vs.root();
    let hidden = i64::try_from(HIDDEN).context("hidden units")?;
    let l1 = glorot::linear(&root, "l1", 2, hidden, &mut rng);
    let l2 = glorot::linear(&root, "l2", hidden, 1, &mut rng);
    let forward = |x: &Tensor| l2.forward(&l1.forward(x).relu()).sigmoid();
    #[expect(clippy::cast_possible_truncation, reason = "the network runs in f32")]
    let x_all: Vec<f32> = rows
        .iter()
        .flat_map(|r| [r[0].abs() as f32, r[1] as f32])
        .collect();
    let y_all: Vec<f32> = labels.iter().map(|&d| f32::from(u8::from(d))).collect();
    let mut opt = nn::Adam::default()
        .build(&vs, options.lr)
        .context("failed to build Adam")?;
    let full = n / options.batch_size;
    let mut losses = Vec::with_capacity(options.epochs);
    for epoch in 0..options.epochs {
        let order = training::epoch_order(n, options.seed, epoch);
        let mut total = 0.0;
        for b in 0..full {
            let idx = &order[b * options.batch_size..(b + 1) * options.batch_size];
            let x: Vec<f32> = idx
                .iter()
                .flat_map(|&i| [x_all[2 * i], x_all[2 * i + 1]])
                .collect();
            let y: Vec<f32> = idx.iter().map(|&i| y_all[i]).collect();
            let bs = i64::try_from(idx.len()).context("batch size")?;
            let x = Tensor::from_slice(&x).reshape([bs, 2]);
            let y = Tensor::from_slice(&y).reshape([bs, 1]);
            let loss = (forward(&x) - y).square().mean(Kind::Float);
            opt.backward_step(&loss);
            total += loss.double_value(&[]);
        }
        #[expect(clippy::cast_precision_loss, reason = "batch counts are small")]
        losses.push(total / full as f64);
    }
    let w1 = floats(&l1.ws)?;
    let b1 = floats(l1.bs.as_ref().context("biased")?)?;
    let w2 = floats(&l2.ws)?;
    let b2 = floats(l2.bs.as_ref().context("biased")?)?;
    let mut model = ErrorModel {
        w1: [[0.0; 2]; HIDDEN],
        b1: [0.0; HIDDEN],
        w2: [0.0; HIDDEN],
        b2: b2[0],
    };
    for i in 0..HIDDEN {
        model.w1[i] = [w1[2 * i], w1[2 * i + 1]];
        model.b1[i] = b1[i];
        model.w2[i] = w2[i];
    }
    Ok(ErrorFit { model, losses })
}

#[cfg(test)]
mod tests {
    use rand::Rng as _;

    use super::*;

    #[test]
    fn the_fit_recovers_a_known_cone_and_is_deterministic() {
        // Labels drawn from a model with a falling-with-τ, zero-outside-|h| shape.
        let truth = |h: f64, tau: f64| {
            if h.abs() > 30.0 + 10.0 * tau {
                0.0
            } else {
                0.9 / (1.0 + ((tau - 15.0) / 3.0).exp())
            }
        };
        crate::learn::threads::use_threads(1);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for _ in 0..2048 {
            let (h, tau) = (rng.random_range(-300.0..300.0), rng.random_range(0.0..40.0));
            rows.push([h, tau]);
            labels.push(rng.random::<f64>() < truth(h, tau));
        }
        let options = ErrorFitOptions {
            epochs: 80,
            batch_size: 256,
            lr: 1e-2,
            seed: 3,
        };
        let a = fit_error_model(&rows, &labels, &options).unwrap();
        assert!(a.losses[a.losses.len() - 1] < a.losses[0], "{:?}", a.losses);
        // Near the truth where there is data: detected inside the cone, not outside it.
        assert!(a.model.p(0.0, 5.0) > 0.6, "{}", a.model.p(0.0, 5.0));
        assert!(a.model.p(250.0, 5.0) < 0.15, "{}", a.model.p(250.0, 5.0));
        assert!(a.model.p(0.0, 35.0) < 0.2, "{}", a.model.p(0.0, 35.0));
        let b = fit_error_model(&rows, &labels, &options).unwrap();
        assert_eq!(a.model, b.model);
        assert!(fit_error_model(&rows[..10], &labels[..10], &options).is_err());
    }
}
