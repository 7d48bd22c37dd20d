//! [`CliError`]: every way a command can fail, each mapped to one exit code.

use std::fmt;

use crate::cli::exit_code;
use crate::engine::pipeline::Problems;
use crate::engine::{PipelineError, StoreError};

/// A failed command.
#[derive(Debug)]
pub enum CliError {
    /// The command line names something that does not exist.
    Usage(String),
    /// The pipeline file is unreadable or invalid.
    Pipeline(PipelineError),
    /// The cache failed.
    Store(StoreError),
    /// Instances failed; the run summary was already reported.
    StageFailed(String),
    /// The cache has corrupt entries (`pipe cache verify`).
    CacheCorrupt(String),
    /// Results a command needs are not in the cache (`pipe report`).
    NotCached(String),
    /// A remote cache could not be used.
    Remote(String),
    /// A signal stopped the run (its number); the summary was already reported.
    Interrupted(i32),
    /// Anything else.
    Internal(anyhow::Error),
}

impl CliError {
    /// The exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => exit_code::USAGE,
            CliError::Pipeline(_) => exit_code::INVALID_PIPELINE,
            CliError::Store(_) | CliError::CacheCorrupt(_) | CliError::NotCached(_) => {
                exit_code::CACHE
            }
            CliError::StageFailed(_) => exit_code::STAGE_FAILED,
            CliError::Remote(_) => exit_code::REMOTE,
            CliError::Interrupted(sig) if *sig == libc::SIGINT => exit_code::INTERRUPTED,
            CliError::Interrupted(_) => exit_code::TERMINATED,
            CliError::Internal(_) => exit_code::INTERNAL,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Usage(m)
            | CliError::StageFailed(m)
            | CliError::CacheCorrupt(m)
            | CliError::NotCached(m)
            | CliError::Remote(m) => {
                write!(f, "error: {m}")
            }
            CliError::Pipeline(PipelineError::Invalid { file, problems }) => {
                let name = file.display().to_string();
                writeln!(
                    f,
                    "{}",
                    Problems {
                        file: &name,
                        problems,
                        severity: "error",
                    }
                )?;
                let n = problems.len();
                write!(
                    f,
                    "error: `{}` is not a valid pipeline ({n} problem{})",
                    file.display(),
                    if n == 1 { "" } else { "s" }
                )
            }
            CliError::Interrupted(sig) => write!(
                f,
                "error: stopped by {}; finished results are kept, unfinished work was discarded",
                if *sig == libc::SIGINT {
                    "SIGINT"
                } else {
                    "SIGTERM"
                }
            ),
            CliError::Pipeline(e) => write_chain(f, e),
            CliError::Store(e) => write_chain(f, e),
            CliError::Internal(e) => {
                write!(f, "error: {e}")?;
                for cause in e.chain().skip(1) {
                    write!(f, "\n\nCaused by:\n  {cause}")?;
                }
                Ok(())
            }
        }
    }
}

fn write_chain(f: &mut fmt::Formatter<'_>, e: &dyn std::error::Error) -> fmt::Result {
    write!(f, "error: {e}")?;
    let mut source = e.source();
    while let Some(s) = source {
        write!(f, "\n\nCaused by:\n  {s}")?;
        source = s.source();
    }
    Ok(())
}

impl From<PipelineError> for CliError {
    fn from(e: PipelineError) -> Self {
        CliError::Pipeline(e)
    }
}

impl From<StoreError> for CliError {
    fn from(e: StoreError) -> Self {
        CliError::Store(e)
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        CliError::Internal(e.into())
    }
}
