//! "Risk of each perception error" on the encounter set (§5.7): at every step t of every
//! flown encounter, s_t = mdp_state(own_t, intruder_t, a_{t−1}) (a_0 = 0) and
//! ρ_0(s_t, x_t), the expected cost under the evaluation tables (hmax = 500), with x_t either
//! the paper's proxy detected_t := (a_t ≠ 0) or the detection flags the perception reported.
//! Pooled values are kept as a CDF on the integers 0..=150: the count of values below x.

use serde::{Deserialize, Serialize};

use crate::risk::dp::Solution;
use crate::systems::daa::closed_loop::Outcome;
use crate::systems::daa::controller::Policy;
use crate::systems::daa::encounter::mdp_state;
use crate::systems::daa::risk_labels::expected_cost;

/// The largest x of the CDF (the largest cost).
pub const CDF_MAX: usize = 150;

/// One step's state and risks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRisk {
    /// The controller state (h, ḣ, a_prev, τ).
    pub state: [f64; 4],
    /// ρ_0(s_t, a_t ≠ 0).
    pub proxy: f64,
    /// ρ_0(s_t, detected_t).
    pub flagged: f64,
}

/// Every step of `o`.
pub fn step_risks(solution: &Solution, policy: &Policy, o: &Outcome) -> Vec<StepRisk> {
    (0..o.actions.len())
        .map(|t| {
            let a_prev = if t == 0 { 0.0 } else { o.actions[t - 1] };
            let state = mdp_state(&o.own[t], &o.intruder[t], a_prev);
            let risk = |x: bool| expected_cost(solution, policy, state, f64::from(u8::from(x)));
            StepRisk {
                state,
                proxy: risk(o.actions[t] != 0.0),
                flagged: risk(o.detected[t]),
            }
        })
        .collect()
}

/// Pooled risks as counts below each integer x = 0..=150.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RiskCdf {
    /// Values pooled.
    pub values: u64,
    /// Proxy risks below x, for x = 0..=150.
    pub proxy_below: Vec<u64>,
    /// Flag risks below x.
    pub flagged_below: Vec<u64>,
}

/// How many of `values` lie below each integer x = 0..=CDF_MAX: a value v is below every
/// x ≥ ⌊v⌋ + 1, so one histogram of ⌊v⌋ + 1 and a running sum give all the counts.
fn below_counts(values: impl Iterator<Item = f64>) -> Vec<u64> {
    let mut from = vec![0u64; CDF_MAX + 2];
    for v in values.filter(|v| !v.is_nan()) {
        #[expect(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            clippy::cast_precision_loss,
            reason = "clamped to the histogram's range"
        )]
        let k = (v.floor() + 1.0).clamp(0.0, (CDF_MAX + 1) as f64) as usize;
        from[k] += 1;
    }
    from.truncate(CDF_MAX + 1);
    let mut total = 0;
    for c in &mut from {
        total += *c;
        *c = total;
    }
    from
}

impl RiskCdf {
    /// The CDF of `risks`.
    pub fn of(risks: &[StepRisk]) -> RiskCdf {
        RiskCdf {
            values: risks.len() as u64,
            proxy_below: below_counts(risks.iter().map(|r| r.proxy)),
            flagged_below: below_counts(risks.iter().map(|r| r.flagged)),
        }
    }

    /// Pools `other` in.
    pub fn add(&mut self, other: &RiskCdf) {
        if self.proxy_below.is_empty() {
            self.proxy_below = vec![0; other.proxy_below.len()];
            self.flagged_below = vec![0; other.flagged_below.len()];
        }
        self.values += other.values;
        for (a, b) in self.proxy_below.iter_mut().zip(&other.proxy_below) {
            *a += b;
        }
        for (a, b) in self.flagged_below.iter_mut().zip(&other.flagged_below) {
            *a += b;
        }
    }

    /// Fractions of steps whose proxy risk is below x. (The flag risks, kept in
    /// `flagged_below`, give the same curve: a frame is rendered and detected only where the
    /// true-state advisory alerts, so no report draws them.)
    pub fn fractions(&self) -> Vec<f64> {
        #[expect(clippy::cast_precision_loss, reason = "counts below 2^52")]
        self.proxy_below
            .iter()
            .map(|&c| c as f64 / self.values.max(1) as f64)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng as _;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::risk::atoms::CostAtoms;
    use crate::risk::dp::{Keep, solve};
    use crate::systems::daa::closed_loop::{Bernoulli, Perfect, simulate};
    use crate::systems::daa::encounter::sample_encounters;
    use crate::systems::daa::risk_mdp::DaaRiskMdp;

    #[test]
    fn counts_below_match_a_direct_count() {
        let values = [0.0, 0.5, 1.0, 2.999, 149.5, 150.0, 200.0, -0.25];
        let got = below_counts(values.iter().copied());
        for (x, &c) in got.iter().enumerate() {
            let want = values.iter().filter(|&&v| v < x as f64).count() as u64;
            assert_eq!(c, want, "below {x}");
        }
    }

    #[test]
    fn the_cdf_is_a_cdf_and_perfect_perception_is_never_riskier_at_a_step() {
        let policy = Policy::solve(500.0);
        let sol = solve(&DaaRiskMdp::new(&policy), &CostAtoms::daa(), Keep::All);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let encs = sample_encounters(&mut rng, 20);
        let flown = simulate(&encs, 0, &policy, &mut Bernoulli { seed: 2 }, 4);
        let risks: Vec<StepRisk> = flown
            .iter()
            .flat_map(|o| step_risks(&sol, &policy, o))
            .collect();
        assert_eq!(risks.len(), 20 * 50);
        for r in &risks {
            assert!((0.0..=150.0 + 1e-9).contains(&r.proxy), "{r:?}");
            // Where the true-state advisory is clear of conflict, detected or not is the same.
            if policy.action(r.state) == 0.0 {
                assert!((r.proxy - r.flagged).abs() < 1e-9, "{r:?}");
            }
        }
        let cdf = RiskCdf::of(&risks);
        assert_eq!(cdf.values, 1000);
        let f = cdf.fractions();
        assert_eq!(f[0], 0.0);
        assert!(f.windows(2).all(|w| w[0] <= w[1]));
        assert!(f[CDF_MAX] <= 1.0);
        let mut twice = cdf.clone();
        twice.add(&cdf);
        assert_eq!(twice.fractions(), cdf.fractions());
        let doubled: Vec<u64> = cdf.flagged_below.iter().map(|c| 2 * c).collect();
        assert_eq!(twice.flagged_below, doubled);
        // Perfect perception alerts exactly where it detects, so the proxy is exact there.
        let perfect = simulate(&encs, 0, &policy, &mut Perfect, 4);
        for o in &perfect {
            for r in step_risks(&sol, &policy, o) {
                assert!((r.flagged - r.proxy).abs() < 1e-12, "{r:?}");
            }
        }
    }
}
