//! The pendulum's perception network (§2.6): 360 → 64 → 64 → 2 with ReLU, a tanh output
//! scaled to physical units (θ̂ in ±π/4, ω̂ in ±1), Glorot-uniform weights and zero biases,
//! trained by Adam over unshuffled batches on the MSE in physical units, optionally plus
//! λ·ρ_α(s, ŝ − s) (the risk-sensitive loss, §2.13).

use anyhow::{Context as _, ensure};
use pipe::systems::pendulum::epoch_loss::EpochLoss;
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use tch::nn::{self, Module as _, OptimizerConfig as _};
use tch::{Device, Kind, Tensor};

use crate::learn::risk_fn::RiskFn;
use crate::learn::{glorot, training};

/// Observation length (18 × 10 × 2).
pub const INPUTS: i64 = 360;
const HIDDEN: i64 = 64;

/// The network.
pub struct Perception {
    vs: nn::VarStore,
    layers: [nn::Linear; 3],
}

/// How to train.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Passes over the data.
    pub epochs: usize,
    /// Batch size; the last batch of an epoch may be partial.
    pub batch_size: usize,
    /// Adam's learning rate (1e-3; β = (0.9, 0.999), ε = 1e-8).
    pub lr: f64,
}

/// The risk term of the loss: `lambda`·mean ρ(θ, ω, θ̂ − θ, ω̂ − ω).
pub struct RiskLoss<'a> {
    /// The differentiable risk function.
    pub term: &'a dyn RiskFn,
    /// Its weight λ.
    pub lambda: f64,
}

impl Perception {
    /// A freshly initialised network (seeded).
    pub fn new(seed: u64) -> Perception {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let vs = nn::VarStore::new(Device::Cpu);
        let root = vs.root();
        let layers = [
            glorot::linear(&root, "l1", INPUTS, HIDDEN, &mut rng),
            glorot::linear(&root, "l2", HIDDEN, HIDDEN, &mut rng),
            glorot::linear(&root, "l3", HIDDEN, 2, &mut rng),
        ];
        Perception { vs, layers }
    }

    /// (θ̂, ω̂) for a batch `[B, 360]`.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let h = self.layers[0].forward(x).relu();
        let h = self.layers[1].forward(&h).relu();
        let out = self.layers[2].forward(&h).tanh();
        out * Tensor::from_slice(&[std::f32::consts::FRAC_PI_4, 1.0])
    }

    /// Predictions for observations.
    pub fn predict(&self, obs: &[Vec<f32>]) -> anyhow::Result<Vec<(f64, f64)>> {
        if obs.is_empty() {
            return Ok(Vec::new());
        }
        let x = batch(obs)?;
        let y = tch::no_grad(|| self.forward(&x));
        let v = Vec::<f32>::try_from(y.reshape([-1])).context("failed to read predictions")?;
        Ok(v.chunks(2)
            .map(|c| (f64::from(c[0]), f64::from(c[1])))
            .collect())
    }

    /// Trains on (observation, state) pairs for `options.epochs` passes of unshuffled
    /// batches, on the MSE plus `risk` when given; returns each epoch's mean losses.
    pub fn train(
        &mut self,
        obs: &[Vec<f32>],
        states: &[[f64; 2]],
        options: &TrainOptions,
        risk: Option<&RiskLoss<'_>>,
        mut on_epoch: impl FnMut(usize, &EpochLoss),
    ) -> anyhow::Result<Vec<EpochLoss>> {
        ensure!(
            obs.len() == states.len() && !obs.is_empty(),
            "need one state per observation"
        );
        let mut opt = nn::Adam::default()
            .build(&self.vs, options.lr)
            .context("failed to build Adam")?;
        let x = batch(obs)?;
        #[expect(
            clippy::cast_possible_truncation,
            reason = "labels go to the network as f32"
        )]
        let y: Vec<f32> = states.iter().flatten().map(|&v| v as f32).collect();
        let y = Tensor::from_slice(&y).reshape([-1, 2]);
        let n = obs.len();
        let mut epochs = Vec::with_capacity(options.epochs);
        for e in 0..options.epochs {
            let (mut total, mut mse_sum, mut risk_sum) = (0.0, 0.0, 0.0);
            for range in training::batches(obs.len(), options.batch_size) {
                let (start, len) = (
                    i64::try_from(range.start).expect("sizes fit"),
                    i64::try_from(range.len()).expect("sizes fit"),
                );
                let yb = y.narrow(0, start, len);
                let pred = self.forward(&x.narrow(0, start, len));
                let mse = (&pred - &yb).square().mean(Kind::Float);
                let (loss, r) = match risk {
                    Some(rl) => {
                        let q = Tensor::cat(&[&yb, &(&pred - &yb)], 1);
                        let r = rl.term.risk(&q).mean(Kind::Float);
                        (&mse + &r * rl.lambda, r.double_value(&[]))
                    }
                    None => (mse.shallow_clone(), 0.0),
                };
                opt.backward_step(&loss);
                #[expect(clippy::cast_precision_loss, reason = "batch sizes are small")]
                let w = len as f64;
                total += loss.double_value(&[]) * w;
                mse_sum += mse.double_value(&[]) * w;
                risk_sum += r * w;
            }
            #[expect(clippy::cast_precision_loss, reason = "sizes are small")]
            let n = n as f64;
            let epoch = EpochLoss {
                loss: total / n,
                mse: mse_sum / n,
                risk: risk_sum / n,
            };
            on_epoch(e + 1, &epoch);
            epochs.push(epoch);
        }
        Ok(epochs)
    }

    /// Saves the weights (safetensors).
    pub fn save(&self, path: &std::path::Path) -> anyhow::Result<()> {
        self.vs
            .save(path)
            .with_context(|| format!("failed to save {}", path.display()))
    }

    /// Loads weights saved by [`Perception::save`].
    pub fn load(path: &std::path::Path) -> anyhow::Result<Perception> {
        let mut p = Perception::new(0);
        p.vs.load(path)
            .with_context(|| format!("failed to load {}", path.display()))?;
        Ok(p)
    }
}

