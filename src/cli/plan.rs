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
        match e.estimate_s {
            Some(secs) => {
                let _ = writeln!(text, "{status:>8}  {}  (~{})", e.name, duration(secs));
            }
            None => {
                let _ = writeln!(text, "{status:>8}  {}", e.name);
            }
        }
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
    let to_run = p.entries.len() - p.count(PlanStatus::Cached);
    if to_run > 0 {
        let (secs, unknown) = p.cost();
        let _ = match unknown {
            0 => writeln!(
                text,
                "estimated: {} of stage time, from the durations of earlier runs",
                duration(secs)
            ),
            n if n == to_run => writeln!(
                text,
                "estimated: no earlier run of these stages to estimate them by"
            ),
            n => writeln!(
                text,
                "estimated: {} of stage time for {} of them, from earlier runs ({n} without history)",
                duration(secs),
                to_run - n
            ),
        };
    }
    out(&text);
    Ok(())
}

/// `42 s`, `3 min 5 s`, `2 h 10 min`.
fn duration(secs: f64) -> String {
    #[expect(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "durations are small and non-negative"
    )]
    let s = secs.round().max(0.0) as u64;
    match s {
        0..60 if secs < 1.0 => format!("{secs:.2} s"),
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}
