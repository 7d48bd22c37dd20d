//! The seam between the engine and the domain: the [`Stage`] trait stage authors implement,
//! and the [`StageContext`] through which a running stage reads its inputs, writes its
//! outputs and reports progress.
//!
//! A stage never touches the store, the terminal or another stage's files: it reads the
//! folders `ctx.input(..)` hands it and writes under `ctx.out_dir()`. The engine publishes
//! what it wrote only if `run` returns `Ok`.
//!
//! [`Stage`] declares a kind (its params, inputs, version); [`Run`] is how it runs inside
//! the process that planned it. Kinds that need libtorch implement only [`Stage`] here:
//! their `run` lives in the `pipe-worker` binary, which registers it with
//! [`StageRegistry::register_body`](crate::engine::StageRegistry::register_body), and the
//! engine hands their instances to that worker.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A kind of work a pipeline can schedule, such as `risk.solve` or `command`.
///
/// The implementing type *is* the parameter block: the engine deserializes a stage's
/// `params:` (unknown fields are errors, so mark the struct `deny_unknown_fields`) into
/// `Self` and hashes `Self`'s serialization into the fingerprint. So everything that changes
/// the outputs must be a field, or a bump of `VERSION`: never the environment, the clock or
/// an unseeded RNG.
pub trait Stage:
    Serialize + DeserializeOwned + schemars::JsonSchema + Send + Sync + 'static
{
    /// The `kind:` name used in pipeline files: `<area>.<file>`.
    const KIND: &'static str;
    /// Bump when the code changes what this stage writes for the same params and inputs.
    const VERSION: u32;
    /// One line for `pipe stages`.
    const DOC: &'static str;
    /// The inputs this kind reads; pipeline files bind each under `inputs:`.
    const INPUTS: &'static [InputDecl] = &[];
    /// Kinds such as `command` take whatever inputs a pipeline binds.
    const ANY_INPUTS: bool = false;
    /// Report kinds set this: their outputs are copied under `reports/` after a run.
    const PUBLISH: bool = false;

    /// Checks param values beyond their types (ranges, ordering, finiteness). Each issue
    /// names the param's path, e.g. `grid.theta`.
    fn validate(&self) -> Vec<ParamIssue> {
        Vec::new()
    }

    /// What an instance reserves unless its params say otherwise (`pipe stages KIND`
    /// shows it).
    const RESOURCES: Resources = Resources::DEFAULT;

    /// Thread slots and exclusive resources this stage needs; a pipeline's `resources:`
    /// block overrides it.
    fn resources(&self) -> Resources {
        Self::RESOURCES
    }

    /// The values of its context beyond params and inputs that change what this stage
    /// computes, so that they join its key: `instance` (its instance name), `pipeline_dir`
    /// (the pipeline file's folder, relative to the project folder). Stages of the project's own kinds read
    /// neither; a `command` does when its arguments name them.
    fn key_context(&self) -> Vec<ContextValue> {
        Vec::new()
    }

    /// The inputs, deps and files its params name, checked when the pipeline is loaded.
    fn mentions(&self) -> Vec<Mention> {
        Vec::new()
    }

    /// Optional inputs that these params need bound, each with why (`lambda` > 0 needs
    /// risk labels): checked when the pipeline is loaded, not hours later at run time.
    fn required_inputs(&self) -> Vec<(&'static str, String)> {
        Vec::new()
    }
}

/// Something a stage's params refer to by name or path, for the loader to check against
/// the pipeline ([`Stage::mentions`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mention {
    /// The param it is in, e.g. `argv[2]`.
    pub param: String,
    /// What it names.
    pub what: Mentioned,
}

/// What a [`Mention`] names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Mentioned {
    /// An input, by name (`{inputs.NAME}`): it must be bound.
    Input(String),
    /// A dep, by name (`{deps.NAME}`): it must be declared.
    Dep(String),
    /// Text that may be a file the stage reads, relative to the pipeline's folder
    /// (`train.py` in `python3 train.py`): when it is one, it should be a dep.
    Path(String),
}

