//! Runs of the demo worker kinds.

pub mod fit;
