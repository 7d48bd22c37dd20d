//! A figure written twice, as `<stem>.png` and `<stem>.svg`, from one drawing routine.

use std::path::Path;

use anyhow::Context as _;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::report::font::register_font;

/// Something that draws itself on any plotters backend.
pub(crate) trait Figure {
    /// Size in pixels.
    fn size(&self) -> (u32, u32);

    /// Draws the whole figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static;
}

/// Writes `dir/<stem>.png` and `dir/<stem>.svg`.
pub(crate) fn write_figure(dir: &Path, stem: &str, f: &impl Figure) -> anyhow::Result<()> {
    register_font()?;
    let png = dir.join(format!("{stem}.png"));
    {
        let root = BitMapBackend::new(&png, f.size()).into_drawing_area();
        f.draw(&root)
            .with_context(|| format!("failed to draw {}", png.display()))?;
    }
    let svg = dir.join(format!("{stem}.svg"));
    {
        let root = SVGBackend::new(&svg, f.size()).into_drawing_area();
        f.draw(&root)
            .with_context(|| format!("failed to draw {}", svg.display()))?;
    }
    Ok(())
}
