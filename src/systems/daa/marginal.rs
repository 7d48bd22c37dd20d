//! Marginalising the DAA risk over ḣ and a_prev (§3.8) and the weight map (§3.9).
//!
//! The latent weights come from simulating the risk MDP under the nominal detector
//! (x ~ Bernoulli(p_detect)) and the design controller from h ~ U(−200, 200),
//! ḣ ~ U(−10, 10), a_prev = 0, τ = 40, collecting every pre-transition state (41 per
//! episode), and binning ḣ into [k − 0.5, k + 0.5) for k = −10..10 and a_prev into
//! [−12, −4), [−4, 4), [4, 12). The marginal distribution at (h, τ, x) mixes the solved
//! distributions at (h, k, a_j, τ) with weights w_ḣ(k)·w_a(j) (ḣ and a_prev independent).

use rand::{Rng, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::risk::cvar::cvar;
use crate::risk::dp::Solution;
use crate::risk::tables::mixture_across_layers;
use crate::risk::weight::{WeightRule, risk_weight};
use crate::systems::daa::controller::Policy;
use crate::systems::daa::detection::p_detect;
use crate::systems::daa::mdp::{ACTIONS, NOISE, transition};
use crate::systems::daa::risk_mdp::DaaRiskMdp;

/// Histogram weights of ḣ ∈ −10..10 and a_prev ∈ [−8, 0, 8].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatentWeights {
    /// w_ḣ(k) for k = −10..10 (index k + 10).
    pub dh: Vec<f64>,
    /// w_a(j) for the actions in order.
    pub a_prev: Vec<f64>,
    /// States collected.
    pub samples: usize,
}

/// Simulates `episodes` episodes (seeded) and bins their states.
pub fn latent_weights(policy: &Policy, episodes: usize, seed: u64) -> LatentWeights {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut dh = vec![0.0; 21];
    let mut a_prev = vec![0.0; 3];
    let mut samples = 0;
    for _ in 0..episodes {
        let mut s: [f64; 4] = [
            rng.random_range(-200.0..200.0),
            rng.random_range(-10.0..10.0),
            0.0,
            40.0,
        ];
        for _ in 0..=40 {
            samples += 1;
            let bin = (s[1] + 10.5).floor();
            if (0.0..21.0).contains(&bin) {
                #[expect(
                    clippy::cast_possible_truncation,
                    clippy::cast_sign_loss,
                    reason = "checked range"
                )]
                let b = bin as usize;
                dh[b] += 1.0;
            }
            let j = if s[2] < -4.0 {
                0
            } else if s[2] < 4.0 {
                1
            } else {
                2
            };
            a_prev[j] += 1.0;
            let detected = rng.random::<f64>() < p_detect(s[0], s[3]);
            let a = policy.action(s);
            let succ = transition(s, a, detected);
            let u: f64 = rng.random();
            s = if u < NOISE[0].1 {
                succ[0].0
            } else if u < NOISE[0].1 + NOISE[1].1 {
                succ[1].0
            } else {
                succ[2].0
            };
        }
    }
    let norm = |v: &mut Vec<f64>| {
        let t: f64 = v.iter().sum();
        v.iter_mut().for_each(|x| *x /= t);
    };
    norm(&mut dh);
    norm(&mut a_prev);
    LatentWeights {
        dh,
        a_prev,
        samples,
    }
}

/// The marginal risk ρ̄_α(h, τ, x) and the weight map over (h, τ).
pub struct MarginalRisk<'a> {
    /// The solved risk distributions (Q kept for every τ layer).
    pub solution: &'a Solution,
    /// The controller whose grid indexes them.
    pub policy: &'a Policy,
    /// The latent weights.
    pub latent: &'a LatentWeights,
}

impl MarginalRisk<'_> {
    /// The marginal distribution over atoms at (h, τ) when detection is `x` (0 missed,
    /// 1 detected; fractional values interpolate).
    pub fn mixture(&self, h: f64, tau: f64, x: f64) -> Vec<f64> {
        let errors = DaaRiskMdp::error_grid();
        let mut out = vec![0.0; self.solution.atoms.len()];
        for (k, wk) in self.latent.dh.iter().enumerate() {
            for (j, wj) in self.latent.a_prev.iter().enumerate() {
                let w = wk * wj;
                if w == 0.0 {
                    continue;
                }
                #[expect(clippy::cast_precision_loss, reason = "small index")]
                let dh = k as f64 - 10.0;
                let m = mixture_across_layers(
                    self.solution,
                    &self.policy.grid,
                    &errors,
                    &[h, dh, ACTIONS[j], tau],
                    &[x],
                );
                for (o, v) in out.iter_mut().zip(m) {
                    *o += w * v;
                }
            }
        }
        out
    }

    /// ρ̄_α(h, τ, x).
    pub fn rho(&self, h: f64, tau: f64, x: f64, alpha: f64) -> f64 {
        cvar(&self.solution.atoms, &self.mixture(h, tau, x), alpha)
    }

    /// The weight at (h, τ): max − min over x (the code) or max − ρ̄(detected) (the paper).
    pub fn weight(&self, h: f64, tau: f64, alpha: f64, rule: WeightRule) -> f64 {
        let missed = self.rho(h, tau, 0.0, alpha);
        let detected = self.rho(h, tau, 1.0, alpha);
        risk_weight(rule, &[missed, detected], detected)
    }
}
