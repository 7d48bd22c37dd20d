//! Stopping a run cleanly, and stage processes that never outlive `pipe`.
//!
//! [`install`] turns SIGINT and SIGTERM into a request to stop: nothing new starts, every
//! stage process (each in a process group of its own) is sent SIGTERM, then SIGKILL after a
//! grace period; the scheduler records what finished, the reservations of what did not are
//! dropped (their locks released, their staging removed), the summary is printed and `pipe`
//! exits with 130 or 143. A second signal exits at once. Stage processes are registered
//! with the [`watchdog`](crate::process::watchdog) (or started with `PR_SET_PDEATHSIG`), so
//! even a SIGKILLed `pipe` takes them with it.

use std::collections::BTreeSet;
use std::io;
use std::os::unix::process::CommandExt as _;
use std::process::{Child, Command, ExitStatus};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::{Mutex, OnceLock, mpsc};
use std::time::Duration;

use rustix::process::{Pid, Signal, kill_process_group};

use crate::process::{secrets, watchdog};

static SIGNAL: AtomicI32 = AtomicI32::new(0);
static GROUPS: Mutex<BTreeSet<i32>> = Mutex::new(BTreeSet::new());

/// The signal that asked this process to stop, if one did.
pub fn requested() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The conventional exit code after a stop request: 128 + the signal.
pub fn exit_code() -> Option<i32> {
    requested().map(|s| 128 + s)
}

fn signal_groups(sig: Signal) {
    let groups = GROUPS
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    for &g in groups.iter() {
        if let Some(pid) = Pid::from_raw(g) {
            let _ = kill_process_group(pid, sig);
        }
    }
}

/// Handles SIGINT and SIGTERM for the rest of the process (see the module doc). `grace`
/// is how long stage processes get between SIGTERM and SIGKILL; `on_stuck` runs, and the
/// process exits, if the run has still not wound down `grace` after that.
pub fn install(grace: Duration, on_stuck: fn(i32)) -> io::Result<()> {
    let mut signals = signal_hook::iterator::Signals::new([libc::SIGINT, libc::SIGTERM])?;
    std::thread::Builder::new()
        .name("pipe-signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                if SIGNAL
                    .compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst)
                    .is_err()
                {
                    signal_groups(Signal::KILL);
                    std::process::exit(128 + sig);
                }
                signal_groups(Signal::TERM);
                std::thread::spawn(move || {
                    std::thread::sleep(grace);
                    signal_groups(Signal::KILL);
                    std::thread::sleep(grace);
                    on_stuck(sig);
                    std::process::exit(128 + sig);
                });
            }
        })?;
    Ok(())
}

/// Makes the child die with this process: `PR_SET_PDEATHSIG` set between fork and exec,
/// and the exec refused if the parent died before that.
#[allow(unsafe_code)]
fn die_with_parent(cmd: &mut Command) {
    let parent = rustix::process::getpid();
    // SAFETY: the closure runs in the forked child before exec. It calls only `prctl` and
    // `getppid` (both async-signal-safe system calls) and allocates nothing: the error it
    // may return is built from a raw errno.
    unsafe {
        cmd.pre_exec(move || {
            rustix::process::set_parent_process_death_signal(Some(Signal::KILL))
                .map_err(io::Error::from)?;
            if rustix::process::getppid() != Some(parent) {
                return Err(io::Error::from_raw_os_error(libc::ESRCH));
            }
            Ok(())
        });
    }
}

type SpawnRequest = (Command, mpsc::Sender<io::Result<Child>>);

/// Forks every child from one thread that lives as long as the process: `PR_SET_PDEATHSIG`
/// fires when the *thread* that forked a child ends, and a persistent worker outlives the
/// instance thread that first needed it.
fn spawner() -> &'static Mutex<mpsc::Sender<SpawnRequest>> {
    static SPAWNER: OnceLock<Mutex<mpsc::Sender<SpawnRequest>>> = OnceLock::new();
    SPAWNER.get_or_init(|| {
        let (tx, rx) = mpsc::channel::<SpawnRequest>();
        std::thread::Builder::new()
            .name("pipe-spawner".into())
            .spawn(move || {
                for (mut cmd, back) in rx {
                    let _ = back.send(cmd.spawn());
                }
            })
            .expect("a thread to start child processes from");
        Mutex::new(tx)
    })
}

/// Starts `cmd` as a stage or worker process: in a process group of its own (which a stop
/// request signals as a whole), dying with `pipe`. Refused once a stop was requested. Call
/// [`forget_group`] with its pid once it has been waited for.
pub(crate) fn spawn_in_group(mut cmd: Command, persistent: bool) -> io::Result<Child> {
    if requested().is_some() {
        return Err(io::Error::new(
            io::ErrorKind::Interrupted,
            "the run is stopping",
        ));
    }
    cmd.process_group(0);
    secrets::scrub(&mut cmd);
    // A stage process is waited for by the thread that starts it; with the watchdog it is
    // `vfork`ed from that thread. A persistent worker, or a stage without a watchdog, gets
    // `PR_SET_PDEATHSIG`, forked from the one thread that lives as long as the process.
    let watched = !persistent && watchdog::available();
    let mut child = if watched {
        cmd.spawn()?
    } else {
        die_with_parent(&mut cmd);
        let (back, spawned) = mpsc::channel();
        spawner()
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .send((cmd, back))
            .map_err(|_| io::Error::other("the spawner thread is gone"))?;
        spawned
            .recv()
            .map_err(|_| io::Error::other("the spawner thread is gone"))??
    };
    let pgid = i32::try_from(child.id()).unwrap_or(0);
    if watched {
        watchdog::register(pgid);
    }
    // A stage's stdin is its gate (`watchdog::gated`), opened once it is registered (or the
    // watchdog is gone: it runs unguarded, as without one). A worker's stdin is its requests.
    if !persistent && let Some(mut gate) = child.stdin.take() {
        use std::io::Write as _;
        let _ = gate.write_all(b"go\n");
    }
    GROUPS
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .insert(pgid);
    // A signal that arrived between the check above and the registration.
    if requested().is_some()
        && let Some(pid) = Pid::from_raw(pgid)
    {
        let _ = kill_process_group(pid, Signal::TERM);
    }
    Ok(child)
}

/// Kills what is left in the process group of `pid` and stops signalling it.
pub(crate) fn forget_group(pid: u32) {
    let pgid = i32::try_from(pid).unwrap_or(0);
    if let Some(pid) = Pid::from_raw(pgid) {
        let _ = kill_process_group(pid, Signal::KILL);
    }
    watchdog::release(pgid);
    GROUPS
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .remove(&pgid);
}

/// A command for a stage process of `program`, to give [`run_stage_process`] once its
/// arguments, environment, folder and output are set (never its stdin: `/dev/null`).
pub fn stage_command(program: impl AsRef<std::ffi::OsStr>) -> Command {
    watchdog::gated(program.as_ref())
}

/// Runs `cmd` (from [`stage_command`]) to completion as a stage process ([`spawn_in_group`]).
pub fn run_stage_process(cmd: Command) -> io::Result<ExitStatus> {
    let mut child = spawn_in_group(cmd, false)?;
    let status = child.wait();
    // Whatever the stage left running in its group (`cmd &`) ends with it: nothing may
    // write into its outputs once they are being recorded.
    forget_group(child.id());
    status
}
