//! What a [`LocalStore`] keeps beside its results, and looking after it: run journals,
//! `verify`, `gc` and `usage`.

use std::collections::BTreeSet;
use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::engine::fingerprint::{Digest, Fingerprint, KeyComponents};
use crate::engine::regular_file::read_regular;
use crate::engine::store::layout::make_removable;
use crate::engine::store::local::{RecordRead, is_read_only, unique};
use crate::engine::store::{LocalStore, StoreError, io_err};

const MAX_JOURNAL_BYTES: u64 = 1 << 30;

/// The latest run of one pipeline, or of one of its experiments: what each instance's key
/// was and what it used. `gc` keeps what any journal names.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Journal {
    /// The pipeline file, relative to its project's root (journals written by an older pipe:
    /// as given on its command line).
    pub pipeline: String,
    /// The experiment this run was (`--set`, `--name`); `None` for the file as written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment: Option<Experiment>,
    /// When the run finished, seconds since the Unix epoch.
    pub finished_unix: u64,
    /// Each instance, in dependency order.
    pub instances: Vec<JournalEntry>,
}

/// A named variant of a pipeline: the file with overrides, whose runs are kept apart from
/// the file's own (their journal, their reports).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Experiment {
    /// Its name (`--name`, else `set-` and the start of the overrides' digest).
    pub name: String,
    /// The `--set` overrides that make it, as given.
    pub overrides: Vec<String>,
}

/// Which journal: a pipeline file's own (keyed by its path relative to the project root, so
/// a project moved or copied keeps its history) or one of its experiments'.
#[derive(Clone, Debug)]
pub struct JournalName {
    tag: String,
    /// The file's own journal as an older pipe named it (by its absolute path), read when
    /// the new one is absent.
    legacy: Option<String>,
}

impl JournalName {
    /// The journal of `file` in the project at `root`, or of its experiment `experiment`.
    pub fn new(file: &Path, root: &Path, experiment: Option<&str>) -> JournalName {
        let file_abs = fs::canonicalize(file).unwrap_or_else(|_| file.to_path_buf());
        let root_abs = fs::canonicalize(root).unwrap_or_else(|_| root.to_path_buf());
        let rel = project_path(&file_abs, &root_abs);
        let stem = file
            .file_stem()
            .map_or_else(|| "pipeline".into(), |s| s.to_string_lossy().into_owned());
        let base = format!("{stem}-{}", Digest::of(rel.as_bytes()).short());
        match experiment {
            Some(e) => JournalName {
                tag: format!("{base}@{e}"),
                legacy: None,
            },
            None => JournalName {
                tag: base,
                legacy: Some(pipeline_tag(file)),
            },
        }
    }
}

/// `file`'s path relative to `root`, with `/` (absolute when it lies outside).
pub fn project_path(file: &Path, root: &Path) -> String {
    file.strip_prefix(root).map_or_else(
        |_| file.to_string_lossy().into_owned(),
        |rel| {
            rel.components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect::<Vec<_>>()
                .join("/")
        },
    )
}

/// Whether `name` can name an experiment: 1 to 64 of letters, digits, `.`, `_` and `-`,
/// starting with a letter or digit (it names a journal and a reports folder).
pub fn valid_experiment_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name.starts_with(|c: char| c.is_ascii_alphanumeric())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
}

/// One instance in a [`Journal`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct JournalEntry {
    /// Its name.
    pub name: String,
    /// Its fingerprint, when it got that far.
    pub fingerprint: Option<Fingerprint>,
    /// Its key components, when known.
    pub key: Option<KeyComponents>,
    /// Its output digest, when it has a result.
    pub outputs: Option<Digest>,
}

/// What `verify` found.
#[derive(Debug, Default, Serialize)]
pub struct VerifyReport {
    /// Records read.
    pub records: usize,
    /// Blobs hashed.
    pub blobs: usize,
    /// Each problem found.
    pub problems: Vec<String>,
}

