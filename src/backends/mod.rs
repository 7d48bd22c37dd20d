//! Where instances execute beyond the planning process, and the caches a team shares: the
//! backends of the [`engine`](crate::engine), which they use and which never names them.
//!
//! - [`worker`]: `pipe-worker` processes for the kinds that need libtorch;
//! - [`slurm`]: a run as Slurm jobs;
//! - [`remote`]: shared caches (a folder, HTTP, S3);
//! - [`run`](fn@run): a whole run on this machine or a cluster, with its journal and reports;
//!   [`recompute`](fn@recompute): `pipe verify --recompute`.

mod local;
mod publish;
mod recompute;
pub mod remote;
mod run;
pub mod slurm;
pub mod worker;

pub use publish::{folder_name, publish};
pub use recompute::{Recomputed, cached_instances, recompute};
pub use run::{ExecutorChoice, RunOptions, journal_name, reports_folder, run, run_in};