/// How a [`Stage`] runs in this process.
pub trait Run: Stage {
    /// Reads `ctx.input(..)`, writes under `ctx.out_dir()`.
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()>;
}

/// Where a kind's instances run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunsIn {
    /// In the process that schedules them.
    Process,
    /// In a `pipe-worker` process (kinds that need libtorch): the scheduling process never
    /// loads it.
    Worker,
}

/// A value of a stage's context that can join its key ([`Stage::key_context`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContextValue {
    /// The instance's name (it carries the stage id, which keys otherwise never hold).
    Instance,
    /// The folder of the pipeline file, relative to the project folder.
    PipelineDir,
}

/// One input a kind declares.
#[derive(Clone, Copy, Debug)]
pub struct InputDecl {
    /// The name bound under `inputs:`.
    pub name: &'static str,
    /// `true` when the stage gathers every instance of the bound stage (an aggregating
    /// input); `false` when it takes exactly one and fans out with a matrixed upstream.
    pub many: bool,
    /// `true` when a pipeline may leave it unbound.
    pub optional: bool,
    /// One line for `pipe stages`.
    pub doc: &'static str,
    /// The kinds whose results it reads (empty: any); binding another is refused when
    /// the pipeline is loaded.
    pub kinds: &'static [&'static str],
}

impl InputDecl {
    /// A required input bound to exactly one upstream result.
    pub const fn one(name: &'static str, doc: &'static str) -> InputDecl {
        InputDecl {
            name,
            many: false,
            optional: false,
            doc,
            kinds: &[],
        }
    }

    /// A required input gathering every instance of the bound stage.
    pub const fn many(name: &'static str, doc: &'static str) -> InputDecl {
        InputDecl {
            many: true,
            ..InputDecl::one(name, doc)
        }
    }

    /// The same input, reading only results of `kinds`.
    pub const fn from(self, kinds: &'static [&'static str]) -> InputDecl {
        InputDecl { kinds, ..self }
    }

    /// The same input, allowed to stay unbound.
    pub const fn optional(self) -> InputDecl {
        InputDecl {
            optional: true,
            ..self
        }
    }
}

/// A param value that fits its type but not its meaning.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamIssue {
    /// Dotted path below `params`, e.g. `alpha` or `grid.theta`.
    pub path: String,
    /// What is wrong, e.g. "must be in [-1, 1], got 1.5".
    pub message: String,
}

impl ParamIssue {
    /// An issue with the param at `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        ParamIssue {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// What a stage instance reserves from the scheduler.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Resources {
    /// CPU slots (of `--jobs`); a stage that needs more than `--jobs` gets all of them.
    pub threads: usize,
    /// Whether it needs the one `gpu` slot.
    pub gpu: bool,
    /// Memory to ask a cluster for, in MiB (`--mem`; a local run does not limit it).
    pub memory_mb: Option<u64>,
    /// Wall time to ask a cluster for, in seconds (`--time`; a local run does not limit it).
    pub time_s: Option<u64>,
}

impl Resources {
    /// One thread slot, no GPU, no cluster wishes.
    pub const DEFAULT: Resources = Resources {
        threads: 1,
        gpu: false,
        memory_mb: None,
        time_s: None,
    };
}

impl Default for Resources {
    fn default() -> Self {
        Resources::DEFAULT
    }
}

/// One upstream result a stage reads: a read-only folder of files.
#[derive(Clone, Debug)]
pub struct InputArtifact {
    /// The upstream instance's name, e.g. `train[alpha=0.2]`.
    pub instance: String,
    /// Its matrix values.
    pub axes: BTreeMap<String, serde_json::Value>,
    /// Its fingerprint (hex): `pipe show` takes it, and reports cite it.
    pub fingerprint: String,
    /// The folder holding its outputs. Never write into it.
    pub dir: PathBuf,
}

/// Everything a running stage may touch.
pub struct StageContext<'a> {
    pub(crate) instance: &'a str,
    pub(crate) axes: &'a BTreeMap<String, serde_json::Value>,
    pub(crate) inputs: &'a BTreeMap<String, Vec<InputArtifact>>,
    pub(crate) out_dir: &'a Path,
    pub(crate) pipeline_dir: &'a Path,
    pub(crate) deps: &'a BTreeMap<String, Vec<String>>,
    pub(crate) threads: usize,
    pub(crate) log: &'a mut File,
    pub(crate) progress: &'a (dyn Fn(u64, u64) + Sync),
}

