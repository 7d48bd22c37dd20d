//! The detector's unit tests: shapes, the loss by hand, seeded training.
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
