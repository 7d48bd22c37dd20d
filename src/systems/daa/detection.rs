//! The nominal detection error model p_detect(|h|, τ) (§3.7): a 2-10-1 ReLU/sigmoid network
//! of raw (|h| in m, τ in s), evaluated in f32 as the authors did. [`ErrorModel::authors`]
//! holds their weights (which reproduce the paper's risk tables); a refit to our own detector
//! (`learn::error_model_fit`) is an [`ErrorModel`] too.

#![expect(
    clippy::excessive_precision,
    reason = "the authors' weights, digit for digit"
)]

use serde::{Deserialize, Serialize};

const W1: [[f32; 2]; 10] = [
    [0.342_231_69, -0.150_134_33],
    [-0.078_018_196, -0.361_038_83],
    [-0.349_607_17, -0.510_082_84],
    [-0.514_768_8, 0.577_018_5],
    [0.636_681_86, -0.149_230_32],
    [0.415_169_95, 0.119_231_74],
    [0.054_114_51, -2.342_270_9],
    [0.374_993_38, -0.469_706_68],
    [0.610_049_2, -0.626_149],
    [0.678_746_94, 0.241_197_68],
];
const B1: [f32; 10] = [
    0.942_404_1,
    0.0,
    0.0,
    -1.011_370_9,
    -0.898_048_34,
    0.971_717_8,
    0.841_102_7,
    0.796_068_4,
    -0.734_513_16,
    -0.974_503_93,
];
const W2: [f32; 10] = [
    0.271_317_63,
    0.641_230_8,
    0.583_180_8,
    -0.218_397_04,
    -0.188_436_22,
    0.402_787_48,
    -0.941_334_3,
    0.566_843_6,
    -0.136_904_2,
    -0.403_039_16,
];
const B2: f32 = 0.974_362_37;

/// Hidden units of the network.
pub const HIDDEN: usize = 10;
/// The authors' refit of the error model (§3.7): passes over the data.
pub const FIT_EPOCHS: usize = 250;
/// The authors' refit: images per batch (the last, partial batch is dropped).
pub const FIT_BATCH: usize = 512;
/// The authors' refit: Adam's learning rate.
pub const FIT_LR: f64 = 1e-3;

/// The weights of a 2-10-1 detection model: z = ReLU(W1·[|h|, τ] + b1), p = σ(W2·z + b2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorModel {
    /// Row i: (w_i,|h|, w_i,τ).
    pub w1: [[f32; 2]; HIDDEN],
    /// Hidden biases.
    pub b1: [f32; HIDDEN],
    /// Output weights.
    pub w2: [f32; HIDDEN],
    /// Output bias.
    pub b2: f32,
}

impl ErrorModel {
    /// The authors' fitted weights (§3.7).
    pub fn authors() -> ErrorModel {
        ErrorModel {
            w1: W1,
            b1: B1,
            w2: W2,
            b2: B2,
        }
    }

    /// Probability that the intruder is detected at relative altitude `h` and time `tau`.
    #[expect(clippy::cast_possible_truncation, reason = "the network runs in f32")]
    pub fn p(&self, h: f64, tau: f64) -> f64 {
        let x = [h.abs() as f32, tau as f32];
        let mut z = self.b2;
        for i in 0..HIDDEN {
            let a = (self.w1[i][0] * x[0] + self.w1[i][1] * x[1] + self.b1[i]).max(0.0);
            z += self.w2[i] * a;
        }
        f64::from(1.0 / (1.0 + (-z).exp()))
    }
}

/// The authors' p_detect(|h|, τ).
pub fn p_detect(h: f64, tau: f64) -> f64 {
    ErrorModel::authors().p(h, tau)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_outputs_match_the_spec() {
        let cases = [
            (
                0.0,
                [
                    0.783, 0.760, 0.557, 0.343, 0.179, 0.083, 0.036, 0.015, 0.007,
                ],
            ),
            (
                50.0,
                [
                    0.305, 0.786, 0.523, 0.246, 0.089, 0.028, 0.009, 0.003, 0.001,
                ],
            ),
        ];
        for (h, want) in cases {
            for (k, w) in want.iter().enumerate() {
                let tau = 5.0 * f64::from(u8::try_from(k).unwrap());
                let p = p_detect(h, tau);
                assert!((p - w).abs() < 6e-4, "p({h}, {tau}) = {p}, want {w}");
            }
        }
        assert!(p_detect(300.0, 0.0) < 5e-4);
        assert!((p_detect(-50.0, 5.0) - p_detect(50.0, 5.0)).abs() < 1e-12);
    }
}
