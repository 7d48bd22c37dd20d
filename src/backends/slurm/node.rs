//! A Slurm job's side: `pipe __slurm-job SPEC INDEX` executes exactly one instance of a
//! submission on the node, reading its inputs from and committing its result to the cache,
//! as a local run would (reserve → run → commit, workers for the kinds that need libtorch).

use std::path::Path;

use crate::backends::local::Local;
use crate::backends::remote::{RemoteSettings, RemoteUse};
use crate::backends::slurm::on_remote::fetch_spec;
use crate::backends::slurm::spec::{Spec, SpecKey};
use crate::backends::worker::WorkerPool;
use crate::engine::events::Observer;
use crate::engine::executor::{Executor as _, Job, Outcome};
use crate::engine::fingerprint::Fingerprint;
use crate::engine::registry::StageRegistry;
use crate::engine::store::LocalStore;

/// The name of the hidden subcommand.
pub const ARG: &str = "__slurm-job";

/// How the job ended.
pub enum JobEnd {
    /// It ran for this many seconds and committed its result.
    Ran(f64),
    /// Another process had committed it.
    Cached,
}

/// The instance of this array element: task `$SLURM_ARRAY_TASK_ID` of `elements` (as
/// the client wrote them: `task:instance[+n],…`).
pub fn array_element(elements: &str) -> Result<usize, String> {
    let task = std::env::var("SLURM_ARRAY_TASK_ID").map_err(|_| {
        "`--elements` is for array jobs, and SLURM_ARRAY_TASK_ID is not set".to_string()
    })?;
    let task: u32 = task
        .parse()
        .map_err(|_| format!("SLURM_ARRAY_TASK_ID=`{task}` is not a task number"))?;
    crate::backends::slurm::arrays::instance_of(elements, task)
}

/// What a job did, for its log.
pub struct JobReport {
    /// The instance.
    pub instance: String,
    /// Its fingerprint.
    pub fingerprint: String,
    /// How it ended.
    pub end: JobEnd,
}

/// Where a job reads its submission.
pub enum SpecAt<'a> {
    /// A file of the shared cache.
    File(&'a Path),
    /// The remote the run's nodes share, by the spec's digest: inputs are pulled from it
    /// and the result pushed to it.
    Remote(std::sync::Arc<RemoteSettings>, &'a str),
}

/// Executes instance `index` of the submission frozen in `spec` against the cache at
/// `cache_dir`; `worker` runs the kinds that need libtorch; `observer` hears the job's
/// events (its log).
pub fn run_job(
    registry: &StageRegistry,
    cache_dir: &Path,
    spec: SpecAt<'_>,
    index: usize,
    worker: &Path,
    observer: &dyn Observer,
) -> Result<JobReport, String> {
    let (bytes, remote) = match spec {
        SpecAt::File(path) => (
            std::fs::read(path)
                .map_err(|e| format!("failed to read the submission `{}`: {e}", path.display()))?,
            None,
        ),
        SpecAt::Remote(settings, digest) => (fetch_spec(&settings, digest)?, Some(settings)),
    };
    let spec: Spec =
        serde_json::from_slice(&bytes).map_err(|e| format!("the submission is not valid: {e}"))?;
    let store = LocalStore::open(cache_dir).map_err(|e| e.to_string())?;
    // Held like a local run's: `pipe cache gc` waits rather than sweep this job's staging.
    let _guard = store.begin_run().map_err(|e| e.to_string())?;
    let entry = spec
        .instances
        .get(&index)
        .ok_or_else(|| format!("instance #{index} is not in this submission"))?;
    let SpecKey::Template(template) = &entry.key else {
        return Err(format!("`{}` needs no job: it was cached", entry.name));
    };
    let kind = registry
        .get(&template.kind)
        .ok_or_else(|| format!("this pipe does not know stage kind `{}`", template.kind))?;
    if kind.version != template.version {
        return Err(format!(
            "this pipe runs version {} of `{}`, the submission keyed version {}: the node runs \
             another build of pipe than the client",
            kind.version, template.kind, template.version
        ));
    }
    let stage = kind
        .build(template.params.clone())
        .map_err(|e| format!("the params of `{}` do not build: {e:?}", entry.name))?;
    let local = Local {
        workers: WorkerPool::new(worker.to_path_buf(), store.cache_dir()),
        remote: remote
            .clone()
            .map(|settings| RemoteUse::new(settings, store.clone())),
    };
    let fetch = |fp: &Fingerprint| match &local.remote {
        Some(r) => pulled(r.pull("an input", fp, observer)),
        None => Ok(None),
    };
    let resolved = spec.resolve(&store, index, &fetch)?;
    let threads = std::env::var("SLURM_CPUS_PER_TASK")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(entry.threads)
        .max(1);
    let job = Job {
        name: &entry.name,
        axes: &entry.axes,
        stage: stage.as_ref(),
        fingerprint: resolved.key.fingerprint(),
        key: resolved.key,
        inputs: resolved.inputs,
        threads,
        pipeline_dir: &spec.pipeline_dir,
        deps: entry.deps.clone(),
    };
    let fingerprint = job.fingerprint;
    // With a remote, what another job already pushed is taken from it.
    let fetched = local.fetch(&entry.name, &fingerprint, observer);
    let end = match fetched.unwrap_or_else(|| local.execute(job, &store, observer)) {
        Outcome::Ran(_, secs) => JobEnd::Ran(secs),
        Outcome::Pulled(_) => JobEnd::Cached,
        // What this node's cache held already goes to the remote too (a result computed
        // here was pushed by the executor, one pulled came from there).
        Outcome::Cached(_) => match local
            .remote
            .as_ref()
            .and_then(|r| r.push(&fingerprint, observer))
        {
            Some(Outcome::Failed(e)) => return Err(e),
            _ => JobEnd::Cached,
        },
        Outcome::Failed(message) => return Err(message),
    };
    Ok(JobReport {
        instance: entry.name.clone(),
        fingerprint: fingerprint.to_hex(),
        end,
    })
}

/// What a pull before computing gave, as the spec's resolution wants it.
fn pulled(outcome: Option<Outcome>) -> Result<Option<crate::engine::store::Artifact>, String> {
    match outcome {
        Some(Outcome::Pulled(a) | Outcome::Cached(a)) => Ok(Some(a)),
        Some(Outcome::Failed(e)) => Err(e),
        Some(Outcome::Ran(..)) | None => Ok(None),
    }
}
