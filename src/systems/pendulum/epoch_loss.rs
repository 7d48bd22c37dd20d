//! [`EpochLoss`]: one training epoch's mean losses, as `pendulum.train` records them.

use serde::{Deserialize, Serialize};

/// One epoch's mean losses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochLoss {
    /// The minimised loss, MSE + λ·risk.
    pub loss: f64,
    /// The MSE part.
    pub mse: f64,
    /// The mean risk term (before λ); 0 without one.
    pub risk: f64,
}
