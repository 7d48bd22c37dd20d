//! Stage kind `risk.mdp_solve`: an MDP written as files by an upstream stage (usually a
//! `command` running the user's script) checked row by row and solved by the distributional
//! DP of the built-in systems. Writes the tables (`tables.json` + `tables.f64`), the MDP's
//! header (`mdp.json`) and `summary.json`.

use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, ParamIssue, Resources, Run, Stage, StageContext};
use crate::risk::dp::{Keep, RiskMdp as _, solve};
use crate::risk::grid::RectangleGrid;
use crate::risk::mdp_files::{FileMdp, SPEC_FILE};
use crate::risk::solution_io::save;
use crate::stages::risk::solved::TABLES;

/// Which layers keep their distributions.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum KeepLayers {
    /// The top layer (time-to-go layers − 1): a risk function of the state alone.
    #[default]
    Top,
    /// Every layer: a risk function of the state and the time to go.
    All,
}

/// Params of `risk.mdp_solve`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MdpSolve {
    /// The folder of the MDP inside the bound result (`.` when it is the result itself).
    #[serde(default = "here", skip_serializing_if = "is_here")]
    pub dir: String,
    /// Which layers keep their distributions (`top` or `all`).
    #[serde(default, skip_serializing_if = "is_top")]
    pub keep: KeepLayers,
}

fn here() -> String {
    ".".into()
}

fn is_here(d: &str) -> bool {
    d == "."
}

fn is_top(k: &KeepLayers) -> bool {
    *k == KeepLayers::Top
}

/// Input `mdp`.
pub const MDP: InputDecl = InputDecl::one(
    "mdp",
    "a result holding mdp.json, error_model.npy and transitions/",
);

impl Stage for MdpSolve {
    const KIND: &'static str = "risk.mdp_solve";
    const RESOURCES: Resources = Resources {
        threads: 2,
        ..Resources::DEFAULT
    };
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "checks and solves an MDP written as files for its cost distributions (tables.f64)";
    const INPUTS: &'static [InputDecl] = &[MDP];

    fn validate(&self) -> Vec<ParamIssue> {
        let p = std::path::Path::new(&self.dir);
        if p.is_absolute()
            || p.components()
                .any(|c| matches!(c, std::path::Component::ParentDir))
        {
            return vec![ParamIssue::new(
                "dir",
                format!(
                    "`{}` leaves the bound result; name a folder inside it",
                    self.dir
                ),
            )];
        }
        Vec::new()
    }
}

impl Run for MdpSolve {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let dir = ctx.input(MDP.name)?.join(&self.dir);
        let mdp = FileMdp::load(&dir).map_err(|e| {
            anyhow::anyhow!("the MDP of input `mdp` ({}) is not valid: {e:#}", self.dir)
        })?;
        let keep = match self.keep {
            KeepLayers::Top => Keep::Top,
            KeepLayers::All => Keep::All,
        };
        let solution = ctx.parallel(|| solve(&mdp, mdp.atoms(), keep))?;
        let cuts = |g: &RectangleGrid| (0..g.dims()).map(|d| g.cuts(d).to_vec()).collect();
        save(
            ctx.out_dir(),
            TABLES,
            &solution,
            cuts(mdp.grid()),
            cuts(mdp.error_grid()),
        )?;
        std::fs::write(
            ctx.out_dir().join(SPEC_FILE),
            serde_json::to_vec_pretty(&mdp.spec)?,
        )?;
        let summary = serde_json::json!({
            "states": mdp.grid().len(),
            "errors": mdp.error_grid().len(),
            "layers": mdp.spec.layers,
            "atoms": solution.atoms.len(),
            "transitions": mdp.transitions(),
            "kept": solution.kept,
        });
        std::fs::write(
            ctx.out_dir().join("summary.json"),
            serde_json::to_vec_pretty(&summary)?,
        )?;
        ctx.log(&format!(
            "{} states × {} errors × {} layers, {} transitions, {} atoms",
            mdp.grid().len(),
            mdp.error_grid().len(),
            mdp.spec.layers,
            mdp.transitions(),
            solution.atoms.len()
        ))
    }
}
