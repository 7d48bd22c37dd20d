//! `pipe run <pipeline>`.

use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Args;

use crate::backends::remote::RemoteSettings;
use crate::backends::slurm::{NodeRemote, SlurmOptions};
use crate::backends::{ExecutorChoice, RunOptions, run as run_pipeline};
use crate::cli::error::CliError;
use crate::cli::progress::{Bars, Lines};
use crate::cli::project::{Project, Variant, open_with};
use crate::cli::{err_line, out};
use crate::engine::{Observer, RunSummary};
use crate::process::interrupt;

#[derive(Debug, Args)]
pub(crate) struct RunArgs {
    /// The pipeline file, e.g. `pipelines/demo.yaml`.
    pipeline: PathBuf,
    /// Thread slots to fill at once (default: the number of cores).
    #[arg(long, short)]
    jobs: Option<usize>,
    /// After a failure, keep starting instances that do not depend on it.
    #[arg(long, short = 'k')]
    keep_going: bool,
    /// `--set` overrides, and the experiment they make (`--name`).
    #[command(flatten)]
    variant: Variant,
    /// Print the run summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Refuse to run when a command names a file of the pipeline's folder that no `deps:`
    /// declares (by default a warning: editing such a file does not rerun the stage).
    #[arg(long)]
    strict_deps: bool,
    /// Also write the JSON run summary to this file.
    #[arg(long, value_name = "FILE")]
    summary: Option<PathBuf>,
    /// Plain lines instead of progress bars, and a line for every cached instance.
    #[arg(long, short)]
    verbose: bool,
    /// Where instances execute: `local` (this machine) or `slurm` (one `sbatch` job per
    /// instance that is not cached; the cache must be on a filesystem the nodes share).
    #[arg(long, value_enum, default_value_t = Executor::Local)]
    executor: Executor,
    /// With `--executor slurm`: return once the jobs are submitted (`pipe status` follows them).
    #[arg(long, requires = "executor")]
    detach: bool,
    /// With `--executor slurm`: an extra `sbatch` option for every job, as one argument
    /// (`--sbatch=--partition=gpu`; repeatable; after the pipeline's `slurm:` options).
    #[arg(long = "sbatch", value_name = "OPTION", allow_hyphen_values = true)]
    sbatch: Vec<String>,
    /// With `--executor slurm`: never more than N of this run's jobs (array elements count)
    /// pending or running; the rest go out as earlier ones end (default: `[slurm] max_queued`
    /// of `pipe.toml`, else no limit).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    max_queued: Option<u64>,
    /// The shared cache to pull results from before computing them (default: `cache.remote`
    /// of `pipe.toml`, or $PIPE_REMOTE).
    #[arg(long, value_name = "NAME")]
    remote: Option<String>,
    /// Also push every result this run computes to the remote.
    #[arg(long, conflicts_with = "offline")]
    push: bool,
    /// Never touch a remote.
    #[arg(long)]
    offline: bool,
    /// Fail instead of computing locally when the remote cannot be used.
    #[arg(long, conflicts_with = "offline")]
    require_remote: bool,
}

/// `--executor`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Executor {
    /// This machine.
    Local,
    /// Slurm jobs.
    Slurm,
}

/// The Slurm options of a run: the jobs run this very `pipe` (or `[slurm] pipe`), polled
/// every `PIPE_SLURM_POLL_S` seconds (default 1).
fn slurm_options(args: &RunArgs) -> Result<SlurmOptions, CliError> {
    slurm_settings(&args.pipeline, &args.sbatch, args.max_queued, args.detach)
}

