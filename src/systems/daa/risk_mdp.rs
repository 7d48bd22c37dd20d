//! The DAA risk MDP (§3.5–3.6): errors are the detection flag x ∈ {0 = missed,
//! 1 = detected} (the code's convention), with π_e(x = 1 | s) = p_detect(|h|, τ). The
//! design controller sees the true state; T(s, a, x) moves it. A state at τ = 0 ends with
//! cost 150 − |h|, projected (negative costs land on atom 0). Layers are τ = 0..40 over
//! the (h, ḣ, a_prev) grid.

use crate::risk::dp::{RiskMdp, Successor};
use crate::risk::grid::RectangleGrid;
use crate::systems::daa::controller::{Policy, TAU_MAX};
use crate::systems::daa::detection::ErrorModel;
use crate::systems::daa::mdp::transition;

/// The DAA's risk MDP under a solved controller.
pub struct DaaRiskMdp<'a> {
    /// The controller (its grid's h range is the risk grid's).
    pub policy: &'a Policy,
    /// π_e: the probability of detection at each state.
    pub errors: ErrorModel,
    layer_grid: RectangleGrid,
}

impl<'a> DaaRiskMdp<'a> {
    /// The risk MDP on `policy`'s grid with the authors' error model.
    pub fn new(policy: &'a Policy) -> DaaRiskMdp<'a> {
        DaaRiskMdp::with_errors(policy, ErrorModel::authors())
    }

    /// The risk MDP on `policy`'s grid with the error model `errors`.
    pub fn with_errors(policy: &'a Policy, errors: ErrorModel) -> DaaRiskMdp<'a> {
        let g = &policy.grid;
        let layer_grid = RectangleGrid::new(vec![
            g.cuts(0).to_vec(),
            g.cuts(1).to_vec(),
            g.cuts(2).to_vec(),
        ])
        .expect("valid grid");
        DaaRiskMdp {
            policy,
            errors,
            layer_grid,
        }
    }

    /// The error grid: x ∈ [0, 1].
    pub fn error_grid() -> RectangleGrid {
        RectangleGrid::new(vec![vec![0.0, 1.0]]).expect("valid grid")
    }
}

#[expect(clippy::cast_precision_loss, reason = "layers are small")]
fn tau_of(layer: usize) -> f64 {
    layer as f64
}

impl RiskMdp for DaaRiskMdp<'_> {
    fn grid(&self) -> &RectangleGrid {
        &self.layer_grid
    }

    fn layers(&self) -> usize {
        TAU_MAX + 1
    }

    fn errors(&self) -> usize {
        2
    }

    fn error_probs(&self, layer: usize, _state: usize, state: &[f64], out: &mut [f64]) {
        let p = self.errors.p(state[0], tau_of(layer));
        out[0] = 1.0 - p;
        out[1] = p;
    }

    fn successors(
        &self,
        layer: usize,
        _state: usize,
        state: &[f64],
        error: usize,
        out: &mut Vec<Successor>,
    ) {
        let s = [state[0], state[1], state[2], tau_of(layer)];
        if layer == 0 {
            out.push(Successor::Terminal {
                prob: 1.0,
                cost: 150.0 - s[0].abs(),
            });
            return;
        }
        let a = self.policy.action(s);
        for (s2, p) in transition(s, a, error == 1) {
            out.push(Successor::Next {
                prob: p,
                point: [s2[0], s2[1], s2[2], 0.0],
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::risk::atoms::CostAtoms;
    use crate::risk::dp::Solution;
    use crate::risk::dp::{Keep, solve};
    use crate::risk::rejection::Accepted;
    use crate::risk::tables::rho_across_layers;
    use crate::risk::weight::WeightRule;
    use crate::systems::daa::marginal::{MarginalRisk, latent_weights};
    use crate::systems::daa::mdp::ACTIONS;
    use crate::systems::daa::risk_labels::{self, Latent};
    use crate::systems::daa::risk_sampler::{
        BASELINE, RiskState, SCALE, Weigher, sample_risk_states,
    };

    /// Golden values of spec §3.13 (independent numpy reproduction, hmax = 300).
    #[test]
    fn daa_golden_values() {
        let policy = Policy::solve(300.0);
        let mdp = DaaRiskMdp::new(&policy);
        let sol = solve(&mdp, &CostAtoms::daa(), Keep::All);
        for layer in &sol.q {
            for chunk in layer.chunks(sol.atoms.len()) {
                let total: f64 = chunk.iter().sum();
                assert!((total - 1.0).abs() < 1e-9, "a distribution sums to {total}");
            }
        }
        tabled_rho(&sol, &policy);
        let latent = latent_weights(&policy, 10_000, 1);
        assert!((latent.dh[10] - 0.720).abs() < 0.02, "{:?}", latent.dh);
        assert!(
            (latent.a_prev[1] - 0.935).abs() < 0.02,
            "{:?}",
            latent.a_prev
        );
        let marginal = MarginalRisk {
            solution: &sol,
            policy: &policy,
            latent: &latent,
        };
        marginal_rho_and_weights(&marginal);
        // The labels draw on from where the sampler's stream stopped.
        let (acc, rng) = risk_sampling(&marginal);
        risk_labels_of(&sol, &policy, &marginal, &acc, rng);
    }

    /// ρ at states of the tables (§3.13), missed and detected.
    fn tabled_rho(sol: &Solution, policy: &Policy) {
        let errors = DaaRiskMdp::error_grid();
        for (s, missed, detected) in [
            ([0.0, 0.0, 0.0, 20.0], 116.4647, 114.3546),
            ([0.0, 0.0, 0.0, 10.0], 140.9643, 134.8108),
            ([0.0, 0.0, 0.0, 30.0], 113.5672, 112.5674),
            ([-50.0, 0.0, 0.0, 12.0], 78.9029, 77.0669),
            ([100.0, 0.0, 0.0, 15.0], 50.0, 50.0),
        ] {
            let m = rho_across_layers(sol, &policy.grid, &errors, &s, &[0.0], 0.0);
            let d = rho_across_layers(sol, &policy.grid, &errors, &s, &[1.0], 0.0);
            assert!((m - missed).abs() < 1e-4, "{s:?} missed {m}, want {missed}");
            assert!(
                (d - detected).abs() < 1e-4,
                "{s:?} detected {d}, want {detected}"
            );
        }
    }

    /// The marginal over (ḣ, a_prev): ρ and the weight at (h, τ), and its table.
    fn marginal_rho_and_weights(marginal: &MarginalRisk<'_>) {
        for (h, tau, missed, detected, weight) in [
            (0.0, 40.0, 110.867, 110.788, 0.078),
            (0.0, 30.0, 111.688, 110.574, 1.114),
            (0.0, 20.0, 113.706, 110.457, 3.248),
            (0.0, 9.0, 142.301, 130.005, 12.296),
            (50.0, 5.0, 95.474, 91.807, 3.668),
            (-50.0, 5.0, 95.771, 92.696, 3.076),
        ] {
            let m = marginal.rho(h, tau, 0.0, 0.0);
            let d = marginal.rho(h, tau, 1.0, 0.0);
            let w = marginal.weight(h, tau, 0.0, WeightRule::MaxMinusMin);
            assert!(
                ((m - missed) / missed).abs() < 0.05,
                "({h}, {tau}) missed {m}, want {missed}"
            );
            assert!(
                ((d - detected) / detected).abs() < 0.05,
                "({h}, {tau}) detected {d}"
            );
            assert!(
                ((w - weight) / weight).abs() < 0.05,
                "({h}, {tau}) weight {w}, want {weight}"
            );
        }
        // Tabulated weights agree with the direct marginal (exact at α = 0).
        let map =
            crate::systems::daa::risk_sampler::WeightMap::new(marginal, WeightRule::MaxMinusMin);
        for (h, tau) in [(0.0, 9.0), (37.5, 12.3), (-120.0, 4.5), (10.0, 55.0)] {
            let direct = marginal.weight(h, tau, 0.0, WeightRule::MaxMinusMin);
            assert!((map.weight(h, tau) - direct).abs() < 1e-9, "({h}, {tau})");
        }
        // The spec gives 0 / 0 to three decimals.
        assert!(marginal.weight(300.0, 10.0, 0.0, WeightRule::MaxMinusMin) < 1e-3);
    }

    /// Risk-driven acceptance favours risky states at the rate its rule says, and the exact
    /// weigher agrees with the table at α = 0; the 500 accepted states and the stream.
    fn risk_sampling(
        marginal: &MarginalRisk<'_>,
    ) -> (Accepted<RiskState>, rand_chacha::ChaCha8Rng) {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(2);
        let map = Weigher::Table(crate::systems::daa::risk_sampler::WeightMap::new(
            marginal,
            WeightRule::MaxMinusMin,
        ));
        let acc = sample_risk_states(
            &mut rng,
            500,
            &map,
            crate::systems::daa::geometry::FOV_MAX_DEPTH,
        );
        assert_eq!(acc.samples.len(), 500);
        // Acceptance favours risky states: accepted ones weigh more than proposals do.
        let mean = |v: &[f64]| v.iter().sum::<f64>() / f64::from(u32::try_from(v.len()).unwrap());
        let accepted: Vec<f64> = acc.samples.iter().map(|s| map.weight(s.h, s.tau)).collect();
        let proposed: Vec<f64> = (0..2000)
            .map(|_| {
                let g = crate::systems::daa::geometry::sample_fov(&mut rng);
                let (h, tau) = crate::systems::daa::geometry::h_tau(&g, &mut rng);
                map.weight(h, tau)
            })
            .collect();
        assert!(
            mean(&accepted) > 2.0 * mean(&proposed),
            "{} vs {}",
            mean(&accepted),
            mean(&proposed)
        );
        // The acceptance rule: P(accept) = E[min(1, w/15 + 0.01)] over proposals.
        let p_accept = proposed
            .iter()
            .map(|w| (w * SCALE + BASELINE).min(1.0))
            .sum::<f64>()
            / 2000.0;
        let rate = 500.0 / f64::from(u32::try_from(acc.proposals).unwrap());
        assert!(
            (rate - p_accept).abs() < 0.25 * p_accept,
            "acceptance {rate} vs {p_accept}"
        );
        // The exact path agrees with the table at α = 0 and gives a CVaR weight at α ≠ 0.
        let exact = |alpha| Weigher::Exact {
            marginal,
            alpha,
            rule: WeightRule::MaxMinusMin,
        };
        for (h, tau) in [(0.0, 9.0), (37.5, 12.3), (10.0, 55.0)] {
            assert!((exact(0.0).weight(h, tau) - map.weight(h, tau)).abs() < 1e-9);
        }
        assert!((exact(0.5).weight(0.0, 9.0) - map.weight(0.0, 9.0)).abs() > 1e-3);
        (acc, rng)
    }

    /// Risk labels (§3.10): the tables at the drawn state, rounded to 6 decimals.
    fn risk_labels_of(
        sol: &Solution,
        policy: &Policy,
        marginal: &MarginalRisk<'_>,
        acc: &Accepted<RiskState>,
        mut rng: rand_chacha::ChaCha8Rng,
    ) {
        let c = |s: [f64; 4], x| risk_labels::expected_cost(sol, policy, s, x);
        assert!((c([0.0, 0.0, 0.0, 10.0], 0.0) - 140.9643).abs() < 1e-4);
        assert!((c([-50.0, 0.0, 0.0, 12.0], 1.0) - 77.0669).abs() < 1e-4);
        assert_eq!(c([0.0, 0.0, 0.0, 80.0], 1.0), c([0.0, 0.0, 0.0, 40.0], 1.0));
        let mut still = 0;
        for s in acc.samples.iter().take(200) {
            let l = risk_labels::label(marginal, &s.geometry, Latent::Draw, &mut rng);
            assert_eq!(l.h, s.geometry.u0 - s.geometry.u1);
            assert!(l.tau <= 40.0 && l.dh.fract() == 0.0 && l.dh.abs() <= 10.0);
            assert!(ACTIONS.contains(&l.a_prev));
            let s4 = [l.h, l.dh, l.a_prev, l.tau];
            assert!((l.detected - c(s4, 1.0)).abs() <= 5e-7);
            assert!((l.missed - c(s4, 0.0)).abs() <= 5e-7);
            assert!((0.0..=150.0).contains(&l.detected) && (0.0..=150.0).contains(&l.missed));
            still += usize::from(l.dh == 0.0);
            let m = risk_labels::label(marginal, &s.geometry, Latent::Marginal, &mut rng);
            assert!(m.dh.is_nan());
            assert!((m.missed - marginal.rho(m.h, m.tau, 0.0, 0.0)).abs() <= 5e-7);
        }
        // ḣ = 0 is drawn about as often as its latent weight (0.72).
        assert!((100..=190).contains(&still), "{still} of 200");
    }
}
