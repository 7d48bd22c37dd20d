//! `pipe status`: where the latest Slurm submission of a pipeline stands, instance by
//! instance, from the cache (the truth for what is done) and the queue (for the rest).

use std::collections::HashMap;

use serde::Serialize;

use crate::backends::slurm::queue::{self, JobState, SlurmError};
use crate::backends::slurm::state;
use crate::engine::fingerprint::Digest;
use crate::engine::instance_key::instance_key;
use crate::engine::pipeline::Pipeline;
use crate::engine::store::{Check, LocalStore, Store};

/// Where one instance stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InstanceState {
    /// Its result is in the cache.
    Done,
    /// Its job is running.
    Running,
    /// Its job waits (for its inputs or for resources).
    Pending,
    /// Its job ended without a result.
    Failed,
    /// Its job was cancelled because an upstream job failed.
    Skipped,
    /// Not cached, and no job of the latest submission is computing it.
    NotSubmitted,
}

/// One instance of `pipe status`.
#[derive(Clone, Debug, Serialize)]
pub struct StatusLine {
    /// Its name.
    pub instance: String,
    /// Where it stands.
    pub state: InstanceState,
    /// Its Slurm job, if the latest submission has one.
    pub job: Option<String>,
    /// What the queue says (state and reason), if it lists the job.
    pub queue: Option<String>,
}

/// The state of every instance of `pipeline` against its latest submission.
pub fn status(pipeline: &Pipeline, store: &LocalStore) -> Result<Vec<StatusLine>, SlurmError> {
    let jobs: HashMap<usize, state::Submitted> = state::latest(store, &pipeline.file)
        .into_iter()
        .filter(|s| {
            pipeline
                .instances
                .get(s.index)
                .is_some_and(|i| i.name == s.instance)
        })
        .map(|s| (s.index, s))
        .collect();
    let queue = if jobs.is_empty() {
        HashMap::new()
    } else {
        queue::states()?
    };
    let mut outputs: Vec<Option<Digest>> = vec![None; pipeline.instances.len()];
    let mut lines: Vec<StatusLine> = Vec::with_capacity(pipeline.instances.len());
    for (i, inst) in pipeline.instances.iter().enumerate() {
        if let Ok(key) = instance_key(pipeline, i, &outputs)
            && let Ok(Check::Hit(a)) = store.check(&key.fingerprint())
        {
            outputs[i] = Some(a.record.outputs);
            lines.push(StatusLine {
                instance: inst.name.clone(),
                state: InstanceState::Done,
                job: jobs.get(&i).map(|s| s.job.clone()),
                queue: None,
            });
            continue;
        }
        let job = jobs.get(&i);
        let listed = job.and_then(|s| queue::state_of(&queue, &s.job));
        let upstream_failed = inst.deps().iter().any(|&u| {
            matches!(
                lines[u].state,
                InstanceState::Failed | InstanceState::Skipped
            )
        });
        let state = match (job, listed) {
            (None, _) => InstanceState::NotSubmitted,
            (Some(_), Some(st)) if st.never_satisfied() => InstanceState::Skipped,
            (Some(_), Some(JobState::Pending(_))) => InstanceState::Pending,
            (Some(_), Some(JobState::Running)) => InstanceState::Running,
            (Some(_), _) if upstream_failed => InstanceState::Skipped,
            (Some(_), _) => InstanceState::Failed,
        };
        lines.push(StatusLine {
            instance: inst.name.clone(),
            state,
            job: job.map(|s| s.job.clone()),
            queue: listed.map(|st| match st {
                JobState::Pending(r) => format!("PENDING ({r})"),
                JobState::Running => "RUNNING".to_string(),
                JobState::Ended(s) => s.clone(),
            }),
        });
    }
    Ok(lines)
}

/// The log of `instance`'s job in the latest submission of `pipeline`, with the job's id.
pub fn job_log(
    pipeline: &Pipeline,
    store: &LocalStore,
    instance: &str,
) -> Option<(String, Vec<u8>)> {
    let s = state::latest(store, &pipeline.file)
        .into_iter()
        .find(|s| s.instance == instance)?;
    let bytes = std::fs::read(state::log_path(store, &s)).ok()?;
    Some((s.job, bytes))
}
