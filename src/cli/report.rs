//! `pipe report <pipeline>`: rebuilds a pipeline's reports from the cache alone. Every
//! instance but the report stages' must already be cached; the report stages run (or are
//! served from the cache) and their outputs are published again under `reports/`.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::backends::RunOptions;
use crate::cli::err_line;
use crate::cli::error::CliError;
use crate::cli::project::{Variant, open};
use crate::cli::run::{execute, print_summary, stop_on_signals};
use crate::engine::PlanStatus;

#[derive(Debug, Args)]
pub(crate) struct ReportArgs {
    /// The pipeline file.
    pipeline: PathBuf,
    /// `--set` overrides, and the experiment they make (`--name`).
    #[command(flatten)]
    variant: Variant,
    /// Plain lines instead of progress bars.
    #[arg(long, short)]
    verbose: bool,
}

pub(crate) fn run(args: &ReportArgs, cache: Option<&Path>) -> Result<(), CliError> {
    let project = open(&args.pipeline, cache, &args.variant)?;
    let pipeline = &project.pipeline;
    let mut publishing = vec![false; pipeline.instances.len()];
    for s in pipeline.stages.iter().filter(|s| s.publish) {
        for &i in &s.instances {
            publishing[i] = true;
        }
    }
    if !publishing.contains(&true) {
        return Err(CliError::Usage(format!(
            "`{}` has no report stages (kinds that publish, or stages with `publish: true`)",
            args.pipeline.display()
        )));
    }
    let plan = project.plan()?;
    let missing: Vec<&str> = plan
        .entries
        .iter()
        .enumerate()
        .filter(|(i, e)| !publishing[*i] && e.status != PlanStatus::Cached)
        .map(|(_, e)| e.name.as_str())
        .collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(5).map(|n| format!("`{n}`")).collect();
        let more = if missing.len() > 5 {
            format!(" and {} more", missing.len() - 5)
        } else {
            String::new()
        };
        return Err(CliError::NotCached(format!(
            "{} of {} instances are not in the cache, so the reports cannot be rebuilt from it alone: {}{more}\nhint: run `pipe run {}` first (or `pipe plan` to see why)",
            missing.len(),
            plan.entries.len(),
            shown.join(", "),
            args.pipeline.display()
        )));
    }
    stop_on_signals()?;
    let summary = execute(&project, RunOptions::default(), args.verbose)?;
    print_summary(&summary);
    if let Some(sig) = crate::process::interrupt::requested() {
        return Err(CliError::Interrupted(sig));
    }
    if !summary.ok {
        return Err(CliError::StageFailed("a report stage failed".into()));
    }
    for s in pipeline.stages.iter().filter(|s| s.publish) {
        err_line(&format!(
            "report `{}` → {}",
            s.id,
            project.reports_of().join(&s.id).display()
        ));
    }
    Ok(())
}
