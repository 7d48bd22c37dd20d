//! A Slurm job's side: `pipe __slurm-job SPEC INDEX` executes exactly one instance of a
//! submission on the node, reading its inputs from and committing its result to the cache,
//! as a local run would (reserve → run → commit, workers for the kinds that need libtorch).

use std::path::Path;

use crate::backends::local::Local;
use crate::backends::slurm::spec::{Spec, SpecKey};
use crate::backends::worker::WorkerPool;
use crate::engine::events::Observer;
use crate::engine::executor::{Executor as _, Job, Outcome};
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

/// Executes instance `index` of the submission frozen in `spec` against the cache at
/// `cache_dir`; `worker` runs the kinds that need libtorch; `observer` hears the job's
/// events (its log).
pub fn run_job(
    registry: &StageRegistry,
    cache_dir: &Path,
    spec: &Path,
    index: usize,
    worker: &Path,
    observer: &dyn Observer,
) -> Result<JobReport, String> {
    let bytes = std::fs::read(spec)
        .map_err(|e| format!("failed to read the submission `{}`: {e}", spec.display()))?;
    let spec: Spec = serde_json::from_slice(&bytes)
        .map_err(|e| format!("the submission `{}` is not valid: {e}", spec.display()))?;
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
    let resolved = spec.resolve(&store, index)?;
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
    let fingerprint = job.fingerprint.to_hex();
    let local = Local {
        workers: WorkerPool::new(worker.to_path_buf(), store.cache_dir()),
        remote: None,
    };
    let end = match local.execute(job, &store, observer) {
        Outcome::Ran(_, secs) => JobEnd::Ran(secs),
        Outcome::Cached(_) | Outcome::Pulled(_) => JobEnd::Cached,
        Outcome::Failed(message) => return Err(message),
    };
    Ok(JobReport {
        instance: entry.name.clone(),
        fingerprint,
        end,
    })
}
