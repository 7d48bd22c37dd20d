//! Report outputs: tables (polars → CSV + Parquet) and figures (plotters → PNG + SVG).
//! Stages call these; nothing here knows a pipeline.

pub mod heatmap;
pub mod table;
