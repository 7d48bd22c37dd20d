//! The Slurm executor: the instances of a run that are not cached go out as `sbatch` jobs
//! running `pipe __slurm-job` ([`node`]) on a node — the instances of a stage that wait on
//! the same upstream jobs as one job array, after those jobs (`afterok`, or `aftercorr` for
//! chains of per-point stages); the cache (which the nodes must share with the client) is the
//! only channel between jobs. Plan, keys, cache and events are those of a local run; only where an
//! instance executes changes.
//!
//! - [`client`]: a run's state, failures, cancelling; the run's [`Event`](crate::engine::Event)s.
//! - [`poll`]: waiting on the queue.
//! - [`submit`]: what goes out when, within `max_queued`, retrying refusals.
//! - [`arrays`]: which instances share one `sbatch --array`, after what.
//! - [`spec`]: the keys a submission freezes for its jobs.
//! - [`on_remote`]: nodes that share a remote instead of the cache.
//! - [`preview`]: the `sbatch` lines `pipe plan --executor slurm` shows.
//! - [`state`]: what a submission leaves under `cache/v1/slurm/` (jobs, logs, latest).
//! - [`queue`]: `sbatch`, `squeue`, `sacct`, `scancel`.
//! - [`status`]: where the latest submission of a pipeline stands (`pipe status`).

mod arrays;
mod client;
mod node;
mod on_remote;
mod poll;
mod preview;
mod queue;
mod spec;
mod state;
mod status;
mod submit;

pub use client::SlurmOptions;
pub(crate) use client::execute_pipeline;
pub use node::{ARG, JobEnd, JobReport, SpecAt, array_element, run_job};
pub use on_remote::NodeRemote;
pub use preview::sbatch_lines;
pub use queue::SlurmError;
pub use state::live_runs;
pub use status::{InstanceState, StatusLine, job_log, status};