/// The Slurm options for `pipeline` from `pipe.toml` and these flags.
pub(crate) fn slurm_settings(
    pipeline: &Path,
    sbatch: &[String],
    max_queued: Option<u64>,
    detach: bool,
) -> Result<SlurmOptions, CliError> {
    let config = crate::cli::remotes::slurm(pipeline_folder(pipeline))?;
    // `[slurm] pipe` names the program on the nodes, its worker beside it (unless
    // $PIPE_WORKER says where the worker is).
    let (program, worker) = match config.pipe {
        Some(p) => {
            let worker = std::env::var_os(crate::backends::worker::PROGRAM_ENV)
                .is_none()
                .then(|| p.with_file_name("pipe-worker"));
            (p, worker)
        }
        None => (
            std::env::current_exe().map_err(|e| {
                CliError::Internal(anyhow::Error::new(e).context("failed to find the pipe program"))
            })?,
            None,
        ),
    };
    let poll = match std::env::var("PIPE_SLURM_POLL_S") {
        Ok(v) => v
            .parse::<f64>()
            .ok()
            .filter(|s| s.is_finite() && *s > 0.0)
            .map(Duration::from_secs_f64)
            .ok_or_else(|| {
                CliError::Usage(format!(
                    "PIPE_SLURM_POLL_S=`{v}` is not a number of seconds"
                ))
            })?,
        Err(_) => Duration::from_secs(1),
    };
    for o in sbatch {
        if !o.starts_with("--") || o.contains(char::is_whitespace) {
            return Err(CliError::Usage(format!(
                "`--sbatch {o}`: give one `--name[=value]` sbatch option per `--sbatch`, without spaces"
            )));
        }
    }
    Ok(SlurmOptions {
        program,
        worker,
        detach,
        poll,
        sbatch: sbatch.to_vec(),
        max_queued: max_queued.map(|n| n as usize).or(config.max_queued),
        remote: None,
        node_cache: config.node_cache,
    })
}

pub(crate) fn run(args: &RunArgs, cache: Option<&Path>) -> Result<(), CliError> {
    if args.executor == Executor::Local
        && (args.detach || !args.sbatch.is_empty() || args.max_queued.is_some())
    {
        return Err(CliError::Usage(
            "`--detach`, `--sbatch` and `--max-queued` need `--executor slurm`".to_string(),
        ));
    }
    let project = open_with(&args.pipeline, cache, &args.variant, args.strict_deps)?;
    stop_on_signals()?;
    let remote = if args.offline {
        None
    } else {
        match crate::cli::remotes::choose(pipeline_folder(&args.pipeline), args.remote.as_deref())?
        {
            Some(chosen) => Some(std::sync::Arc::new(RemoteSettings {
                remote: chosen.remote,
                push: args.push || chosen.push,
                require: args.require_remote,
            })),
            None if args.push || args.require_remote => {
                return Err(CliError::Usage(
                    "`--push` and `--require-remote` need a remote: configure one in pipe.toml"
                        .to_string(),
                ));
            }
            None => None,
        }
    };
    let executor = match args.executor {
        Executor::Local => ExecutorChoice::Local,
        Executor::Slurm => ExecutorChoice::Slurm(node_remote(slurm_options(args)?, args, &remote)?),
    };
    let options = RunOptions {
        jobs: args.jobs.unwrap_or(RunOptions::default().jobs).max(1),
        keep_going: args.keep_going,
        executor,
        remote,
        ..RunOptions::default()
    };
    let summary = execute(&project, options, args.verbose)?;
    let json = serde_json::to_string_pretty(&summary).expect("summaries serialize");
    if let Some(path) = &args.summary {
        std::fs::write(path, &json)?;
    }
    if args.json {
        out(&(json + "\n"));
    }
    print_summary(&summary);
    if summary.counts.submitted > 0 {
        err_line(&format!(
            "submitted {} instance(s) to Slurm; `pipe status {}` shows where they stand",
            summary.counts.submitted,
            args.pipeline.display()
        ));
    }
    if let Some(sig) = interrupt::requested() {
        return Err(CliError::Interrupted(sig));
    }
    if summary.ok {
        Ok(())
    } else {
        Err(CliError::StageFailed(format!(
            "{} of {} instances failed",
            summary.counts.failed, summary.counts.total
        )))
    }
}

/// `--executor slurm --remote NAME`: the nodes share remote NAME instead of the cache.
fn node_remote(
    slurm: SlurmOptions,
    args: &RunArgs,
    remote: &Option<std::sync::Arc<RemoteSettings>>,
) -> Result<SlurmOptions, CliError> {
    if args.detach && args.remote.is_some() && remote.is_some() {
        return Err(CliError::Usage(
            "`--detach` with `--remote`: the client pulls each result from the remote as its job ends, so it must stay (run without `--detach`)".to_string(),
        ));
    }
    Ok(with_node_remote(slurm, args.remote.as_deref(), remote))
}