/// What `gc` removed (or would remove).
#[derive(Debug, Default, Serialize)]
pub struct GcReport {
    /// Records removed.
    pub records: usize,
    /// Blobs removed.
    pub blobs: usize,
    /// Bytes of blobs removed.
    pub bytes: u64,
    /// Journals that could not be read: gc cannot tell what their pipelines use, so it
    /// removed no record at all.
    pub unreadable_journals: Vec<String>,
    /// Each record removed (or that would be): its instance and why.
    pub removed: Vec<(String, &'static str)>,
    /// Journals (pipeline, experiment) whose pipeline file no longer exists: what they name
    /// is kept unless they are dropped.
    pub missing_pipelines: Vec<(String, Option<String>)>,
    /// Whether those journals were dropped.
    pub dropped_missing: bool,
}

/// What the store holds.
#[derive(Debug, Default, Serialize)]
pub struct Usage {
    /// Records.
    pub records: usize,
    /// Blobs.
    pub blobs: usize,
    /// Bytes in blobs.
    pub blob_bytes: u64,
}

/// Every journal that parsed, and the names of those that did not.
pub struct Journals {
    /// The readable journals.
    pub journals: Vec<Journal>,
    /// Where each of them is.
    pub paths: Vec<PathBuf>,
    /// Files under `runs/` that could not be read as a journal.
    pub unreadable: Vec<String>,
}

impl LocalStore {
    /// Every record in the store (unreadable ones as errors).
    pub fn records(&self) -> Result<Vec<(Fingerprint, RecordRead)>, StoreError> {
        let dir = self.root.join("ac");
        let mut out = Vec::new();
        for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
            let entry = entry.map_err(io_err("list", &dir))?;
            let Ok(key) = entry.file_name().to_string_lossy().parse::<Digest>() else {
                continue;
            };
            if let Some(r) = self.read_record(&key)? {
                out.push((key, r));
            }
        }
        out.sort_by_key(|(k, _)| *k);
        Ok(out)
    }

    /// The latest run `name` names, if any (none when its journal is unreadable).
    pub fn journal(&self, name: &JournalName) -> Result<Option<Journal>, StoreError> {
        for tag in std::iter::once(&name.tag).chain(&name.legacy) {
            if let Some(j) = self.read_journal(&self.journal_path(tag))? {
                return Ok(Some(j));
            }
        }
        Ok(None)
    }

    fn read_journal(&self, path: &Path) -> Result<Option<Journal>, StoreError> {
        match read_regular(path, MAX_JOURNAL_BYTES) {
            Ok(bytes) => Ok(serde_json::from_slice(&bytes).ok()),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
            Err(e) if e.kind() == ErrorKind::InvalidData => Ok(None),
            Err(e) => Err(io_err("read", path)(e)),
        }
    }

    /// Replaces the journal `name` names (atomically); the file's journal under an older
    /// pipe's name goes, so gc does not keep what only it named.
    pub fn write_journal(&self, name: &JournalName, journal: &Journal) -> Result<(), StoreError> {
        let path = self.journal_path(&name.tag);
        let tmp = self.root.join("tmp").join(format!("journal-{}", unique()));
        let bytes = serde_json::to_vec_pretty(journal).expect("journals serialize");
        let written = fs::write(&tmp, bytes).and_then(|()| fs::rename(&tmp, &path));
        match written {
            Ok(()) => {
                if let Some(legacy) = &name.legacy {
                    let _ = fs::remove_file(self.journal_path(legacy));
                }
                Ok(())
            }
            Err(e) if is_read_only(&e) => Err(self.read_only("record the run's journal")),
            Err(e) => {
                let _ = fs::remove_file(&tmp);
                Err(io_err("write", &path)(e))
            }
        }
    }

