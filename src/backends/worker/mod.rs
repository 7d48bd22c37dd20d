//! Instances executed by a process other than the one that planned them.
//!
//! Kinds that need libtorch run in `pipe-worker`, a second binary of this project that
//! links it (the `pipe` binary does not, so every command that trains nothing starts in
//! milliseconds). The planner hands a worker one instance at a time as a [`Request`] — the
//! instance's key (kind, version, params, input digests), its name, matrix values, the
//! fingerprints of its inputs and its thread reservation — on the worker's stdin; the worker
//! reads the inputs' records from the same cache, runs the same reserve → run → commit as
//! an in-process instance, and answers with [`Reply`] lines: progress while it runs, then
//! how it ended. The result itself travels through the cache, never through the pipe.
//!
//! Workers are persistent (as Bazel's): [`WorkerPool`] starts one per concurrently running
//! worker instance and reuses it for the rest of the run, so a pipeline of many small
//! trainings pays libtorch's start-up once per thread slot, not once per instance.

mod pool;
mod protocol;
mod serve;

use std::path::PathBuf;

pub(crate) use pool::WorkerPool;
pub use protocol::{InputRef, Reply, Request};
pub use serve::serve;

/// The environment variable naming the worker program (tests and unusual installs).
pub const PROGRAM_ENV: &str = "PIPE_WORKER";

/// The worker program: `$PIPE_WORKER`, else `pipe-worker` beside the running executable.
pub fn program() -> PathBuf {
    if let Some(p) = std::env::var_os(PROGRAM_ENV) {
        return PathBuf::from(p);
    }
    std::env::current_exe()
        .map(|exe| exe.with_file_name("pipe-worker"))
        .unwrap_or_else(|_| PathBuf::from("pipe-worker"))
}
