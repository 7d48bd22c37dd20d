//! Everything that touches libtorch (through `tch`): models, training loops, thread
//! control. Nothing else in the crate names `tch`.

pub mod mlp;
pub mod perception;
pub mod risk_lookup;
pub mod threads;
