//! The pipeline file as read, before expansion: stages, their input bindings, `resources:`
//! overrides and `--set` overrides. `read.rs` builds them, `expand.rs` consumes them.

use crate::engine::pipeline::deps::RawDep;
use crate::engine::pipeline::matrix::Matrix;
use crate::engine::pipeline::slurm_block::SlurmBlock;
use crate::engine::pipeline::yaml::{self, Loc, Node};
use crate::engine::stage::Resources;

/// A stage as read from the file, checked but not expanded.
pub(crate) struct RawStage<'n> {
    pub(crate) id: String,
    pub(crate) loc: Loc,
    pub(crate) kind: &'static str,
    pub(crate) params: Option<&'n Node>,
    pub(crate) inputs: Vec<RawInput>,
    pub(crate) matrix: Option<Matrix>,
    pub(crate) resources: Option<ResourcesOverride>,
    pub(crate) publish: bool,
    pub(crate) overrides: Vec<Override>,
    /// Its `slurm:` block over the file's.
    pub(crate) slurm: SlurmBlock,
    /// Its `deps:` entries.
    pub(crate) deps: Vec<RawDep>,
}

/// One `inputs:` entry.
pub(crate) struct RawInput {
    pub(crate) name: String,
    pub(crate) loc: Loc,
    pub(crate) upstream: String,
    pub(crate) bind: Bind,
}

/// How an input binds its upstream's instances.
pub(crate) enum Bind {
    /// Exactly one, matched on shared axes.
    One,
    /// Exactly one among those with the given axis values (which do not fan out the
    /// consumer), matched on the remaining shared axes.
    Pick {
        with: Vec<(String, serde_json::Value, Loc)>,
    },
    /// All that agree outside `over` (all of them when `over` is absent).
    Gather { over: Option<Vec<(String, Loc)>> },
}

/// A `--set stage.param=value` from the command line.
#[derive(Clone, Debug)]
pub struct Override {
    /// The stage id.
    pub stage: String,
    /// Dotted path below `params`.
    pub path: String,
    /// The value.
    pub value: serde_json::Value,
}

impl Override {
    /// Parses `stage.param=value` (the value as a YAML scalar: `0.5`, `true`, `name`).
    pub fn parse(text: &str) -> Result<Override, String> {
        let (lhs, rhs) = text
            .split_once('=')
            .ok_or_else(|| format!("`{text}` is not of the form `stage.param=value`"))?;
        let (stage, path) = lhs
            .split_once('.')
            .ok_or_else(|| format!("`{lhs}` names no param: use `stage.param=value`"))?;
        if stage.is_empty() || path.is_empty() {
            return Err(format!("`{text}` is not of the form `stage.param=value`"));
        }
        let value = yaml::parse_scalar(rhs).map_err(|e| format!("bad value in `{text}`: {e}"))?;
        Ok(Override {
            stage: stage.to_string(),
            path: path.to_string(),
            value,
        })
    }
}

/// A stage's `resources:` block: each field, when given, replaces the kind's own wish.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ResourcesOverride {
    pub(super) threads: Option<usize>,
    pub(super) gpu: Option<bool>,
    pub(super) memory_mb: Option<u64>,
    pub(super) time_s: Option<u64>,
}

impl ResourcesOverride {
    pub(crate) fn apply(self, base: Resources) -> Resources {
        Resources {
            threads: self.threads.unwrap_or(base.threads),
            gpu: self.gpu.unwrap_or(base.gpu),
            memory_mb: self.memory_mb.or(base.memory_mb),
            time_s: self.time_s.or(base.time_s),
        }
    }
}
