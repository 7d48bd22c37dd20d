//! The closed loop of §5.4: encounters flown in lockstep, the controller (hmax = 500) acting
//! on what perception reports, vertical random walks for both aircraft, NMAC counted.
//!
//! Common random numbers: encounter `e` draws its vertical noise from stream `e` of the
//! noise seed (ownship first, then intruder, each step), so every perception system meets
//! the same encounters with the same noise; a perception system that needs randomness of its
//! own draws it per (encounter, step) from a seed of its own. Perception is asked only where
//! the controller, given the true state, would alert: elsewhere detected and missed give the
//! same action (clear of conflict), so skipping those frames changes no trajectory. Which
//! frames were perceived is recorded.

use rand::{Rng, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use crate::systems::daa::controller::Policy;
use crate::systems::daa::detection::p_detect;
use crate::systems::daa::encounter::{Aircraft, Encounter, STEPS, is_nmac, mdp_state};
use crate::systems::daa::mdp::{DDH_MAX, NOISE, State};
use crate::systems::sign;

/// One frame perception is asked about.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Index of the encounter in its set.
    pub encounter: usize,
    /// Step, 0-based (the authors' t − 1).
    pub step: usize,
    /// The ownship.
    pub own: Aircraft,
    /// The intruder.
    pub intruder: Aircraft,
    /// The true controller state.
    pub state: State,
}

/// What reports detections to the controller.
pub trait Perception {
    /// Whether the intruder is detected in each frame (one answer per frame, in order).
    fn detect(&mut self, frames: &[Frame]) -> Vec<bool>;
}

/// No perception at all: the controller never alerts.
pub struct NoAlerts;

impl Perception for NoAlerts {
    fn detect(&mut self, frames: &[Frame]) -> Vec<bool> {
        vec![false; frames.len()]
    }
}

/// Perfect perception: always detected.
pub struct Perfect;

impl Perception for Perfect {
    fn detect(&mut self, frames: &[Frame]) -> Vec<bool> {
        vec![true; frames.len()]
    }
}

/// Detections drawn i.i.d. per frame: Bernoulli(p_detect(|h|, min(τ, 40))) with the §3.7
/// model, each from its own (encounter, step) stream of `seed`.
pub struct Bernoulli {
    /// The seed of the draws.
    pub seed: u64,
}

impl Perception for Bernoulli {
    fn detect(&mut self, frames: &[Frame]) -> Vec<bool> {
        frames
            .iter()
            .map(|f| {
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
                rng.set_stream((f.encounter * STEPS + f.step) as u64);
                let [h, _, _, tau] = f.state;
                rng.random::<f64>() < p_detect(h.abs(), tau.min(40.0))
            })
            .collect()
    }
}

/// What one encounter did.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Whether it was a near mid-air collision.
    pub nmac: bool,
    /// The effective action at each step.
    pub actions: Vec<f64>,
    /// Whether perception was asked at each step.
    pub perceived: Vec<bool>,
    /// Its answer there (false where it was not asked).
    pub detected: Vec<bool>,
    /// The recorded ownship and intruder at each step.
    pub own: Vec<Aircraft>,
    /// The intruder.
    pub intruder: Vec<Aircraft>,
}

fn noise<R: Rng>(rng: &mut R) -> f64 {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (w, p) in NOISE {
        acc += p;
        if u < acc {
            return w;
        }
    }
    NOISE[NOISE.len() - 1].0
}

/// §3.2 step 3: the rate moves toward the target by at most `DDH_MAX`.
fn toward(rate: f64, target: f64) -> f64 {
    if (target - rate).abs() < DDH_MAX {
        target
    } else {
        rate + sign(target - rate) * DDH_MAX
    }
}

