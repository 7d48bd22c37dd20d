//! The pendulum's perception network (§2.6): 360 → 64 → 64 → 2 with ReLU, a tanh output
//! scaled to physical units (θ̂ in ±π/4, ω̂ in ±1), Glorot-uniform weights and zero biases,
//! trained by Adam on the MSE in physical units over unshuffled batches.

use anyhow::{Context as _, ensure};
use tch::nn::{self, Module as _, OptimizerConfig as _};
use tch::{Device, Kind, Tensor};

/// Observation length (18 × 10 × 2).
pub const INPUTS: i64 = 360;
const HIDDEN: i64 = 64;

/// The network.
pub struct Perception {
    vs: nn::VarStore,
    layers: [nn::Linear; 3],
}

fn glorot(vs: &nn::Path<'_>, name: &str, fan_in: i64, fan_out: i64) -> nn::Linear {
    #[expect(clippy::cast_precision_loss, reason = "layer sizes are small")]
    let a = (6.0 / (fan_in + fan_out) as f64).sqrt();
    nn::linear(
        vs / name,
        fan_in,
        fan_out,
        nn::LinearConfig {
            ws_init: nn::Init::Uniform { lo: -a, up: a },
            bs_init: Some(nn::Init::Const(0.0)),
            bias: true,
        },
    )
}

impl Perception {
    /// A freshly initialised network (seeded).
    pub fn new(seed: u64) -> Perception {
        #[expect(
            clippy::cast_possible_wrap,
            reason = "seeds are reinterpreted, not compared"
        )]
        tch::manual_seed(seed as i64);
        let vs = nn::VarStore::new(Device::Cpu);
        let root = vs.root();
        let layers = [
            glorot(&root, "l1", INPUTS, HIDDEN),
            glorot(&root, "l2", HIDDEN, HIDDEN),
            glorot(&root, "l3", HIDDEN, 2),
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

    /// Trains on (observation, state) pairs with MSE for `epochs` passes of unshuffled
    /// batches of `batch_size` (the last one partial); returns the mean loss of each epoch.
    pub fn train_mse(
        &mut self,
        obs: &[Vec<f32>],
        states: &[[f64; 2]],
        epochs: usize,
        batch_size: usize,
        lr: f64,
        mut on_epoch: impl FnMut(usize, f64),
    ) -> anyhow::Result<Vec<f64>> {
        ensure!(
            obs.len() == states.len() && !obs.is_empty(),
            "need one state per observation"
        );
        let mut opt = nn::Adam::default()
            .build(&self.vs, lr)
            .context("failed to build Adam")?;
        let x = batch(obs)?;
        #[expect(
            clippy::cast_possible_truncation,
            reason = "labels go to the network as f32"
        )]
        let y: Vec<f32> = states.iter().flatten().map(|&v| v as f32).collect();
        let y = Tensor::from_slice(&y).reshape([-1, 2]);
        let n = i64::try_from(obs.len()).expect("sizes fit");
        let b = i64::try_from(batch_size.max(1)).expect("sizes fit");
        let mut losses = Vec::with_capacity(epochs);
        for e in 0..epochs {
            let mut total = 0.0;
            let mut start = 0;
            while start < n {
                let len = b.min(n - start);
                let loss = (self.forward(&x.narrow(0, start, len)) - y.narrow(0, start, len))
                    .square()
                    .mean(Kind::Float);
                opt.backward_step(&loss);
                #[expect(clippy::cast_precision_loss, reason = "batch sizes are small")]
                let w = len as f64;
                total += loss.double_value(&[]) * w;
                start += len;
            }
            #[expect(clippy::cast_precision_loss, reason = "sizes are small")]
            let mean = total / n as f64;
            losses.push(mean);
            on_epoch(e + 1, mean);
        }
        Ok(losses)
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
            .map(|s| crate::systems::pendulum::render::observe(s[0], s[1], 0.0, &mut rng))
            .collect();
        let mut p = Perception::new(2);
        let losses = p.train_mse(&obs, &states, 60, 32, 1e-3, |_, _| {}).unwrap();
        assert!(
            losses.last().unwrap() < &(losses[0] / 3.0),
            "{} → {}",
            losses[0],
            losses.last().unwrap()
        );
    }
}
