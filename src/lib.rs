//! `pipe`: risk-driven design of perception systems as a declarative, content-hash-cached,
//! parallel experiment pipeline.
//!
//! | module | owns | on disk |
//! |---|---|---|
//! | [`cli`] | argument parsing, printing, progress bars, environment, exit codes | — |
//! | [`engine`] | pipeline files, sweeps, fingerprints, the store, the scheduler | `pipelines/`, `cache/v1/` |
//! | [`stages`] | the kinds a pipeline can use: thin adapters over the modules below | — |
//! | [`learn`] | everything that touches libtorch (through `tch`) | — |
//!
//! Dependencies point one way: `cli → engine + stages`, `stages → engine + learn`; the
//! engine imports no domain module.

pub mod cli;
pub mod engine;
pub mod learn;
pub mod report;
pub mod risk;
pub mod stages;
pub mod systems;
