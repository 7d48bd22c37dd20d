//! Everything that touches libtorch (through `tch`): models, training loops, thread
//! control. Nothing else in the crate names `tch`.

pub mod detector;
pub mod error_model_fit;
mod glorot;
pub mod mlp;
pub mod perception;
pub mod risk_fn;
pub mod risk_lookup;
pub mod risk_surrogate;
pub mod threads;
pub mod training;