    /// The experiments of the pipeline whose own journal is `file`, by name.
    pub fn experiments(&self, file: &JournalName) -> Result<Vec<Journal>, StoreError> {
        let dir = self.root.join("runs");
        let prefix = format!("{}@", file.tag);
        let mut out = Vec::new();
        for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
            let entry = entry.map_err(io_err("list", &dir))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with(&prefix)
                && let Some(j) = self.read_journal(&entry.path())?
            {
                out.push(j);
            }
        }
        out.sort_by(|a, b| {
            a.experiment
                .as_ref()
                .map(|e| &e.name)
                .cmp(&b.experiment.as_ref().map(|e| &e.name))
        });
        Ok(out)
    }

    /// Removes the journal `name` names; whether there was one. What only it kept is gc's.
    pub fn remove_journal(&self, name: &JournalName) -> Result<bool, StoreError> {
        let path = self.journal_path(&name.tag);
        match fs::remove_file(&path) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(false),
            Err(e) => Err(io_err("remove", &path)(e)),
        }
    }

    /// Whether the pipeline file journal `j` belongs to is gone from the project this cache
    /// sits in: its path is relative to the project root, the cache's parent, and is taken
    /// as gone only where the folder that held it is still there (a cache kept outside its
    /// project cannot tell); an absolute one, of an older pipe, is looked at where it is.
    fn pipeline_gone(&self, j: &Journal) -> bool {
        let Some(project) = self.cache_dir().parent() else {
            return false;
        };
        let file = project.join(&j.pipeline);
        let folder_there = file.parent().is_some_and(Path::is_dir);
        folder_there
            && matches!(fs::symlink_metadata(&file), Err(e) if e.kind() == ErrorKind::NotFound)
    }

    fn journal_path(&self, tag: &str) -> PathBuf {
        self.root.join("runs").join(format!("{tag}.json"))
    }

    /// Every journal (one per pipeline that ran), and the files that are not one.
    pub fn journals(&self) -> Result<Journals, StoreError> {
        let dir = self.root.join("runs");
        let mut out = Journals {
            journals: Vec::new(),
            paths: Vec::new(),
            unreadable: Vec::new(),
        };
        for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
            let entry = entry.map_err(io_err("list", &dir))?;
            let parsed = read_regular(&entry.path(), MAX_JOURNAL_BYTES)
                .ok()
                .and_then(|bytes| serde_json::from_slice(&bytes).ok());
            match parsed {
                Some(j) => {
                    out.journals.push(j);
                    out.paths.push(entry.path());
                }
                None => out
                    .unreadable
                    .push(format!("runs/{}", entry.file_name().to_string_lossy())),
            }
        }
        out.unreadable.sort();
        Ok(out)
    }

    /// Checks every record and blob; nothing is changed.
    pub fn verify(&self) -> Result<VerifyReport, StoreError> {
        let mut report = VerifyReport::default();
        for (key, record) in self.records()? {
            report.records += 1;
            match record {
                Err(e) => report
                    .problems
                    .push(format!("record `{}`: {e}", key.short())),
                Ok(r) => {
                    if let Err(e) = self.check_artifact(&r) {
                        report.problems.push(format!(
                            "record `{}` (`{}`): {e}",
                            key.short(),
                            r.instance
                        ));
                    }
                }
            }
        }
        let dir = self.root.join("cas");
        for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
            let entry = entry.map_err(io_err("list", &dir))?;
            report.blobs += 1;
            let name = entry.file_name().to_string_lossy().into_owned();
            match name.parse::<Digest>() {
                Ok(d) => {
                    if let Err(e) = self.verify_blob(&d, None) {
                        report.problems.push(e);
                    }
                }
                Err(_) => report.problems.push(format!("stray file `cas/{name}`")),
            }
        }
        report.problems.sort();
        report.problems.dedup();
        Ok(report)
    }

    /// Removes everything the latest run of each pipeline and of each experiment does not
    /// use, and stale staging; with `drop_missing`, first the journals of pipelines whose
    /// file is gone ([`GcReport::missing_pipelines`] names them either way). Fails if a run
    /// is in progress. While any journal is unreadable no record is removed
    /// (what it used cannot be told), and the report names the journal. Under `slurm/`, each
    /// submission's folder is kept when `live_runs` (asked while the cache is held) names it.
    pub fn gc(
        &self,
        dry_run: bool,
        drop_missing: bool,
        live_runs: &dyn Fn(&LocalStore) -> BTreeSet<String>,
    ) -> Result<GcReport, StoreError> {
        let _guard = self.exclusive()?;
        let journals = self.journals()?;
        let mut report = GcReport {
            dropped_missing: drop_missing,
            ..GcReport::default()
        };
        let mut keep_records = BTreeSet::new();
        for (j, path) in journals.journals.iter().zip(&journals.paths) {
            if self.pipeline_gone(j) {
                report.missing_pipelines.push((
                    j.pipeline.clone(),
                    j.experiment.as_ref().map(|e| e.name.clone()),
                ));
                if drop_missing {
                    if !dry_run {
                        remove_any(path).map_err(io_err("remove", path))?;
                    }
                    continue;
                }
            }
            keep_records.extend(j.instances.iter().filter_map(|e| e.fingerprint));
        }
        let keep_all = !journals.unreadable.is_empty();
        let mut keep_blobs = BTreeSet::new();
        report.unreadable_journals = journals.unreadable;
        for (key, record) in self.records()? {
            let live = keep_all || keep_records.contains(&key);
            match record {
                Ok(r) if live => {
                    keep_blobs.insert(r.outputs);
                    keep_blobs.insert(r.log);
                    if let Ok(m) = self.read_manifest(&r.outputs) {
                        keep_blobs.extend(m.files.values().map(|f| f.digest));
                    }
                }
                Err(_) if keep_all => {}
                _ => {
                    report.records += 1;
                    report.removed.push(match &record {
                        Ok(r) => (r.instance.clone(), "no journal names it"),
                        Err(_) => (key.short(), "it cannot be read"),
                    });
                    if !dry_run {
                        let p = self.record_path(&key);
                        remove_any(&p).map_err(io_err("remove", &p))?;
                    }
                }
            }
        }
        if keep_all {
            // Blobs are only reachable through records; with every record kept, keep
            // every blob too.
            return Ok(report);
        }
        self.sweep_blobs(&keep_blobs, dry_run, &mut report)?;
        // Slurm submissions: each pipeline's latest and those its jobs came from.
        let live_runs = live_runs(self);
        for sub in ["views", "tmp", "locks", "failed", "stamps", "slurm"] {
            let dir = self.root.join(sub);
            for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
                let entry = entry.map_err(io_err("list", &dir))?;
                let name = entry.file_name().to_string_lossy().into_owned();
                let keep = match sub {
                    "views" => name
                        .parse::<Digest>()
                        .is_ok_and(|d| keep_blobs.contains(&d)),
                    "failed" | "stamps" => name
                        .parse::<Digest>()
                        .is_ok_and(|d| keep_records.contains(&d)),
                    "slurm" => name == "latest" || live_runs.contains(&name),
                    _ => false,
                };
                if !keep && !dry_run {
                    let _ = remove_any(&entry.path());
                }
            }
        }
        Ok(report)
    }

    /// Removes (or counts, on a dry run) every blob not in `keep_blobs`.
    fn sweep_blobs(
        &self,
        keep_blobs: &BTreeSet<Digest>,
        dry_run: bool,
        report: &mut GcReport,
    ) -> Result<(), StoreError> {
        let cas = self.root.join("cas");
        for entry in fs::read_dir(&cas).map_err(io_err("list", &cas))? {
            let entry = entry.map_err(io_err("list", &cas))?;
            let keep = entry
                .file_name()
                .to_string_lossy()
                .parse::<Digest>()
                .is_ok_and(|d| keep_blobs.contains(&d));
            if !keep {
                report.blobs += 1;
                report.bytes += entry.metadata().map_or(0, |m| m.len());
                if !dry_run {
                    remove_any(&entry.path()).map_err(io_err("remove", &entry.path()))?;
                }
            }
        }
        Ok(())
    }

    /// Sizes of what is stored.
    pub fn usage(&self) -> Result<Usage, StoreError> {
        let mut u = Usage::default();
        let cas = self.root.join("cas");
        for entry in fs::read_dir(&cas).map_err(io_err("list", &cas))? {
            let entry = entry.map_err(io_err("list", &cas))?;
            u.blobs += 1;
            u.blob_bytes += entry.metadata().map_or(0, |m| m.len());
        }
        u.records = self.records()?.len();
        Ok(u)
    }
}

/// Removes a file, or a folder with everything in it (read-only folders included).
fn remove_any(path: &Path) -> std::io::Result<()> {
    if fs::symlink_metadata(path)?.is_dir() {
        make_removable(path);
        fs::remove_dir_all(path)
    } else {
        fs::remove_file(path)
    }
}

/// `<stem>-<digest of the absolute path>`: names what the cache keeps per pipeline file on
/// this machine (Slurm's latest submission; the journals of an older pipe).
pub(crate) fn pipeline_tag(file: &Path) -> String {
    let abs = fs::canonicalize(file).unwrap_or_else(|_| file.to_path_buf());
    let stem = file
        .file_stem()
        .map_or_else(|| "pipeline".into(), |s| s.to_string_lossy().into_owned());
    let tag = Digest::of(abs.to_string_lossy().as_bytes()).short();
    format!("{stem}-{tag}")
}
