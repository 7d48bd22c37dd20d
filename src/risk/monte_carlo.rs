//! Monte Carlo rollouts of a [`RiskMdp`]: the process whose cost distribution the DP
//! computes exactly. Errors are drawn from π_e, successors by their probabilities, grid
//! vertices by their interpolation weights (interpolation acts as a random snap to a
//! vertex), and a terminal cost lands on an atom by its projection weights. Used to check
//! the DP against simulation.

use rand::Rng;

use crate::risk::atoms::CostAtoms;
use crate::risk::dp::{RiskMdp, Successor};
use crate::risk::grid::MAX_DIMS;

fn pick<R: Rng>(rng: &mut R, weights: impl Iterator<Item = f64>) -> usize {
    let weights: Vec<f64> = weights.collect();
    let total: f64 = weights.iter().sum();
    let u = rng.random::<f64>() * total;
    let mut acc = 0.0;
    let mut last = 0;
    for (i, &w) in weights.iter().enumerate() {
        acc += w;
        last = i;
        if u < acc {
            return i;
        }
    }
    last
}

/// The atom index a rollout from vertex `state` of `layer` ends on, with the first error
/// fixed to `first_error` (or drawn from π_e when `None`).
pub fn rollout<R: Rng>(
    mdp: &dyn RiskMdp,
    atoms: &CostAtoms,
    layer: usize,
    state: usize,
    first_error: Option<usize>,
    rng: &mut R,
) -> usize {
    let grid = mdp.grid();
    let mut point = [0.0; MAX_DIMS];
    grid.vertex(state, &mut point);
    let mut layer = layer;
    let mut vertex = state;
    let mut first = first_error;
    let mut probs = vec![0.0; mdp.errors()];
    let mut succ = Vec::new();
    loop {
        let s = &point[..grid.dims()];
        let m = match first.take() {
            Some(m) => m,
            None => {
                mdp.error_probs(layer, vertex, s, &mut probs);
                pick(rng, probs.iter().copied())
            }
        };
        succ.clear();
        mdp.successors(layer, vertex, s, m, &mut succ);
        let k = pick(
            rng,
            succ.iter().map(|x| match x {
                Successor::Terminal { prob, .. } | Successor::Next { prob, .. } => *prob,
            }),
        );
        match succ[k] {
            Successor::Terminal { cost, .. } => {
                let ip = atoms.project(cost);
                let j = pick(rng, ip.iter().map(|(_, w)| w));
                return ip.iter().nth(j).expect("picked").0;
            }
            Successor::Next { point: next, .. } => {
                let ip = grid.interpolants(&next[..grid.dims()]);
                let j = pick(rng, ip.iter().map(|(_, w)| w));
                let v = ip.iter().nth(j).expect("picked").0;
                grid.vertex(v, &mut point);
                vertex = v;
                layer -= 1;
            }
        }
    }
}
