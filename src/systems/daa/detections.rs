//! From the detector's output map to boxes, and the closed loop's acceptance test (§5.4).
//!
//! The map (`daa-perception.md` §3) has four channels per cell of a `rows × cols` grid, each
//! cell `stride` rendered pixels square: objectness logit, dx and dy (tanh · 0.75 cells from
//! the cell centre), log box width in full-resolution pixels; box height is 3w/8. Decoding
//! keeps cells with sigmoid(objectness) > the confidence threshold (0.25) that are 3 × 3
//! local maxima. A frame counts as detected when some box's **top-left corner** lies within
//! 100 full-resolution pixels of the true centre (the authors' test, so a perfect box is
//! rejected below ≈ 91 m).

/// Channels per cell.
pub const CHANNELS: usize = 4;
/// Largest centre offset from the cell centre, in cells.
pub const MAX_OFFSET: f64 = 0.75;
/// The confidence threshold.
pub const CONFIDENCE: f64 = 0.25;
/// The acceptance tolerance, full-resolution pixels.
pub const TOLERANCE: f64 = 100.0;
/// Rendered pixels per output cell of the detector (`learn::detector`'s four stride-2
/// layers).
pub const STRIDE: i64 = 16;

/// The output grid's geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputGrid {
    /// Cell rows.
    pub rows: usize,
    /// Cell columns.
    pub cols: usize,
    /// Rendered pixels per cell.
    pub stride: f64,
    /// Full-resolution pixels per rendered pixel.
    pub scale: f64,
}

impl OutputGrid {
    /// The grid of a `width × height` rendered frame with cells `stride` pixels square.
    pub fn of_frame(width: usize, height: usize, stride: usize) -> OutputGrid {
        OutputGrid {
            rows: height / stride,
            cols: width / stride,
            stride: stride as f64,
            scale: crate::systems::daa::camera::WIDTH / width as f64,
        }
    }
}

/// One decoded box, full-resolution pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// Centre, from the left.
    pub xc: f64,
    /// Centre, from the top.
    pub yc: f64,
    /// Width.
    pub width: f64,
    /// Height (3w/8).
    pub height: f64,
    /// sigmoid(objectness).
    pub score: f64,
}

impl Detection {
    /// The top-left corner.
    pub fn corner(&self) -> (f64, f64) {
        (self.xc - self.width / 2.0, self.yc - self.height / 2.0)
    }
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The boxes in one output map (`CHANNELS × rows × cols`, channel-major), best first.
pub fn decode(map: &[f32], grid: &OutputGrid, confidence: f64) -> Vec<Detection> {
    let (rows, cols) = (grid.rows, grid.cols);
    assert_eq!(
        map.len(),
        CHANNELS * rows * cols,
        "an output map of the grid's shape"
    );
    let at = |ch: usize, r: usize, c: usize| f64::from(map[(ch * rows + r) * cols + c]);
    let mut out = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let logit = at(0, r, c);
            let score = sigmoid(logit);
            if score <= confidence {
                continue;
            }
            let mut peak = true;
            for dr in -1i64..=1 {
                for dc in -1i64..=1 {
                    let (rr, cc) = (r as i64 + dr, c as i64 + dc);
                    if (dr, dc) == (0, 0)
                        || rr < 0
                        || cc < 0
                        || rr >= rows as i64
                        || cc >= cols as i64
                    {
                        continue;
                    }
                    #[expect(
                        clippy::cast_sign_loss,
                        clippy::cast_possible_truncation,
                        reason = "checked in range"
                    )]
                    let other = at(0, rr as usize, cc as usize);
                    if other > logit {
                        peak = false;
                    }
                }
            }
            if !peak {
                continue;
            }
            let dx = at(1, r, c).tanh() * MAX_OFFSET;
            let dy = at(2, r, c).tanh() * MAX_OFFSET;
            let width = at(3, r, c).exp();
            out.push(Detection {
                xc: (c as f64 + 0.5 + dx) * grid.stride * grid.scale,
                yc: (r as f64 + 0.5 + dy) * grid.stride * grid.scale,
                width,
                height: 3.0 * width / 8.0,
                score,
            });
        }
    }
    out.sort_by(|a, b| b.score.total_cmp(&a.score));
    out
}

