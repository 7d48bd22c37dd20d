//! Pendulum stage kinds. Stage files: `risk_solve.rs` (`pendulum.risk_solve`),
//! `risk_maps.rs` (`pendulum.risk_maps`).

pub mod risk_maps;
pub mod risk_solve;
