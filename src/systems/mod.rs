//! Pure domain models: the inverted pendulum and vision-based detect-and-avoid. No engine,
//! no libtorch.

pub mod daa;
pub mod pendulum;

/// sign(x) with sign(0) = 0 (Julia's `sign`; Rust's `f64::signum(0.0)` is 1).
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}
