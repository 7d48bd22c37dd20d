//! Stage kind `table.parquet`: a copy of a result (usually a `command` stage's report, which
//! a numpy script writes as CSV) with every top-level `X.csv` also written as `X.parquet`,
//! so a user's own report comes out as CSV and Parquet like the built-in ones.

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use crate::engine::{InputDecl, Run, Stage, StageContext};
use crate::report::table::csv_to_parquet;

/// Params of `table.parquet` (none).
#[derive(Clone, Debug, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TableParquet {}

/// Input `tables`.
pub const TABLES: InputDecl = InputDecl::one("tables", "a result with CSV tables");

impl Stage for TableParquet {
    const KIND: &'static str = "table.parquet";
    const VERSION: u32 = 1;
    const DOC: &'static str = "copies a result and writes each of its CSV tables as Parquet too";
    const INPUTS: &'static [InputDecl] = &[TABLES];
}

/// Copies the files of `from` into `to`, folders included.
fn copy_tree(from: &std::path::Path, to: &std::path::Path) -> anyhow::Result<()> {
    for entry in
        std::fs::read_dir(from).with_context(|| format!("failed to list {}", from.display()))?
    {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            std::fs::create_dir_all(&target)?;
            copy_tree(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), &target)
                .with_context(|| format!("failed to copy {}", entry.path().display()))?;
        }
    }
    Ok(())
}

impl Run for TableParquet {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let from = ctx.input(TABLES.name)?.to_path_buf();
        let out = ctx.out_dir().to_path_buf();
        copy_tree(&from, &out)?;
        let mut converted = Vec::new();
        let mut names: Vec<_> = std::fs::read_dir(&from)?
            .filter_map(Result::ok)
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        for name in names {
            if let Some(stem) = name.strip_suffix(".csv") {
                csv_to_parquet(&from.join(&name), &out.join(format!("{stem}.parquet")))?;
                converted.push(stem.to_string());
            }
        }
        ctx.log(&format!(
            "{} table(s) as Parquet: {}",
            converted.len(),
            converted.join(", ")
        ))
    }
}
