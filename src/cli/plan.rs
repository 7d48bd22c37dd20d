//! `pipe plan <pipeline>`: each instance as cached / will run / waiting, with reasons.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::project::open;
use crate::engine::PlanStatus;

#[derive(Debug, Args)]
pub(crate) struct PlanArgs {
    /// The pipeline file.
    pipeline: PathBuf,
    /// Override a param: `--set stage.param=value` (repeatable).
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    sets: Vec<String>,
    /// Print the plan as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &PlanArgs, cache: Option<&Path>) -> Result<(), CliError> {
    let project = open(&args.pipeline, cache, &args.sets)?;
    let p = project.plan()?;
    if args.json {
        out(&(serde_json::to_string_pretty(&p).expect("plans serialize") + "\n"));
        return Ok(());
    }
    let mut text = String::new();
    for e in &p.entries {
        let status = match e.status {
            PlanStatus::Cached => "cached",
            PlanStatus::WillRun => "will run",
            PlanStatus::Waiting => "waiting",
        };
        let _ = writeln!(text, "{status:>8}  {}", e.name);
        for r in &e.reasons {
            let _ = writeln!(text, "          - {r}");
        }
    }
    let _ = writeln!(
        text,
        "\n{} instances: {} cached, {} will run, {} waiting on upstream",
        p.entries.len(),
        p.count(PlanStatus::Cached),
        p.count(PlanStatus::WillRun),
        p.count(PlanStatus::Waiting)
    );
    out(&text);
    Ok(())
}