/// `slurm` with remote `name` shared by the nodes, when one was named and is in use.
pub(crate) fn with_node_remote(
    mut slurm: SlurmOptions,
    name: Option<&str>,
    remote: &Option<std::sync::Arc<RemoteSettings>>,
) -> SlurmOptions {
    if let (Some(name), Some(settings)) = (name, remote) {
        slurm.remote = Some(NodeRemote {
            name: name.to_string(),
            settings: settings.clone(),
            node_cache: slurm.node_cache.take(),
        });
    }
    slurm
}

/// The folder `pipe.toml` is looked for from: the pipeline's.
pub(crate) fn pipeline_folder(pipeline: &Path) -> &Path {
    pipeline
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Makes SIGINT and SIGTERM stop the run cleanly (stage processes get 5 s between SIGTERM
/// and SIGKILL; in-process stages that have not ended 5 s after that are abandoned).
pub(crate) fn stop_on_signals() -> Result<(), CliError> {
    fn stuck(sig: i32) {
        err_line(&format!(
            "pipe: stopped by signal {sig}; stages still running in this process were abandoned (nothing of theirs is recorded)"
        ));
    }
    interrupt::install(Duration::from_secs(5), stuck)
        .map_err(|e| CliError::Internal(anyhow::Error::new(e).context("failed to handle signals")))
}

/// Runs the project's pipeline with progress bars on a terminal (plain lines otherwise, or
/// with `verbose`), publishing its reports.
pub(crate) fn execute(
    project: &Project,
    options: RunOptions,
    verbose: bool,
) -> Result<RunSummary, CliError> {
    let options = RunOptions {
        experiment: project.experiment.clone(),
        ..options
    };
    if let Some(e) = &project.experiment {
        err_line(&format!(
            "experiment `{}` ({}): its reports go to {}",
            e.name,
            if e.overrides.is_empty() {
                "no overrides".to_string()
            } else {
                e.overrides
                    .iter()
                    .map(|o| format!("--set {o}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            },
            project.reports_of().display()
        ));
    }
    let tty = std::io::stderr().is_terminal() && !verbose;
    let summary = if tty {
        let bars = Bars::new();
        let s = run_pipeline(
            &project.pipeline,
            &project.store,
            &bars as &dyn Observer,
            options,
            Some(&project.reports),
        );
        bars.finish();
        s?
    } else {
        let lines = Lines { verbose };
        run_pipeline(
            &project.pipeline,
            &project.store,
            &lines,
            options,
            Some(&project.reports),
        )?
    };
    Ok(summary)
}

/// Prints the one-line outcome of a run and each failure.
pub(crate) fn print_summary(s: &RunSummary) {
    let c = s.counts;
    let mut parts = vec![format!("{} cached", c.cached)];
    if c.pulled > 0 {
        parts.push(format!("{} pulled", c.pulled));
    }
    parts.push(format!("{} ran", c.ran));
    if c.failed > 0 {
        parts.push(format!("{} failed", c.failed));
    }
    if c.skipped > 0 {
        parts.push(format!("{} skipped", c.skipped));
    }
    if c.not_run > 0 {
        parts.push(format!("{} not run", c.not_run));
    }
    if c.submitted > 0 {
        parts.push(format!("{} submitted", c.submitted));
    }
    err_line(&format!(
        "{}: {} instances: {} in {:.2}s",
        s.pipeline,
        c.total,
        parts.join(", "),
        s.elapsed_s
    ));
    for i in s.instances.iter().filter(|i| i.error.is_some()) {
        err_line(&format!(
            "\nerror in `{}`:\n  {}",
            i.name,
            i.error.as_deref().unwrap_or_default().replace('\n', "\n  ")
        ));
    }
    if c.failed > 0 && !s.instances.is_empty() {
        err_line(
            "\nhint: fix the failure and run again: finished results are kept, so only the failed and skipped instances rerun",
        );
    }
}
