//! The lines between a planner and a `pipe-worker`: one JSON [`Request`] per instance on the
//! worker's stdin, JSON [`Reply`] lines back on its protocol stream.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::engine::fingerprint::{Fingerprint, KeyComponents};

/// One instance to execute.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Request {
    /// The instance's name, e.g. `train[alpha=0.2]`.
    pub instance: String,
    /// Its matrix values.
    pub axes: BTreeMap<String, serde_json::Value>,
    /// Its key: kind, version, params, input digests. The worker recomputes the fingerprint
    /// from it, so what it commits is keyed by exactly what it ran.
    pub key: KeyComponents,
    /// Input name → the results bound to it, looked up in the cache by fingerprint.
    pub inputs: BTreeMap<String, Vec<InputRef>>,
    /// Thread slots it holds.
    pub threads: usize,
    /// The folder of the pipeline file.
    pub pipeline_dir: PathBuf,
    /// Its deps.
    #[serde(default)]
    pub deps: crate::engine::deps::DepRun,
}

/// One upstream result of a [`Request`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputRef {
    /// The upstream instance's name.
    pub instance: String,
    /// Its matrix values.
    pub axes: BTreeMap<String, serde_json::Value>,
    /// Its fingerprint: the worker reads its record and manifest from the cache.
    pub fingerprint: Fingerprint,
}

/// What a worker says about the instance it was given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case", deny_unknown_fields)]
pub enum Reply {
    /// Its key is reserved and its stage started.
    Started,
    /// The stage reported progress.
    Progress {
        /// Units done.
        done: u64,
        /// Units in all.
        total: u64,
    },
    /// It ran and its result is committed to the cache.
    Ran {
        /// How long the stage ran.
        duration_s: f64,
    },
    /// Another process committed it first; the cache holds it.
    Cached,
    /// It failed; nothing was recorded.
    Failed {
        /// The error and its causes, one per line.
        message: String,
    },
}
