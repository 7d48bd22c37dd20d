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
                h = h.relu();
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
                    flat.extend(options.sensor.expose(&data.frames[i], noise));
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
mod tests {
    use super::*;

    /// A plain-Rust 2-D convolution (zero padding k/2), for checking libtorch's.
    fn conv(
        x: &[f32],
        (c, h, w): (usize, usize, usize),
        wt: &[f32],
        b: &[f32],
        (o, k, s): (usize, usize, usize),
    ) -> (Vec<f32>, usize, usize) {
        let p = k / 2;
        let (ho, wo) = ((h + 2 * p - k) / s + 1, (w + 2 * p - k) / s + 1);
        let mut y = vec![0.0f32; o * ho * wo];
        for oc in 0..o {
            for i in 0..ho {
                for j in 0..wo {
                    let mut acc = b[oc];
                    for ic in 0..c {
                        for di in 0..k {
                            for dj in 0..k {
                                let (yi, xj) = (
                                    (i * s + di) as i64 - p as i64,
                                    (j * s + dj) as i64 - p as i64,
                                );
                                if yi < 0 || xj < 0 || yi >= h as i64 || xj >= w as i64 {
                                    continue;
                                }
                                #[expect(
                                    clippy::cast_sign_loss,
                                    clippy::cast_possible_truncation,
                                    reason = "checked"
                                )]
                                let v = x[(ic * h + yi as usize) * w + xj as usize];
                                acc += v * wt[((oc * c + ic) * k + di) * k + dj];
                            }
                        }
                    }
                    y[(oc * ho + i) * wo + j] = acc;
                }
            }
        }
        (y, ho, wo)
    }

    #[test]
    fn forward_matches_a_hand_computation_and_has_the_grid_shape() {
        let d = Detector::new(11, Device::Cpu);
        assert!(
            (29_000..32_000).contains(&d.parameters()),
            "{}",
            d.parameters()
        );
        // A 32 × 48 frame: output 2 × 3.
        let (h, w) = (32usize, 48usize);
        let frame: Vec<f32> = (0..h * w)
            .map(|i| ((i * 37 % 101) as f32) / 100.0)
            .collect();
        let maps = d
            .output_maps(std::slice::from_ref(&frame), h as i64, w as i64)
            .unwrap();
        assert_eq!(maps[0].len(), 4 * 2 * 3);
        let mut x: Vec<f32> = frame.iter().map(|v| (v - 0.6) / 0.2).collect();
        let (mut c, mut hh, mut ww) = (1usize, h, w);
        for (i, (layer, &(_, o, k, s))) in d.layers.iter().zip(LAYERS.iter()).enumerate() {
            let wt = Vec::<f32>::try_from(layer.ws.reshape([-1])).unwrap();
            let b = Vec::<f32>::try_from(layer.bs.as_ref().unwrap().shallow_clone()).unwrap();
            let (y, ho, wo) = conv(
                &x,
                (c, hh, ww),
                &wt,
                &b,
                (o as usize, k as usize, s as usize),
            );
            x = if i + 1 < LAYERS.len() {
                y.into_iter().map(|v| v.max(0.0)).collect()
            } else {
                y
            };
            (c, hh, ww) = (o as usize, ho, wo);
        }
        for (a, b) in maps[0].iter().zip(&x) {
            assert!((a - b).abs() < 1e-4 * (1.0 + b.abs()), "{a} vs {b}");
        }
        // The objectness prior, and a full frame maps to the 11 × 20 grid.
        let last = Vec::<f32>::try_from(d.layers[6].bs.as_ref().unwrap().shallow_clone()).unwrap();
        assert_eq!(last, [OBJECTNESS_BIAS, 0.0, 0.0, 0.0]);
        let full = d.output_maps(&[vec![0.6; 176 * 320]], 176, 320).unwrap();
        assert_eq!(full[0].len(), 4 * 11 * 20);
    }

    #[test]
    fn training_lowers_the_loss_and_is_deterministic() {
        // 48 × 64 frames (a 3 × 4 grid): a bright 6-px square on grey noise in half of them.
        let (h, w) = (48usize, 64usize);
        let mut frames = Vec::new();
        let mut targets = Vec::new();
        for k in 0..64usize {
            let mut f = vec![120u8; h * w];
            let t = if k % 2 == 0 {
                let (r, c) = (k % 3, (k / 3) % 4);
                let (y0, x0) = (r * 16 + 5, c * 16 + 5);
                for y in y0..y0 + 6 {
                    for x in x0..x0 + 6 {
                        f[y * w + x] = 250;
                    }
                }
                #[expect(clippy::cast_possible_wrap, reason = "small")]
                Some(Target {
                    row: r as i64,
                    col: c as i64,
                    dx: 0.0,
                    dy: 0.0,
                    log_width: 40f32.ln(),
                })
            } else {
                None
            };
            frames.push(f);
            targets.push(t);
        }
        let data = TrainingSet {
            frames: &frames,
            height: h as i64,
            width: w as i64,
            targets: &targets,
            risk: None,
        };
        let options = TrainOptions {
            epochs: 12,
            batch_size: 16,
            max_lr: 5e-3,
            shuffle_seed: 1,
            noise_seed: 2,
            sensor: Sensor::default(),
        };
        crate::learn::threads::use_threads(1);
        let mut a = Detector::new(5, Device::Cpu);
        let la = a.train(&data, &options, |_, _| {}).unwrap();
        assert!(la[la.len() - 1] < 0.5 * la[0], "{la:?}");
        let mut b = Detector::new(5, Device::Cpu);
        let lb = b.train(&data, &options, |_, _| {}).unwrap();
        assert_eq!(la, lb, "seeded training on CPU is deterministic");
        // The trained objectness peaks at the positive cell of a training image.
        let map = a
            .output_maps(
                &[Sensor { sigma: 0.0 }.expose(&frames[0], Noise::image(0, 0))],
                h as i64,
                w as i64,
            )
            .unwrap();
        let obj = &map[0][..12];
        let best = (0..12).max_by(|&i, &j| obj[i].total_cmp(&obj[j])).unwrap();
        assert_eq!(best, 0, "{obj:?}");
    }

    /// The risk term's value and gradient against a hand computation on a 1 × 2 grid.
    #[test]
    fn the_risk_term_matches_a_hand_computation() {
        // Two images, a 1 × 2 grid; logits of channel 0 are (o00, o01) and (o10, o11).
        let logits = [0.3f32, -1.2, 2.0, 0.5];
        let mut raw = vec![0.0f32; 2 * 4 * 2];
        for i in 0..2 {
            for c in 0..2 {
                raw[i * 8 + c] = logits[i * 2 + c];
            }
        }
        let target = |col| Target {
            row: 0,
            col,
            dx: 0.0,
            dy: 0.0,
            log_width: 0.0,
        };
        let targets = [Some(target(1)), None];
        let risks = [[2.0f32, 7.0], [1.0, 9.0]];
        let plain = |out: &Tensor| Detector::loss(out, &targets, None).double_value(&[]);
        let out = Tensor::from_slice(&raw)
            .reshape([2, 4, 1, 2])
            .set_requires_grad(true);
        let lambda = 0.5;
        let with = Detector::loss(
            &out,
            &targets,
            Some(DetectorRisk {
                lambda,
                risks: &risks,
            }),
        );
        // Only image 0's positive cell (o01 = −1.2) carries the term.
        let p = 1.0 / (1.0 + (1.2f64).exp());
        let term = lambda * (p * 2.0 + (1.0 - p) * 7.0) / 2.0;
        let base = plain(&out.detach());
        assert!((with.double_value(&[]) - base - term).abs() < 1e-5);
        with.backward();
        let g = Vec::<f32>::try_from(out.grad().reshape([-1])).unwrap();
        // d/do01: BCE (p − 1)/B plus λ·(dr − ndr)·p(1 − p)/B.
        let want = (p - 1.0) / 2.0 + lambda * (2.0 - 7.0) * p * (1.0 - p) / 2.0;
        assert!((f64::from(g[1]) - want).abs() < 1e-5, "{} vs {want}", g[1]);
        // A cell without a target gets the BCE gradient only: σ(o)/B.
        let q = 1.0 / (1.0 + (-0.3f64).exp());
        assert!((f64::from(g[0]) - q / 2.0).abs() < 1e-5, "{}", g[0]);
        // Image 1 has no target: nothing of its risks enters.
        let r = 1.0 / (1.0 + (-2.0f64).exp());
        assert!((f64::from(g[8]) - r / 2.0).abs() < 1e-5, "{}", g[8]);
    }

    #[test]
    fn weights_are_seeded_and_round_trip_through_a_file() {
        let a = Detector::new(3, Device::Cpu);
        let b = Detector::new(3, Device::Cpu);
        let frame = vec![vec![0.5f32; 64 * 64]];
        assert_eq!(
            a.output_maps(&frame, 64, 64).unwrap(),
            b.output_maps(&frame, 64, 64).unwrap()
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("detector.safetensors");
        a.save(&path).unwrap();
        let c = Detector::load(&path, Device::Cpu).unwrap();
        assert_eq!(
            a.output_maps(&frame, 64, 64).unwrap(),
            c.output_maps(&frame, 64, 64).unwrap()
        );
        let other = Detector::new(4, Device::Cpu);
        assert_ne!(
            a.output_maps(&frame, 64, 64).unwrap(),
            other.output_maps(&frame, 64, 64).unwrap()
        );
    }
}
