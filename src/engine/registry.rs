//! The [`StageRegistry`]: `kind:` name → how to build a stage from its params.
//!
//! The registry is a value passed in, not a global: the binary fills it with
//! `stages::register_all`, tests with toy kinds. Stage authors only see [`Stage`]; the
//! engine works with the object-safe [`DynStage`] the registry wraps them in.

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::engine::field_names::field_names;
use crate::engine::stage::{
    ContextValue, InputDecl, Mention, ParamIssue, Resources, Run, RunsIn, Stage, StageContext,
};

/// A stage instance as the engine sees it: its params fixed, its kind erased.
pub trait DynStage: Send + Sync {
    /// The resolved params as JSON (what is hashed).
    fn params_json(&self) -> serde_json::Value;
    /// The stage's own resource wish (before a pipeline's `resources:` override).
    fn resources(&self) -> Resources;
    /// The context values that join its key ([`Stage::key_context`]).
    fn key_context(&self) -> Vec<ContextValue>;
    /// What its params name ([`Stage::mentions`]).
    fn mentions(&self) -> Vec<Mention>;
    /// Optional inputs its params need ([`Stage::required_inputs`]).
    fn required_inputs(&self) -> Vec<(&'static str, String)>;
    /// Where it runs: here, or in a worker process.
    fn runs_in(&self) -> RunsIn;
    /// Runs it in this process (an error for a kind whose run lives in a worker).
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()>;
}

/// A kind whose run is its [`Run`] impl.
struct InProcess<S>(S);

/// A kind declared here whose run lives in `pipe-worker`.
struct InWorker<S>(S);

/// A kind declared by the library and run by a body the worker binary registered.
struct WithBody<S: Stage> {
    stage: S,
    body: Body<S>,
}

/// The run of a kind declared without one ([`StageRegistry::register_body`]).
pub type Body<S> = fn(&S, &mut StageContext<'_>) -> anyhow::Result<()>;

fn params_json<S: Stage>(stage: &S) -> serde_json::Value {
    serde_json::to_value(stage).expect("params serialize to JSON")
}

macro_rules! declared_parts {
    ($field:tt) => {
        fn params_json(&self) -> serde_json::Value {
            params_json(&self.$field)
        }

        fn resources(&self) -> Resources {
            Stage::resources(&self.$field)
        }

        fn key_context(&self) -> Vec<ContextValue> {
            Stage::key_context(&self.$field)
        }

        fn mentions(&self) -> Vec<Mention> {
            Stage::mentions(&self.$field)
        }

        fn required_inputs(&self) -> Vec<(&'static str, String)> {
            Stage::required_inputs(&self.$field)
        }
    };
}

impl<S: Run> DynStage for InProcess<S> {
    declared_parts!(0);

    fn runs_in(&self) -> RunsIn {
        RunsIn::Process
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        Run::run(&self.0, ctx)
    }
}

impl<S: Stage> DynStage for InWorker<S> {
    declared_parts!(0);

    fn runs_in(&self) -> RunsIn {
        RunsIn::Worker
    }

    fn run(&self, _ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        anyhow::bail!(
            "stage kind `{}` needs libtorch and runs in a `pipe-worker` process, not in this one",
            S::KIND
        )
    }
}

impl<S: Stage> DynStage for WithBody<S> {
    declared_parts!(stage);

    fn runs_in(&self) -> RunsIn {
        RunsIn::Process
    }

    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        (self.body)(&self.stage, ctx)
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
    /// Where its instances run.
    pub runs_in: RunsIn,
    /// The JSON Schema of its params (types, defaults, which are required, the doc
    /// comments), made when asked for: `pipe stages KIND`, and a params block that failed.
    pub schema: fn() -> serde_json::Value,
    /// What an instance reserves unless its params say otherwise.
    pub resources: Resources,
    build: Builder,
}

type Builder =
    Arc<dyn Fn(serde_json::Value) -> Result<Arc<dyn DynStage>, ParamsError> + Send + Sync>;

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

fn schema_of<S: Stage>() -> serde_json::Value {
    schemars::schema_for!(S).to_value()
}

/// Deserializes and validates `S`'s params.
fn parse<S: Stage>(params: serde_json::Value) -> Result<S, ParamsError> {
    // The names given, kept for the error path (deserializing consumes the params).
    let given: Option<Vec<String>> = params.as_object().map(|m| m.keys().cloned().collect());
    let stage: S = match serde_path_to_error::deserialize(params) {
        Ok(stage) => stage,
        Err(e) => {
            // Every missing and unknown field of the block at once, not serde's first.
            let fields = given.map_or_else(Vec::new, |g| field_issues(&schema_of::<S>(), &g));
            if !fields.is_empty() {
                return Err(ParamsError::Values(fields));
            }
            return Err(ParamsError::Shape {
                path: match e.path().to_string() {
                    p if p == "." => String::new(),
                    p => p,
                },
                message: e.into_inner().to_string(),
            });
        }
    };
    let issues = stage.validate();
    if issues.is_empty() {
        Ok(stage)
    } else {
        Err(ParamsError::Values(issues))
    }
}

/// The fields `schema` requires that `given` lacks, and those given that it does not know.
fn field_issues(schema: &serde_json::Value, given: &[String]) -> Vec<ParamIssue> {
    let known: Vec<&str> = schema["properties"]
        .as_object()
        .map(|p| p.keys().map(String::as_str).collect())
        .unwrap_or_default();
    let mut issues: Vec<ParamIssue> = schema["required"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(serde_json::Value::as_str)
        .filter(|r| !given.iter().any(|g| g == r))
        .map(|r| ParamIssue::new("", format!("missing required param `{r}`")))
        .collect();
    let expected = known
        .iter()
        .map(|k| format!("`{k}`"))
        .collect::<Vec<_>>()
        .join(", ");
    issues.extend(
        given
            .iter()
            .filter(|g| !known.contains(&g.as_str()))
            .map(|g| {
                let guess = crate::engine::did_you_mean::did_you_mean(g, known.iter().copied())
                    .map_or_else(String::new, |d| format!(" ({d})"));
                ParamIssue::new(
                    g.clone(),
                    format!("unknown field `{g}`{guess}, expected one of {expected}"),
                )
            }),
    );
    issues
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

    /// Adds kind `S`, run in this process.
    ///
    /// # Panics
    /// If a kind of that name is already registered: two kinds must never share a name.
    pub fn register<S: Run>(&mut self) {
        self.insert::<S>(
            RunsIn::Process,
            Arc::new(|p| Ok(Arc::new(InProcess(parse::<S>(p)?)))),
        );
    }

    /// Adds kind `S`, whose instances run in a `pipe-worker` process (kinds that need
    /// libtorch): this process plans, keys and schedules them but never runs them.
    ///
    /// # Panics
    /// If a kind of that name is already registered.
    pub fn register_worker<S: Stage>(&mut self) {
        self.insert::<S>(
            RunsIn::Worker,
            Arc::new(|p| Ok(Arc::new(InWorker(parse::<S>(p)?)))),
        );
    }

    /// Gives worker kind `S` its run, in the process that executes it (`pipe-worker`).
    ///
    /// # Panics
    /// If `S` was not registered with [`register_worker`](Self::register_worker): a worker
    /// runs exactly the kinds the planner declared.
    pub fn register_body<S: Stage>(&mut self, body: Body<S>) {
        let known = self.kinds.remove(S::KIND);
        assert!(
            known.is_some_and(|k| k.runs_in == RunsIn::Worker),
            "stage kind `{}` is not a declared worker kind",
            S::KIND
        );
        self.insert::<S>(
            RunsIn::Process,
            Arc::new(move |p| {
                Ok(Arc::new(WithBody {
                    stage: parse::<S>(p)?,
                    body,
                }))
            }),
        );
    }

    fn insert<S: Stage>(&mut self, runs_in: RunsIn, build: Builder) {
        let info = KindInfo {
            kind: S::KIND,
            version: S::VERSION,
            doc: S::DOC,
            inputs: S::INPUTS,
            any_inputs: S::ANY_INPUTS,
            publish: S::PUBLISH,
            fields: field_names::<S>(),
            runs_in,
            schema: schema_of::<S>,
            resources: S::RESOURCES,
            build,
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
