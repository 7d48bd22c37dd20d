//! The Slurm executor: every instance of a run that is not cached becomes one `sbatch` job
//! running `pipe __slurm-job` ([`node`]) on a node, with its upstream jobs as `afterok`
//! dependencies; the cache (which the nodes must share with the client) is the only channel
//! between jobs. Plan, keys, cache and events are those of a local run; only where an
//! instance executes changes.
//!
//! - [`client`]: submit, poll, cancel; the run's [`Event`](crate::engine::Event)s.
//! - [`spec`]: the keys a submission freezes for its jobs.
//! - [`state`]: what a submission leaves under `cache/v1/slurm/` (jobs, logs, latest).
//! - [`queue`]: `sbatch`, `squeue`, `sacct`, `scancel`.
//! - [`status`]: where the latest submission of a pipeline stands (`pipe status`).

mod client;
mod node;
mod queue;
mod spec;
mod state;
mod status;
mod submit;

pub use client::SlurmOptions;
pub(crate) use client::execute_pipeline;
pub use node::{ARG, JobEnd, JobReport, run_job};
pub use queue::SlurmError;
pub use state::live_runs;
pub use status::{InstanceState, StatusLine, job_log, status};
