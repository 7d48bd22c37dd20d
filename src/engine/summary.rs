//! [`RunSummary`]: the machine-readable account of a run (`pipe run --json`), stable for
//! tests and scripts to assert on.

use serde::Serialize;

use crate::engine::fingerprint::Digest;

/// How one instance ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Its result was in the cache (or another run computed it while we waited).
    Cached,
    /// Its result was pulled from the shared cache.
    Pulled,
    /// It ran and its result was published.
    Ran,
    /// It failed.
    Failed,
    /// An input failed, so it did not run.
    Skipped,
    /// The run stopped (after a failure, without `--keep-going`) before it started.
    NotRun,
    /// Handed to a cluster scheduler by a run that did not wait (`--detach`).
    Submitted,
}

/// One instance of a run.
#[derive(Clone, Debug, Serialize)]
pub struct InstanceResult {
    /// Its name.
    pub name: String,
    /// Its stage id.
    pub stage: String,
    /// Its matrix values, axis by axis (the values its name shows, typed).
    pub axes: std::collections::BTreeMap<String, serde_json::Value>,
    /// Its kind.
    pub kind: String,
    /// How it ended.
    pub status: Status,
    /// Its fingerprint, when its inputs were known.
    pub fingerprint: Option<Digest>,
    /// Its output digest, when it has a result.
    pub outputs: Option<Digest>,
    /// How long it ran, when it ran.
    pub duration_s: Option<f64>,
    /// Why it failed.
    pub error: Option<String>,
    /// The failed upstream, when skipped.
    pub skipped_because: Option<String>,
}

impl InstanceResult {
    /// Every instance of `pipeline`, not run yet: where a run starts from.
    pub(crate) fn not_run(pipeline: &crate::engine::pipeline::Pipeline) -> Vec<InstanceResult> {
        pipeline
            .instances
            .iter()
            .map(|inst| InstanceResult {
                name: inst.name.clone(),
                stage: pipeline.stages[inst.stage].id.clone(),
                axes: inst.axes.clone(),
                kind: inst.kind.clone(),
                status: Status::NotRun,
                fingerprint: None,
                outputs: None,
                duration_s: None,
                error: None,
                skipped_because: None,
            })
            .collect()
    }
}

/// Counts by status.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// Instances in all.
    pub total: usize,
    /// Found in the cache.
    pub cached: usize,
    /// Pulled from the shared cache.
    pub pulled: usize,
    /// Computed.
    pub ran: usize,
    /// Failed.
    pub failed: usize,
    /// Skipped for a failed input.
    pub skipped: usize,
    /// Not started.
    pub not_run: usize,
    /// Handed to a cluster scheduler, not waited for.
    pub submitted: usize,
}

/// A whole run.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// The pipeline file.
    pub pipeline: String,
    /// Whether every instance is cached or ran.
    pub ok: bool,
    /// Counts by status.
    pub counts: Counts,
    /// Wall time of the run.
    pub elapsed_s: f64,
    /// Every instance, in dependency order.
    pub instances: Vec<InstanceResult>,
}

impl RunSummary {
    pub(crate) fn new(pipeline: String, instances: Vec<InstanceResult>, elapsed_s: f64) -> Self {
        let mut counts = Counts {
            total: instances.len(),
            ..Counts::default()
        };
        for i in &instances {
            match i.status {
                Status::Cached => counts.cached += 1,
                Status::Pulled => counts.pulled += 1,
                Status::Ran => counts.ran += 1,
                Status::Failed => counts.failed += 1,
                Status::Skipped => counts.skipped += 1,
                Status::NotRun => counts.not_run += 1,
                Status::Submitted => counts.submitted += 1,
            }
        }
        RunSummary {
            pipeline,
            ok: counts.failed == 0 && counts.skipped == 0 && counts.not_run == 0,
            counts,
            elapsed_s,
            instances,
        }
    }

    /// The instance called `name`.
    pub fn instance(&self, name: &str) -> Option<&InstanceResult> {
        self.instances.iter().find(|i| i.name == name)
    }

    /// Names of the instances that ran.
    pub fn ran(&self) -> Vec<&str> {
        self.instances
            .iter()
            .filter(|i| i.status == Status::Ran)
            .map(|i| i.name.as_str())
            .collect()
    }
}
