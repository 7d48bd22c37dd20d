//! What a Slurm submission leaves in the cache, under `cache/v1/slurm/`:
//!
//! ```text
//! slurm/<run>/spec.json         the frozen keys its jobs resolve (spec.rs)
//! slurm/<run>/jobs.jsonl        one line per instance it waits on: index, name, job id, the
//!                               submission holding the job's spec, the template's digest
//! slurm/<run>/logs/<job>.log    each job's stdout and stderr (`123.log`, `123_4.log`)
//! slurm/latest/<pipeline-tag>   the pipeline's latest submission (`pipe status`, reruns)
//! ```
//!
//! Lines are appended as jobs are submitted, so a client killed mid-submission leaves every
//! job it submitted on record, and a rerun adopts them instead of submitting them again.

use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions};
use std::io::{BufRead as _, BufReader, Write as _};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::backends::slurm::queue::JobId;
use crate::backends::slurm::spec::Spec;
use crate::engine::fingerprint::{Digest, canonical_json};
use crate::engine::instance_key::KeyTemplate;
use crate::engine::store::{LocalStore, pipeline_tag};

/// One job a submission waits on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Submitted {
    /// The instance's index in the pipeline.
    pub(crate) index: usize,
    /// Its name.
    pub(crate) instance: String,
    /// Its Slurm job.
    pub(crate) job: JobId,
    /// The submission that submitted the job (and holds its spec and log).
    pub(crate) run: String,
    /// The digest of the key template it was submitted with.
    pub(crate) template: Digest,
}

/// The digest a [`Submitted`] line keeps of a template.
pub(crate) fn template_digest(t: &KeyTemplate) -> Digest {
    Digest::of(&canonical_json(t))
}

fn slurm_dir(store: &LocalStore) -> PathBuf {
    store.root().join("slurm")
}

/// One submission's folder.
pub(crate) struct RunDir {
    pub(crate) id: String,
    /// The digest of its `spec.json`.
    pub(crate) spec_digest: Digest,
    dir: PathBuf,
    jobs: File,
}

fn io(what: &str, path: &Path) -> impl FnOnce(std::io::Error) -> String {
    let m = format!("failed to {what} `{}`", path.display());
    move |e| format!("{m}: {e}")
}

impl RunDir {
    /// A new submission of `pipeline` with its spec written, recorded as the pipeline's latest.
    pub(crate) fn create(
        store: &LocalStore,
        pipeline: &Path,
        spec: &Spec,
    ) -> Result<RunDir, String> {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let id = format!("{secs}-{}", std::process::id());
        let dir = slurm_dir(store).join(&id);
        fs::create_dir_all(dir.join("logs")).map_err(io("create", &dir))?;
        let spec_path = dir.join("spec.json");
        let tmp = dir.join("spec.json.tmp");
        let bytes = serde_json::to_vec(spec).expect("specs serialize");
        let spec_digest = Digest::of(&bytes);
        fs::write(&tmp, &bytes)
            .and_then(|()| fs::rename(&tmp, &spec_path))
            .map_err(io("write", &spec_path))?;
        let jobs_path = dir.join("jobs.jsonl");
        let jobs = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&jobs_path)
            .map_err(io("create", &jobs_path))?;
        let latest = slurm_dir(store).join("latest");
        fs::create_dir_all(&latest).map_err(io("create", &latest))?;
        let pointer = latest.join(pipeline_tag(pipeline));
        let tmp = latest.join(format!("{}.tmp-{id}", pipeline_tag(pipeline)));
        fs::write(&tmp, &id)
            .and_then(|()| fs::rename(&tmp, &pointer))
            .map_err(io("write", &pointer))?;
        Ok(RunDir {
            id,
            spec_digest,
            dir,
            jobs,
        })
    }

    /// Records one job it waits on.
    pub(crate) fn record(&mut self, s: &Submitted) -> Result<(), String> {
        let mut line = serde_json::to_string(s).expect("lines serialize");
        line.push('\n');
        self.jobs
            .write_all(line.as_bytes())
            .map_err(io("append to", &self.dir.join("jobs.jsonl")))
    }
}

/// The spec file of submission `run`.
pub(crate) fn spec_path(store: &LocalStore, run: &str) -> PathBuf {
    slurm_dir(store).join(run).join("spec.json")
}

/// Where Slurm writes the logs of submission `run`'s jobs.
pub(crate) fn logs_dir(store: &LocalStore, run: &str) -> PathBuf {
    slurm_dir(store).join(run).join("logs")
}

/// The log of a submitted job: `logs/<job>.log` (`123.log`, `123_4.log` for an array's
/// element); submissions of an older pipe named it by the instance's index.
pub(crate) fn log_path(store: &LocalStore, s: &Submitted) -> PathBuf {
    let dir = logs_dir(store, &s.run);
    let by_index = dir.join(format!("{}.log", s.index));
    // A job id read from the cache names a file only when it is one (digits and `_`).
    let valid = !s.job.is_empty() && s.job.chars().all(|c| c.is_ascii_digit() || c == '_');
    match valid.then(|| dir.join(format!("{}.log", s.job))) {
        Some(by_job) if by_job.exists() || !by_index.exists() => by_job,
        _ => by_index,
    }
}

/// The jobs the latest submission of `pipeline` waited on (empty when there was none).
/// Unreadable lines (a client killed mid-line) are skipped.
pub(crate) fn latest(store: &LocalStore, pipeline: &Path) -> Vec<Submitted> {
    let pointer = slurm_dir(store).join("latest").join(pipeline_tag(pipeline));
    let Ok(id) = fs::read_to_string(pointer) else {
        return Vec::new();
    };
    if !valid_run_id(id.trim()) {
        return Vec::new();
    }
    let Ok(f) = File::open(slurm_dir(store).join(id.trim()).join("jobs.jsonl")) else {
        return Vec::new();
    };
    BufReader::new(f)
        .lines()
        .map_while(Result::ok)
        .filter_map(|l| serde_json::from_str::<Submitted>(&l).ok())
        .filter(|s| valid_run_id(&s.run))
        .collect()
}

/// A run id as [`RunDir::create`] makes them: digits and one `-` (so one read from the cache
/// cannot name a path outside it).
fn valid_run_id(id: &str) -> bool {
    !id.is_empty() && id.chars().all(|c| c.is_ascii_digit() || c == '-')
}

/// The submissions gc keeps: each pipeline's latest, and those its jobs came from (adopted
/// jobs keep their spec and log in the submission that submitted them).
pub fn live_runs(store: &LocalStore) -> BTreeSet<String> {
    let mut live = BTreeSet::new();
    let Ok(pointers) = fs::read_dir(slurm_dir(store).join("latest")) else {
        return live;
    };
    for p in pointers.flatten() {
        let Ok(id) = fs::read_to_string(p.path()) else {
            continue;
        };
        let id = id.trim().to_string();
        if !valid_run_id(&id) {
            continue;
        }
        if let Ok(f) = File::open(slurm_dir(store).join(&id).join("jobs.jsonl")) {
            live.extend(
                BufReader::new(f)
                    .lines()
                    .map_while(Result::ok)
                    .filter_map(|l| serde_json::from_str::<Submitted>(&l).ok())
                    .map(|s| s.run),
            );
        }
        live.insert(id);
    }
    live
}
