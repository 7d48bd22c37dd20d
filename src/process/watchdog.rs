//! Stage processes that die with `pipe` without `pipe` forking for each of them.
//!
//! `PR_SET_PDEATHSIG` must be set between fork and exec, which forces the standard library
//! to `fork` the whole (large, multi-threaded) process instead of `vfork`ing it: for a
//! pipeline of many small commands that was a fifth of the run's CPU. So the CLI names a
//! watchdog program ([`enable`]: `pipe` itself, as `pipe __watchdog`), started once, in a
//! process group of its own, with a pipe to its stdin: each stage process group is
//! registered (`+pgid`) when it starts and released (`-pgid`) when it has been waited for,
//! and when the pipe closes — `pipe` exited, or was killed — the watchdog SIGKILLs every
//! group still registered. Without a watchdog (the engine used as a library, or the
//! watchdog gone) stage processes get `PR_SET_PDEATHSIG` as before.
//!
//! A stage starts behind a gate ([`gated`]): `/bin/sh -c 'read -r _ && exec "$@" </dev/null'
//! pipe-gate PROGRAM ARGS…` waits for a line on its stdin before it becomes the stage; `pipe`
//! sends it only once the group is registered. A `pipe` killed between the spawn and the
//! registration closes the gate's pipe instead: `read` meets the end of its input, and the
//! gate exits without running the stage, so no stage ever runs unregistered. (A shell
//! rather than `pipe` itself: `exec`ing the large `pipe` binary cost 2–3 ms of system time
//! per stage, dash a fraction of one.)

use std::collections::BTreeSet;
use std::io::{BufRead as _, Write as _};
use std::os::unix::process::CommandExt as _;
use std::path::PathBuf;
use std::process::{ChildStdin, Command, Stdio};
use std::sync::{Mutex, OnceLock, PoisonError};

use rustix::process::{Pid, Signal, kill_process_group};

/// The argument that makes `pipe` a watchdog.
pub const ARG: &str = "__watchdog";
/// The gate's script: one line read (the go), then the stage, stdin `/dev/null`.
const GATE: &str = "read -r _ && exec \"$@\" </dev/null";
/// The gate's exit code when it could not start the stage's program (the shell's).
pub const GATE_NOT_STARTED: i32 = 127;

static PROGRAM: OnceLock<PathBuf> = OnceLock::new();
static WATCHDOG: Mutex<Option<ChildStdin>> = Mutex::new(None);

/// Guards stage processes with `program ARG` (started on first need) from now on.
pub fn enable(program: PathBuf) {
    let _ = PROGRAM.set(program);
}

/// Whether a watchdog is running (starting it if one is enabled and not yet started).
pub(crate) fn available() -> bool {
    let Some(program) = PROGRAM.get() else {
        return false;
    };
    let mut w = WATCHDOG.lock().unwrap_or_else(PoisonError::into_inner);
    if w.is_none() {
        let child = Command::new(program)
            .arg(ARG)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn();
        *w = child.ok().and_then(|mut c| c.stdin.take());
    }
    w.is_some()
}

/// A command that runs `program` as a stage process: behind the gate when a watchdog runs
/// (its stdin is the gate's: callers set arguments, environment, folder and output, never
/// stdin; the stage's stdin is `/dev/null`), else `program` itself with stdin `/dev/null`.
pub(crate) fn gated(program: &std::ffi::OsStr) -> Command {
    if available() {
        let mut cmd = Command::new("/bin/sh");
        cmd.args(["-c", GATE, "pipe-gate"])
            .arg(program)
            .stdin(Stdio::piped());
        cmd
    } else {
        let mut cmd = Command::new(program);
        cmd.stdin(Stdio::null());
        cmd
    }
}

fn send(line: &str) -> bool {
    let mut w = WATCHDOG.lock().unwrap_or_else(PoisonError::into_inner);
    let ok = w
        .as_mut()
        .is_some_and(|stdin| stdin.write_all(line.as_bytes()).is_ok());
    if !ok {
        *w = None;
    }
    ok
}

/// Registers a started stage process group; `false` when no watchdog took it.
pub(crate) fn register(pgid: i32) -> bool {
    send(&format!("+{pgid}\n"))
}

/// Releases a group that has been waited for (its id may be reused from now on).
pub(crate) fn release(pgid: i32) {
    send(&format!("-{pgid}\n"));
}

/// The watchdog itself: track groups from stdin; when it closes, kill those left.
pub fn serve() {
    let mut groups = BTreeSet::new();
    for line in std::io::stdin().lock().lines() {
        let Ok(line) = line else { break };
        let (op, id) = line.split_at(line.len().min(1));
        match (op, id.parse::<i32>()) {
            ("+", Ok(g)) => {
                groups.insert(g);
            }
            ("-", Ok(g)) => {
                groups.remove(&g);
            }
            _ => {}
        }
    }
    for g in groups {
        if let Some(pid) = Pid::from_raw(g) {
            let _ = kill_process_group(pid, Signal::KILL);
        }
    }
}
