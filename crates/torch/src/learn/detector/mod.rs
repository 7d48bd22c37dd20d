//! The DAA detector standing in for YOLOv5 (`daa-perception.md` §3): a fully convolutional
//! network of ≈ 30 k parameters, ReLU throughout, mapping a 320 × 176 grayscale frame to an
//! 11 × 20 grid of (objectness logit, dx, dy, log width) — stride 16 rendered pixels, 96 at
//! full resolution. Input normalised as (x − 0.6)/0.2; Glorot-uniform weights from a seeded
//! stream of our own; objectness bias −5. Decoding lives in `systems::daa::detections`.

use anyhow::{Context as _, ensure};
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use tch::nn::{self, Module as _, OptimizerConfig as _};
use tch::{Device, Kind, Reduction, Tensor};

use crate::learn::{glorot, training};
use pipe::systems::daa::detections::MAX_OFFSET;
use pipe::systems::daa::sensor::{Noise, Sensor};

/// (in channels, out channels, kernel, stride) of each layer.
pub const LAYERS: [(i64, i64, i64, i64); 7] = [
    (1, 8, 3, 2),
    (8, 16, 3, 1),
    (16, 24, 3, 2),
    (24, 32, 3, 2),
    (32, 32, 3, 2),
    (32, 32, 3, 1),
    (32, 4, 1, 1),
];
/// Initial objectness bias: a prior of sigmoid(−5) ≈ 0.7 % per cell.
pub const OBJECTNESS_BIAS: f32 = -5.0;
pub use pipe::systems::daa::detections::STRIDE;

/// The one intruder of a training image: the cell holding its centre and the regression
/// targets there (offset from the cell centre in cells, log width in full-resolution px).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Cell row.
    pub row: i64,
    /// Cell column.
    pub col: i64,
    /// Horizontal offset, cells, in [−0.5, 0.5).
    pub dx: f32,
    /// Vertical offset, cells.
    pub dy: f32,
    /// ln(box width).
    pub log_width: f32,
}

/// Clean 8-bit frames and their targets (`None`: no intruder centre in the image).
pub struct TrainingSet<'a> {
    /// Row-major frames, `height × width` bytes each.
    pub frames: &'a [Vec<u8>],
    /// Frame height, pixels.
    pub height: i64,
    /// Frame width, pixels.
    pub width: i64,
    /// One target per frame.
    pub targets: &'a [Option<Target>],
    /// The risk-sensitive loss (§3.11): λ and one risk pair per frame (`None`: the plain
    /// loss).
    pub risk: Option<DetectorRisk<'a>>,
}

/// How to train.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Passes over the data.
    pub epochs: usize,
    /// Images per batch.
    pub batch_size: usize,
    /// The one-cycle schedule's peak learning rate (Adam).
    pub max_lr: f64,
    /// Seed of the per-epoch shuffles.
    pub shuffle_seed: u64,
    /// Seed of the sensor noise, drawn fresh for every image in every epoch.
    pub noise_seed: u64,
    /// The camera's sensor: its noise is drawn fresh for every image in every epoch.
    pub sensor: Sensor,
}

/// The detector's risk term: λ and each image's (ρ(detected), ρ(missed)), for a training
/// set or one batch of it.
#[derive(Clone, Copy, Debug)]
pub struct DetectorRisk<'a> {
    /// The weight of the term.
    pub lambda: f64,
    /// One pair per image.
    pub risks: &'a [[f32; 2]],
}

/// Frames per forward pass in [`Detector::output_maps`].
pub const FORWARD_CHUNK: usize = 16;

/// The network.
pub struct Detector {
    vs: nn::VarStore,
    layers: Vec<nn::Conv2D>,
}

impl Detector {
    /// A freshly initialised network on `device` (weights from `seed`).
    pub fn new(seed: u64, device: Device) -> Detector {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let layers: Vec<nn::Conv2D> = LAYERS
            .iter()
            .enumerate()
            .map(|(i, &(c_in, c_out, k, s))| {
                glorot::conv2d(&root, &format!("c{i}"), (c_in, c_out, k), s, &mut rng)
            })
            .collect();
        let last = layers.last().expect("seven layers");
        tch::no_grad(|| {
            let bs = last.bs.as_ref().expect("biased");
            let _ = bs.get(0).shallow_clone().fill_(f64::from(OBJECTNESS_BIAS));
        });
        Detector { vs, layers }
    }

