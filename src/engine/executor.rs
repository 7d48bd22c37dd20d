//! One instance: reserve its key → run the stage → commit its outputs. Errors and panics
//! become an [`Outcome`]; nothing a stage does can leave a partial entry in the store.
//!
//! [`Executor`] is the seam between the scheduler and where an instance runs: on the
//! scheduler's thread ([`execute`], [`InProcess`]), or in a backend (`src/backends/`: a
//! `pipe-worker` process, a Slurm job), which runs the same [`execute`] against the same
//! store.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read as _, Seek as _, SeekFrom};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use crate::engine::deps::DepRun;
use crate::engine::events::{Event, Observer};
use crate::engine::fingerprint::{Fingerprint, KeyComponents};
use crate::engine::registry::DynStage;
use crate::engine::stage::{InputArtifact, RunsIn, StageContext};
use crate::engine::store::{Artifact, Lookup, Manifest, RecordDraft, Reservation, Store};

/// How executing one instance ended.
pub(crate) enum Outcome {
    /// Another process committed it while we waited for its lock.
    Cached(Artifact),
    /// It was pulled from a shared cache (verified, now in the local one).
    Pulled(Artifact),
    /// It ran; its result is published.
    Ran(Artifact, f64),
    /// It failed; the message holds the error chain.
    Failed(String),
}

/// One upstream result bound to an input: laid out privately for the stage once its key is
/// reserved.
pub(crate) struct InputSource {
    pub(crate) instance: String,
    pub(crate) axes: BTreeMap<String, serde_json::Value>,
    pub(crate) fingerprint: Fingerprint,
    pub(crate) manifest: Manifest,
}

/// Everything one execution needs.
pub(crate) struct Job<'a> {
    pub(crate) name: &'a str,
    pub(crate) axes: &'a BTreeMap<String, serde_json::Value>,
    pub(crate) stage: &'a dyn DynStage,
    pub(crate) key: KeyComponents,
    pub(crate) fingerprint: Fingerprint,
    pub(crate) inputs: BTreeMap<String, Vec<InputSource>>,
    pub(crate) threads: usize,
    pub(crate) pipeline_dir: &'a Path,
    /// Its deps: the paths `{deps.NAME}` stands for, the files to check.
    pub(crate) deps: DepRun,
}

fn chain(e: &anyhow::Error) -> String {
    let mut s = e.to_string();
    for cause in e.chain().skip(1) {
        s.push_str("\ncaused by: ");
        s.push_str(&cause.to_string());
    }
    s
}

/// The last lines of a stage's log, for the run's error message.
fn log_tail(reservation: &Reservation) -> Option<String> {
    const BYTES: u64 = 4096;
    const LINES: usize = 20;
    let mut f = File::open(reservation.log_path()).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(BYTES))).ok()?;
    let mut bytes = Vec::new();
    f.read_to_end(&mut bytes).ok()?;
    let text = String::from_utf8_lossy(&bytes);
    let lines: Vec<&str> = text.lines().collect();
    // A cut first line is dropped unless it is all there is.
    let skip = usize::from(len > BYTES && lines.len() > 1);
    let lines = &lines[skip..];
    let tail = &lines[lines.len().saturating_sub(LINES)..];
    (!tail.is_empty()).then(|| tail.join("\n"))
}

/// A failure of the stage itself: its log is kept, and its tail joins the message.
fn stage_failed(store: &dyn Store, reservation: &Reservation, error: String) -> Outcome {
    store.keep_failed_log(reservation);
    let message = if crate::process::interrupt::requested().is_some() {
        format!("interrupted: {error}")
    } else {
        error
    };
    Outcome::Failed(match log_tail(reservation) {
        Some(tail) => format!("{message}\nlast lines of its log:\n{tail}"),
        None => message,
    })
}

fn lay_out_inputs(
    store: &dyn Store,
    reservation: &mut Reservation,
    sources: BTreeMap<String, Vec<InputSource>>,
) -> Result<BTreeMap<String, Vec<InputArtifact>>, String> {
    let mut inputs = BTreeMap::new();
    for (k, (name, list)) in sources.into_iter().enumerate() {
        let mut laid = Vec::with_capacity(list.len());
        for (j, src) in list.into_iter().enumerate() {
            let dir = store
                .lay_out(reservation, &format!("{k}-{j}"), &src.manifest)
                .map_err(|e| format!("failed to lay out input `{name}`: {e}"))?;
            laid.push(InputArtifact {
                instance: src.instance,
                axes: src.axes,
                fingerprint: src.fingerprint.to_string(),
                dir,
            });
        }
        inputs.insert(name, laid);
    }
    Ok(inputs)
}

