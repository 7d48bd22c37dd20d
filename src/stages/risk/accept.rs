//! Stage kind `risk.accept`: risk-driven selection of a user's proposals (§2.14, §3.9). Each
//! proposed state s, in order, is accepted when u < scale·w_α(s) + baseline for a seeded
//! u ~ U(0, 1), until `count` are; w_α(s) is the risk weight of the solved MDP at s (ρ
//! mixed at s itself, not interpolated between vertex weights). Reads `proposals.npy`
//! (rows of state coordinates) from the bound `proposals` result; writes `accepted.npy`
//! (the accepted rows), `accepted_rows.npy` (their indices in the proposals),
//! `accepted_weights.npy`, `accepted.{csv,parquet}` and `summary.json`.

use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::report::table::{Values, write_columns};
use crate::risk::mdp_files::{read_float_array, write_npy};
use crate::risk::weight::WeightRule;
use crate::stages::params;
use crate::stages::risk::export::TABLES;
use crate::stages::risk::solved::{Solved, is_paper_rule, paper_rule, risk_at};

/// The file of proposals a `proposals` result holds.
pub const PROPOSALS_FILE: &str = "proposals.npy";

fn one() -> f64 {
    1.0
}

fn is_one(x: &f64) -> bool {
    *x == 1.0
}

/// Params of `risk.accept`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Accept {
    /// How many proposals to accept.
    pub count: usize,
    /// The seed of the acceptance draws.
    pub seed: u64,
    /// The baseline acceptance (> 0: every state keeps some mass; the pendulum's 0.05).
    pub baseline: f64,
    /// The scale of the weight (the pendulum's 1, the DAA's 1/15).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub scale: f64,
    /// CVaR level α in [−1, 1].
    #[serde(default, skip_serializing_if = "params::is_default")]
    pub alpha: f64,
    /// The layer (time to go); the top kept layer when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layer: Option<usize>,
    /// The weight rule: `max_minus_zero` (the paper's) or `max_minus_min`.
    #[serde(default = "paper_rule", skip_serializing_if = "is_paper_rule")]
    pub rule: WeightRule,
}

/// Input `proposals`.
pub const PROPOSALS: InputDecl = InputDecl::one(
    "proposals",
    "a result holding proposals.npy: rows of state coordinates",
);

impl Stage for Accept {
    const KIND: &'static str = "risk.accept";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "accepts a user's proposed states by risk weight (rejection sampling, seeded)";
    const INPUTS: &'static [InputDecl] = &[TABLES, PROPOSALS];

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::at_least("count", self.count, 1),
            params::positive("baseline", self.baseline),
            params::non_negative("scale", self.scale),
            params::alpha("alpha", self.alpha),
        ])
    }
}

impl Run for Accept {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let solved = Solved::read(ctx.input(TABLES.name)?)?;
        let table = solved.table(self.layer)?;
        let path = ctx.input(PROPOSALS.name)?.join(PROPOSALS_FILE);
        let (values, shape) = read_float_array(&path, PROPOSALS_FILE)?;
        let ds = solved.grid.dims();
        let [rows, width] = shape[..] else {
            anyhow::bail!("{PROPOSALS_FILE} has shape {shape:?}; it is (proposals, {ds})");
        };
        anyhow::ensure!(
            width as usize == ds,
            "{PROPOSALS_FILE} has {width} columns; the MDP's states have {ds} coordinates"
        );
        if let Some((i, x)) = values.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            anyhow::bail!("{PROPOSALS_FILE} row {}: {x} is not a coordinate", i / ds);
        }
        let weights: Vec<f64> = ctx.parallel(|| {
            values
                .par_chunks(ds)
                .map(|s| risk_at(&table, &solved.errors, s, self.alpha, self.rule).1)
                .collect()
        })?;
        let (picked, used) = self.select(&weights);
        anyhow::ensure!(
            picked.len() == self.count,
            "only {} of {} proposals were accepted ({} wanted): supply more proposals or ask \
             for fewer",
            picked.len(),
            rows,
            self.count
        );
        let out = ctx.out_dir().to_path_buf();
        let picked_w: Vec<f64> = picked.iter().map(|&i| weights[i]).collect();
        write_accepted(&out, &solved, &values, &picked, &picked_w)?;
        let mean = |w: &[f64]| w.iter().sum::<f64>() / w.len() as f64;
        let summary = serde_json::json!({
            "proposals": rows,
            "proposals_used": used,
            "accepted": picked.len(),
            "acceptance_rate": picked.len() as f64 / used as f64,
            "mean_weight_of_proposals_used": mean(&weights[..used]),
            "mean_weight_of_accepted": mean(&picked_w),
        });
        std::fs::write(
            out.join("summary.json"),
            serde_json::to_vec_pretty(&summary)?,
        )?;
        ctx.log(&format!(
            "accepted {} of {used} proposals ({:.1} %)",
            picked.len(),
            100.0 * picked.len() as f64 / used as f64
        ))
    }
}

impl Accept {
    /// The proposals accepted, in order, until `count` are, and how many were drawn.
    fn select(&self, weights: &[f64]) -> (Vec<usize>, usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut picked = Vec::with_capacity(self.count);
        let mut used = 0;
        for (i, w) in weights.iter().enumerate() {
            if picked.len() == self.count {
                break;
            }
            used += 1;
            let u: f64 = rng.random();
            if u < self.scale * w + self.baseline {
                picked.push(i);
            }
        }
        (picked, used)
    }
}

/// `accepted.npy`, `accepted_rows.npy`, `accepted_weights.npy` and `accepted.{csv,parquet}`.
fn write_accepted(
    out: &std::path::Path,
    solved: &Solved,
    values: &[f64],
    picked: &[usize],
    picked_w: &[f64],
) -> anyhow::Result<()> {
    let ds = solved.grid.dims();
    let accepted: Vec<f64> = picked
        .iter()
        .flat_map(|&i| values[i * ds..(i + 1) * ds].iter().copied())
        .collect();
    write_npy(
        &out.join("accepted.npy"),
        &[picked.len() as u64, ds as u64],
        &accepted,
    )?;
    let index: Vec<u64> = picked.iter().map(|&i| i as u64).collect();
    write_npy(
        &out.join("accepted_rows.npy"),
        &[index.len() as u64],
        &index,
    )?;
    write_npy(
        &out.join("accepted_weights.npy"),
        &[picked_w.len() as u64],
        picked_w,
    )?;
    let mut cols: Vec<(String, Values)> = vec![(
        "proposal".into(),
        Values::Num(index.iter().map(|&i| i as f64).collect()),
    )];
    for (d, a) in solved.spec.state.iter().enumerate() {
        cols.push((
            a.name.clone(),
            Values::Num(picked.iter().map(|&i| values[i * ds + d]).collect()),
        ));
    }
    cols.push(("weight".into(), Values::Num(picked_w.to_vec())));
    write_columns(out, "accepted", cols)
}