impl StageContext<'_> {
    /// The instance's name, e.g. `train[alpha=0.2]`.
    pub fn instance(&self) -> &str {
        self.instance
    }

    /// The instance's matrix values (its own and those it inherited from upstream).
    pub fn axes(&self) -> &BTreeMap<String, serde_json::Value> {
        self.axes
    }

    /// The folder of the single upstream result bound to `name`.
    pub fn input(&self, name: &str) -> anyhow::Result<&Path> {
        Ok(&self.input_artifact(name)?.dir)
    }

    /// The single upstream result bound to `name`: its folder, instance and fingerprint.
    pub fn input_artifact(&self, name: &str) -> anyhow::Result<&InputArtifact> {
        match self.inputs(name)? {
            [one] => Ok(one),
            many => bail!("input `{name}` holds {} results, expected one", many.len()),
        }
    }

    /// The single upstream result bound to `name`, or `None` when the pipeline left this
    /// optional input unbound.
    pub fn optional_input_artifact(&self, name: &str) -> anyhow::Result<Option<&InputArtifact>> {
        if self.inputs.contains_key(name) {
            self.input_artifact(name).map(Some)
        } else {
            Ok(None)
        }
    }

    /// The folder of the single upstream result bound to `name`, or `None` when the
    /// pipeline left this optional input unbound.
    pub fn optional_input(&self, name: &str) -> anyhow::Result<Option<&Path>> {
        if self.inputs.contains_key(name) {
            self.input(name).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Every upstream result bound to `name` (one for a plain input, all gathered instances,
    /// ordered by their matrix values, for a gathering one).
    pub fn inputs(&self, name: &str) -> anyhow::Result<&[InputArtifact]> {
        self.inputs
            .get(name)
            .map(Vec::as_slice)
            .with_context(|| format!("stage has no input named `{name}`"))
    }

    /// Names of the bound inputs.
    pub fn input_names(&self) -> impl Iterator<Item = &str> {
        self.inputs.keys().map(String::as_str)
    }

    /// Where the stage writes its outputs. Everything under it is published.
    pub fn out_dir(&self) -> &Path {
        self.out_dir
    }

    /// The folder of the pipeline file, for stages that resolve paths relative to it.
    pub fn pipeline_dir(&self) -> &Path {
        self.pipeline_dir
    }

    /// What the dep called `name` stands for: paths relative to the pipeline's folder (the
    /// file, the folder, or each file a glob matched).
    pub fn dep(&self, name: &str) -> anyhow::Result<&[String]> {
        self.deps
            .get(name)
            .map(Vec::as_slice)
            .with_context(|| format!("stage has no dep named `{name}`"))
    }

    /// The thread slots this instance holds: size thread pools (and libtorch) with it.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `f` on a rayon pool of exactly this instance's thread slots, so the parallel
    /// kernels inside it use what the scheduler reserved and no more.
    pub fn parallel<T: Send>(&self, f: impl FnOnce() -> T + Send) -> anyhow::Result<T> {
        Ok(self.pool()?.install(f))
    }

    /// A rayon pool of exactly this instance's thread slots, for work that must hand it
    /// around (state that is not `Send` stays outside the pool's closures).
    pub fn pool(&self) -> anyhow::Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads)
            .build()
            .context("failed to start the stage's threads")
    }

    /// Reports progress (e.g. epochs done of total) to whoever is watching.
    pub fn progress(&self, done: u64, total: u64) {
        (self.progress)(done, total);
    }

    /// Appends a line to the instance's log, kept in the store beside its outputs.
    pub fn log(&mut self, line: &str) -> anyhow::Result<()> {
        writeln!(self.log, "{line}").context("failed to write the stage log")
    }

    /// The log file itself, for stages that stream a child process into it.
    pub fn log_file(&self) -> anyhow::Result<File> {
        self.log.try_clone().context("failed to open the stage log")
    }
}
