//! Stage kind `pendulum.risk_maps`: ρ_α from solved tables, cheap enough to sweep α without
//! solving again. Writes the slice ρ_α([0.2, 0], ε) over εθ ∈ [−0.4, 0.4], εω ∈ [−1, 1]
//! (paper fig. `pend_cvar_slices`) and, over θ ∈ [−π/4, π/4], ω ∈ [−2, 2], max_ε ρ_α,
//! ρ_α(s, 0) and the weight w_α (fig. `pend_risk_weights`), as tables and heatmaps.

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Run, Stage, StageContext};
use crate::report::heatmap::{Heatmap, write_heatmap};
use crate::report::table::write_table;
use crate::risk::grid::linspace;
use crate::risk::solution_io::load;
use crate::risk::weight::{WeightRule, risk_weight};
use crate::stages::params;
use crate::systems::pendulum::risk_function::PendulumRisk;

fn default_rule() -> WeightRule {
    WeightRule::MaxMinusZero
}
fn default_resolution() -> usize {
    41
}

/// Params of `pendulum.risk_maps`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RiskMaps {
    /// CVaR level in [−1, 1] (0 = expectation).
    pub alpha: f64,
    /// `max_minus_zero` (the paper; data generation) or `max_minus_min` (the plots).
    #[serde(default = "default_rule")]
    pub weight_rule: WeightRule,
    /// Points per axis of each map.
    #[serde(default = "default_resolution")]
    pub resolution: usize,
}

/// Input `tables`.
pub const TABLES: InputDecl =
    InputDecl::one("tables", "a `pendulum.risk_solve` result").from(&["pendulum.risk_solve"]);

impl Stage for RiskMaps {
    const KIND: &'static str = "pendulum.risk_maps";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "ρ_α slices, max-risk, zero-error risk and weight maps from pendulum tables";
    const INPUTS: &'static [InputDecl] = &[TABLES];
    const PUBLISH: bool = true;

    fn validate(&self) -> Vec<ParamIssue> {
        params::issues([
            params::alpha("alpha", self.alpha),
            params::at_least("resolution", self.resolution, 2),
        ])
    }
}

impl Run for RiskMaps {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let (meta, solution) = load(ctx.input(TABLES.name)?, "tables")?;
        let risk = PendulumRisk::new(&meta, solution)?;
        let out = ctx.out_dir().to_path_buf();
        let n = self.resolution;
        let a = self.alpha;

        let slice = write_error_slice(&out, &risk, n, a)?;

        let th = linspace(-std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4, n);
        let om = linspace(-2.0, 2.0, n);
        let (mut ct, mut co, mut maxes, mut zeros, mut weights) =
            (vec![], vec![], vec![], vec![], vec![]);
        for &w in &om {
            for &t in &th {
                let rhos = risk.rho_at_error_points([t, w], a);
                let zero = risk.rho([t, w], [0.0, 0.0], a);
                ct.push(t);
                co.push(w);
                maxes.push(rhos.iter().copied().fold(f64::NEG_INFINITY, f64::max));
                zeros.push(zero);
                weights.push(risk_weight(self.weight_rule, &rhos, zero));
            }
        }
        write_table(
            &out,
            "risk_map",
            vec![
                ("theta", ct),
                ("omega", co),
                ("max_rho", maxes.clone()),
                ("rho_zero", zeros.clone()),
                ("weight", weights.clone()),
            ],
        )?;
        for (stem, title, values) in [
            ("max_risk", format!("max_ε ρ_α(s, ε), α = {a}"), &maxes),
            ("zero_error_risk", format!("ρ_α(s, 0), α = {a}"), &zeros),
            ("weight", format!("w_α(s), α = {a}"), &weights),
        ] {
            write_heatmap(
                &out,
                stem,
                &Heatmap {
                    title: &title,
                    x_label: "θ (rad)",
                    y_label: "ω (rad/s)",
                    xs: &th,
                    ys: &om,
                    values,
                    range: (0.0, 0.8),
                },
            )?;
        }
        ctx.log(&format!(
            "slice range [{:.6}, {:.6}]",
            min(&slice),
            max(&slice)
        ))
    }
}

/// ρ_α(s, ε) over the error grid at s = (0.2, 0): `cvar_slice.{csv,parquet,png}`.
fn write_error_slice(
    out: &std::path::Path,
    risk: &PendulumRisk,
    n: usize,
    a: f64,
) -> anyhow::Result<Vec<f64>> {
    let et = linspace(-0.4, 0.4, n);
    let eo = linspace(-1.0, 1.0, n);
    let (mut xs, mut ys, mut slice) = (vec![], vec![], vec![]);
    for &w in &eo {
        for &t in &et {
            xs.push(t);
            ys.push(w);
            slice.push(risk.rho([0.2, 0.0], [t, w], a));
        }
    }
    write_table(
        out,
        "cvar_slice",
        vec![("eps_theta", xs), ("eps_omega", ys), ("rho", slice.clone())],
    )?;
    write_heatmap(
        out,
        "cvar_slice",
        &Heatmap {
            title: &format!("ρ_α([0.2, 0], ε), α = {a}"),
            x_label: "εθ (rad)",
            y_label: "εω (rad/s)",
            xs: &et,
            ys: &eo,
            values: &slice,
            range: (0.159, 0.66),
        },
    )?;
    Ok(slice)
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}