    /// The number of trainable values.
    pub fn parameters(&self) -> i64 {
        self.vs
            .trainable_variables()
            .iter()
            .map(Tensor::numel)
            .map(|n| n as i64)
            .sum()
    }

    /// Its variables (for an optimiser).
    pub fn vars(&self) -> &nn::VarStore {
        &self.vs
    }

    /// The output map `[B, 4, H/16, W/16]` of frames `[B, 1, H, W]` in [0, 1].
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = (x - 0.6) / 0.2;
        let n = self.layers.len();
        for (i, layer) in self.layers.iter().enumerate() {
            h = layer.forward(&h);
            if i + 1 < n {
                // In place: a convolution's backward needs its input, not its output, and
                // ReLU's own backward reads the result (same values, one buffer less).
                let _ = h.relu_();
            }
        }
        h
    }

    /// Output maps of `frames` (each `height × width`, row-major), one `Vec` per frame in
    /// the channel-major layout `systems::daa::detections::decode` reads. Frames go through
    /// the network [`FORWARD_CHUNK`] at a time: on the CPU that is faster than one large
    /// batch, whose first layers' activations do not stay in cache (1.6 against 2.6 ms per
    /// frame on one thread; `cargo bench --bench daa`).
    pub fn output_maps(
        &self,
        frames: &[Vec<f32>],
        height: i64,
        width: i64,
    ) -> anyhow::Result<Vec<Vec<f32>>> {
        let pixels = usize::try_from(height * width).context("frame size")?;
        ensure!(
            frames.iter().all(|f| f.len() == pixels),
            "frames of {height} × {width}"
        );
        let mut out = Vec::with_capacity(frames.len());
        for chunk in frames.chunks(FORWARD_CHUNK) {
            let flat: Vec<f32> = chunk.iter().flatten().copied().collect();
            let b = i64::try_from(chunk.len()).context("batch size")?;
            let x = Tensor::from_slice(&flat)
                .reshape([b, 1, height, width])
                .to_device(self.vs.device());
            let y = tch::no_grad(|| self.forward(&x)).to_device(Device::Cpu);
            let per = y.numel() / chunk.len();
            let v =
                Vec::<f32>::try_from(y.reshape([-1])).context("failed to read the output maps")?;
            out.extend(v.chunks(per).map(<[f32]>::to_vec));
        }
        Ok(out)
    }

    /// Objectness BCE summed over cells plus smooth-L1 on (dx, dy, log w) at the positive
    /// cell, both averaged over the batch: the loss of `out` `[B, 4, R, C]` against `targets`.
    /// With a [`DetectorRisk`], λ·t·(p̂·ρ(detected) + (1 − p̂)·ρ(missed)) is added at every cell
    /// (t = 1 at the positive cell, 0 elsewhere; p̂ = σ(objectness)), summed and averaged
    /// over the batch as the BCE is (§3.11 with YOLO's IoU target replaced by 1).
    pub fn loss(
        out: &Tensor,
        targets: &[Option<Target>],
        risk: Option<DetectorRisk<'_>>,
    ) -> Tensor {
        let size = out.size();
        let (b, rows, cols) = (size[0], size[2], size[3]);
        let cells = usize::try_from(rows * cols).expect("grid size");
        let n = targets.len();
        let mut object = vec![0.0f32; n * cells];
        let mut reg = vec![0.0f32; 3 * n * cells];
        let mut mask = vec![0.0f32; n * cells];
        for (i, t) in targets.iter().enumerate() {
            if let Some(t) = t {
                let cell = usize::try_from(t.row * cols + t.col).expect("a cell");
                object[i * cells + cell] = 1.0;
                mask[i * cells + cell] = 1.0;
                for (k, v) in [t.dx, t.dy, t.log_width].into_iter().enumerate() {
                    reg[(i * 3 + k) * cells + cell] = v;
                }
            }
        }
        let device = out.device();
        let object = Tensor::from_slice(&object)
            .reshape([b, rows, cols])
            .to_device(device);
        let mask = Tensor::from_slice(&mask)
            .reshape([b, 1, rows, cols])
            .to_device(device);
        let reg = Tensor::from_slice(&reg)
            .reshape([b, 3, rows, cols])
            .to_device(device);
        let bce = out.select(1, 0).binary_cross_entropy_with_logits::<Tensor>(
            &object,
            None,
            None,
            Reduction::Sum,
        );
        let offsets = out.narrow(1, 1, 2).tanh() * MAX_OFFSET;
        let pred = Tensor::cat(&[offsets, out.narrow(1, 3, 1)], 1);
        let box_loss = (pred.smooth_l1_loss(&reg, Reduction::None, 1.0) * &mask).sum(Kind::Float);
        let mut total = bce + box_loss;
        if let Some(r) = risk {
            assert_eq!(r.risks.len(), n, "one risk pair per image");
            let column = |k: usize| {
                let v: Vec<f32> = r.risks.iter().map(|p| p[k]).collect();
                Tensor::from_slice(&v).reshape([b, 1, 1]).to_device(device)
            };
            let (detected, missed) = (column(0), column(1));
            let p = out.select(1, 0).sigmoid();
            let expected: Tensor = &p * detected + (1.0 - &p) * missed;
            total += (expected * &object).sum(Kind::Float) * r.lambda;
        }
        #[expect(clippy::cast_precision_loss, reason = "batch sizes are small")]
        let b = b as f64;
        total / b
    }

    /// Trains with Adam on the one-cycle schedule, shuffled batches and fresh sensor noise
    /// per image and epoch; returns each epoch's mean loss.
    pub fn train(
        &mut self,
        data: &TrainingSet<'_>,
        options: &TrainOptions,
        mut on_epoch: impl FnMut(usize, f64),
    ) -> anyhow::Result<Vec<f64>> {
        let n = data.frames.len();
        ensure!(
            n > 0 && data.targets.len() == n,
            "need one target per frame"
        );
        ensure!(
            data.risk.is_none_or(|r| r.risks.len() == n),
            "need one risk pair per frame"
        );
        let pixels = usize::try_from(data.height * data.width).context("frame size")?;
        ensure!(
            data.frames.iter().all(|f| f.len() == pixels),
            "frames of the stated size"
        );
        let mut opt = nn::Adam::default()
            .build(&self.vs, options.max_lr)
            .context("failed to build Adam")?;
        let steps = options.epochs * n.div_ceil(options.batch_size.max(1));
        let mut step = 0;
        let mut losses = Vec::with_capacity(options.epochs);
        for epoch in 0..options.epochs {
            let order = training::epoch_order(n, options.shuffle_seed, epoch);
            let mut total = 0.0;
            for range in training::batches(n, options.batch_size) {
                let idx = &order[range];
                let mut flat = Vec::with_capacity(idx.len() * pixels);
                for &i in idx {
                    let noise = Noise::epoch_image(options.noise_seed, epoch, n, i);
                    options
                        .sensor
                        .expose_into(&data.frames[i], noise, &mut flat);
                }
                let b = i64::try_from(idx.len()).context("batch size")?;
                let x = Tensor::from_slice(&flat)
                    .reshape([b, 1, data.height, data.width])
                    .to_device(self.vs.device());
                let targets: Vec<Option<Target>> = idx.iter().map(|&i| data.targets[i]).collect();
                opt.set_lr(training::one_cycle(options.max_lr, steps, step));
                let risk = data.risk.filter(|r| r.lambda != 0.0);
                let risks: Vec<[f32; 2]> = risk
                    .map(|r| idx.iter().map(|&i| r.risks[i]).collect())
                    .unwrap_or_default();
                let term = risk.map(|r| DetectorRisk {
                    lambda: r.lambda,
                    risks: &risks,
                });
                let loss = Detector::loss(&self.forward(&x), &targets, term);
                opt.backward_step(&loss);
                #[expect(clippy::cast_precision_loss, reason = "batch sizes are small")]
                let w = idx.len() as f64;
                total += loss.double_value(&[]) * w;
                step += 1;
            }
            #[expect(clippy::cast_precision_loss, reason = "sizes are small")]
            let mean = total / n as f64;
            on_epoch(epoch + 1, mean);
            losses.push(mean);
        }
        Ok(losses)
    }

    /// Saves the weights (safetensors).
    pub fn save(&self, path: &std::path::Path) -> anyhow::Result<()> {
        self.vs
            .save(path)
            .with_context(|| format!("failed to save {}", path.display()))
    }

    /// Loads weights saved by [`Detector::save`] onto `device`.
    pub fn load(path: &std::path::Path, device: Device) -> anyhow::Result<Detector> {
        let mut d = Detector::new(0, device);
        d.vs.load(path)
            .with_context(|| format!("failed to load {}", path.display()))?;
        Ok(d)
    }
}

#[cfg(test)]
mod tests;
