//! The [`StageRegistry`]: `kind:` name → how to build a stage from its params.
//!
//! The registry is a value passed in, not a global: the binary fills it with
//! `stages::register_all`, tests with toy kinds. Stage authors only see [`Stage`]; the
//! engine works with the object-safe [`DynStage`] that a blanket impl provides.

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::engine::field_names::field_names;
use crate::engine::stage::{ContextValue, InputDecl, ParamIssue, Resources, Stage, StageContext};

/// A stage instance as the engine sees it: its params fixed, its kind erased.
pub trait DynStage: Send + Sync {
    /// The resolved params as JSON (what is hashed).
    fn params_json(&self) -> serde_json::Value;
    /// The stage's own resource wish (before a pipeline's `resources:` override).
    fn resources(&self) -> Resources;
    /// The context values that join its key ([`Stage::key_context`]).
    fn key_context(&self) -> Vec<ContextValue>;
    /// Runs it.
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()>;
}

impl<S: Stage> DynStage for S {
    fn params_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("params serialize to JSON")
    }

    fn resources(&self) -> Resources {
        Stage::resources(self)
    }

    fn key_context(&self) -> Vec<ContextValue> {
        Stage::key_context(self)
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        Stage::run(self, ctx)
    }
}

/// Why params did not build a stage.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParamsError {
    /// The params do not fit the kind's params struct (unknown field, wrong type, missing).
    Shape {
        /// Dotted path below `params` (empty for the block itself).
        path: String,
        /// serde's message.
        message: String,
    },
    /// They fit, but some values are out of range.
    Values(Vec<ParamIssue>),
}

/// Everything the engine knows about one kind.
#[derive(Clone)]
pub struct KindInfo {
    /// The `kind:` name.
    pub kind: &'static str,
    /// Its code version (part of every fingerprint).
    pub version: u32,
    /// One line of documentation.
    pub doc: &'static str,
    /// Declared inputs.
    pub inputs: &'static [InputDecl],
    /// Whether it takes any inputs a pipeline binds.
    pub any_inputs: bool,
    /// Whether its outputs are published under `reports/`.
    pub publish: bool,
    /// Top-level param names.
    pub fields: Vec<&'static str>,
    build: fn(serde_json::Value) -> Result<Arc<dyn DynStage>, ParamsError>,
}

impl KindInfo {
    /// Builds a stage from params (deserialize, then validate).
    pub fn build(&self, params: serde_json::Value) -> Result<Arc<dyn DynStage>, ParamsError> {
        (self.build)(params)
    }

    /// The declared input called `name`.
    pub fn input(&self, name: &str) -> Option<&InputDecl> {
        self.inputs.iter().find(|i| i.name == name)
    }
}

fn build<S: Stage>(params: serde_json::Value) -> Result<Arc<dyn DynStage>, ParamsError> {
    let stage: S = serde_path_to_error::deserialize(params).map_err(|e| ParamsError::Shape {
        path: match e.path().to_string() {
            p if p == "." => String::new(),
            p => p,
        },
        message: e.into_inner().to_string(),
    })?;
    let issues = stage.validate();
    if issues.is_empty() {
        Ok(Arc::new(stage))
    } else {
        Err(ParamsError::Values(issues))
    }
}

/// The known kinds.
#[derive(Clone, Default)]
pub struct StageRegistry {
    kinds: BTreeMap<&'static str, KindInfo>,
}

impl StageRegistry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds kind `S`.
    ///
    /// # Panics
    /// If a kind of that name is already registered: two kinds must never share a name.
    pub fn register<S: Stage>(&mut self) {
        let info = KindInfo {
            kind: S::KIND,
            version: S::VERSION,
            doc: S::DOC,
            inputs: S::INPUTS,
            any_inputs: S::ANY_INPUTS,
            publish: S::PUBLISH,
            fields: field_names::<S>(),
            build: build::<S>,
        };
        let previous = self.kinds.insert(S::KIND, info);
        assert!(
            previous.is_none(),
            "stage kind `{}` registered twice",
            S::KIND
        );
    }

    /// The kind called `name`.
    pub fn get(&self, name: &str) -> Option<&KindInfo> {
        self.kinds.get(name)
    }

    /// Every kind, by name.
    pub fn kinds(&self) -> impl Iterator<Item = &KindInfo> {
        self.kinds.values()
    }
}
