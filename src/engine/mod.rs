//! The generic engine: pipeline file → validated [`Pipeline`] → instances keyed by
//! [`Fingerprint`] → [`Store`] → scheduler → [`Event`]s and a [`RunSummary`].
//!
//! It never names a pendulum: kinds come in through a [`StageRegistry`], and the engine
//! never prints (the CLI renders [`Event`]s). Where instances execute beyond this process —
//! `pipe-worker` processes, Slurm jobs — and shared caches are the backends beside it
//! (`src/backends/`), which use the engine and which it never names.
#![warn(missing_docs)]

pub mod deps;
mod did_you_mean;
pub(crate) mod events;
pub(crate) mod executor;
mod field_names;
pub(crate) mod fingerprint;
pub(crate) mod instance_key;
pub mod isa_pin;
pub(crate) mod ledger;
pub mod pipeline;
mod plan;
mod ready;
pub(crate) mod registry;
pub(crate) mod regular_file;
pub(crate) mod scheduler;
mod slots;
pub(crate) mod stage;
pub mod store;
pub(crate) mod summary;

pub use events::{Event, Observer, Silent};
pub use fingerprint::{DepKey, Digest, Fingerprint, GatheredKey, InputKey, KeyComponents};
pub use instance_key::{walk_keys, walk_keys_in_waves};
pub use pipeline::{
    Binding, DEFAULT_MAX_INSTANCES, Instance, LoadOptions, Override, Pipeline, PipelineError,
    StageDef, load, load_with,
};
pub use plan::{
    Elsewhere, FileChange, Plan, PlanEntry, PlanStatus, Reason, estimate_from, plan, wall_estimate,
};
pub use registry::{Body, DynStage, KindInfo, ParamsError, StageRegistry};
pub use stage::{
    ContextValue, InputArtifact, InputDecl, Mention, Mentioned, ParamIssue, Resources, Run, RunsIn,
    Stage, StageContext,
};
pub use store::{LocalStore, MemoryStore, ReadOnly, Store, StoreError};
pub use summary::{Counts, InstanceResult, RunSummary, Status};
