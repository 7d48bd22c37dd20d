//! What a run learns of each instance as it goes — its key, its result, how it ended — and
//! the [`Executed`] it leaves: the bookkeeping every executor shares (the local scheduler,
//! the Slurm client), so that both report an instance the same way.

use std::time::Instant;

use crate::engine::events::{Event, Observer};
use crate::engine::fingerprint::{Digest, Fingerprint, KeyComponents};
use crate::engine::instance_key::instance_key;
use crate::engine::pipeline::Pipeline;
use crate::engine::store::{Artifact, Check, Store};
use crate::engine::summary::{InstanceResult, RunSummary, Status};

/// What a run leaves besides its summary: each instance's key and result, for the journal.
pub(crate) struct Executed {
    pub(crate) summary: RunSummary,
    pub(crate) keys: Vec<Option<KeyComponents>>,
    pub(crate) artifacts: Vec<Option<Artifact>>,
}

/// The cache's answer for an instance whose inputs are done.
pub(crate) enum Found {
    /// Its result is there (and recorded as cached).
    Cached,
    /// It has to run (a corrupt entry, warned about, counts as missing).
    Missing,
    /// The cache could not be read.
    Unreadable(String),
}

/// Per-instance keys and results of one run.
pub(crate) struct Ledger<'a> {
    pub(crate) pipeline: &'a Pipeline,
    pub(crate) observer: &'a dyn Observer,
    pub(crate) keys: Vec<Option<KeyComponents>>,
    /// Each finished instance's outputs digest (what its consumers' keys name).
    pub(crate) outputs: Vec<Option<Digest>>,
    pub(crate) artifacts: Vec<Option<Artifact>>,
    pub(crate) results: Vec<InstanceResult>,
    clock: Instant,
}

impl<'a> Ledger<'a> {
    /// A run of `pipeline` starts: nothing known yet (the observer hears how many).
    pub(crate) fn new(pipeline: &'a Pipeline, observer: &'a dyn Observer) -> Self {
        let n = pipeline.instances.len();
        observer.on_event(&Event::Planned { total: n });
        Ledger {
            pipeline,
            observer,
            keys: vec![None; n],
            outputs: vec![None; n],
            artifacts: vec![None; n],
            results: InstanceResult::not_run(pipeline),
            clock: Instant::now(),
        }
    }

    /// The name of instance `i`.
    pub(crate) fn name(&self, i: usize) -> &'a str {
        &self.pipeline.instances[i].name
    }

    /// Keys `i` from its inputs' outputs (`None` while one of them is not done): its
    /// fingerprint, hashed once and kept with its result.
    pub(crate) fn key(&mut self, i: usize) -> Option<Fingerprint> {
        let key = instance_key(self.pipeline, i, &self.outputs).ok()?;
        let fp = key.fingerprint();
        self.results[i].fingerprint = Some(fp);
        self.keys[i] = Some(key);
        Some(fp)
    }

    /// The fingerprint [`key`](Self::key) gave `i`.
    pub(crate) fn fingerprint(&self, i: usize) -> Fingerprint {
        self.results[i].fingerprint.expect("keyed first")
    }

    /// Looks `i` (keyed) up in `store`; a hit completes it as cached.
    pub(crate) fn look_up(&mut self, i: usize, store: &dyn Store) -> Found {
        let fp = self.fingerprint(i);
        let name = self.name(i);
        match store.check(&fp) {
            Ok(Check::Hit(a)) => {
                self.observer.on_event(&Event::Cached { instance: name });
                self.complete(i, *a, Status::Cached, None);
                Found::Cached
            }
            Ok(Check::Miss) => Found::Missing,
            Ok(Check::Corrupt(why)) => {
                let message =
                    format!("cached result of `{name}` is corrupt ({why}); recomputing it");
                self.observer
                    .on_event(&Event::Warning { message: &message });
                Found::Missing
            }
            Err(e) => Found::Unreadable(format!("failed to read the cache: {e}")),
        }
    }

    /// `i` has a result.
    pub(crate) fn complete(
        &mut self,
        i: usize,
        artifact: Artifact,
        status: Status,
        duration_s: Option<f64>,
    ) {
        self.outputs[i] = Some(artifact.record.outputs);
        let r = &mut self.results[i];
        r.status = status;
        r.outputs = Some(artifact.record.outputs);
        r.duration_s = duration_s;
        self.artifacts[i] = Some(artifact);
    }

    /// `i` failed with `error`.
    pub(crate) fn fail(&mut self, i: usize, error: &str) {
        self.observer.on_event(&Event::Failed {
            instance: self.name(i),
            error,
        });
        let r = &mut self.results[i];
        r.status = Status::Failed;
        r.error = Some(error.to_string());
    }

    /// `i` will not run because `because` failed.
    pub(crate) fn skip(&mut self, i: usize, because: usize) {
        self.results[i].status = Status::Skipped;
        self.results[i].skipped_because = Some(self.name(because).to_string());
        self.observer.on_event(&Event::Skipped {
            instance: self.name(i),
            because: self.name(because),
        });
    }

    /// The run is over: `i` in `not_run` never started.
    pub(crate) fn finish(mut self, not_run: impl IntoIterator<Item = (usize, Status)>) -> Executed {
        for (i, status) in not_run {
            self.results[i].status = status;
        }
        Executed {
            summary: RunSummary::new(
                self.pipeline.file.display().to_string(),
                self.results,
                self.clock.elapsed().as_secs_f64(),
            ),
            keys: self.keys,
            artifacts: self.artifacts,
        }
    }
}
