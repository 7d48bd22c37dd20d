//! Stage kind `risk.export`: ρ_α(s, ε) of a solved MDP in formats a training script reads
//! without `pipe`: on every (state, error) vertex (`rho.npy`, shape (S, M)), the risk weight
//! w(s) (`weight.npy`, shape (S,)), both as long tables (`rho.{csv,parquet}`,
//! `weight.{csv,parquet}`), and, for a bound `queries` result, at its points
//! (`rho_at_queries.npy`). `rho.json` says what every axis and index means. With
//! `distributions: true` it also writes the cost distributions themselves
//! (`distributions.npy`, (S, M, N), and `atoms.npy`), from which `python/pipe_risk.py`
//! computes ρ at any point and any α exactly as `pipe` does.

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::report::table::{Values, write_columns};
use crate::risk::grid::{MAX_DIMS, RectangleGrid};
use crate::risk::mdp_files::{Axis, write_npy};
use crate::risk::tables::RiskTable;
use crate::risk::weight::WeightRule;
use crate::stages::params;
use crate::stages::risk::solved::{Solved, is_paper_rule, paper_rule, risk_at};

/// The file of query points a `queries` result holds.
pub const QUERIES_FILE: &str = "queries.npy";

/// Params of `risk.export`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Export {
    /// CVaR level α in [−1, 1] (0: the expected cost).
    #[serde(default, skip_serializing_if = "params::is_default")]
    pub alpha: f64,
    /// The layer (time to go) to export; the top kept layer when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layer: Option<usize>,
    /// The weight rule: `max_minus_zero` (the paper's) or `max_minus_min`.
    #[serde(default = "paper_rule", skip_serializing_if = "is_paper_rule")]
    pub rule: WeightRule,
    /// Also write the cost distributions and atoms (ρ at any point and α, in Python).
    #[serde(default, skip_serializing_if = "params::is_default")]
    pub distributions: bool,
}

/// Input `tables`.
pub const TABLES: InputDecl =
    InputDecl::one("tables", "a solved MDP (`risk.mdp_solve`)").from(&["risk.mdp_solve"]);
/// Input `queries`.
pub const QUERIES: InputDecl = InputDecl::one(
    "queries",
    "a result holding queries.npy: rows of state then error coordinates",
)
.optional();

impl Stage for Export {
    const KIND: &'static str = "risk.export";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "writes ρ_α(s, ε) and the risk weight w(s) as .npy (+ rho.json) and Parquet, for Python";
    const INPUTS: &'static [InputDecl] = &[TABLES, QUERIES];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([params::alpha("alpha", self.alpha)])
    }
}

/// ρ at every (state, error) vertex of `layer`, state-major, and w at every state.
fn vertex_risk(
    solved: &Solved,
    table: &RiskTable<'_>,
    alpha: f64,
    rule: WeightRule,
) -> (Vec<f64>, Vec<f64>) {
    let (states, errors) = (solved.grid.len(), solved.errors.len());
    let mut rho = Vec::with_capacity(states * errors);
    let mut weight = Vec::with_capacity(states);
    let mut s = [0.0; MAX_DIMS];
    for v in 0..states {
        solved.grid.vertex(v, &mut s);
        let (row, w) = risk_at(table, &solved.errors, &s[..solved.grid.dims()], alpha, rule);
        weight.push(w);
        rho.extend(row);
    }
    (rho, weight)
}

/// The coordinates of every vertex of `grid`, a column per dimension named by `axes`.
fn vertex_columns(grid: &RectangleGrid, axes: &[Axis], repeat: usize) -> Vec<(String, Values)> {
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(grid.len() * repeat); grid.dims()];
    let mut p = [0.0; MAX_DIMS];
    for v in 0..grid.len() {
        grid.vertex(v, &mut p);
        for _ in 0..repeat {
            for (d, c) in cols.iter_mut().enumerate() {
                c.push(p[d]);
            }
        }
    }
    axes.iter()
        .map(|a| a.name.clone())
        .zip(cols.into_iter().map(Values::Num))
        .collect()
}