/// Runs one instance whose inputs are done, somewhere: the seam the scheduler calls.
pub(crate) trait Executor: Sync {
    /// Executes `job` against `store`, reporting to `observer`.
    fn execute(&self, job: Job<'_>, store: &dyn Store, observer: &dyn Observer) -> Outcome;

    /// How many [`fetch`](Self::fetch)es a run keeps in flight (0: this executor finds
    /// results nowhere but the store).
    fn fetch_limit(&self) -> usize {
        0
    }

    /// Instance `name`'s result (key `fp`) from elsewhere (a shared cache), looked up before it
    /// takes a slot: `None` to compute it.
    fn fetch(&self, name: &str, fp: &Fingerprint, observer: &dyn Observer) -> Option<Outcome> {
        let _ = (name, fp, observer);
        None
    }
}

/// This process, for every kind: the executor of runs against a store other than a
/// cache folder (kinds that need a worker fail).
pub(crate) struct InProcess;

impl Executor for InProcess {
    fn execute(&self, job: Job<'_>, store: &dyn Store, observer: &dyn Observer) -> Outcome {
        match job.stage.runs_in() {
            RunsIn::Process => execute(job, store, observer),
            RunsIn::Worker => Outcome::Failed(NO_WORKER.to_string()),
        }
    }
}

/// Why a kind that needs libtorch cannot run here.
const NO_WORKER: &str = "this stage needs libtorch, which runs in `pipe-worker`, and this run has no worker \
     (it runs against a store other than a local cache folder)";

/// Runs `job` in this process: reserve, lay out inputs, run, check, commit.
pub(crate) fn execute(job: Job<'_>, store: &dyn Store, observer: &dyn Observer) -> Outcome {
    let name = job.name;
    let mut reservation = match store.reserve(&job.fingerprint) {
        Ok(Lookup::Hit(a)) => return Outcome::Cached(*a),
        Ok(Lookup::Miss(r)) => r,
        Err(e) => return Outcome::Failed(format!("failed to reserve a cache entry: {e}")),
    };
    let dep_stamps = match job.deps.check_before() {
        Ok(s) => s,
        // The reservation is given back when it drops.
        Err(e) => return Outcome::Failed(e),
    };
    let inputs = match lay_out_inputs(store, &mut reservation, job.inputs) {
        Ok(inputs) => inputs,
        Err(e) => return Outcome::Failed(e),
    };
    observer.on_event(&Event::Started { instance: name });
    let started_unix = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let clock = Instant::now();
    let out_dir = reservation.out_dir();
    let log_path = reservation.log_path();
    let mut log = match File::options().append(true).open(&log_path) {
        Ok(f) => f,
        Err(e) => return Outcome::Failed(format!("failed to open the stage log: {e}")),
    };
    let progress = |done: u64, total: u64| {
        observer.on_event(&Event::Progress {
            instance: name,
            done,
            total,
        });
    };
    let mut ctx = StageContext {
        instance: name,
        axes: job.axes,
        inputs: &inputs,
        out_dir: &out_dir,
        pipeline_dir: job.pipeline_dir,
        deps: &job.deps.shown,
        threads: job.threads,
        log: &mut log,
        progress: &progress,
    };
    let result = catch_unwind(AssertUnwindSafe(|| job.stage.run(&mut ctx)));
    drop(log);
    match result {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return stage_failed(store, &reservation, chain(&e)),
        Err(panic) => {
            let msg = panic_message(panic.as_ref());
            return stage_failed(store, &reservation, format!("the stage panicked: {msg}"));
        }
    }
    if let Err(e) = job.deps.check_after(&dep_stamps) {
        return stage_failed(store, &reservation, e);
    }
    if let Err(e) = reservation.check_inputs() {
        return stage_failed(
            store,
            &reservation,
            format!(
                "{e}; inputs are read-only, so nothing was recorded (write under the output folder instead)"
            ),
        );
    }
    let duration_s = clock.elapsed().as_secs_f64();
    commit(store, reservation, job.key, name, started_unix, duration_s)
}

/// Publishes a finished instance's outputs and its record.
fn commit(
    store: &dyn Store,
    reservation: Reservation,
    key: KeyComponents,
    name: &str,
    started_unix: u64,
    duration_s: f64,
) -> Outcome {
    let draft = RecordDraft {
        key,
        instance: name.to_string(),
        started_unix,
        duration_s,
        numerics: crate::engine::isa_pin::facts(),
    };
    match store.commit(reservation, draft) {
        Ok(a) => Outcome::Ran(a, duration_s),
        Err(e) => Outcome::Failed(format!("failed to publish the outputs: {e}")),
    }
}

/// What a stage's panic said.
fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(ToString::to_string)
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string())
}
