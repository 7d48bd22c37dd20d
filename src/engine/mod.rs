//! The generic engine: pipeline file → validated [`Pipeline`] → instances keyed by
//! [`Fingerprint`] → [`Store`] → scheduler → [`Event`]s and a [`RunSummary`].
//!
//! It never names a pendulum: kinds come in through a [`StageRegistry`], and the engine
//! never prints (the CLI renders [`Event`]s).
#![warn(missing_docs)]

pub mod deps;
mod events;
mod executor;
mod field_names;
mod fingerprint;
mod instance_key;
pub mod interrupt;
pub mod pipeline;
mod plan;
mod publish;
mod recompute;
mod registry;
mod regular_file;
pub mod remote;
mod run;
mod scheduler;
pub mod slurm;
mod stage;
pub mod store;
mod summary;
pub mod watchdog;
pub mod worker;

pub use events::{Event, Observer, Silent};
pub use fingerprint::{DepKey, Digest, Fingerprint, GatheredKey, InputKey, KeyComponents};
pub use instance_key::walk_keys;
pub use pipeline::{
    Binding, DEFAULT_MAX_INSTANCES, Instance, LoadOptions, Override, Pipeline, PipelineError,
    StageDef, load, load_with,
};
pub use plan::{
    FileChange, Plan, PlanEntry, PlanStatus, Reason, estimate_from, plan, wall_estimate,
};
pub use publish::{folder_name, publish};
pub use recompute::{Recomputed, cached_instances, recompute};
pub use registry::{Body, DynStage, KindInfo, ParamsError, StageRegistry};
pub use run::{run, run_in};
pub use scheduler::{ExecutorChoice, RunOptions};
pub use stage::{
    ContextValue, InputArtifact, InputDecl, Mention, Mentioned, ParamIssue, Resources, Run, RunsIn,
    Stage, StageContext,
};
pub use store::{LocalStore, MemoryStore, ReadOnly, Store, StoreError};
pub use summary::{Counts, InstanceResult, RunSummary, Status};