/// Flies `encounters` (their indices in the set are `first..`) in lockstep.
pub fn simulate(
    encounters: &[Encounter],
    first: usize,
    policy: &Policy,
    perception: &mut dyn Perception,
    noise_seed: u64,
) -> Vec<Outcome> {
    let n = encounters.len();
    let mut rngs: Vec<ChaCha8Rng> = (0..n)
        .map(|e| {
            let mut r = ChaCha8Rng::seed_from_u64(noise_seed);
            r.set_stream((first + e) as u64);
            r
        })
        .collect();
    // (z, ż) of each aircraft and the previous action.
    let mut vert: Vec<[f64; 5]> = encounters
        .iter()
        .map(|e| [e.own.z, 0.0, e.intruder.z, 0.0, 0.0])
        .collect();
    let mut out: Vec<Outcome> = (0..n)
        .map(|_| Outcome {
            nmac: false,
            actions: Vec::with_capacity(STEPS),
            perceived: Vec::with_capacity(STEPS),
            detected: Vec::with_capacity(STEPS),
            own: Vec::with_capacity(STEPS),
            intruder: Vec::with_capacity(STEPS),
        })
        .collect();
    for t in 0..STEPS {
        let mut frames = Vec::new();
        let mut advice = vec![0.0; n];
        for (e, enc) in encounters.iter().enumerate() {
            let [z0, dz0, z1, dz1, a_prev] = vert[e];
            let own = enc.own.at(t, z0, dz0);
            let intruder = enc.intruder.at(t, z1, dz1);
            out[e].own.push(own);
            out[e].intruder.push(intruder);
            let state = mdp_state(&own, &intruder, a_prev);
            advice[e] = policy.action(state);
            if advice[e] != 0.0 {
                frames.push(Frame {
                    encounter: first + e,
                    step: t,
                    own,
                    intruder,
                    state,
                });
            }
        }
        let answers = perception.detect(&frames);
        assert_eq!(answers.len(), frames.len(), "one answer per frame");
        let mut detected = vec![None; n];
        for (f, d) in frames.iter().zip(answers) {
            detected[f.encounter - first] = Some(d);
        }
        for e in 0..n {
            let a = if detected[e] == Some(true) {
                advice[e]
            } else {
                0.0
            };
            out[e].actions.push(a);
            out[e].perceived.push(detected[e].is_some());
            out[e].detected.push(detected[e] == Some(true));
            let [z0, dz0, z1, dz1, _] = vert[e];
            let rng = &mut rngs[e];
            let dz0_next = toward(dz0, a) + noise(rng);
            let dz1_next = toward(dz1, 0.0) + noise(rng);
            vert[e] = [z0 + dz0, dz0_next, z1 + dz1, dz1_next, a];
        }
    }
    for o in &mut out {
        o.nmac = is_nmac(&o.own, &o.intruder);
    }
    out
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng as _;

    use super::*;
    use crate::systems::daa::encounter::sample_encounters;

    fn count(policy: &Policy, encs: &[Encounter], p: &mut dyn Perception) -> usize {
        simulate(encs, 0, policy, p, 1)
            .iter()
            .filter(|o| o.nmac)
            .count()
    }

    /// §5.9's references on 300 encounters (the 1000-encounter bounds, scaled and widened).
    #[test]
    fn references_bracket_the_spec() {
        let policy = Policy::solve(500.0);
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let encs = sample_encounters(&mut rng, 300);
        let none = count(&policy, &encs, &mut NoAlerts);
        assert!((285..=300).contains(&none), "no alerts: {none}/300");
        assert_eq!(count(&policy, &encs, &mut Perfect), 0);
        let b = count(&policy, &encs, &mut Bernoulli { seed: 7 });
        assert!((60..=105).contains(&b), "Bernoulli: {b}/300");
    }

    #[test]
    fn the_same_seed_flies_the_same_encounters_in_any_block_split() {
        let policy = Policy::solve(500.0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let encs = sample_encounters(&mut rng, 20);
        let whole = simulate(&encs, 0, &policy, &mut Bernoulli { seed: 5 }, 9);
        let mut parts = simulate(&encs[..7], 0, &policy, &mut Bernoulli { seed: 5 }, 9);
        parts.extend(simulate(
            &encs[7..],
            7,
            &policy,
            &mut Bernoulli { seed: 5 },
            9,
        ));
        assert_eq!(whole, parts);
        // Frames where the true-state advisory is COC are never perceived.
        for o in &whole {
            for (t, &p) in o.perceived.iter().enumerate() {
                if !p {
                    assert_eq!(o.actions[t], 0.0);
                }
            }
        }
    }
}
