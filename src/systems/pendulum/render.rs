//! The pendulum camera (§2.5): a 70 × 40 frame of the rod, block-averaged to 18 × 10, two
//! frames (now and one step back) per observation, optional Gaussian pixel noise.
//!
//! Pixel-exact with the authors' renderer: rod points rounded half-to-even, row/column 1
//! never painted, the frame flipped so the pivot is at the bottom, and the last row-block of
//! the downsampling only 2 rows tall.

use rand::Rng;
use rand_distr::{Distribution as _, Normal};

use crate::systems::pendulum::dynamics::DT;

/// Full-resolution frame: 70 rows × 40 columns.
pub const FRAME_ROWS: usize = 70;
/// Columns of a full frame.
pub const FRAME_COLS: usize = 40;
/// Downsampled rows.
pub const ROWS: usize = 18;
/// Downsampled columns.
pub const COLS: usize = 10;
/// Network input length: 18 × 10 × 2.
pub const OBSERVATION_LEN: usize = ROWS * COLS * 2;

/// The full frame for rod angle `phi`, row-major `[r][c]` (0-based, row 0 the top).
#[expect(
    clippy::cast_possible_truncation,
    reason = "rounded pixel coordinates are small"
)]
pub fn frame(phi: f64) -> Vec<[f64; FRAME_COLS]> {
    // P: 40 "x" rows × 70 "length" columns, 1-based as in the spec.
    let mut p = [[1.0f64; FRAME_ROWS + 1]; FRAME_COLS + 1];
    let (s, c) = phi.sin_cos();
    for u in -5i32..=5 {
        for v in 0i32..=70 {
            let (u, v) = (f64::from(u), f64::from(v));
            let x = (u * c - v * s).round_ties_even() as i64;
            let y = (u * s + v * c).round_ties_even() as i64;
            let (row, col) = (x + 20, y);
            if row > 1 && row <= FRAME_COLS as i64 && col > 1 && col <= FRAME_ROWS as i64 {
                p[row as usize][col as usize] = 0.0;
            }
        }
    }
    // F[r, c] = P[c, 71 − r] (1-based).
    (1..=FRAME_ROWS)
        .map(|r| {
            let mut row = [0.0; FRAME_COLS];
            for (c, cell) in row.iter_mut().enumerate() {
                *cell = p[c + 1][FRAME_ROWS + 1 - r];
            }
            row
        })
        .collect()
}

/// Block-averages a frame with stride 4 into 18 × 10 (row-major).
#[expect(clippy::cast_precision_loss, reason = "block sizes are tiny")]
pub fn downsample(f: &[[f64; FRAME_COLS]]) -> [[f64; COLS]; ROWS] {
    let mut out = [[0.0; COLS]; ROWS];
    for (j, out_row) in out.iter_mut().enumerate() {
        for (i, cell) in out_row.iter_mut().enumerate() {
            let rows = 4 * j..(4 * j + 4).min(FRAME_ROWS);
            let cols = 4 * i..(4 * i + 4).min(FRAME_COLS);
            let n = (rows.len() * cols.len()) as f64;
            *cell = rows
                .flat_map(|r| cols.clone().map(move |c| f[r][c]))
                .sum::<f64>()
                / n;
        }
    }
    out
}

/// Round half to even by the 1.5·2^52 trick: exact for |x| < 2^51 in the default rounding
/// mode, and free of the library call `round_ties_even` becomes on CPUs without SSE4.1.
fn round_half_even(x: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    (x + SHIFT) - SHIFT
}

