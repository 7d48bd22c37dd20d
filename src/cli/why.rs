//! `pipe why <pipeline> <instance>`: which key components changed since the last run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::project::{Variant, open};
use crate::engine::PlanStatus;

#[derive(Debug, Args)]
pub(crate) struct WhyArgs {
    /// The pipeline file.
    pipeline: PathBuf,
    /// The instance, e.g. `train[alpha=0.2]` (quote it in the shell).
    instance: String,
    /// `--set` overrides, and the experiment they make (`--name`).
    #[command(flatten)]
    variant: Variant,
}

pub(crate) fn run(args: &WhyArgs, cache: Option<&Path>) -> Result<(), CliError> {
    let project = open(&args.pipeline, cache, &args.variant)?;
    let Some(index) = project.pipeline.instance(&args.instance) else {
        let names: Vec<&str> = project
            .pipeline
            .instances
            .iter()
            .map(|i| i.name.as_str())
            .filter(|n| n.starts_with(args.instance.split('[').next().unwrap_or_default()))
            .take(8)
            .collect();
        return Err(CliError::Usage(format!(
            "no instance `{}` in `{}`{}",
            args.instance,
            args.pipeline.display(),
            if names.is_empty() {
                String::new()
            } else {
                format!("\n\nhint: instances of that stage: {}", names.join(", "))
            }
        )));
    };
    let p = project.plan()?;
    let mut text = String::new();
    let mut at = index;
    loop {
        let e = &p.entries[at];
        match e.status {
            PlanStatus::Cached => {
                let _ = writeln!(
                    text,
                    "`{}` is cached (fingerprint {}); a run would not compute it",
                    e.name,
                    e.fingerprint.map(|f| f.short()).unwrap_or_default()
                );
                break;
            }
            PlanStatus::WillPull => {
                let _ = writeln!(
                    text,
                    "`{}` is on the shared cache (fingerprint {}); a run would pull it",
                    e.name,
                    e.fingerprint.map(|f| f.short()).unwrap_or_default()
                );
                break;
            }
            PlanStatus::WillRun => {
                let _ = writeln!(text, "`{}` will run because:", e.name);
                for r in &e.reasons {
                    let _ = writeln!(text, "  - {r}");
                }
                break;
            }
            PlanStatus::Waiting => {
                let _ = writeln!(text, "`{}` waits for an upstream that will run:", e.name);
                for r in &e.reasons {
                    let _ = writeln!(text, "  - {r}");
                }
                // Follow the upstream that blocks it.
                let up = e
                    .waits_for
                    .as_deref()
                    .and_then(|n| project.pipeline.instance(n));
                match up {
                    Some(u) if u != at => at = u,
                    _ => break,
                }
            }
        }
    }
    out(&text);
    Ok(())
}
