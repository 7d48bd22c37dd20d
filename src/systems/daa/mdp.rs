//! The DAA MDP (§3.1–3.3). State (h, ḣ, a_prev, τ): relative altitude (m, positive when
//! the intruder is below), relative vertical rate (m/s), the previous effective action and
//! the time to loss of horizontal separation (s). Actions are target vertical rates.

use crate::systems::sign;

/// Target vertical rates, in this order: descend, clear of conflict, climb.
pub const ACTIONS: [f64; 3] = [-8.0, 0.0, 8.0];
/// Largest change of ḣ per 1-s step.
pub const DDH_MAX: f64 = 1.0;
/// |h| below this at τ = 0 is a collision.
pub const COLLISION_THRESHOLD: f64 = 50.0;
/// Reward of a collision.
pub const REWARD_COLLISION: f64 = -100.0;
/// Reward of any change of action.
pub const REWARD_CHANGE: f64 = -1.0;
/// Rate noise values and probabilities, added after the acceleration limit.
pub const NOISE: [(f64, f64); 3] = [(-0.5, 0.1), (0.0, 0.8), (0.5, 0.1)];

/// (h, ḣ, a_prev, τ).
pub type State = [f64; 4];

fn f32r(x: f64) -> f64 {
    #[expect(
        clippy::cast_possible_truncation,
        reason = "the authors store states as f32"
    )]
    let y = x as f32;
    f64::from(y)
}

/// T(s, a, x) (§3.2): the three successors with their probabilities. `detected` false
/// forces the action to clear of conflict.
pub fn transition(s: State, a: f64, detected: bool) -> [(State, f64); 3] {
    let [h, dh, _, tau] = s;
    let a = if detected { a } else { 0.0 };
    let h2 = h + dh;
    let dh2 = if (a - dh).abs() < DDH_MAX {
        a
    } else {
        dh + sign(a - dh) * DDH_MAX
    };
    let tau2 = (tau - 1.0).max(-1.0);
    NOISE.map(|(w, p)| ([f32r(h2), f32r(dh2 + w), f32r(a), f32r(tau2)], p))
}

/// R(s, a) (§3.3).
pub fn reward(s: State, a: f64) -> f64 {
    let [h, _, a_prev, tau] = s;
    let collision = if h.abs() < COLLISION_THRESHOLD && tau.abs() < f64::EPSILON {
        REWARD_COLLISION
    } else {
        0.0
    };
    let change = if a == a_prev { 0.0 } else { REWARD_CHANGE };
    collision + change
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transition_uses_the_old_rate_and_limits_acceleration() {
        let succ = transition([100.0, -3.0, 0.0, 10.0], 8.0, true);
        let (s, p) = succ[1];
        assert_eq!(p, 0.8);
        assert_eq!(s, [97.0, -2.0, 8.0, 9.0]);
        assert_eq!(succ[0].0[1], -2.5);
        // Missed: the action is forced to 0; ḣ within 1 of 0 snaps to it.
        let (s, _) = transition([0.0, 0.5, 8.0, 0.0], -8.0, false)[1];
        assert_eq!(s, [0.5, 0.0, 0.0, -1.0]);
    }

    #[test]
    fn reward_charges_collisions_and_changes() {
        assert_eq!(reward([10.0, 0.0, 0.0, 0.0], 0.0), -100.0);
        assert_eq!(reward([10.0, 0.0, 0.0, 1.0], 8.0), -1.0);
        assert_eq!(reward([60.0, 0.0, 8.0, 0.0], 8.0), 0.0);
    }
}
