//! Closed-loop episodes and the mean-time-to-failure metric (§2.3), batched across
//! episodes so a perception network can run on all of them at once.
//!
//! Each episode starts at θ0, ω0 ~ U(−0.1, 0.1) (stored as f32). Every step renders the
//! true state (with fresh pixel noise), perceives, controls and steps; a step earns 1 when
//! its pre-step state had |θ| ≤ π/4, and the step that finds |θ| > π/4 earns 0 and ends the
//! episode. The return, at most `max_steps`, is the time to failure in steps.

use rand::Rng;

use crate::systems::pendulum::controller::control;
use crate::systems::pendulum::dynamics::{State, Step, step};
use crate::systems::pendulum::render::observe;

/// Initial states of `n` episodes.
pub fn initial_states<R: Rng>(n: usize, rng: &mut R) -> Vec<State> {
    (0..n)
        .map(|_| {
            let th: f32 = rng.random_range(-0.1..0.1);
            let om: f32 = rng.random_range(-0.1..0.1);
            [f64::from(th), f64::from(om)]
        })
        .collect()
}

/// Runs every episode from `starts` in lockstep; `perceive` maps a batch of observations
/// (one per running episode) to perceived (θ̂, ω̂). Returns each episode's return.
pub fn run_episodes<R: Rng>(
    starts: &[State],
    max_steps: usize,
    pixel_noise: f64,
    rng: &mut R,
    mut perceive: impl FnMut(&[Vec<f32>]) -> Vec<(f64, f64)>,
) -> Vec<usize> {
    let mut states: Vec<State> = starts.to_vec();
    let mut returns = vec![0usize; starts.len()];
    let mut alive: Vec<usize> = (0..starts.len()).collect();
    for _ in 0..max_steps {
        if alive.is_empty() {
            break;
        }
        let obs: Vec<Vec<f32>> = alive
            .iter()
            .map(|&e| observe(states[e][0], states[e][1], pixel_noise, rng))
            .collect();
        let perceived = perceive(&obs);
        let mut still = Vec::with_capacity(alive.len());
        for (&e, (th, om)) in alive.iter().zip(perceived) {
            match step(states[e], control(th, om)) {
                Step::Next(s) => {
                    states[e] = s;
                    returns[e] += 1;
                    still.push(e);
                }
                Step::Failed => {}
            }
        }
        alive = still;
    }
    returns
}

/// Mean of the returns: the mean time to failure.
pub fn mean_time_to_failure(returns: &[usize]) -> f64 {
    #[expect(clippy::cast_precision_loss, reason = "returns are at most 500")]
    let mean = returns.iter().sum::<usize>() as f64 / returns.len().max(1) as f64;
    mean
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng as _;

    #[test]
    fn perfect_perception_balances_and_blind_perception_fails() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let starts = initial_states(10, &mut rng);
        // A "perception" that reads the true state back from the episode's own bookkeeping:
        // with the true state the rule-based controller never fails.
        let mut truth = starts.clone();
        let perfect = run_episodes(&starts, 500, 0.0, &mut rng, |obs| {
            let out: Vec<(f64, f64)> = truth.iter().take(obs.len()).map(|s| (s[0], s[1])).collect();
            for s in &mut truth {
                if let Step::Next(n) = step(*s, control(s[0], s[1])) {
                    *s = n;
                }
            }
            out
        });
        assert_eq!(mean_time_to_failure(&perfect), 500.0);
        // Always perceiving the upright rest state gives no torque: gravity wins.
        let blind = run_episodes(&starts, 500, 0.0, &mut rng, |obs| {
            vec![(0.0, 0.0); obs.len()]
        });
        assert!(mean_time_to_failure(&blind) < 100.0, "{blind:?}");
        assert!(blind.iter().all(|&r| r < 500));
    }
}
