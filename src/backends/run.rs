//! A whole run against the local store: hold the cache for the run, execute, record the
//! run's journal (for `pipe why` and gc), and publish report stages under `reports/`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{SystemTime, UNIX_EPOCH};

use crate::backends::local::Local;
use crate::backends::publish::{folder_name, publish};
use crate::backends::remote::{RemoteSettings, RemoteUse};
use crate::backends::slurm::{self, SlurmOptions};
use crate::backends::worker::{self, WorkerPool};
use crate::engine::events::{Event, Observer};
use crate::engine::executor::InProcess;
use crate::engine::ledger::Executed;
use crate::engine::pipeline::Pipeline;
use crate::engine::scheduler::execute_pipeline;
use crate::engine::store::{
    Experiment, Journal, JournalEntry, JournalName, LocalStore, Store, StoreError, project_path,
};
use crate::engine::summary::RunSummary;

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Thread slots (`--jobs`).
    pub jobs: usize,
    /// Keep starting independent instances after a failure.
    pub keep_going: bool,
    /// The `pipe-worker` program that runs the kinds needing libtorch
    /// ([`worker::program`] by default).
    pub worker: PathBuf,
    /// Where instances execute.
    pub executor: ExecutorChoice,
    /// A shared cache to pull from (and push to), for local runs.
    pub remote: Option<Arc<RemoteSettings>>,
    /// The experiment this run is (its journal and reports apart from the file's own).
    pub experiment: Option<Experiment>,
}

/// Where a run's instances execute.
#[derive(Clone, Debug, Default)]
pub enum ExecutorChoice {
    /// On this machine, `jobs` thread slots at a time.
    #[default]
    Local,
    /// As Slurm jobs (the cache must be on a filesystem the nodes share).
    Slurm(SlurmOptions),
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            jobs: std::thread::available_parallelism().map_or(1, usize::from),
            keep_going: false,
            worker: worker::program(),
            executor: ExecutorChoice::Local,
            remote: None,
            experiment: None,
        }
    }
}

/// Runs `pipeline` against any store (a [`MemoryStore`](crate::engine::MemoryStore)
/// in tests), without a journal or reports. Kinds that run in a worker fail: a worker needs
/// a cache folder to share with this process.
pub fn run_in(
    pipeline: &Pipeline,
    store: &dyn Store,
    observer: &dyn Observer,
    options: RunOptions,
) -> RunSummary {
    execute_pipeline(
        pipeline,
        &InProcess,
        store,
        observer,
        options.jobs,
        options.keep_going,
    )
    .summary
}

/// Runs `pipeline`; with `reports`, copies the results of publishing stages to
/// `reports/<pipeline>/<stage>/` (one folder per instance for a matrixed stage, named by
/// [`folder_name`]; an experiment's to `reports/<pipeline>@<experiment>/`, beside an
/// `experiment.json` naming its overrides).
pub fn run(
    pipeline: &Pipeline,
    store: &LocalStore,
    observer: &dyn Observer,
    options: RunOptions,
    reports: Option<&Path>,
) -> Result<RunSummary, StoreError> {
    let _guard = store.begin_run()?;
    let executed = match &options.executor {
        ExecutorChoice::Local => {
            let executor = Local {
                workers: WorkerPool::new(options.worker.clone(), store.cache_dir()),
                remote: options
                    .remote
                    .clone()
                    .map(|settings| RemoteUse::new(settings, store.clone())),
            };
            execute_pipeline(
                pipeline,
                &executor,
                store,
                observer,
                options.jobs,
                options.keep_going,
            )
        }
        ExecutorChoice::Slurm(slurm) => {
            let executed = slurm::execute_pipeline(
                pipeline,
                store,
                observer,
                options.keep_going,
                &options.worker,
                slurm,
            );
            if slurm.detach {
                // Nothing has ended yet: the journal and reports wait for a run that does.
                return Ok(executed.summary);
            }
            executed
        }
    };
    let experiment = options.experiment.as_ref();
    record_journal(pipeline, store, observer, &executed, experiment)?;
    if let Some(root) = reports {
        publish_reports(
            pipeline,
            store,
            &executed,
            &root.join(reports_folder(pipeline, experiment)),
        )?;
        if let Some(e) = experiment {
            write_experiment_note(pipeline, e, &root.join(reports_folder(pipeline, Some(e))))?;
        }
    }
    Ok(executed.summary)
}

