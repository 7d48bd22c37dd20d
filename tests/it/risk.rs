//! The distributional DP against simulation: at a few states of each system, the solved
//! cost distribution agrees with 20,000 rollouts of the abstracted MDP (mean within 3
//! standard errors, and a two-sample Kolmogorov–Smirnov test that does not reject at 1 %).

use pipe::risk::atoms::CostAtoms;
use pipe::risk::dp::{Keep, RiskMdp, solve};
use pipe::risk::monte_carlo::rollout;
use pipe::systems::daa::controller::Policy;
use pipe::systems::daa::risk_mdp::DaaRiskMdp;
use pipe::systems::pendulum::error_model::{ErrorGrid, ErrorModel};
use pipe::systems::pendulum::risk_mdp::{HORIZON, PendulumRiskMdp};
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

const N: usize = 20_000;

fn check(mdp: &dyn RiskMdp, atoms: &CostAtoms, keep: Keep, cases: &[(usize, usize, usize)]) {
    let sol = solve(mdp, atoms, keep);
    let x = atoms.values();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for &(layer, state, error) in cases {
        let dist = sol.dist(layer, state, error);
        let total: f64 = dist.iter().sum();
        assert!((total - 1.0).abs() < 1e-9, "distribution sums to {total}");
        let mc: Vec<usize> = (0..N)
            .map(|_| rollout(mdp, atoms, layer, state, Some(error), &mut rng))
            .collect();
        // Samples drawn from the DP's distribution, for the two-sample test.
        let dp: Vec<usize> = (0..N)
            .map(|_| {
                let u: f64 = rng.random();
                let mut acc = 0.0;
                dist.iter()
                    .position(|p| {
                        acc += p;
                        u < acc
                    })
                    .unwrap_or(dist.len() - 1)
            })
            .collect();
        #[expect(clippy::cast_precision_loss, reason = "sample counts are small")]
        let n = N as f64;
        let mean_dp: f64 = dist.iter().zip(x).map(|(p, v)| p * v).sum();
        let var_dp: f64 = dist
            .iter()
            .zip(x)
            .map(|(p, v)| p * (v - mean_dp).powi(2))
            .sum();
        let mean_mc = mc.iter().map(|&i| x[i]).sum::<f64>() / n;
        let se = (var_dp / n).sqrt();
        assert!(
            (mean_mc - mean_dp).abs() <= 3.0 * se + 1e-12,
            "layer {layer} state {state} error {error}: MC mean {mean_mc} vs DP {mean_dp} (se {se})"
        );
        let cdf = |s: &[usize], k: usize| {
            #[expect(clippy::cast_precision_loss, reason = "sample counts are small")]
            let c = s.iter().filter(|&&i| i <= k).count() as f64 / n;
            c
        };
        let d = (0..x.len())
            .map(|k| (cdf(&mc, k) - cdf(&dp, k)).abs())
            .fold(0.0, f64::max);
        let critical = 1.628 * (2.0 / n).sqrt(); // α = 1 %
        assert!(
            d < critical,
            "KS statistic {d} ≥ {critical} at layer {layer} state {state}"
        );
    }
}

#[test]
fn pendulum_dp_matches_monte_carlo() {
    let mdp = PendulumRiskMdp::new(ErrorModel::paper(ErrorGrid::Default));
    let g = &mdp.grid;
    // θ index 25 ≈ +0.2, ω index 19 = 0 (grid is 39 × 39, θ fastest).
    let s = |i: usize, j: usize| i + g.cuts(0).len() * j;
    let zero = 5 + 11 * 10;
    check(
        &mdp,
        &CostAtoms::pendulum(),
        Keep::Top,
        &[
            (HORIZON, s(25, 19), zero),
            (HORIZON, s(19, 19), 0),
            (HORIZON, s(30, 10), 200),
        ],
    );
}

#[test]
fn daa_dp_matches_monte_carlo() {
    let policy = Policy::solve(300.0);
    let mdp = DaaRiskMdp::new(&policy);
    // h index 20 = 0, ḣ index 10 = 0, a_prev index 1 = COC.
    let s = |h: usize, dh: usize, a: usize| h + 41 * (dh + 21 * a);
    check(
        &mdp,
        &CostAtoms::daa(),
        Keep::All,
        &[
            (10, s(20, 10, 1), 0),
            (20, s(20, 10, 1), 1),
            (12, s(15, 12, 1), 0),
        ],
    );
}
