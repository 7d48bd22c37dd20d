//! Grouped bar charts (PNG and SVG): per category, our mean ± standard error beside a
//! reference value ± its error (e.g. the paper's), one panel per experiment.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::report::figure::{Figure, write_figure};

/// A value and its standard error; `mean` is NaN where there is none.
#[derive(Clone, Copy, Debug)]
pub struct Bar {
    /// The bar's height.
    pub mean: f64,
    /// Half the error bar.
    pub se: f64,
}

impl Bar {
    /// Mean ± standard error of `xs` (sample s.d. / √n; 0 for one value; NaN for none).
    pub fn of_samples(xs: &[f64]) -> Bar {
        if xs.is_empty() {
            return Bar {
                mean: f64::NAN,
                se: f64::NAN,
            };
        }
        #[expect(clippy::cast_precision_loss, reason = "a handful of trials")]
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let se = if xs.len() > 1 {
            (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / n.sqrt()
        } else {
            0.0
        };
        Bar { mean, se }
    }
}

/// One panel: categories along x, two bars each.
pub struct BarPanel<'a> {
    /// Panel title.
    pub title: &'a str,
    /// Category labels.
    pub labels: &'a [String],
    /// Our values, one per label.
    pub ours: &'a [Bar],
    /// Reference values, one per label.
    pub reference: &'a [Bar],
}

/// A figure of panels side by side.
pub struct BarFigure<'a> {
    /// y-axis label.
    pub y_label: &'a str,
    /// y range.
    pub y_range: (f64, f64),
    /// Decimals of the y tick labels.
    pub y_digits: usize,
    /// Legend names of the two series (drawn above the panels, never over a bar).
    pub series: (&'a str, &'a str),
    /// Decimals of the value printed above each bar (a zero-height bar still says 0).
    pub value_digits: usize,
    /// A horizontal line across every panel, with its label (e.g. an episode's step limit).
    pub limit: Option<(f64, &'a str)>,
    /// The panels.
    pub panels: &'a [BarPanel<'a>],
}

/// A panel's chart: categories along x, values along y.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

const OURS: RGBColor = RGBColor(31, 119, 180);
const REFERENCE: RGBColor = RGBColor(190, 190, 190);

impl Figure for BarFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (
            480 * u32::try_from(self.panels.len().max(1)).unwrap_or(1),
            420,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let f = self;
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let (legend, body) = root.split_vertically(30);
        f.legend(&legend)?;
        let areas = body.split_evenly((1, f.panels.len().max(1)));
        for (area, p) in areas.iter().zip(f.panels) {
            f.panel(area, p)?;
        }
        root.present().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        Ok(())
    }
}

impl BarFigure<'_> {
    /// The two series' names above the panels.
    fn legend<DB: DrawingBackend>(&self, legend: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let f = self;
        for (k, (name, color)) in [(f.series.0, OURS), (f.series.1, REFERENCE)]
            .into_iter()
            .enumerate()
        {
            let x = 70 + 330 * i32::try_from(k).unwrap_or(0);
            legend
                .draw(&Rectangle::new([(x, 10), (x + 14, 22)], color.filled()))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            legend
                .draw(&Text::new(name, (x + 20, 8), ("sans-serif", 15)))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        }
        Ok(())
    }

    /// One panel: its bars, their values and error bars, and the limit line.
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &BarPanel<'_>,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let f = self;
        #[expect(clippy::cast_precision_loss, reason = "a handful of categories")]
        let n = p.labels.len() as f64;
        let mut chart = ChartBuilder::on(area)
            .caption(p.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(-0.5..n - 0.5, f.y_range.0..f.y_range.1)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let labels = p.labels.to_vec();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(labels.len() * 2 + 1)
            .x_label_formatter(&move |x: &f64| {
                let i = x.round();
                if (x - i).abs() > 1e-6 || i < 0.0 {
                    return String::new();
                }
                #[expect(
                    clippy::cast_possible_truncation,
                    clippy::cast_sign_loss,
                    reason = "checked ≥ 0"
                )]
                labels.get(i as usize).cloned().unwrap_or_default()
            })
            .y_desc(f.y_label)
            .y_label_formatter(&|y: &f64| format!("{y:.digits$}", digits = f.y_digits))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        for (values, offset, color) in [(p.ours, -0.2, OURS), (p.reference, 0.2, REFERENCE)] {
            f.bars(&mut chart, values, offset, color)?;
        }
        if let Some((y, label)) = f.limit {
            f.limit_line(&mut chart, n, y, label)?;
        }
        Ok(())
    }

    /// One series' bars at `offset` from each category, each with its value and error bar.
    fn bars<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        values: &[Bar],
        offset: f64,
        color: RGBColor,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let f = self;
        let bars: Vec<(f64, Bar)> = values
            .iter()
            .enumerate()
            .filter(|(_, b)| b.mean.is_finite())
            .map(|(i, b)| {
                #[expect(clippy::cast_precision_loss, reason = "a handful of categories")]
                let x = i as f64 + offset;
                (x, *b)
            })
            .collect();
        chart
            .draw_series(bars.iter().map(|(x, b)| {
                Rectangle::new([(x - 0.18, 0.0), (x + 0.18, b.mean)], color.filled())
            }))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        // Each bar's value above it (above its error bar).
        let digits = f.value_digits;
        let lift = 0.015 * (f.y_range.1 - f.y_range.0);
        chart
            .draw_series(bars.iter().map(|(x, b)| {
                let top = b.mean + b.se.max(0.0) + lift;
                Text::new(
                    format!("{:.digits$}", b.mean),
                    (x - 0.17, top.min(f.y_range.1)),
                    ("sans-serif", 12).into_font().color(&BLACK),
                )
            }))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        // Error bars: a vertical stroke with caps.
        chart
            .draw_series(bars.iter().filter(|(_, b)| b.se > 0.0).flat_map(|(x, b)| {
                let (lo, hi) = (b.mean - b.se, b.mean + b.se);
                [
                    PathElement::new(vec![(*x, lo), (*x, hi)], BLACK),
                    PathElement::new(vec![(x - 0.06, lo), (x + 0.06, lo)], BLACK),
                    PathElement::new(vec![(x - 0.06, hi), (x + 0.06, hi)], BLACK),
                ]
            }))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        Ok(())
    }

    /// A dashed line across the panel at `y`, labelled at its left end.
    fn limit_line<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        n: f64,
        y: f64,
        label: &str,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let f = self;
        let dash = ShapeStyle {
            color: BLACK.to_rgba(),
            filled: false,
            stroke_width: 1,
        };
        // Dashes of 1/40 of the axis, as many gaps.
        let dashes = (0..40).map(|k| {
            let x0 = -0.5 + n * f64::from(k) / 40.0;
            PathElement::new(vec![(x0, y), (x0 + n / 80.0, y)], dash)
        });
        chart
            .draw_series(dashes)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.to_string(),
                (-0.45, y + 0.01 * (f.y_range.1 - f.y_range.0)),
                ("sans-serif", 12),
            )))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        Ok(())
    }
}

/// Writes `dir/<stem>.png` and `dir/<stem>.svg`.
pub fn write_bars(dir: &Path, stem: &str, f: &BarFigure<'_>) -> anyhow::Result<()> {
    write_figure(dir, stem, f)
}
