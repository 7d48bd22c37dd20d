//! Line charts (PNG and SVG): a few named series of (x, y) points on shared axes, e.g. a
//! detection rate against range per perception system. Points with a non-finite y break
//! the line.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::report::figure::{Figure, write_figure};

/// One named series.
pub struct Series<'a> {
    /// Legend name.
    pub name: &'a str,
    /// The points, x ascending.
    pub points: &'a [(f64, f64)],
    /// A reference (e.g. a model's prediction): drawn thin, with crosses.
    pub reference: bool,
    /// Palette index (default: the series' position), so a series and its reference can
    /// share a colour.
    pub color: Option<usize>,
}

/// A chart.
pub struct LineFigure<'a> {
    /// Title above the chart.
    pub title: &'a str,
    /// x-axis label.
    pub x_label: &'a str,
    /// y-axis label.
    pub y_label: &'a str,
    /// x range.
    pub x_range: (f64, f64),
    /// y range.
    pub y_range: (f64, f64),
    /// The series.
    pub series: &'a [Series<'a>],
    /// Where the legend goes.
    pub legend: Legend,
}

/// Where a chart's legend goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Legend {
    /// Inside the plot, upper right.
    UpperRight,
    /// Beside the plot, in a strip to its right: for charts whose curves fill the plot.
    Beside,
}

/// Width of the strip a [`Legend::Beside`] takes, pixels.
const LEGEND_STRIP: u32 = 250;

/// A colour of the palette: Tableau's ten, every one dark enough to read on white.
pub(crate) fn palette(i: usize) -> RGBColor {
    const TEN: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = TEN[i % TEN.len()];
    RGBColor(r, g, b)
}

/// Runs of consecutive points with a finite y.
fn runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &(x, y) in points {
        if y.is_finite() {
            out.last_mut().expect("never empty").push((x, y));
        } else if !out.last().expect("never empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

impl Figure for LineFigure<'_> {
    fn size(&self) -> (u32, u32) {
        match self.legend {
            Legend::UpperRight => (720, 440),
            Legend::Beside => (720 + LEGEND_STRIP, 440),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let f = self;
        let e = |e| anyhow::anyhow!("{e:?}");
        root.fill(&WHITE).map_err(e)?;
        let (plot, strip) = match f.legend {
            Legend::UpperRight => (root.clone(), None),
            Legend::Beside => {
                let (w, _) = root.dim_in_pixel();
                let (plot, strip) = root.split_horizontally(w - LEGEND_STRIP);
                (plot, Some(strip))
            }
        };
        let mut chart = ChartBuilder::on(&plot)
            .caption(f.title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(f.x_range.0..f.x_range.1, f.y_range.0..f.y_range.1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(f.x_label)
            .y_desc(f.y_label)
            .x_label_formatter(&|x: &f64| format!("{x:.0}"))
            .y_label_formatter(&|y: &f64| format!("{y:.1}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        for (i, s) in f.series.iter().enumerate() {
            let color = palette(s.color.unwrap_or(i)).to_rgba();
            // A reference is drawn thin, with crosses.
            let style = ShapeStyle {
                color,
                filled: false,
                stroke_width: if s.reference { 1 } else { 2 },
            };
            let mut first = true;
            for run in runs(s.points) {
                if s.reference {
                    chart
                        .draw_series(run.iter().map(|p| Cross::new(*p, 4, style)))
                        .map_err(e)?;
                } else {
                    chart
                        .draw_series(run.iter().map(|p| Circle::new(*p, 3, color.filled())))
                        .map_err(e)?;
                }
                let anno = chart
                    .draw_series(std::iter::once(PathElement::new(run, style)))
                    .map_err(e)?;
                if first && strip.is_none() {
                    anno.label(s.name)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
                }
                first = false;
            }
        }
        match &strip {
            None => chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(e)?,
            Some(strip) => f.legend_beside(strip)?,
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

impl LineFigure<'_> {
    /// The legend in its strip beside the plot: each series' line (and crosses) and name.
    fn legend_beside<DB: DrawingBackend>(
        &self,
        strip: &DrawingArea<DB, Shift>,
    ) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (f, e) = (self, |e| anyhow::anyhow!("{e:?}"));
        for (i, s) in f.series.iter().enumerate() {
            let color = palette(s.color.unwrap_or(i)).to_rgba();
            let y = 60 + 24 * i32::try_from(i).unwrap_or(0);
            let style = ShapeStyle {
                color,
                filled: false,
                stroke_width: if s.reference { 1 } else { 2 },
            };
            strip
                .draw(&PathElement::new(vec![(8, y), (32, y)], style))
                .map_err(e)?;
            if s.reference {
                strip.draw(&Cross::new((20, y), 4, style)).map_err(e)?;
            }
            strip
                .draw(&Text::new(s.name, (40, y - 8), ("sans-serif", 14)))
                .map_err(e)?;
        }
        Ok(())
    }
}

/// Writes `dir/<stem>.png` and `dir/<stem>.svg`.
pub fn write_lines(dir: &Path, stem: &str, f: &LineFigure<'_>) -> anyhow::Result<()> {
    write_figure(dir, stem, f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_points_break_the_line() {
        let r = runs(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
        assert!(runs(&[(0.0, f64::NAN)]).is_empty());
    }
}
