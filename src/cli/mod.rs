//! The command line: the only code that prints, reads the environment, owns the terminal
//! or picks exit codes. Each command is a thin file over one engine call.

mod aws;
mod cache;
mod credentials;
mod dag;
mod error;
pub mod exit_code;
mod experiments;
mod holdings;
mod param_words;
mod plan;
mod progress;
mod project;
mod remote_cmds;
mod remotes;
mod report;
mod run;
mod show;
mod stages;
mod status;
mod why;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

pub use error::CliError;

/// Risk-driven design of perception systems, as a cached, parallel pipeline.
#[derive(Debug, Parser)]
#[command(name = "pipe", version, about, long_about = None)]
#[command(
    after_help = "Exit codes: 0 ok, 1 internal error, 2 usage, 3 invalid pipeline, 4 a stage failed, 5 cache error, 6 remote error."
)]
pub struct Cli {
    /// The cache folder (default: the nearest `cache/` above the pipeline, else `./cache`).
    #[arg(long, global = true, env = "PIPE_CACHE", value_name = "DIR")]
    cache: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a pipeline: compute every instance that is not cached.
    Run(run::RunArgs),
    /// Rebuild a pipeline's reports from the cache alone (nothing else may need to run).
    Report(report::ReportArgs),
    /// Show what a run would do with each instance, and why.
    Plan(plan::PlanArgs),
    /// Explain why one instance would run (its key components against the last run).
    Why(why::WhyArgs),
    /// Print the instance graph as DOT or Mermaid.
    Dag(dag::DagArgs),
    /// List the stage kinds and their params.
    Stages(stages::StagesArgs),
    /// Show one instance's record, inputs, outputs and log.
    Show(show::ShowArgs),
    /// Inspect and maintain the cache.
    #[command(subcommand)]
    Cache(cache::CacheCommand),
    /// List and remove a pipeline's experiments (runs with `--set` or `--name`).
    #[command(subcommand)]
    Exp(experiments::ExpCommand),
    /// Where the latest Slurm submission of a pipeline stands, instance by instance.
    Status(status::StatusArgs),
    /// Executes one instance of a Slurm submission (what each job runs).
    #[command(name = "__slurm-job", hide = true)]
    SlurmJob(status::SlurmJobArgs),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    let cache = cli.cache.as_deref();
    match cli.command {
        Command::Run(a) => run::run(&a, cache),
        Command::Report(a) => report::run(&a, cache),
        Command::Plan(a) => plan::run(&a, cache),
        Command::Why(a) => why::run(&a, cache),
        Command::Dag(a) => dag::run(&a),
        Command::Stages(a) => stages::run(&a),
        Command::Show(a) => show::run(&a, cache),
        Command::Cache(c) => cache::run(&c, cache),
        Command::Exp(c) => experiments::run(&c, cache),
        Command::Status(a) => status::run(&a, cache),
        Command::SlurmJob(a) => status::slurm_job(&a, cache),
    }
}

/// Writes `text` to stdout; a closed pipe (`pipe plan | head`) is not an error.
pub(crate) fn out(text: &str) {
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    let _ = stdout.write_all(text.as_bytes());
    let _ = stdout.flush();
}

/// Writes a line to stderr.
pub(crate) fn err_line(text: &str) {
    use std::io::Write as _;
    let _ = writeln!(
        std::io::stderr().lock(),
        "{}",
        crate::process::secrets::redact(text)
    );
}
