//! The demo pipeline's kinds (`pipelines/demo.yaml`): noisy samples of a sine, an MLP
//! fitted to them with libtorch, and a table gathering every fit. Small enough to run in
//! seconds, real enough to show sweeps, gathering, caching and training.
//!
//! Stage files: `samples.rs` (`demo.samples`), `fit.rs` (`demo.fit`), `summary.rs`
//! (`demo.summary`).

pub mod fit;
pub mod samples;
pub mod summary;
