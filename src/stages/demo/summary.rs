//! Stage kind `demo.summary`: gathers every `demo.fit` into `summary.csv` (one row per fit:
//! its matrix values, final training and true MSE) and `summary.md`.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, Run, Stage, StageContext};
use crate::stages::demo::fit::FitMetrics;
use crate::stages::json_file::JsonArtifact as _;

/// Params of `demo.summary` (none).
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Summary {}

/// Input `fits`.
pub const FITS: InputDecl =
    InputDecl::many("fits", "every `demo.fit` instance").from(&["demo.fit"]);

impl Stage for Summary {
    const KIND: &'static str = "demo.summary";
    const VERSION: u32 = 1;
    const DOC: &'static str = "tabulates every gathered demo.fit (summary.csv, summary.md)";
    const INPUTS: &'static [InputDecl] = &[FITS];
    const PUBLISH: bool = true;
}

impl Run for Summary {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let fits = ctx.inputs(FITS.name)?;
        let axes: BTreeSet<&String> = fits.iter().flat_map(|f| f.axes.keys()).collect();
        let mut header: Vec<String> = axes.iter().map(|a| (*a).clone()).collect();
        header.extend(["train_mse".into(), "true_mse".into()]);
        let mut csv = header.join(",") + "\n";
        let mut md = format!(
            "| {} |\n|{}\n",
            header.join(" | "),
            "---|".repeat(header.len())
        );
        for f in fits {
            let m = FitMetrics::read(&f.dir)?;
            let mut row: Vec<String> = axes
                .iter()
                .map(|a| f.axes.get(*a).map_or_else(String::new, ToString::to_string))
                .collect();
            // JSON's spelling of the numbers, as the table has always had them.
            row.push(serde_json::to_string(&m.train_mse)?);
            row.push(serde_json::to_string(&m.true_mse)?);
            writeln!(csv, "{}", row.join(",")).expect("writing to a string");
            writeln!(md, "| {} |", row.join(" | ")).expect("writing to a string");
        }
        std::fs::write(ctx.out_dir().join("summary.csv"), csv)
            .context("failed to write summary.csv")?;
        std::fs::write(ctx.out_dir().join("summary.md"), md).context("failed to write summary.md")
    }
}
