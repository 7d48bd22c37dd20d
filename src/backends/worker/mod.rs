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

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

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

/// The environment variable naming a shell command that builds the worker program when it
/// is missing. `scripts/pipe` sets it, so a first command that trains nothing compiles only
/// the planner, and the first one that needs libtorch builds the worker then.
pub const BUILD_ENV: &str = "PIPE_WORKER_BUILD";

/// Makes sure `program` exists before a worker instance needs it: when it does not and
/// `$PIPE_WORKER_BUILD` names a command, runs that once per process (callers arriving
/// meanwhile wait for it) and says so through `notice`.
pub(crate) fn ensure(program: &Path, notice: impl FnOnce(&str)) -> Result<(), String> {
    static BUILT: Mutex<Option<Result<(), String>>> = Mutex::new(None);
    if program.is_file() {
        return Ok(());
    }
    let missing = || {
        format!(
            "this stage needs libtorch, which runs in the worker `{}`, and it does not exist: \
             build it with `cargo build --release --workspace` (scripts/pipe does), or name \
             it with ${PROGRAM_ENV}",
            program.display()
        )
    };
    let Some(build) = std::env::var_os(BUILD_ENV).filter(|b| !b.is_empty()) else {
        return Err(missing());
    };
    let mut built = BUILT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(done) = built.as_ref() {
        return done.clone();
    }
    notice(&format!(
        "`{}` is not built yet: building it now (libtorch and the training code, a few minutes on a first use)",
        program.display()
    ));
    let done = match Command::new("sh").arg("-c").arg(&build).output() {
        Ok(out) if out.status.success() && program.is_file() => Ok(()),
        Ok(out) => {
            let log = String::from_utf8_lossy(&out.stderr);
            let tail: Vec<&str> = log.lines().rev().take(20).collect();
            Err(format!(
                "building the worker with ${BUILD_ENV} (`{}`) failed ({}); its last lines:\n{}\n{}",
                build.to_string_lossy(),
                out.status,
                tail.into_iter().rev().collect::<Vec<_>>().join("\n"),
                missing()
            ))
        }
        Err(e) => Err(format!(
            "could not start ${BUILD_ENV} (`{}`): {e}",
            build.to_string_lossy()
        )),
    };
    *built = Some(done.clone());
    done
}
