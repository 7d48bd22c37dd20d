//! Heatmaps (PNG and SVG) with a colour bar, for the paper's risk, weight, policy and
//! detection maps.

use std::path::Path;

use anyhow::bail;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

use crate::report::figure::{Figure, write_figure};

/// A heatmap of `values[j·xs.len() + i]` at (xs[i], ys[j]) (cell centres, increasing).
pub struct Heatmap<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// x-axis label.
    pub x_label: &'a str,
    /// y-axis label.
    pub y_label: &'a str,
    /// Cell centres along x.
    pub xs: &'a [f64],
    /// Cell centres along y.
    pub ys: &'a [f64],
    /// Values, y-major.
    pub values: &'a [f64],
    /// Colour range (values outside clamp).
    pub range: (f64, f64),
}

fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    let mut e = Vec::with_capacity(n + 1);
    let first = if n > 1 {
        c[0] - (c[1] - c[0]) / 2.0
    } else {
        c[0] - 0.5
    };
    e.push(first);
    for w in c.windows(2) {
        e.push((w[0] + w[1]) / 2.0);
    }
    let last = if n > 1 {
        c[n - 1] + (c[n - 1] - c[n - 2]) / 2.0
    } else {
        c[0] + 0.5
    };
    e.push(last);
    e
}

impl Figure for Heatmap<'_> {
    fn size(&self) -> (u32, u32) {
        (720, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let h = self;
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let (main, bar) = root.split_horizontally(root.dim_in_pixel().0 - 110);
        let xe = edges(h.xs);
        let ye = edges(h.ys);
        let (lo, hi) = h.range;
        let mut chart = ChartBuilder::on(&main)
            .caption(h.title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(xe[0]..xe[xe.len() - 1], ye[0]..ye[ye.len() - 1])
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(h.x_label)
            .y_desc(h.y_label)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let nx = h.xs.len();
        chart
            .draw_series(h.values.iter().enumerate().map(|(k, &v)| {
                let (i, j) = (k % nx, k / nx);
                let c = ViridisRGB::get_color_normalized(v.clamp(lo, hi), lo, hi);
                Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], c.filled())
            }))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(50)
            .margin_right(10)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let (a, b) = (
                lo + (hi - lo) * k as f64 / steps as f64,
                lo + (hi - lo) * (k + 1) as f64 / steps as f64,
            );
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                ViridisRGB::get_color_normalized(a, lo, hi).filled(),
            )
        }))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        root.present().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        Ok(())
    }
}

/// Writes `dir/<stem>.png` and `dir/<stem>.svg`.
pub fn write_heatmap(dir: &Path, stem: &str, h: &Heatmap<'_>) -> anyhow::Result<()> {
    if h.values.len() != h.xs.len() * h.ys.len() {
        bail!(
            "heatmap `{stem}` has {} values for a {}×{} grid",
            h.values.len(),
            h.xs.len(),
            h.ys.len()
        );
    }
    write_figure(dir, stem, h)
}
