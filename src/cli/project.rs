//! Where things are: the cache a command uses and the `reports/` folder beside it, and
//! loading the pipeline a command names.

use std::path::{Path, PathBuf};

use crate::cli::err_line;
use crate::cli::error::CliError;
use clap::Args;

use crate::engine::deps::DepStamps;
use crate::engine::pipeline::Problems;
use crate::engine::store::{Experiment, JournalName, valid_experiment_name};
use crate::engine::{
    DEFAULT_MAX_INSTANCES, LoadOptions, LocalStore, Override, Pipeline, Plan, ReadOnly, load_with,
    plan,
};
use crate::stages::registry;

/// The cache folder, always as an absolute path (stage commands run in the pipeline's
/// folder, so a relative `{out}` would point elsewhere): `--cache`/`PIPE_CACHE` if given;
/// else the nearest `cache/` folder in `start` or above it; else `./cache`.
pub(crate) fn cache_dir(explicit: Option<&Path>, start: &Path) -> PathBuf {
    let absolute = |p: &Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir().map_or_else(|_| p.to_path_buf(), |cwd| cwd.join(p))
        }
    };
    if let Some(p) = explicit {
        return absolute(p);
    }
    let start = std::fs::canonicalize(start).unwrap_or_else(|_| start.to_path_buf());
    let mut dir = Some(start.as_path());
    while let Some(d) = dir {
        if d.join("cache").is_dir() {
            return d.join("cache");
        }
        dir = d.parent();
    }
    absolute(Path::new("cache"))
}

/// A command's pipeline, store and reports folder, and the experiment it is (if any).
pub(crate) struct Project {
    pub(crate) pipeline: Pipeline,
    pub(crate) store: LocalStore,
    pub(crate) reports: PathBuf,
    pub(crate) experiment: Option<Experiment>,
}

/// Which variant of a pipeline a command is about: the file as written, or an experiment —
/// the file with `--set` overrides, named by `--name` (else by the overrides themselves).
/// An experiment's runs keep their own journal and reports (`reports/<pipeline>@<name>/`),
/// so neither `why`, estimates nor `gc` mix it up with the file's own.
#[derive(Clone, Debug, Default, Args)]
pub(crate) struct Variant {
    /// Override a param: `--set stage.param=value` (repeatable); the run is then an
    /// experiment, apart from the file's own runs.
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    pub(crate) sets: Vec<String>,
    /// Name the experiment (letters, digits, `.`, `_`, `-`; default with `--set`: `set-`
    /// and the start of the overrides' digest). Without `--set`: the file as written, under
    /// that name.
    #[arg(long = "name", value_name = "NAME")]
    pub(crate) name: Option<String>,
}

impl Variant {
    /// The experiment these flags make, `None` for the file as written.
    pub(crate) fn experiment(&self) -> Result<Option<Experiment>, CliError> {
        let name = match (&self.name, self.sets.is_empty()) {
            (None, true) => return Ok(None),
            (Some(n), _) => n.clone(),
            (None, false) => {
                let digest = crate::engine::Digest::of(self.sets.join("\n").as_bytes());
                format!("set-{}", &digest.to_hex()[..8])
            }
        };
        if !valid_experiment_name(&name) {
            return Err(CliError::Usage(format!(
                "`{name}` cannot name an experiment: 1 to 64 letters, digits, `.`, `_` or `-`, starting with a letter or digit"
            )));
        }
        Ok(Some(Experiment {
            name,
            overrides: self.sets.clone(),
        }))
    }
}

impl Project {
    /// What a run would do now, with reasons against the pipeline's last run (read-only).
    pub(crate) fn plan(&self) -> Result<Plan, CliError> {
        self.plan_with(&|_| None)
    }

    /// [`plan`](Self::plan), with what the shared cache holds (`elsewhere`) marked as pulled.
    pub(crate) fn plan_with(
        &self,
        elsewhere: &dyn Fn(&crate::engine::Fingerprint) -> Option<crate::engine::Elsewhere>,
    ) -> Result<Plan, CliError> {
        // An experiment that has not run yet is compared with the file's own last run, the
        // one it departs from.
        let journal = match self.store.journal(&self.journal_name())? {
            None if self.experiment.is_some() => self
                .store
                .journal(&crate::backends::journal_name(&self.pipeline, None))?,
            j => j,
        };
        Ok(plan(
            &self.pipeline,
            &ReadOnly(self.store.clone()),
            journal.as_ref(),
            elsewhere,
        )?)
    }
}

impl Project {
    /// The journal of this project's variant.
    pub(crate) fn journal_name(&self) -> JournalName {
        crate::backends::journal_name(&self.pipeline, self.experiment.as_ref())
    }

    /// Where its variant's reports are published.
    pub(crate) fn reports_of(&self) -> PathBuf {
        self.reports.join(crate::backends::reports_folder(
            &self.pipeline,
            self.experiment.as_ref(),
        ))
    }
}

/// Loads `file` (as `variant` makes it) and opens its cache.
pub(crate) fn open(
    file: &Path,
    cache: Option<&Path>,
    variant: &Variant,
) -> Result<Project, CliError> {
    open_with(file, cache, variant, false)
}

/// [`open`], with undeclared reads as errors when `strict_deps`. The file's warnings are
/// printed once, here.
pub(crate) fn open_with(
    file: &Path,
    cache: Option<&Path>,
    variant: &Variant,
    strict_deps: bool,
) -> Result<Project, CliError> {
    let experiment = variant.experiment()?;
    let sets = &variant.sets;
    // The pin joins the keys of libtorch kinds: every command computes them alike.
    let asked = crate::engine::isa_pin::requested().map_err(CliError::Usage)?;
    if crate::engine::isa_pin::effective().map_err(CliError::Usage)? != asked {
        err_line(&format!(
            "warning: {}",
            crate::engine::isa_pin::FALLBACK_NOTICE
        ));
    }
    let overrides = sets
        .iter()
        .map(|s| Override::parse(s).map_err(CliError::Usage))
        .collect::<Result<Vec<_>, _>>()?;
    let max_instances = match std::env::var("PIPE_MAX_INSTANCES") {
        Ok(v) => v.parse().map_err(|_| {
            CliError::Usage(format!(
                "PIPE_MAX_INSTANCES=`{v}` is not a count of instances"
            ))
        })?,
        Err(_) => DEFAULT_MAX_INSTANCES,
    };
    let start = file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let dir = cache_dir(cache, start);
    // The pipeline is checked before the cache is opened: a bad file is exit 3 whatever
    // the state of the cache.
    let stamps = DepStamps::of_cache(&dir.join("v1"));
    let options = LoadOptions {
        max_instances,
        stamps: Some(&stamps),
        strict_deps,
    };
    let pipeline = load_with(file, &registry(), &overrides, &options)?;
    if !pipeline.warnings.is_empty() {
        let warnings = Problems {
            file: &file.display().to_string(),
            problems: &pipeline.warnings,
            severity: "warning",
        };
        err_line(&warnings.to_string());
    }
    let store = LocalStore::open(&dir)?;
    let root = std::fs::canonicalize(&dir)
        .ok()
        .and_then(|d| d.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."));
    Ok(Project {
        pipeline,
        store,
        reports: root.join("reports"),
        experiment,
    })
}

/// Opens the cache for commands that take no pipeline.
pub(crate) fn open_store(cache: Option<&Path>) -> Result<LocalStore, CliError> {
    Ok(LocalStore::open(&cache_dir(cache, Path::new(".")))?)
}
