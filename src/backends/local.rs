//! This machine as an executor: in-process kinds on the scheduler's thread, worker kinds in
//! `pipe-worker` processes, and a shared cache pulled from before computing (up to its
//! `transfers` lookups at once, none holding a slot) and pushed to after.

use crate::backends::remote::RemoteUse;
use crate::backends::worker::WorkerPool;
use crate::engine::events::Observer;
use crate::engine::executor::{Executor, Job, Outcome, execute};
use crate::engine::fingerprint::Fingerprint;
use crate::engine::stage::RunsIn;
use crate::engine::store::Store;

/// This machine: in-process kinds on the calling thread, worker kinds in `pipe-worker`
/// processes kept for the run (one per concurrently running worker instance).
pub(crate) struct Local {
    pub(crate) workers: WorkerPool,
    /// A shared cache: pulled from before computing, pushed to after.
    pub(crate) remote: Option<RemoteUse>,
}

impl Executor for Local {
    /// Computes `job` (the scheduler fetched it from the remote first, without a slot), then
    /// pushes its result where the run pushes.
    fn execute(&self, job: Job<'_>, store: &dyn Store, observer: &dyn Observer) -> Outcome {
        let fp = job.fingerprint;
        let outcome = self.compute(job, store, observer);
        if let (Some(r), Outcome::Ran(..)) = (&self.remote, &outcome)
            && let Some(failed) = r.push(&fp, observer)
        {
            return failed;
        }
        outcome
    }

    fn fetch_limit(&self) -> usize {
        self.remote
            .as_ref()
            .map_or(0, |r| r.settings.remote.policy().transfers)
    }

    fn fetch(&self, name: &str, fp: &Fingerprint, observer: &dyn Observer) -> Option<Outcome> {
        self.remote.as_ref()?.pull(name, fp, observer)
    }
}

impl Local {
    fn compute(&self, job: Job<'_>, store: &dyn Store, observer: &dyn Observer) -> Outcome {
        match job.stage.runs_in() {
            RunsIn::Process => execute(job, store, observer),
            RunsIn::Worker => self.workers.execute(job, store, observer),
        }
    }
}
