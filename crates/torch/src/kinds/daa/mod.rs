//! Runs of the detect-and-avoid worker kinds.

pub mod error_model;
pub mod models;
pub mod train;
