//! The DAA controller (§3.4): value iteration by backward induction over the grid
//! (h, ḣ, a_prev, τ), h fastest and τ slowest, always assuming detection; the action at a
//! continuous state is the argmax of the multilinearly interpolated Q, ties to the first
//! of [−8, 0, 8].

use rayon::prelude::*;

use crate::risk::grid::{RectangleGrid, linspace, power_spaced};
use crate::systems::daa::mdp::{ACTIONS, State, reward, transition};

/// Largest τ on the grid.
pub const TAU_MAX: usize = 40;

/// The controller's grid with |h| ≤ `hmax`: h (41 power-0.5 points), ḣ (21 on [−10, 10]),
/// a_prev (the actions) and τ (0..40).
pub fn grid(hmax: f64) -> RectangleGrid {
    #[expect(clippy::cast_precision_loss, reason = "τ values are small")]
    RectangleGrid::new(vec![
        power_spaced(hmax, 21, 0.5),
        linspace(-10.0, 10.0, 21),
        ACTIONS.to_vec(),
        (0..=TAU_MAX).map(|t| t as f64).collect(),
    ])
    .expect("valid grid")
}

/// Q(s, a) over the grid, one table per action.
#[derive(Clone, Debug)]
pub struct Policy {
    /// The grid.
    pub grid: RectangleGrid,
    /// Q for each action, indexed by grid vertex.
    pub q: [Vec<f64>; 3],
}

impl Policy {
    /// The largest |h| of its grid, m.
    pub fn hmax(&self) -> f64 {
        self.grid.cuts(0).last().copied().unwrap_or(f64::NAN)
    }

    /// Solves for `hmax` (300 for design, 500 for evaluation).
    pub fn solve(hmax: f64) -> Policy {
        let grid = grid(hmax);
        let per_layer = grid.len() / (TAU_MAX + 1);
        let mut u = vec![0.0; grid.len()];
        let mut q = [
            vec![0.0; grid.len()],
            vec![0.0; grid.len()],
            vec![0.0; grid.len()],
        ];
        for layer in 0..=TAU_MAX {
            let range = layer * per_layer..(layer + 1) * per_layer;
            let (done, rest) = u.split_at_mut(range.start);
            let u_layer = &mut rest[..per_layer];
            let qa: Vec<[f64; 3]> = (0..per_layer)
                .into_par_iter()
                .map(|i| {
                    let mut s = [0.0; 4];
                    grid.vertex(range.start + i, &mut s);
                    let mut out = [0.0; 3];
                    for (k, &a) in ACTIONS.iter().enumerate() {
                        let mut value = reward(s, a);
                        for (s2, p) in transition(s, a, true) {
                            if s2[3] >= 0.0 {
                                value += p * grid
                                    .interpolants(&s2)
                                    .iter()
                                    .map(|(v, w)| w * done[v])
                                    .sum::<f64>();
                            }
                        }
                        out[k] = value;
                    }
                    out
                })
                .collect();
            for (i, vals) in qa.iter().enumerate() {
                for k in 0..3 {
                    q[k][range.start + i] = vals[k];
                }
                u_layer[i] = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            }
        }
        Policy { grid, q }
    }

    /// A policy from saved Q tables (one per action, in grid order).
    pub fn from_tables(hmax: f64, q: [Vec<f64>; 3]) -> Option<Policy> {
        let grid = grid(hmax);
        q.iter()
            .all(|t| t.len() == grid.len())
            .then_some(Policy { grid, q })
    }

    /// The action at a continuous state: argmax of interpolated Q, ties to the first.
    pub fn action(&self, s: State) -> f64 {
        let ip = self.grid.interpolants(&s);
        let mut best = f64::NEG_INFINITY;
        let mut action = ACTIONS[0];
        for (k, &a) in ACTIONS.iter().enumerate() {
            let v: f64 = ip.iter().map(|(i, w)| w * self.q[k][i]).sum();
            if v > best {
                best = v;
                action = a;
            }
        }
        action
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_slice_matches_the_spec() {
        let p = Policy::solve(300.0);
        let act = |h: f64, tau: f64| p.action([h, 0.0, 0.0, tau]);
        // h = +20: climb for τ ≈ 6–24; h = −20: descend.
        for tau in [8.0, 15.0, 22.0] {
            assert_eq!(act(20.0, tau), 8.0, "h=20 τ={tau}");
            assert_eq!(act(-20.0, tau), -8.0, "h=-20 τ={tau}");
        }
        assert_eq!(act(50.0, 8.0), 8.0);
        // No alert far away in h, at large τ, or when a collision is unavoidable.
        for tau in [2.0, 10.0, 20.0, 38.0] {
            assert_eq!(act(150.0, tau), 0.0, "h=150 τ={tau}");
        }
        assert_eq!(act(0.0, 2.0), 0.0);
        assert_eq!(act(0.0, 39.0), 0.0);
        assert_ne!(act(0.0, 20.0), 0.0);
    }
}