impl Run for Export {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let solved = Solved::read(ctx.input(TABLES.name)?)?;
        let table = solved.table(self.layer)?;
        let layer = table.layer;
        let (states, errors) = (solved.grid.len(), solved.errors.len());
        let (rho, weight) = ctx.parallel(|| vertex_risk(&solved, &table, self.alpha, self.rule))?;
        let out = ctx.out_dir().to_path_buf();
        write_npy(&out.join("rho.npy"), &[states as u64, errors as u64], &rho)?;
        write_npy(&out.join("weight.npy"), &[states as u64], &weight)?;
        write_long_tables(&out, &solved, &rho, &weight)?;
        if self.distributions {
            write_distributions(&out, &solved, layer)?;
        }
        let queried = match ctx.optional_input(QUERIES.name)? {
            Some(dir) => {
                Some(self.write_queries(&solved, &table, &dir.join(QUERIES_FILE), &out)?)
            }
            None => None,
        };
        let sidecar = serde_json::json!({
            "format": 1,
            "alpha": self.alpha,
            "layer": layer,
            "rule": self.rule,
            "cost": solved.spec.cost,
            "state": solved.spec.state,
            "error": solved.spec.error,
            "order": "a vertex index runs the first dimension fastest; rho.npy[s, m] is ρ at state vertex s and error vertex m",
            "files": {
                "rho": "rho.npy",
                "weight": "weight.npy",
                "distributions": self.distributions.then_some("distributions.npy"),
                "atoms": self.distributions.then_some("atoms.npy"),
                "rho_at_queries": queried.map(|_| "rho_at_queries.npy"),
            },
        });
        std::fs::write(out.join("rho.json"), serde_json::to_vec_pretty(&sidecar)?)?;
        let (lo, hi) = rho
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        ctx.log(&format!(
            "ρ at α = {} on layer {layer}: {states} states × {errors} errors, range [{lo:.6}, {hi:.6}]{}",
            self.alpha,
            queried.map_or(String::new(), |n| format!("; {n} query points"))
        ))
    }
}

/// `rho.{csv,parquet}` (state coordinates, each repeated per error, the error's, ρ) and
/// `weight.{csv,parquet}` (state coordinates, w).
fn write_long_tables(
    out: &std::path::Path,
    solved: &Solved,
    rho: &[f64],
    weight: &[f64],
) -> anyhow::Result<()> {
    let (states, errors) = (solved.grid.len(), solved.errors.len());
    let mut cols = vertex_columns(&solved.grid, &solved.spec.state, errors);
    let mut e_cols: Vec<Vec<f64>> = vec![Vec::with_capacity(rho.len()); solved.errors.dims()];
    let mut e = [0.0; MAX_DIMS];
    for _ in 0..states {
        for m in 0..errors {
            solved.errors.vertex(m, &mut e);
            for (d, c) in e_cols.iter_mut().enumerate() {
                c.push(e[d]);
            }
        }
    }
    cols.extend(
        solved
            .spec
            .error
            .iter()
            .map(|a| a.name.clone())
            .zip(e_cols.into_iter().map(Values::Num)),
    );
    cols.push(("rho".into(), Values::Num(rho.to_vec())));
    write_columns(out, "rho", cols)?;
    let mut cols = vertex_columns(&solved.grid, &solved.spec.state, 1);
    cols.push(("weight".into(), Values::Num(weight.to_vec())));
    write_columns(out, "weight", cols)
}

/// `distributions.npy` (S, M, N) of `layer` and `atoms.npy` (N).
fn write_distributions(out: &std::path::Path, solved: &Solved, layer: usize) -> anyhow::Result<()> {
    let (states, errors) = (solved.grid.len(), solved.errors.len());
    let n = solved.solution.atoms.len();
    let mut all = Vec::with_capacity(states * errors * n);
    for v in 0..states {
        for m in 0..errors {
            all.extend_from_slice(solved.solution.dist(layer, v, m));
        }
    }
    write_npy(
        &out.join("distributions.npy"),
        &[states as u64, errors as u64, n as u64],
        &all,
    )?;
    write_npy(&out.join("atoms.npy"), &[n as u64], &solved.solution.atoms)
}

impl Export {
    /// ρ at each row of `path` (state coordinates, then error coordinates); returns the rows.
    fn write_queries(
        &self,
        solved: &Solved,
        table: &RiskTable<'_>,
        path: &std::path::Path,
        out: &std::path::Path,
    ) -> anyhow::Result<usize> {
        let (values, shape) = crate::risk::mdp_files::read_float_array(path, QUERIES_FILE)?;
        let (ds, de) = (solved.grid.dims(), solved.errors.dims());
        let [rows, width] = shape[..] else {
            anyhow::bail!(
                "{QUERIES_FILE} has shape {shape:?}; it is (queries, {})",
                ds + de
            );
        };
        anyhow::ensure!(
            width as usize == ds + de,
            "{QUERIES_FILE} has {width} columns; it is {ds} state then {de} error coordinates"
        );
        let mut rho = Vec::with_capacity(rows as usize);
        for (r, q) in values.chunks(ds + de).enumerate() {
            if let Some(x) = q.iter().find(|x| !x.is_finite()) {
                anyhow::bail!("{QUERIES_FILE} row {r}: {x} is not a coordinate");
            }
            rho.push(table.rho(&q[..ds], &q[ds..], self.alpha));
        }
        write_npy(&out.join("rho_at_queries.npy"), &[rows], &rho)?;
        Ok(rows as usize)
    }
}
