//! A small fully connected network (tanh hidden layers) fitted by Adam to minimise mean
//! squared error, on CPU, seeded and deterministic.

use anyhow::{Context as _, ensure};
use tch::nn::{self, Module as _, OptimizerConfig as _};
use tch::{Device, Kind, Tensor};

/// How to fit.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Width of each hidden layer.
    pub hidden: Vec<usize>,
    /// Passes over the data (full batch).
    pub epochs: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Seeds the initial weights.
    pub seed: u64,
}

/// A fitted model's training curve and final error.
#[derive(Clone, Debug)]
pub struct Fit {
    /// Mean squared error after each epoch.
    pub losses: Vec<f64>,
    /// Predictions on the training inputs after the last epoch.
    pub predictions: Vec<f64>,
}

/// Fits `y ≈ f(x)` for rows `x` (each of `x[0].len()` features) and targets `y`.
pub fn fit(x: &[Vec<f64>], y: &[f64], options: &FitOptions) -> anyhow::Result<Fit> {
    ensure!(
        !x.is_empty() && x.len() == y.len(),
        "need as many targets as inputs"
    );
    let features = x[0].len();
    ensure!(
        x.iter().all(|r| r.len() == features),
        "rows differ in length"
    );
    #[expect(
        clippy::cast_possible_wrap,
        reason = "seeds are reinterpreted, not compared"
    )]
    tch::manual_seed(options.seed as i64);
    let vs = nn::VarStore::new(Device::Cpu);
    let mut net = nn::seq();
    let mut width = features;
    for (i, &h) in options.hidden.iter().enumerate() {
        net = net
            .add(nn::linear(
                vs.root() / format!("l{i}"),
                to_i64(width),
                to_i64(h),
                nn::LinearConfig::default(),
            ))
            .add_fn(Tensor::tanh);
        width = h;
    }
    net = net.add(nn::linear(
        vs.root() / "out",
        to_i64(width),
        1,
        nn::LinearConfig::default(),
    ));
    let flat: Vec<f32> = x.iter().flatten().map(|&v| v as f32).collect();
    let xs = Tensor::from_slice(&flat).reshape([to_i64(x.len()), to_i64(features)]);
    let ys_flat: Vec<f32> = y.iter().map(|&v| v as f32).collect();
    let ys = Tensor::from_slice(&ys_flat).reshape([to_i64(y.len()), 1]);
    let mut opt = nn::Adam::default()
        .build(&vs, options.lr)
        .context("failed to build the optimizer")?;
    let mut losses = Vec::with_capacity(options.epochs);
    for _ in 0..options.epochs {
        let loss = (net.forward(&xs) - &ys).square().mean(Kind::Float);
        opt.backward_step(&loss);
        losses.push(loss.double_value(&[]));
    }
    let predictions = tch::no_grad(|| net.forward(&xs)).reshape([-1]);
    let predictions = Vec::<f32>::try_from(&predictions)
        .context("failed to read predictions")?
        .into_iter()
        .map(f64::from)
        .collect();
    Ok(Fit {
        losses,
        predictions,
    })
}

fn to_i64(n: usize) -> i64 {
    i64::try_from(n).expect("sizes fit in i64")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The libtorch toolchain works: an MLP fitted to a few hundred points of a sine
    /// learns it (the loss falls by an order of magnitude), reproducibly.
    #[test]
    fn mlp_fit_lowers_the_loss_and_is_deterministic() {
        crate::learn::threads::use_threads(1);
        let x: Vec<Vec<f64>> = (0..300).map(|i| vec![f64::from(i) / 50.0 - 3.0]).collect();
        let y: Vec<f64> = x.iter().map(|r| r[0].sin()).collect();
        let options = FitOptions {
            hidden: vec![32, 32],
            epochs: 300,
            lr: 1e-2,
            seed: 7,
        };
        let a = fit(&x, &y, &options).unwrap();
        let first = a.losses[0];
        let last = *a.losses.last().unwrap();
        assert!(last < first / 10.0, "loss went {first} → {last}");
        assert!(last < 0.02, "final loss {last}");
        let b = fit(&x, &y, &options).unwrap();
        assert_eq!(a.losses, b.losses);
    }
}
