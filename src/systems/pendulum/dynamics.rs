//! One step of the pendulum (§2.1–2.2), in the authors' exact order: semi-implicit (ω
//! first, θ from the new ω), θ wrapped to [−π, π), ω clipped *after* the θ update, the
//! result stored as f32.

/// g = 10, m = 1, l = 1.
pub const G: f64 = 10.0;
/// Time step, s.
pub const DT: f64 = 0.05;
/// |ω| limit, rad/s.
pub const MAX_SPEED: f64 = 8.0;
/// |a| limit, N·m.
pub const MAX_TORQUE: f64 = 2.0;
/// Failure when |θ| exceeds this.
pub const FAILURE_THRESH: f64 = std::f64::consts::FRAC_PI_4;

/// (θ, ω).
pub type State = [f64; 2];

/// What a step returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// The next state (f32-rounded, as the authors store it).
    Next(State),
    /// |θ| was above the failure threshold: the episode is over (the sentinel state).
    Failed,
}

/// wrap(x) = mod(x + π, 2π) − π, in [−π, π).
pub fn wrap(x: f64) -> f64 {
    (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

/// One step from `s` under torque `a`.
#[expect(
    clippy::cast_possible_truncation,
    reason = "the authors store the state as f32"
)]
pub fn step(s: State, a: f64) -> Step {
    let [theta, omega] = s;
    if theta.abs() > FAILURE_THRESH {
        return Step::Failed;
    }
    let a = a.clamp(-MAX_TORQUE, MAX_TORQUE);
    let omega2 = omega + (-(3.0 * G / 2.0) * (theta + std::f64::consts::PI).sin() + 3.0 * a) * DT;
    let theta2 = wrap(theta + omega2 * DT);
    let omega2 = omega2.clamp(-MAX_SPEED, MAX_SPEED);
    Step::Next([f64::from(theta2 as f32), f64::from(omega2 as f32)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_step_is_semi_implicit_and_clipped_after() {
        // ω' = 0 + (15 sin 0.1 + 3·2)·0.05 (a clipped from 5 to 2); θ' = 0.1 + ω'·0.05.
        let Step::Next([th, om]) = step([0.1, 0.0], 5.0) else {
            panic!("failed")
        };
        let om_want = (15.0 * 0.1f64.sin() + 6.0) * 0.05;
        assert!((om - om_want).abs() < 1e-6);
        assert!((th - (0.1 + om_want * 0.05)).abs() < 1e-6);
        // ω clipped to 8 only after θ moved with the unclipped rate.
        let Step::Next([th, om]) = step([0.0, 7.99], 2.0) else {
            panic!("failed")
        };
        assert_eq!(om, 8.0);
        assert!((th - (7.99 + 0.3) * 0.05).abs() < 1e-6);
        assert_eq!(step([0.8, 0.0], 0.0), Step::Failed);
        assert!((wrap(std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12);
    }
}