fn batch(obs: &[Vec<f32>]) -> anyhow::Result<Tensor> {
    ensure!(
        obs.iter().all(|o| o.len() == 360),
        "observations have 360 values"
    );
    let flat: Vec<f32> = obs.iter().flatten().copied().collect();
    Ok(Tensor::from_slice(&flat).reshape([-1, INPUTS]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The forward pass on fixed weights and input equals a plain-Rust evaluation of
    /// ReLU(W1 x + b1) → ReLU(W2 · + b2) → tanh(W3 · + b3) · (π/4, 1).
    #[test]
    fn forward_pass_matches_a_hand_computation() {
        crate::learn::threads::use_threads(1);
        let p = Perception::new(1);
        let w = |i: i64, j: i64, k: f32| ((i * 7 + j * 3) % 11 - 5) as f32 * k;
        let mats: Vec<(Vec<f32>, Vec<f32>, i64, i64)> = [
            (INPUTS, HIDDEN, 0.01f32),
            (HIDDEN, HIDDEN, 0.02),
            (HIDDEN, 2, 0.05),
        ]
        .iter()
        .map(|&(fi, fo, k)| {
            let ws: Vec<f32> = (0..fo)
                .flat_map(|o| (0..fi).map(move |i| w(o, i, k)))
                .collect();
            let bs: Vec<f32> = (0..fo).map(|o| (o % 3) as f32 * 0.1 - 0.1).collect();
            (ws, bs, fi, fo)
        })
        .collect();
        tch::no_grad(|| {
            for (layer, (ws, bs, fi, fo)) in p.layers.iter().zip(&mats) {
                let mut wt = layer.ws.shallow_clone();
                wt.copy_(&Tensor::from_slice(ws).reshape([*fo, *fi]));
                let mut bt = layer.bs.as_ref().unwrap().shallow_clone();
                bt.copy_(&Tensor::from_slice(bs));
            }
        });
        let x: Vec<f32> = (0..360).map(|i| (i % 17) as f32 / 17.0).collect();
        let mut h: Vec<f64> = x.iter().map(|&v| f64::from(v)).collect();
        for (k, (ws, bs, fi, fo)) in mats.iter().enumerate() {
            let (fi, fo) = (usize::try_from(*fi).unwrap(), usize::try_from(*fo).unwrap());
            h = (0..fo)
                .map(|o| {
                    let z = f64::from(bs[o])
                        + (0..fi)
                            .map(|i| f64::from(ws[o * fi + i]) * h[i])
                            .sum::<f64>();
                    if k < 2 { z.max(0.0) } else { z.tanh() }
                })
                .collect();
        }
        let want = (h[0] * std::f64::consts::FRAC_PI_4, h[1]);
        let got = p.predict(&[x]).unwrap()[0];
        assert!(
            (got.0 - want.0).abs() < 1e-5 && (got.1 - want.1).abs() < 1e-5,
            "{got:?} vs {want:?}"
        );
    }

    #[test]
    fn training_lowers_the_loss() {
        crate::learn::threads::use_threads(1);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let states: Vec<[f64; 2]> = (0..200)
            .map(|_| {
                [
                    rand::Rng::random_range(&mut rng, -0.7..0.7),
                    rand::Rng::random_range(&mut rng, -1.0..1.0),
                ]
            })
            .collect();
        let obs: Vec<Vec<f32>> = states
            .iter()
            .map(|s| pipe::systems::pendulum::render::observe(s[0], s[1], 0.0, &mut rng))
            .collect();
        let options = TrainOptions {
            epochs: 60,
            batch_size: 32,
            lr: 1e-3,
        };
        let mut p = Perception::new(2);
        let losses = p.train(&obs, &states, &options, None, |_, _| {}).unwrap();
        let (first, last) = (losses[0].mse, losses.last().unwrap().mse);
        assert!(last < first / 3.0, "{first} → {last}");
        let mut again = Perception::new(2);
        let same = again
            .train(&obs, &states, &options, None, |_, _| {})
            .unwrap();
        assert_eq!(losses, same, "seeded training is deterministic");

        // A risk term that charges positive θ errors pulls predictions of θ down.
        struct Tilt;
        impl RiskFn for Tilt {
            fn risk(&self, q: &Tensor) -> Tensor {
                q.select(1, 2)
            }
        }
        let risk = RiskLoss {
            term: &Tilt,
            lambda: 0.5,
        };
        let mut tilted = Perception::new(2);
        let with_risk = tilted
            .train(&obs, &states, &options, Some(&risk), |_, _| {})
            .unwrap();
        let bias = |p: &Perception| {
            let pred = p.predict(&obs).unwrap();
            pred.iter()
                .zip(&states)
                .map(|(h, s)| h.0 - s[0])
                .sum::<f64>()
                / 200.0
        };
        assert!(
            bias(&tilted) < bias(&p) - 0.05,
            "{} vs {}",
            bias(&tilted),
            bias(&p)
        );
        let last = with_risk.last().unwrap();
        assert!((last.loss - (last.mse + 0.5 * last.risk)).abs() < 1e-6 + last.loss.abs() * 1e-3);
    }
}
