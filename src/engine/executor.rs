//! One instance: reserve its key → run the stage → commit its outputs. Errors and panics
//! become an [`Outcome`]; nothing a stage does can leave a partial entry in the store.

use std::collections::BTreeMap;
use std::fs::File;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use crate::engine::events::{Event, Observer};
use crate::engine::fingerprint::{Fingerprint, KeyComponents};
use crate::engine::pipeline::Instance;
use crate::engine::stage::{InputArtifact, StageContext};
use crate::engine::store::{Artifact, Lookup, RecordDraft, Store};

/// How executing one instance ended.
pub(crate) enum Outcome {
    /// Another process committed it while we waited for its lock.
    Cached(Artifact),
    /// It ran; its result is published.
    Ran(Artifact, f64),
    /// It failed; the message holds the error chain.
    Failed(String),
}

/// Everything one execution needs.
pub(crate) struct Job<'a> {
    pub(crate) instance: &'a Instance,
    pub(crate) key: KeyComponents,
    pub(crate) fingerprint: Fingerprint,
    pub(crate) inputs: BTreeMap<String, Vec<InputArtifact>>,
    pub(crate) threads: usize,
    pub(crate) pipeline_dir: &'a Path,
}

fn chain(e: &anyhow::Error) -> String {
    let mut s = e.to_string();
    for cause in e.chain().skip(1) {
        s.push_str("\ncaused by: ");
        s.push_str(&cause.to_string());
    }
    s
}

pub(crate) fn execute(job: Job<'_>, store: &dyn Store, observer: &dyn Observer) -> Outcome {
    let name = job.instance.name.as_str();
    let reservation = match store.reserve(&job.fingerprint) {
        Ok(Lookup::Hit(a)) => return Outcome::Cached(*a),
        Ok(Lookup::Miss(r)) => r,
        Err(e) => return Outcome::Failed(format!("failed to reserve a cache entry: {e}")),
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
        axes: &job.instance.axes,
        inputs: &job.inputs,
        out_dir: &out_dir,
        pipeline_dir: job.pipeline_dir,
        threads: job.threads,
        log: &mut log,
        progress: &progress,
    };
    let result = catch_unwind(AssertUnwindSafe(|| job.instance.stage_impl.run(&mut ctx)));
    drop(log);
    match result {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Outcome::Failed(chain(&e)),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(ToString::to_string)
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            return Outcome::Failed(format!("the stage panicked: {msg}"));
        }
    }
    let duration_s = clock.elapsed().as_secs_f64();
    let draft = RecordDraft {
        key: job.key,
        instance: name.to_string(),
        started_unix,
        duration_s,
    };
    match store.commit(reservation, draft) {
        Ok(a) => Outcome::Ran(a, duration_s),
        Err(e) => Outcome::Failed(format!("failed to publish the outputs: {e}")),
    }
}
