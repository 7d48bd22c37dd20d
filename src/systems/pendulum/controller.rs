//! The rule-based controller (§2.4, `continuous_rule(0.0, 2.0, -1)`): with perceived
//! (θ̂, ω̂), ω_target = sign(θ̂)·√(60(1 − cos θ̂)) and a = −ω̂ − ω_target (no clipping here;
//! the dynamics clip).

use crate::systems::sign;

/// The torque for perceived state (θ̂, ω̂).
pub fn control(theta: f64, omega: f64) -> f64 {
    let target = sign(theta) * (60.0 * (1.0 - theta.cos())).sqrt();
    -omega - target
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controller_at_chosen_points() {
        assert_eq!(control(0.0, 0.0), 0.0);
        assert_eq!(control(0.0, 0.5), -0.5);
        let t = (60.0 * (1.0 - 0.2f64.cos())).sqrt();
        assert!((control(0.2, 0.1) - (-0.1 - t)).abs() < 1e-12);
        assert!((control(-0.2, 0.1) - (-0.1 + t)).abs() < 1e-12);
    }

    #[test]
    fn sign_of_zero_is_zero() {
        assert_eq!(crate::systems::sign(0.0), 0.0);
        assert_eq!(crate::systems::sign(-0.0), 0.0);
        assert_eq!(crate::systems::sign(-3.0), -1.0);
    }
}
