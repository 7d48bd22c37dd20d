//! Report outputs: tables (polars → CSV + Parquet), figures (plotters → PNG + SVG) and
//! documents (Markdown + HTML). Stages call these; nothing here knows a pipeline.

pub mod bars;
pub mod document;
mod figure;
mod font;
pub mod grouping;
pub mod heatmap;
pub mod image;
pub mod lines;
pub mod paired;
pub mod provenance;
pub mod table;
