//! Closed-loop episodes and the mean-time-to-failure metric (§2.3), batched across
//! episodes so a perception network can run on all of them at once.
//!
//! Each episode starts at θ0, ω0 ~ U(−0.1, 0.1) (stored as f32). Every step renders the
//! true state (with fresh pixel noise), perceives, controls and steps; a step earns 1 when
//! its pre-step state had |θ| ≤ π/4, and the step that finds |θ| > π/4 earns 0 and ends the
//! episode. The return, at most `max_steps`, is the time to failure in steps.

use rand::{Rng, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use crate::systems::pendulum::controller::control;
use crate::systems::pendulum::dynamics::{State, Step, step};
use crate::systems::pendulum::render::observe;

/// One random stream per episode, from one seed: episode `e` draws its initial state and
/// then its pixel noise step by step from stream `e`, so every perception system evaluated
/// with the same seed sees the same initial states and the same noise at the same step
/// (common random numbers).
pub fn episode_rngs(seed: u64, n: usize) -> Vec<ChaCha8Rng> {
    (0..n)
        .map(|e| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(e as u64);
            r
        })
        .collect()
}

/// Draws each episode's initial state from its own stream.
pub fn initial_states<R: Rng>(rngs: &mut [R]) -> Vec<State> {
    rngs.iter_mut()
        .map(|rng| {
            let th: f32 = rng.random_range(-0.1..0.1);
            let om: f32 = rng.random_range(-0.1..0.1);
            [f64::from(th), f64::from(om)]
        })
        .collect()
}

/// Runs every episode from `starts` in lockstep, episode `e` drawing its noise from
/// `rngs[e]`; `perceive` maps a batch of observations (one per running episode) to
/// perceived (θ̂, ω̂). Returns each episode's return.
pub fn run_episodes<R: Rng>(
    starts: &[State],
    max_steps: usize,
    pixel_noise: f64,
    rngs: &mut [R],
    mut perceive: impl FnMut(&[Vec<f32>]) -> Vec<(f64, f64)>,
) -> Vec<usize> {
    assert_eq!(starts.len(), rngs.len(), "one random stream per episode");
    let mut states: Vec<State> = starts.to_vec();
    let mut returns = vec![0usize; starts.len()];
    let mut alive: Vec<usize> = (0..starts.len()).collect();
    for _ in 0..max_steps {
        if alive.is_empty() {
            break;
        }
        let obs: Vec<Vec<f32>> = alive
            .iter()
            .map(|&e| observe(states[e][0], states[e][1], pixel_noise, &mut rngs[e]))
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

    #[test]
    fn perfect_perception_balances_and_blind_perception_fails() {
        let mut rngs = episode_rngs(4, 10);
        let starts = initial_states(&mut rngs);
        // A "perception" that reads the true state back from the episode's own bookkeeping:
        // with the true state the rule-based controller never fails.
        let mut truth = starts.clone();
        let perfect = run_episodes(&starts, 500, 0.0, &mut rngs, |obs| {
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
        let blind = run_episodes(&starts, 500, 0.0, &mut rngs, |obs| {
            vec![(0.0, 0.0); obs.len()]
        });
        assert!(mean_time_to_failure(&blind) < 100.0, "{blind:?}");
        assert!(blind.iter().all(|&r| r < 500));
    }

    #[test]
    fn one_seed_gives_every_design_the_same_episodes() {
        let a = initial_states(&mut episode_rngs(9, 5));
        assert_eq!(a, initial_states(&mut episode_rngs(9, 5)));
        assert_ne!(a, initial_states(&mut episode_rngs(10, 5)));
        assert!(
            a.windows(2).all(|w| w[0] != w[1]),
            "streams differ per episode"
        );
        assert!(a.iter().flatten().all(|v| v.abs() <= 0.1));
    }
}
