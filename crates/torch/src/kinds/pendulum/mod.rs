//! Runs of the pendulum worker kinds.

pub mod evaluate;
pub mod risk_surrogate;
pub mod train;