/// The run's journal (each instance's key and outputs, for `pipe why` and gc); a cache the
/// user may only read gets a warning instead.
fn record_journal(
    pipeline: &Pipeline,
    store: &LocalStore,
    observer: &dyn Observer,
    executed: &Executed,
    experiment: Option<&Experiment>,
) -> Result<(), StoreError> {
    let name = journal_name(pipeline, experiment);
    let journal = Journal {
        pipeline: pipeline_path(pipeline),
        experiment: experiment.cloned(),
        finished_unix: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        instances: pipeline
            .instances
            .iter()
            .enumerate()
            .map(|(i, inst)| JournalEntry {
                name: inst.name.clone(),
                fingerprint: executed.keys[i].as_ref().map(|k| k.fingerprint()),
                key: executed.keys[i].clone(),
                outputs: executed.artifacts[i].as_ref().map(|a| a.record.outputs),
            })
            .collect(),
    };
    match store.write_journal(&name, &journal) {
        Ok(()) => {}
        // A cache the user may only read still serves runs that compute nothing.
        Err(e @ StoreError::ReadOnly { .. }) => observer.on_event(&Event::Warning {
            message: &format!("{e}: `pipe why` and `pipe cache gc` will not know of this run"),
        }),
        Err(e) => return Err(e),
    }
    Ok(())
}

/// The journal of `pipeline`'s runs, or of its `experiment`'s.
pub fn journal_name(pipeline: &Pipeline, experiment: Option<&Experiment>) -> JournalName {
    JournalName::new(
        &pipeline.file,
        &pipeline.root,
        experiment.map(|e| e.name.as_str()),
    )
}

/// The pipeline file's path in its project, as journals and experiment notes name it
/// (`pipeline.dir` is absolute, the file as given may not be).
fn pipeline_path(pipeline: &Pipeline) -> String {
    let name = Path::new(pipeline.file.file_name().unwrap_or_default());
    project_path(&pipeline.dir.join(name), &pipeline.root)
}

/// Where under `reports/` a run of `pipeline` publishes: `<pipeline>`, or
/// `<pipeline>@<experiment>` for an experiment, so an experiment never overwrites the file's
/// own reports.
pub fn reports_folder(pipeline: &Pipeline, experiment: Option<&Experiment>) -> String {
    match experiment {
        Some(e) => format!("{}@{}", pipeline.name, e.name),
        None => pipeline.name.clone(),
    }
}

/// `experiment.json` in an experiment's reports folder: which overrides made them.
fn write_experiment_note(
    pipeline: &Pipeline,
    e: &Experiment,
    folder: &Path,
) -> Result<(), StoreError> {
    let note = serde_json::json!({
        "experiment": e.name,
        "pipeline": pipeline_path(pipeline),
        "overrides": e.overrides,
    });
    let path = folder.join("experiment.json");
    std::fs::create_dir_all(folder).map_err(crate::engine::store::io_err("create", folder))?;
    let mut bytes = serde_json::to_vec_pretty(&note).expect("notes serialize");
    bytes.push(b'\n');
    std::fs::write(&path, bytes).map_err(crate::engine::store::io_err("write", &path))
}

/// Copies each publishing stage's results to `root/<stage>/` (one folder per instance of a
/// matrixed stage).
fn publish_reports(
    pipeline: &Pipeline,
    store: &LocalStore,
    executed: &Executed,
    root: &Path,
) -> Result<(), StoreError> {
    for stage in pipeline.stages.iter().filter(|s| s.publish) {
        for &i in &stage.instances {
            let Some(a) = &executed.artifacts[i] else {
                continue;
            };
            let inst = &pipeline.instances[i];
            let mut dest = root.join(&stage.id);
            if !inst.axes.is_empty() {
                dest = dest.join(folder_name(&inst.name));
            }
            publish(store, &a.manifest, &dest)?;
        }
    }
    Ok(())
}
