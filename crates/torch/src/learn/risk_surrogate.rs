//! The paper's neural surrogate of the risk function (§2.12): Dense(4 → 64, ReLU) →
//! Dense(64 → 1) on raw (θ, ω, εθ, εω), fitted by Adam to ρ_α at every grid point with MSE
//! over shuffled batches. Outside the table's range it extrapolates, where the table lookup
//! clamps.

use std::path::Path;

use anyhow::{Context as _, ensure};
use rand::SeedableRng as _;
use rand::seq::SliceRandom as _;
use rand_chacha::ChaCha8Rng;
use tch::nn::{self, Module as _, OptimizerConfig as _};
use tch::{Device, Kind, Tensor};

use crate::learn::glorot;
use crate::learn::risk_fn::RiskFn;

const HIDDEN: i64 = 64;

/// The surrogate network.
pub struct Surrogate {
    vs: nn::VarStore,
    layers: [nn::Linear; 2],
}

/// How to fit it.
#[derive(Clone, Debug)]
pub struct SurrogateOptions {
    /// Passes over the samples (200 in the paper).
    pub epochs: usize,
    /// Batch size (1024).
    pub batch_size: usize,
    /// Adam's learning rate (1e-3).
    pub lr: f64,
    /// Seeds the weights and the shuffling.
    pub seed: u64,
}

impl Surrogate {
    /// A freshly initialised network.
    pub fn new(seed: u64) -> Surrogate {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let vs = nn::VarStore::new(Device::Cpu);
        let root = vs.root();
        let layers = [
            glorot::linear(&root, "l1", 4, HIDDEN, &mut rng),
            glorot::linear(&root, "l2", HIDDEN, 1, &mut rng),
        ];
        Surrogate { vs, layers }
    }

    /// Fits ρ values `targets` at `inputs`; returns the network and each epoch's mean loss.
    pub fn fit(
        inputs: &[[f64; 4]],
        targets: &[f64],
        options: &SurrogateOptions,
        mut on_epoch: impl FnMut(usize, f64),
    ) -> anyhow::Result<(Surrogate, Vec<f64>)> {
        ensure!(
            inputs.len() == targets.len() && !inputs.is_empty(),
            "need one target per input"
        );
        let net = Surrogate::new(options.seed);
        let mut opt = nn::Adam::default()
            .build(&net.vs, options.lr)
            .context("failed to build Adam")?;
        #[expect(clippy::cast_possible_truncation, reason = "the network is f32")]
        let x: Vec<f32> = inputs.iter().flatten().map(|&v| v as f32).collect();
        #[expect(clippy::cast_possible_truncation, reason = "the network is f32")]
        let y: Vec<f32> = targets.iter().map(|&v| v as f32).collect();
        let x = Tensor::from_slice(&x).reshape([-1, 4]);
        let y = Tensor::from_slice(&y);
        let mut order: Vec<i64> = (0..i64::try_from(inputs.len()).expect("sizes fit")).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0x5eed);
        let mut losses = Vec::with_capacity(options.epochs);
        for e in 0..options.epochs {
            order.shuffle(&mut rng);
            let mut total = 0.0;
            for chunk in order.chunks(options.batch_size.max(1)) {
                let idx = Tensor::from_slice(chunk);
                let pred = net.forward(&x.index_select(0, &idx));
                let loss = (pred - y.index_select(0, &idx)).square().mean(Kind::Float);
                opt.backward_step(&loss);
                #[expect(clippy::cast_precision_loss, reason = "batch sizes are small")]
                let w = chunk.len() as f64;
                total += loss.double_value(&[]) * w;
            }
            #[expect(clippy::cast_precision_loss, reason = "sizes are small")]
            let mean = total / inputs.len() as f64;
            losses.push(mean);
            on_epoch(e + 1, mean);
        }
        Ok((net, losses))
    }

    /// ρ̂ for queries `[B, 4]`, as `[B]`.
    pub fn forward(&self, q: &Tensor) -> Tensor {
        self.layers[1]
            .forward(&self.layers[0].forward(q).relu())
            .squeeze_dim(1)
    }

    /// Saves the weights (safetensors).
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        self.vs
            .save(path)
            .with_context(|| format!("failed to save {}", path.display()))
    }

    /// Loads weights saved by [`Surrogate::save`].
    pub fn load(path: &Path) -> anyhow::Result<Surrogate> {
        let mut s = Surrogate::new(0);
        s.vs.load(path)
            .with_context(|| format!("failed to load {}", path.display()))?;
        Ok(s)
    }
}

impl RiskFn for Surrogate {
    fn risk(&self, queries: &Tensor) -> Tensor {
        self.forward(queries)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_surrogate_learns_a_smooth_risk_surface() {
        crate::learn::threads::use_threads(1);
        let mut inputs = Vec::new();
        let mut targets = Vec::new();
        for i in 0..12 {
            for j in 0..12 {
                let (t, e) = (f64::from(i) / 11.0 - 0.5, f64::from(j) / 11.0 - 0.5);
                inputs.push([t, 0.0, e, 0.0]);
                targets.push(0.2 + 0.3 * (t - e).abs());
            }
        }
        let options = SurrogateOptions {
            epochs: 300,
            batch_size: 32,
            lr: 1e-2,
            seed: 3,
        };
        let (net, losses) = Surrogate::fit(&inputs, &targets, &options, |_, _| {}).unwrap();
        assert!(losses.last().unwrap() < &1e-3, "{losses:?}");
        let again = Surrogate::fit(&inputs, &targets, &options, |_, _| {})
            .unwrap()
            .1;
        assert_eq!(losses, again, "seeded fits are identical");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.safetensors");
        net.save(&path).unwrap();
        let q = Tensor::from_slice(&[0.3f32, 0.0, -0.2, 0.0]).reshape([1, 4]);
        let a = net.risk(&q).double_value(&[0]);
        let b = Surrogate::load(&path).unwrap().risk(&q).double_value(&[0]);
        assert_eq!(a, b);
        assert!((a - 0.35).abs() < 0.05, "{a}");
    }
}
