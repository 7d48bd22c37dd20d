//! Where things are: the cache a command uses and the `reports/` folder beside it, and
//! loading the pipeline a command names.

use std::path::{Path, PathBuf};

use crate::cli::err_line;
use crate::cli::error::CliError;
use crate::engine::deps::DepStamps;
use crate::engine::pipeline::Problems;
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

/// A command's pipeline, store and reports folder.
pub(crate) struct Project {
    pub(crate) pipeline: Pipeline,
    pub(crate) store: LocalStore,
    pub(crate) reports: PathBuf,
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
        let journal = self.store.journal(&self.pipeline.file)?;
        Ok(plan(
            &self.pipeline,
            &ReadOnly(self.store.clone()),
            journal.as_ref(),
            elsewhere,
        )?)
    }
}

/// Loads `file` (with `--set` overrides) and opens its cache.
pub(crate) fn open(
    file: &Path,
    cache: Option<&Path>,
    sets: &[String],
) -> Result<Project, CliError> {
    open_with(file, cache, sets, false)
}

/// [`open`], with undeclared reads as errors when `strict_deps`. The file's warnings are
/// printed once, here.
pub(crate) fn open_with(
    file: &Path,
    cache: Option<&Path>,
    sets: &[String],
    strict_deps: bool,
) -> Result<Project, CliError> {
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
    })
}

/// Opens the cache for commands that take no pipeline.
pub(crate) fn open_store(cache: Option<&Path>) -> Result<LocalStore, CliError> {
    Ok(LocalStore::open(&cache_dir(cache, Path::new(".")))?)
}