/// `downsample(frame(phi))` without building the frame: the rod's pixels are marked in a
/// 70 × 40 mask and counted per block (a block's mean is its share of white pixels). Equal
/// to the reference bit for bit; 3–4× faster, which is most of an evaluation's time.
#[expect(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_precision_loss,
    reason = "rounded pixel coordinates are small; counts are tiny"
)]
pub fn downsampled_frame(phi: f64) -> [[f64; COLS]; ROWS] {
    // black[r][c] in F's coordinates (0-based): F[r, c] = P[c, 71 − r] (1-based).
    let mut black = [[false; FRAME_COLS]; FRAME_ROWS];
    let (s, c) = phi.sin_cos();
    for u in -5i32..=5 {
        for v in 0i32..=70 {
            let (u, v) = (f64::from(u), f64::from(v));
            let row = round_half_even(u * c - v * s) as i64 + 20;
            let col = round_half_even(u * s + v * c) as i64;
            if row > 1 && row <= FRAME_COLS as i64 && col > 1 && col <= FRAME_ROWS as i64 {
                black[FRAME_ROWS - col as usize][row as usize - 1] = true;
            }
        }
    }
    let mut out = [[0.0; COLS]; ROWS];
    for (j, out_row) in out.iter_mut().enumerate() {
        let rows = 4 * j..(4 * j + 4).min(FRAME_ROWS);
        for (i, cell) in out_row.iter_mut().enumerate() {
            let cols = 4 * i..(4 * i + 4).min(FRAME_COLS);
            let n = rows.len() * cols.len();
            let dark = black[rows.clone()]
                .iter()
                .map(|r| r[cols.clone()].iter().filter(|&&b| b).count())
                .sum::<usize>();
            *cell = (n - dark) as f64 / n as f64;
        }
    }
    out
}

/// The observation of (θ, ω): [now, one step back] frames, with pixel noise `sigma` (0 for
/// none) clamped to [0, 1], flattened column-major (row fastest, then column, then channel)
/// into 360 f32 values.
#[expect(clippy::cast_possible_truncation, reason = "the network takes f32")]
pub fn observe<R: Rng>(theta: f64, omega: f64, sigma: f64, rng: &mut R) -> Vec<f32> {
    let channels = [
        downsampled_frame(theta),
        downsampled_frame(theta - omega * DT),
    ];
    let noise = (sigma > 0.0).then(|| Normal::new(0.0, sigma).expect("a finite σ"));
    let mut out = Vec::with_capacity(OBSERVATION_LEN);
    for ch in &channels {
        for c in 0..COLS {
            for row in ch {
                let mut v = row[c];
                if let Some(n) = &noise {
                    v = (v + n.sample(rng)).clamp(0.0, 1.0);
                }
                out.push(v as f32);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upright_rod_matches_the_check_values() {
        let d = downsample(&frame(0.0));
        // Rows 1–17 (1-based): columns 4–7 are (0.5, 0, 0, 0.75), 1 elsewhere.
        for row in &d[..17] {
            assert_eq!(&row[3..7], &[0.5, 0.0, 0.0, 0.75]);
            assert!(row[..3].iter().chain(&row[7..]).all(|&v| v == 1.0));
        }
        assert_eq!(&d[17][3..7], &[0.75, 0.5, 0.5, 0.875]);
    }

    #[test]
    fn rounding_matches_round_ties_even() {
        for k in -2000..=2000 {
            let x = f64::from(k) * 0.05;
            for y in [x, x + 1e-12, x - 1e-12, x + 0.5, -(x + 0.5)] {
                assert_eq!(round_half_even(y), y.round_ties_even(), "{y}");
            }
        }
    }

    #[test]
    fn the_fast_path_equals_the_reference_renderer() {
        let mut angles: Vec<f64> = (0..4001).map(|k| -2.0 + f64::from(k) * 0.001).collect();
        angles.extend([
            0.0,
            -0.0,
            std::f64::consts::FRAC_PI_4,
            -std::f64::consts::FRAC_PI_4,
            3.0,
            -3.1,
        ]);
        for phi in angles {
            assert_eq!(downsampled_frame(phi), downsample(&frame(phi)), "φ = {phi}");
        }
    }

    #[test]
    fn observations_are_two_channels_in_column_major_order() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        let o = observe(0.0, 0.0, 0.0, &mut rng);
        assert_eq!(o.len(), OBSERVATION_LEN);
        // Column 4 (index 3) of channel 1, rows 1–17: 0.5; the second channel equals it at ω = 0.
        assert!(o[3 * ROWS..3 * ROWS + 17].iter().all(|&v| v == 0.5));
        assert_eq!(&o[..180], &o[180..]);
        let noisy = observe(0.1, 0.5, 0.5, &mut rng);
        assert!(noisy.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_ne!(noisy, observe(0.1, 0.5, 0.0, &mut rng));
    }
}
