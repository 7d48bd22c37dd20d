//! The design-time risk that the risk-driven DAA stages share (§3.8–3.10): the design
//! controller, its solved risk tables and the latent ḣ/a_prev weights, bound as the inputs
//! `controller`, `tables` and `weights`, and checked to be solved for the hmax the stage's
//! param `hmax` names (300 in the paper's set-up: §6.16).

use anyhow::{Context as _, bail};

use crate::engine::{InputDecl, StageContext};
use crate::risk::dp::Solution;
use crate::stages::daa::{load_policy, load_tables};
use crate::stages::json_file::JsonArtifact as _;
use crate::systems::daa::controller::Policy;
use crate::systems::daa::marginal::{LatentWeights, MarginalRisk};

/// Input `controller`.
pub(crate) const CONTROLLER: InputDecl = InputDecl::one(
    "controller",
    "the design `daa.controller` (hmax 300) of the risk tables",
)
.from(&["daa.controller"]);
/// Input `tables`.
pub(crate) const TABLES: InputDecl =
    InputDecl::one("tables", "the `daa.risk_solve` of that controller").from(&["daa.risk_solve"]);
/// Input `weights`.
pub(crate) const WEIGHTS: InputDecl = InputDecl::one(
    "weights",
    "the `daa.risk_weights` of those tables (latent weights)",
)
.from(&["daa.risk_weights"]);

/// The loaded inputs.
pub(crate) struct DesignRisk {
    pub(crate) policy: Policy,
    pub(crate) solution: Solution,
    pub(crate) latent: LatentWeights,
    pub(crate) hmax: f64,
}

impl DesignRisk {
    /// Loads the inputs; `hmax` is the stage's param of that name.
    pub(crate) fn load(ctx: &StageContext<'_>, hmax: f64) -> anyhow::Result<DesignRisk> {
        let missing = |name: &str| {
            format!(
                "input `{name}` must be bound: the risk-driven stages need the design controller, its risk tables and their latent weights"
            )
        };
        let policy = load_policy(
            ctx.optional_input(CONTROLLER.name)?
                .with_context(|| missing("controller"))?,
        )
        .context("failed to read input `controller`")?;
        let (solution, tables_hmax) = load_tables(
            ctx.optional_input(TABLES.name)?
                .with_context(|| missing("tables"))?,
        )
        .context("failed to read input `tables`")?;
        let latent = LatentWeights::read(
            ctx.optional_input(WEIGHTS.name)?
                .with_context(|| missing("weights"))?,
        )
        .context("failed to read input `weights`")?;
        let controller_hmax = policy.hmax();
        if tables_hmax != hmax {
            bail!(
                "param `hmax` is {hmax}, but input `tables` was solved for hmax {tables_hmax}: the risk-driven data and labels use the design tables (hmax 300, spec §6.16); bind the `daa.risk_solve` of the hmax {hmax} controller"
            );
        }
        if controller_hmax != hmax {
            bail!(
                "param `hmax` is {hmax}, but input `controller` was solved for hmax {controller_hmax}; bind the controller the tables were solved with"
            );
        }
        Ok(DesignRisk {
            policy,
            solution,
            latent,
            hmax,
        })
    }

    /// The marginal risk over the latent weights.
    pub(crate) fn marginal(&self) -> MarginalRisk<'_> {
        MarginalRisk {
            solution: &self.solution,
            policy: &self.policy,
            latent: &self.latent,
        }
    }
}

/// The default `hmax` of the design tables.
pub(crate) fn design_hmax() -> f64 {
    300.0
}

/// Whether `hmax` is the default (left out of a stage's params and fingerprint then).
#[expect(clippy::trivially_copy_pass_by_ref, reason = "serde's signature")]
pub(crate) fn is_design_hmax(hmax: &f64) -> bool {
    *hmax == design_hmax()
}