/// §5.4: some box, and the nearest top-left corner within `TOLERANCE` of the true centre.
pub fn accepted(boxes: &[Detection], true_centre: (f64, f64)) -> bool {
    boxes.iter().any(|b| {
        let (x, y) = b.corner();
        (x - true_centre.0).hypot(y - true_centre.1) <= TOLERANCE
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GRID: OutputGrid = OutputGrid {
        rows: 11,
        cols: 20,
        stride: 16.0,
        scale: 6.0,
    };

    fn map(cells: &[(usize, usize, [f32; 4])]) -> Vec<f32> {
        let n = GRID.rows * GRID.cols;
        let mut m = vec![0.0f32; CHANNELS * n];
        for v in &mut m[..n] {
            *v = -5.0;
        }
        for &(r, c, ch) in cells {
            for (k, v) in ch.iter().enumerate() {
                m[(k * GRID.rows + r) * GRID.cols + c] = *v;
            }
        }
        m
    }

    #[test]
    fn decoding_keeps_confident_local_maxima() {
        // A peak at (3, 4) with a weaker neighbour at (3, 5); a lone weak cell below the
        // threshold; a second peak far away.
        let m = map(&[
            (3, 4, [2.0, 0.0, 0.0, 30f32.ln()]),
            (3, 5, [1.0, 0.0, 0.0, 0.0]),
            (8, 15, [0.5, 10.0, -10.0, 60f32.ln()]),
            (0, 0, [-1.5, 0.0, 0.0, 0.0]),
        ]);
        let boxes = decode(&m, &GRID, CONFIDENCE);
        assert_eq!(boxes.len(), 2, "{boxes:?}");
        let b = boxes[0];
        assert!((b.score - sigmoid(2.0)).abs() < 1e-12);
        assert!((b.xc - 4.5 * 96.0).abs() < 1e-9 && (b.yc - 3.5 * 96.0).abs() < 1e-9);
        assert!((b.width - 30.0).abs() < 1e-4 && (b.height - 11.25).abs() < 1e-4);
        // Offsets saturate at ±0.75 cells.
        let far = boxes[1];
        assert!((far.xc - (15.5 + 0.75) * 96.0).abs() < 1e-6, "{}", far.xc);
        assert!((far.yc - (8.5 - 0.75) * 96.0).abs() < 1e-6, "{}", far.yc);
        // Below the threshold nothing is kept.
        assert!(decode(&map(&[]), &GRID, CONFIDENCE).is_empty());
    }

    #[test]
    fn the_corner_test_compares_the_top_left_corner_with_the_true_centre() {
        let perfect = |w: f64| Detection {
            xc: 960.0,
            yc: 528.0,
            width: w,
            height: 3.0 * w / 8.0,
            score: 0.9,
        };
        // A perfect box's corner is 0.534·w from the centre: accepted while w ≤ 187 px,
        // i.e. at slant ranges above ≈ 91 m.
        assert!(accepted(&[perfect(180.0)], (960.0, 528.0)));
        assert!(!accepted(&[perfect(200.0)], (960.0, 528.0)));
        assert!((17_000.0 / (100.0 / (0.5f64.hypot(3.0 / 16.0))) - 91.0).abs() < 0.5);
        // Any one good box suffices; none fails.
        let off = Detection {
            xc: 100.0,
            ..perfect(20.0)
        };
        assert!(accepted(&[off, perfect(20.0)], (960.0, 528.0)));
        assert!(!accepted(&[off], (960.0, 528.0)));
        assert!(!accepted(&[], (960.0, 528.0)));
    }
}
