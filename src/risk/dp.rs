//! Distributional backward induction (§1.4, `solve_cvar_fixed_particle`), layered by
//! time-to-go.
//!
//! A [`RiskMdp`] has layers k = 0..K (time-to-go), each holding the vertices of one
//! rectangle grid (the state grid without its time dimension). A state of layer k moves to
//! layer k − 1 or ends: every successor of a layer-k state either is terminal with a cost,
//! projected onto the atoms, or is a point interpolated on layer k − 1. So
//!
//! Q_k[s][m] = Σ_succ q · (terminal ? proj(cost) : Σ_v w_v · U_{k−1}[v]),
//! U_k[s] = Σ_m p_m(s) · Q_k[s][m],
//!
//! which is the authors' loop over states in grid order with time-to-go slowest, computed a
//! layer at a time (all states of a layer in parallel) and keeping U for two layers only.
//! Q is kept for the layers asked for: the pendulum queries only the top layer (140 MB
//! instead of the authors' 2.95 GB), the DAA all of them.

use rayon::prelude::*;

use crate::risk::atoms::CostAtoms;
use crate::risk::grid::{MAX_DIMS, RectangleGrid};

/// One successor of a state under one error.
#[derive(Clone, Copy, Debug)]
pub enum Successor {
    /// The episode ends with this cost.
    Terminal {
        /// Probability of this successor.
        prob: f64,
        /// Its cost (projected onto the atoms).
        cost: f64,
    },
    /// A state of the next layer down, interpolated on its grid.
    Next {
        /// Probability of this successor.
        prob: f64,
        /// Its coordinates (the first `grid.dims()` entries).
        point: [f64; MAX_DIMS],
    },
}

/// An MDP under a perception error model, as the risk solve sees it.
pub trait RiskMdp: Sync {
    /// The grid of one layer (states of every layer are its vertices, in its order).
    fn grid(&self) -> &RectangleGrid;
    /// Layers: time-to-go 0..layers().
    fn layers(&self) -> usize;
    /// The number M of error values (the error grid's vertices, in its order).
    fn errors(&self) -> usize;
    /// p_m(s) for every error m of vertex `state` (at `point`) of layer `layer`.
    fn error_probs(&self, layer: usize, state: usize, point: &[f64], out: &mut [f64]);
    /// The successors of vertex `state` (at `point`) of layer `layer` when the perception
    /// makes error `error`.
    fn successors(
        &self,
        layer: usize,
        state: usize,
        point: &[f64],
        error: usize,
        out: &mut Vec<Successor>,
    );
}

/// Which layers keep their Q.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Keep {
    /// Only the top layer (time-to-go = layers − 1).
    Top,
    /// Every layer.
    All,
}

/// The solved cost distributions.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Atoms (N).
    pub atoms: Vec<f64>,
    /// Errors (M).
    pub errors: usize,
    /// States per layer (S).
    pub states: usize,
    /// The layers whose Q is kept, ascending.
    pub kept: Vec<usize>,
    /// Q of each kept layer: `[s][m][atom]`, i.e. index `(s·M + m)·N + atom`.
    pub q: Vec<Vec<f64>>,
}

impl Solution {
    /// The distribution over atoms of error `m` in state `s` of layer `layer`.
    ///
    /// # Panics
    /// If the layer's Q was not kept.
    pub fn dist(&self, layer: usize, s: usize, m: usize) -> &[f64] {
        let k = self
            .kept
            .iter()
            .position(|&l| l == layer)
            .unwrap_or_else(|| panic!("Q of layer {layer} was not kept"));
        let n = self.atoms.len();
        let at = (s * self.errors + m) * n;
        &self.q[k][at..at + n]
    }
}

/// Solves `mdp` for cost distributions over `atoms`.
pub fn solve(mdp: &dyn RiskMdp, atoms: &CostAtoms, keep: Keep) -> Solution {
    let grid = mdp.grid();
    let states = grid.len();
    let errors = mdp.errors();
    let n = atoms.len();
    let layers = mdp.layers();
    let mut u_prev = vec![0.0; states * n];
    let mut u_cur = vec![0.0; states * n];
    let mut kept = Vec::new();
    let mut q_out = Vec::new();
    for layer in 0..layers {
        let keep_this = match keep {
            Keep::All => true,
            Keep::Top => layer + 1 == layers,
        };
        let mut q = if keep_this {
            vec![0.0; states * errors * n]
        } else {
            Vec::new()
        };
        let u_prev_ref = &u_prev;
        let work = |s: usize, u: &mut [f64], q_s: Option<&mut [f64]>| {
            let mut point = [0.0; MAX_DIMS];
            grid.vertex(s, &mut point);
            let state = &point[..grid.dims()];
            let mut probs = vec![0.0; errors];
            mdp.error_probs(layer, s, state, &mut probs);
            let mut succ = Vec::with_capacity(4);
            let mut qm = vec![0.0; n];
            u.fill(0.0);
            let mut q_s = q_s;
            for (m, &p) in probs.iter().enumerate() {
                qm.fill(0.0);
                succ.clear();
                mdp.successors(layer, s, state, m, &mut succ);
                add_successors(&succ, atoms, grid, u_prev_ref, &mut qm);
                if p != 0.0 {
                    for (dst, x) in u.iter_mut().zip(&qm) {
                        *dst += p * x;
                    }
                }
                if let Some(q_s) = q_s.as_deref_mut() {
                    q_s[m * n..(m + 1) * n].copy_from_slice(&qm);
                }
            }
        };
        if keep_this {
            u_cur
                .par_chunks_mut(n)
                .zip(q.par_chunks_mut(errors * n))
                .enumerate()
                .for_each(|(s, (u, q_s))| work(s, u, Some(q_s)));
            kept.push(layer);
            q_out.push(q);
        } else {
            u_cur
                .par_chunks_mut(n)
                .enumerate()
                .for_each(|(s, u)| work(s, u, None));
        }
        std::mem::swap(&mut u_prev, &mut u_cur);
    }
    Solution {
        atoms: atoms.values().to_vec(),
        errors,
        states,
        kept,
        q: q_out,
    }
}

/// Adds to `qm` the cost distribution the successors `succ` lead to: a terminal cost
/// projected onto the atoms, a next-layer point as the interpolation of `u_prev` (the
/// layer below's distributions, N per state).
fn add_successors(
    succ: &[Successor],
    atoms: &CostAtoms,
    grid: &RectangleGrid,
    u_prev: &[f64],
    qm: &mut [f64],
) {
    let n = qm.len();
    for s2 in succ {
        match *s2 {
            Successor::Terminal { prob, cost } => {
                for (a, w) in atoms.project(cost).iter() {
                    qm[a] += prob * w;
                }
            }
            Successor::Next { prob, point } => {
                for (v, w) in grid.interpolants(&point[..grid.dims()]).iter() {
                    let pw = prob * w;
                    let src = &u_prev[v * n..(v + 1) * n];
                    for (dst, x) in qm.iter_mut().zip(src) {
                        *dst += pw * x;
                    }
                }
            }
        }
    }
}
