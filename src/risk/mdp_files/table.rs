//! The transition table and the error model, checked row by row and laid out for the DP: the
//! successors of every (layer, state, error) contiguous, in the table's row order.

use crate::risk::dp::Successor;
use crate::risk::grid::{MAX_DIMS, RectangleGrid};
use crate::risk::mdp_files::format::{MdpSpec, Outside};

/// Probabilities of one group may miss 1 by this much.
pub const SUM_TOLERANCE: f64 = 1e-9;

/// The columns of the transition table, one entry per row.
pub(super) struct Columns {
    pub layer: Vec<u64>,
    pub state: Vec<u64>,
    pub error: Vec<u64>,
    pub prob: Vec<f64>,
    pub terminal: Vec<bool>,
    pub cost: Vec<f64>,
    /// `x0 … x{d−1}`: the successor's point (ignored on terminal rows).
    pub x: Vec<Vec<f64>>,
}

/// The successors of every (layer, state, error), in groups.
pub(super) struct Laid {
    /// Group g = (layer·S + state)·M + error holds `succ[offsets[g]..offsets[g + 1]]`.
    pub offsets: Vec<usize>,
    pub succ: Vec<Successor>,
}

/// The words for vertex `index` of `grid`: `p = 1.5, θ = -2`.
fn vertex_words(grid: &RectangleGrid, names: &[String], index: usize) -> String {
    let mut point = [0.0; MAX_DIMS];
    grid.vertex(index, &mut point);
    names
        .iter()
        .zip(&point)
        .map(|(n, v)| format!("{n} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What a table's rows describe, for messages.
pub(super) struct Shape<'a> {
    pub spec: &'a MdpSpec,
    pub grid: &'a RectangleGrid,
    pub errors: &'a RectangleGrid,
}

impl Shape<'_> {
    fn state_names(&self) -> Vec<String> {
        self.spec.state.iter().map(|a| a.name.clone()).collect()
    }

    fn error_names(&self) -> Vec<String> {
        self.spec.error.iter().map(|a| a.name.clone()).collect()
    }

    /// `layer 3, state 17 (p = 1.5, θ = -2), error 4 (ε = 0.5)`.
    fn group_words(&self, layer: usize, state: usize, error: usize) -> String {
        format!(
            "layer {layer}, state {state} ({}), error {error} ({})",
            vertex_words(self.grid, &self.state_names(), state),
            vertex_words(self.errors, &self.error_names(), error)
        )
    }
}

/// Checks every row and lays the table out; the first problem found, located.
pub(super) fn lay_out(shape: &Shape<'_>, c: &Columns) -> Result<Laid, String> {
    let (layers, states, errors) = (shape.spec.layers, shape.grid.len(), shape.errors.len());
    let rows = c.prob.len();
    let groups = layers * states * errors;
    let mut count = vec![0usize; groups + 1];
    let mut sum = vec![0.0f64; groups];
    let mut top_layer = 0;
    for r in 0..rows {
        let (layer, state, error) = check_row(shape, c, r)?;
        let g = (layer * states + state) * errors + error;
        count[g + 1] += 1;
        sum[g] += c.prob[r];
        top_layer = top_layer.max(layer);
    }
    if rows > 0 && top_layer + 1 != layers {
        return Err(format!(
            "the transitions hold layers 0..{top_layer}, but mdp.json says `layers: {layers}`"
        ));
    }
    check_groups(shape, &count, &sum)?;
    for g in 0..groups {
        count[g + 1] += count[g];
    }
    Ok(place(c, count, states, errors))
}

/// Row `r`'s (layer, state, error), or what is wrong with the row.
fn check_row(shape: &Shape<'_>, c: &Columns, r: usize) -> Result<(usize, usize, usize), String> {
    let (layers, states, errors) = (shape.spec.layers, shape.grid.len(), shape.errors.len());
    let at = |what: String| format!("transitions row {r}: {what}");
    let (layer, state, error) = (c.layer[r], c.state[r], c.error[r]);
    for (what, v, n, of) in [
        ("layer", layer, layers, "mdp.json's `layers` allows"),
        ("state", state, states, "the state grid's vertices are"),
        ("error", error, errors, "the error grid's vertices are"),
    ] {
        if v as usize >= n {
            return Err(at(format!("{what} {v}, but {of} 0..{}", n - 1)));
        }
    }
    let (layer, state, error) = (layer as usize, state as usize, error as usize);
    let words = || shape.group_words(layer, state, error);
    let p = c.prob[r];
    if !(0.0..=1.0).contains(&p) {
        return Err(at(format!(
            "probability {p} is outside [0, 1] ({})",
            words()
        )));
    }
    if c.terminal[r] {
        if !c.cost[r].is_finite() {
            return Err(at(format!(
                "terminal cost {} is not finite ({})",
                c.cost[r],
                words()
            )));
        }
        return Ok((layer, state, error));
    }
    if layer == 0 {
        return Err(at(format!(
            "a successor of layer 0 is not terminal, and no layer lies below ({})",
            words()
        )));
    }
    for (d, axis) in shape.spec.state.iter().enumerate() {
        let (x, cuts, name) = (c.x[d][r], shape.grid.cuts(d), &axis.name);
        if !x.is_finite() {
            return Err(at(format!(
                "successor {name} = {x} is not finite ({})",
                words()
            )));
        }
        let (lo, hi) = (cuts[0], cuts[cuts.len() - 1]);
        if shape.spec.outside == Outside::Reject && !(lo..=hi).contains(&x) {
            return Err(at(format!(
                "successor {name} = {x} lies outside the state grid [{lo}, {hi}] ({}); \
                 make it terminal, widen the grid, or set `outside: clamp` in mdp.json",
                words()
            )));
        }
    }
    Ok((layer, state, error))
}

/// Every (layer, state, error) has rows, whose probabilities sum to 1.
fn check_groups(shape: &Shape<'_>, count: &[usize], sum: &[f64]) -> Result<(), String> {
    let (states, errors) = (shape.grid.len(), shape.errors.len());
    for (g, total) in sum.iter().enumerate() {
        let (layer, rest) = (g / (states * errors), g % (states * errors));
        let (state, error) = (rest / errors, rest % errors);
        if count[g + 1] == 0 {
            return Err(format!(
                "no transitions for {}",
                shape.group_words(layer, state, error)
            ));
        }
        if (total - 1.0).abs() > SUM_TOLERANCE {
            return Err(format!(
                "the probabilities of {} sum to {total}, not 1 (within {SUM_TOLERANCE})",
                shape.group_words(layer, state, error)
            ));
        }
    }
    Ok(())
}

/// The successors in groups, each group's rows in table order; `offsets` are the groups'
/// starts (a prefix sum of their sizes).
fn place(c: &Columns, offsets: Vec<usize>, states: usize, errors: usize) -> Laid {
    let mut next = offsets.clone();
    let mut succ = vec![
        Successor::Terminal {
            prob: 0.0,
            cost: 0.0
        };
        c.prob.len()
    ];
    for r in 0..c.prob.len() {
        let g = (c.layer[r] as usize * states + c.state[r] as usize) * errors + c.error[r] as usize;
        succ[next[g]] = if c.terminal[r] {
            Successor::Terminal {
                prob: c.prob[r],
                cost: c.cost[r],
            }
        } else {
            let mut point = [0.0; MAX_DIMS];
            for (p, x) in point.iter_mut().zip(&c.x) {
                *p = x[r];
            }
            Successor::Next {
                prob: c.prob[r],
                point,
            }
        };
        next[g] += 1;
    }
    Laid { offsets, succ }
}

/// Checks the error model p(ε | s), shaped (layers, S, M) or (S, M) when it does not depend
/// on the layer; returns whether it is the latter.
pub(super) fn check_error_model(
    shape: &Shape<'_>,
    probs: &[f64],
    dims: &[u64],
) -> Result<bool, String> {
    let (layers, states, errors) = (
        shape.spec.layers as u64,
        shape.grid.len() as u64,
        shape.errors.len() as u64,
    );
    let stationary = match dims {
        [s, m] if (*s, *m) == (states, errors) => true,
        [l, s, m] if (*l, *s, *m) == (layers, states, errors) => false,
        _ => {
            return Err(format!(
                "error_model.npy has shape {dims:?}; it is (layers, states, errors) = \
                 ({layers}, {states}, {errors}) or (states, errors) = ({states}, {errors})"
            ));
        }
    };
    let m = errors as usize;
    for (row, p) in probs.chunks(m).enumerate() {
        let (layer, state) = if stationary {
            (None, row)
        } else {
            (Some(row / states as usize), row % states as usize)
        };
        let at = || {
            let where_ = layer.map_or(String::new(), |l| format!("layer {l}, "));
            format!(
                "error_model.npy at {where_}state {state} ({})",
                vertex_words(shape.grid, &shape.state_names(), state)
            )
        };
        if let Some((e, v)) = p
            .iter()
            .enumerate()
            .find(|(_, v)| !(0.0..=1.0).contains(*v))
        {
            return Err(format!("{}: p(error {e}) = {v} is outside [0, 1]", at()));
        }
        let total: f64 = p.iter().sum();
        if (total - 1.0).abs() > SUM_TOLERANCE {
            return Err(format!(
                "{}: the error probabilities sum to {total}, not 1 (within {SUM_TOLERANCE})",
                at()
            ));
        }
    }
    Ok(stationary)
}
