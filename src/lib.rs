//! `pipe`: risk-driven design of perception systems as a declarative, content-hash-cached,
//! parallel experiment pipeline.
//!
//! | module | owns | on disk |
//! |---|---|---|
//! | [`cli`] | argument parsing, printing, progress bars, environment, exit codes | — |
//! | [`engine`] | pipeline files, sweeps, fingerprints, the store, the scheduler | `pipelines/`, `cache/v1/` |
//! | [`backends`] | where instances run besides this thread (workers, Slurm) and shared caches; a whole run with its journal and reports | `reports/`, `cache/v1/slurm/` |
//! | [`process`] | the processes `pipe` starts: signals, the watchdog | — |
//! | [`stages`] | the kinds a pipeline can use: thin adapters over the modules below | — |
//! | [`risk`], [`systems`], [`report`] | the numerics of the paper, tables and figures | — |
//!
//! Dependencies point one way: `cli → backends + stages`, `backends → engine`,
//! `stages → engine + systems`, `engine → process`; the engine imports no domain module and
//! none of its backends (`tests/it/architecture.rs` holds these, and finds no import circle). Nothing here links libtorch: the `pipe-torch` crate
//! (`crates/torch`) holds everything that does (`learn`) and the `pipe-worker` binary that
//! runs the kinds needing it.

pub mod backends;
pub mod cli;
pub mod engine;
pub mod process;
pub mod report;
pub mod risk;
pub mod stages;
pub mod systems;
