//! Where things are: the cache a command uses and the `reports/` folder beside it, and
//! loading the pipeline a command names.

use std::path::{Path, PathBuf};

use crate::cli::error::CliError;
use crate::engine::{LocalStore, Override, Pipeline, Plan, ReadOnly, load, plan};
use crate::stages::registry;

/// The cache folder: `--cache`/`PIPE_CACHE` if given; else the nearest `cache/` folder in
/// `start` or above it; else `./cache`.
pub(crate) fn cache_dir(explicit: Option<&Path>, start: &Path) -> PathBuf {
    if let Some(p) = explicit {
        return p.to_path_buf();
    }
    let start = std::fs::canonicalize(start).unwrap_or_else(|_| start.to_path_buf());
    let mut dir = Some(start.as_path());
    while let Some(d) = dir {
        if d.join("cache").is_dir() {
            return d.join("cache");
        }
        dir = d.parent();
    }
    PathBuf::from("cache")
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
        let journal = self.store.journal(&self.pipeline.file)?;
        Ok(plan(
            &self.pipeline,
            &ReadOnly(self.store.clone()),
            journal.as_ref(),
        )?)
    }
}

/// Loads `file` (with `--set` overrides) and opens its cache.
pub(crate) fn open(
    file: &Path,
    cache: Option<&Path>,
    sets: &[String],
) -> Result<Project, CliError> {
    let overrides = sets
        .iter()
        .map(|s| Override::parse(s).map_err(CliError::Usage))
        .collect::<Result<Vec<_>, _>>()?;
    let pipeline = load(file, &registry(), &overrides)?;
    let start = file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let dir = cache_dir(cache, start);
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
