//! `pipe`: risk-driven design of perception systems as a declarative, content-hash-cached,
//! parallel experiment pipeline.
//!
//! | module | owns | on disk |
//! |---|---|---|
//! | [`cli`] | argument parsing, printing, progress bars, environment, exit codes | — |
//! | [`engine`] | pipeline files, sweeps, fingerprints, the store, the scheduler | `pipelines/`, `cache/v1/` |
//! | [`stages`] | the kinds a pipeline can use: thin adapters over the modules below | — |
//! | [`risk`], [`systems`], [`report`] | the numerics of the paper, tables and figures | — |
//!
//! Dependencies point one way: `cli → engine + stages`, `stages → engine + systems`; the
//! engine imports no domain module. Nothing here links libtorch: the `pipe-torch` crate
//! (`crates/torch`) holds everything that does (`learn`) and the `pipe-worker` binary that
//! runs the kinds needing it.

pub mod cli;
pub mod engine;
pub mod report;
pub mod risk;
pub mod stages;
pub mod systems;
