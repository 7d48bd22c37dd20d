//! Grey-level images (PNG) of small arrays, e.g. a camera observation, each cell an
//! enlarged square, panels side by side under their titles.

use std::path::Path;

use anyhow::Context as _;
use plotters::prelude::*;

use crate::report::font::register_font;

/// One panel: `values[r·cols + c]` in [0, 1] (0 black, 1 white), row 0 at the top.
pub struct GrayPanel<'a> {
    /// Title above the panel.
    pub title: &'a str,
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Row-major values.
    pub values: &'a [f64],
}

const TITLE: u32 = 28;
const GAP: u32 = 16;

/// Writes `dir/<stem>.png`: the panels in a row, each cell `scale` pixels square.
pub fn write_gray(
    dir: &Path,
    stem: &str,
    panels: &[GrayPanel<'_>],
    scale: u32,
) -> anyhow::Result<()> {
    register_font()?;
    let to_u32 = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    let width = panels
        .iter()
        .map(|p| to_u32(p.cols) * scale + GAP)
        .sum::<u32>()
        + GAP;
    let height = panels
        .iter()
        .map(|p| to_u32(p.rows) * scale)
        .max()
        .unwrap_or(0)
        + TITLE
        + GAP;
    let path = dir.join(format!("{stem}.png"));
    let draw = || -> anyhow::Result<()> {
        let root = BitMapBackend::new(&path, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let mut x0 = GAP;
        for p in panels {
            anyhow::ensure!(
                p.values.len() == p.rows * p.cols,
                "panel `{}` has the wrong size",
                p.title
            );
            root.draw(&Text::new(
                p.title.to_string(),
                (i32::try_from(x0)?, 4),
                ("sans-serif", 16),
            ))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            for r in 0..p.rows {
                for c in 0..p.cols {
                    #[expect(
                        clippy::cast_possible_truncation,
                        clippy::cast_sign_loss,
                        reason = "clamped to [0, 255]"
                    )]
                    let g = (p.values[r * p.cols + c].clamp(0.0, 1.0) * 255.0).round() as u8;
                    let (x, y) = (x0 + to_u32(c) * scale, TITLE + to_u32(r) * scale);
                    let (x, y, s) = (i32::try_from(x)?, i32::try_from(y)?, i32::try_from(scale)?);
                    root.draw(&Rectangle::new(
                        [(x, y), (x + s, y + s)],
                        RGBColor(g, g, g).filled(),
                    ))
                    .map_err(|e| anyhow::anyhow!("{e:?}"))?;
                }
            }
            x0 += to_u32(p.cols) * scale + GAP;
        }
        root.present().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        Ok(())
    };
    draw().with_context(|| format!("failed to draw {}", path.display()))
}

/// Draws the outline of the box `[x0, x1] × [y0, y1]` (in cells; row-major `values` with
/// `cols` columns) one cell wide in `value`; the parts outside the panel are dropped.
pub fn outline_box(values: &mut [f64], cols: usize, corners: [f64; 4], value: f64) {
    let [x0, y0, x1, y1] = corners;
    let rows = values.len() / cols.max(1);
    let (xr, yr) = (x0.round(), y0.round());
    let (xr1, yr1) = (x1.round(), y1.round());
    for r in 0..rows {
        for c in 0..cols {
            #[expect(clippy::cast_precision_loss, reason = "pixel indices")]
            let (x, y) = (c as f64, r as f64);
            let inside = x >= xr && x <= xr1 && y >= yr && y <= yr1;
            let edge = x == xr || x == xr1 || y == yr || y == yr1;
            if inside && edge {
                values[r * cols + c] = value;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_outline_is_one_cell_wide_and_clipped() {
        let mut v = vec![0.0; 5 * 6];
        outline_box(&mut v, 6, [1.0, 1.0, 3.0, 3.0], 1.0);
        let lit: Vec<usize> = (0..v.len()).filter(|&i| v[i] == 1.0).collect();
        assert_eq!(lit, vec![7, 8, 9, 13, 15, 19, 20, 21]);
        let mut w = vec![0.0; 4];
        outline_box(&mut w, 2, [-5.0, -5.0, 0.0, 9.0], 1.0);
        assert_eq!(w, vec![1.0, 0.0, 1.0, 0.0]);
    }
}
