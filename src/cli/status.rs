//! `pipe status <pipeline>`: the latest Slurm submission, instance by instance; and the
//! hidden `pipe __slurm-job`, which each job of a submission runs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::backends::slurm::{self, InstanceState, JobEnd};
use crate::cli::error::CliError;
use crate::cli::progress::Lines;
use crate::cli::project::{Variant, open};
use crate::cli::{err_line, out};
use crate::stages::registry;

#[derive(Debug, Args)]
pub(crate) struct StatusArgs {
    /// The pipeline file.
    pipeline: PathBuf,
    /// `--set` overrides, and the experiment they make (`--name`).
    #[command(flatten)]
    variant: Variant,
    /// Print the states as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &StatusArgs, cache: Option<&Path>) -> Result<(), CliError> {
    let project = open(&args.pipeline, cache, &args.variant)?;
    let lines = slurm::status(&project.pipeline, &project.store)
        .map_err(|e| CliError::Internal(anyhow::Error::new(e).context("failed to ask Slurm")))?;
    if args.json {
        out(&(serde_json::to_string_pretty(&lines).expect("status serializes") + "\n"));
        return Ok(());
    }
    let width = lines
        .iter()
        .map(|l| l.instance.len())
        .max()
        .unwrap_or(8)
        .max(8);
    let mut text = format!(
        "{:width$}  {:13}  {:>8}  queue\n",
        "instance", "state", "job"
    );
    let mut counts = std::collections::BTreeMap::new();
    for l in &lines {
        let state = serde_json::to_value(l.state).expect("states serialize");
        let state = state.as_str().unwrap_or_default().replace('_', " ");
        *counts.entry(state.clone()).or_insert(0usize) += 1;
        let _ = writeln!(
            text,
            "{:width$}  {:13}  {:>8}  {}",
            l.instance,
            state,
            l.job.as_deref().unwrap_or("-"),
            l.queue.as_deref().unwrap_or("")
        );
    }
    out(&text);
    let summary: Vec<String> = counts.iter().map(|(s, n)| format!("{n} {s}")).collect();
    err_line(&format!(
        "{}: {}",
        args.pipeline.display(),
        summary.join(", ")
    ));
    let unfinished = lines
        .iter()
        .any(|l| matches!(l.state, InstanceState::Running | InstanceState::Pending));
    if !unfinished && lines.iter().any(|l| l.state == InstanceState::Failed) {
        err_line(&format!(
            "hint: `pipe show {} <instance>` shows a failed job's log",
            args.pipeline.display()
        ));
    }
    Ok(())
}

#[derive(Debug, Args)]
pub(crate) struct SlurmJobArgs {
    /// The submission's spec file (with `--remote`, the spec's digest on the remote).
    spec: String,
    /// The remote of `pipe.toml` (found from the working folder) that holds the spec and
    /// the results, where nodes do not share the client's cache.
    #[arg(long, value_name = "NAME")]
    remote: Option<String>,
    /// The instance's index in the pipeline (a plain job).
    #[arg(required_unless_present = "elements", conflicts_with = "elements")]
    index: Option<usize>,
    /// An array job's elements, `task:instance[+n],…`: the job runs the instance of its
    /// `SLURM_ARRAY_TASK_ID`.
    #[arg(long)]
    elements: Option<String>,
}

pub(crate) fn slurm_job(args: &SlurmJobArgs, cache: Option<&Path>) -> Result<(), CliError> {
    let Some(cache) = cache else {
        return Err(CliError::Usage("`__slurm-job` needs `--cache`".to_string()));
    };
    let index = match (&args.elements, args.index) {
        (Some(elements), _) => slurm::array_element(elements).map_err(CliError::Usage)?,
        (None, Some(i)) => i,
        (None, None) => unreachable!("clap requires one"),
    };
    let worker = crate::backends::worker::program();
    let lines = Lines { verbose: true };
    let settings = match &args.remote {
        Some(name) => {
            if args.spec.len() != 64 || !args.spec.bytes().all(|b| b.is_ascii_hexdigit()) {
                return Err(CliError::Usage(format!(
                    "with `--remote`, `{}` should be the spec's digest (64 hex digits)",
                    args.spec
                )));
            }
            let chosen = crate::cli::remotes::choose(Path::new("."), Some(name))?
                .ok_or_else(|| CliError::Usage(format!("remote `{name}` is turned off here")))?;
            Some(std::sync::Arc::new(
                crate::backends::remote::RemoteSettings {
                    remote: chosen.remote,
                    push: true,
                    require: true,
                },
            ))
        }
        None => None,
    };
    let spec = match &settings {
        Some(s) => slurm::SpecAt::Remote(s.clone(), &args.spec),
        None => slurm::SpecAt::File(Path::new(&args.spec)),
    };
    let report = slurm::run_job(&registry(), cache, spec, index, &worker, &lines)
        .map_err(CliError::StageFailed)?;
    err_line(&match report.end {
        JobEnd::Ran(secs) => format!(
            "pipe: ran {} in {secs:.2}s; its result is in the cache under {}",
            report.instance, report.fingerprint
        ),
        JobEnd::Cached => format!(
            "pipe: {} was already in the cache under {}",
            report.instance, report.fingerprint
        ),
    });
    Ok(())
}
