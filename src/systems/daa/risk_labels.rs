//! Risk labels of detector training images (§3.10): for each image, (h, τ) from its
//! geometry by the design-time map (fresh speeds and heading), then the expected cost given
//! detected and given missed, ρ_0(s, 1) and ρ_0(s, 0), from the hmax = 300 tables. The
//! authors draw one (ḣ, a_prev) per image from the latent weights rather than marginalising
//! (§6.18, the default here); [`Latent::Marginal`] uses the marginal ρ̄ of the paper's text.
//! Values are rounded to 6 decimals as the authors wrote them.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::risk::dp::Solution;
use crate::risk::tables::rho_across_layers;
use crate::systems::daa::controller::{Policy, TAU_MAX};
use crate::systems::daa::geometry::{Geometry, h_tau};
use crate::systems::daa::marginal::MarginalRisk;
use crate::systems::daa::mdp::ACTIONS;
use crate::systems::daa::risk_mdp::DaaRiskMdp;

/// How the latent (ḣ, a_prev) enter a label.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Latent {
    /// One draw per image from the latent weights (the authors' code).
    #[default]
    Draw,
    /// The marginal over them (the paper's text).
    Marginal,
}

/// One image's label.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RiskLabel {
    /// Relative altitude the label was computed at, m.
    pub h: f64,
    /// Time to loss of separation (clamped to the grid's 40 s), s.
    pub tau: f64,
    /// The drawn ḣ (NaN when marginal).
    pub dh: f64,
    /// The drawn a_prev (NaN when marginal).
    pub a_prev: f64,
    /// ρ_0(s, detected).
    pub detected: f64,
    /// ρ_0(s, missed).
    pub missed: f64,
}

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// Draws an index from normalised `weights`.
fn categorical<R: Rng>(rng: &mut R, weights: &[f64]) -> usize {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (i, w) in weights.iter().enumerate() {
        acc += w;
        if u < acc {
            return i;
        }
    }
    weights.len() - 1
}

/// ρ_0 at the state (h, ḣ, a_prev, τ) given detection `x` (τ clamped to the grid) from the
/// tables `solution` solved under `policy`.
pub fn expected_cost(solution: &Solution, policy: &Policy, s: [f64; 4], x: f64) -> f64 {
    #[expect(clippy::cast_precision_loss, reason = "small")]
    let tau = s[3].min(TAU_MAX as f64);
    rho_across_layers(
        solution,
        &policy.grid,
        &DaaRiskMdp::error_grid(),
        &[s[0], s[1], s[2], tau],
        &[x],
        0.0,
    )
}

/// The label of the image with geometry `g`; draws (speeds, heading, then ḣ and a_prev)
/// from `rng`.
pub fn label<R: Rng>(
    marginal: &MarginalRisk<'_>,
    g: &Geometry,
    latent: Latent,
    rng: &mut R,
) -> RiskLabel {
    let (h, tau) = h_tau(g, rng);
    #[expect(clippy::cast_precision_loss, reason = "small")]
    let tau = tau.min(TAU_MAX as f64);
    match latent {
        Latent::Draw => {
            #[expect(clippy::cast_precision_loss, reason = "small index")]
            let dh = categorical(rng, &marginal.latent.dh) as f64 - 10.0;
            let a_prev = ACTIONS[categorical(rng, &marginal.latent.a_prev)];
            let s = [h, dh, a_prev, tau];
            RiskLabel {
                h,
                tau,
                dh,
                a_prev,
                detected: round6(expected_cost(marginal.solution, marginal.policy, s, 1.0)),
                missed: round6(expected_cost(marginal.solution, marginal.policy, s, 0.0)),
            }
        }
        Latent::Marginal => RiskLabel {
            h,
            tau,
            dh: f64::NAN,
            a_prev: f64::NAN,
            detected: round6(marginal.rho(h, tau, 1.0, 0.0)),
            missed: round6(marginal.rho(h, tau, 0.0, 0.0)),
        },
    }
}
