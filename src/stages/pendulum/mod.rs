//! Pendulum stage kinds. Stage files: `risk_solve.rs` (`pendulum.risk_solve`),
//! `risk_maps.rs` (`pendulum.risk_maps`), `dataset.rs` (`pendulum.dataset`,
//! `pendulum.risk_dataset`), `risk_function.rs` (`pendulum.risk_function`,
//! `pendulum.risk_surrogate`), `train.rs` (`pendulum.train`), `evaluate.rs`
//! (`pendulum.evaluate`), `report.rs` (`pendulum.report`); `artifacts.rs` holds what they
//! write about their results.

pub mod artifacts;
pub mod dataset;
pub mod evaluate;
pub mod report;
pub mod risk_function;
pub mod risk_maps;
pub mod risk_solve;
pub mod train;
