//! Pipelines: a YAML file → a validated [`Pipeline`] of stage instances in dependency order.
//!
//! `load` is the one step from file to model (syntax, fields, kinds, params, inputs, cycles,
//! matrices: every problem reported at once); after it nothing re-checks. Sweeps are
//! expanded here, so the graph, the scheduler and the store only ever see plain instances.

mod candidates;
pub(crate) mod deps;
mod expand;
mod fields;
mod graph;
mod load;
mod matrix;
mod param_paths;
mod problem;
mod raw;
mod read;
mod read_inputs;
mod references;
mod rows;
pub(crate) mod slurm_block;
mod yaml;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

pub use load::{DEFAULT_MAX_INSTANCES, LoadOptions, MAX_FILE_BYTES, load, load_with};
pub use problem::Problem;
pub use raw::Override;
pub use slurm_block::SlurmBlock;
pub use yaml::Loc;

pub(crate) use problem::Problems;

use crate::engine::registry::DynStage;
use crate::engine::stage::Resources;

/// A validated pipeline: its instances in dependency order (every input precedes its
/// consumer).
pub struct Pipeline {
    /// The file as given on the command line.
    pub file: PathBuf,
    /// The folder holding it (commands and paths in params resolve against it), absolute.
    pub dir: PathBuf,
    /// The project folder: the nearest folder at or above `dir` with `pipe.toml`, a
    /// `cache/` folder or `.git` (else `dir`). Deps never leave it, and `{pipeline_dir}`
    /// joins keys relative to it.
    pub root: PathBuf,
    /// What is worth saying about the file but does not stop it (undeclared reads).
    pub warnings: Vec<Problem>,
    /// The file's stem, e.g. `pendulum` for `pipelines/pendulum.yaml`.
    pub name: String,
    /// Stages in dependency order.
    pub stages: Vec<StageDef>,
    /// Instances in dependency order.
    pub instances: Vec<Instance>,
}

/// One stage of the file (before sweeps expand it).
#[derive(Clone, Debug)]
pub struct StageDef {
    /// The YAML key.
    pub id: String,
    /// Its kind.
    pub kind: String,
    /// Whether its outputs are copied under `reports/` after a successful run.
    pub publish: bool,
    /// Where it is declared.
    pub loc: Loc,
    /// Indices of its instances in [`Pipeline::instances`].
    pub instances: Vec<usize>,
    /// What a cluster scheduler is told for its instances (its `slurm:` over the file's).
    pub slurm: SlurmBlock,
}

/// One schedulable unit: a stage with one set of matrix values.
pub struct Instance {
    /// `train[alpha=0.2,lambda=1]`, or the stage id when it has no matrix values.
    pub name: String,
    /// Index into [`Pipeline::stages`].
    pub stage: usize,
    /// Its kind.
    pub kind: String,
    /// The kind's code version.
    pub version: u32,
    /// Its matrix values, own and inherited.
    pub axes: BTreeMap<String, serde_json::Value>,
    /// The fully resolved params (what is hashed).
    pub params: serde_json::Value,
    /// What it reserves from the scheduler.
    pub resources: Resources,
    /// Input name → the instances bound to it.
    pub inputs: BTreeMap<String, Binding>,
    /// Its `deps:`, resolved and hashed.
    pub file_deps: Vec<Arc<crate::engine::deps::Dep>>,
    pub(crate) stage_impl: Arc<dyn DynStage>,
}

impl Instance {
    /// Every instance this one reads, without repeats.
    pub fn deps(&self) -> Vec<usize> {
        let mut deps: Vec<usize> = self
            .inputs
            .values()
            .flat_map(|b| b.instances.iter().copied())
            .collect();
        deps.sort_unstable();
        deps.dedup();
        deps
    }
}

/// The instances bound to one input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Binding {
    /// Whether the input gathers (a list) rather than takes one result.
    pub many: bool,
    /// Indices into [`Pipeline::instances`], ordered by their matrix values.
    pub instances: Vec<usize>,
}

impl Pipeline {
    /// The pipeline's folder relative to the project folder (`.` when they are one), as
    /// `{pipeline_dir}` joins a key.
    pub fn dir_in_project(&self) -> String {
        match self.dir.strip_prefix(&self.root) {
            Ok(rel) if !rel.as_os_str().is_empty() => rel.display().to_string(),
            _ => ".".to_string(),
        }
    }

    /// The instance called `name`.
    pub fn instance(&self, name: &str) -> Option<usize> {
        self.instances.iter().position(|i| i.name == name)
    }

    /// Every instance that (transitively) reads instance `root`, in dependency order.
    pub fn descendants(&self, root: usize) -> Vec<usize> {
        let mut hit = vec![false; self.instances.len()];
        hit[root] = true;
        let mut out = Vec::new();
        for (i, inst) in self.instances.iter().enumerate().skip(root + 1) {
            if inst.deps().iter().any(|&d| hit[d]) {
                hit[i] = true;
                out.push(i);
            }
        }
        out
    }
}

/// A pipeline file that could not be read or is not valid.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The file could not be read.
    #[error("failed to read pipeline `{}`", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file has mistakes; every one found is listed.
    #[error("{}", Problems { file: &file.display().to_string(), problems, severity: "error" })]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Every problem, in file order.
        problems: Vec<Problem>,
    },
}
