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

/// The latest run of one pipeline: what each instance's key was and what it used.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Journal {
    /// The pipeline file.
    pub pipeline: String,
    /// When the run finished, seconds since the Unix epoch.
    pub finished_unix: u64,
    /// Each instance, in dependency order.
    pub instances: Vec<JournalEntry>,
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

    /// The latest run of the pipeline at `file`, if any (none when its journal is unreadable).
    pub fn journal(&self, file: &Path) -> Result<Option<Journal>, StoreError> {
        let path = self.journal_path(file);
        match read_regular(&path, MAX_JOURNAL_BYTES) {
            Ok(bytes) => Ok(serde_json::from_slice(&bytes).ok()),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
            Err(e) if e.kind() == ErrorKind::InvalidData => Ok(None),
            Err(e) => Err(io_err("read", &path)(e)),
        }
    }

    /// Replaces the latest-run journal of its pipeline (atomically).
    pub fn write_journal(&self, journal: &Journal) -> Result<(), StoreError> {
        let path = self.journal_path(Path::new(&journal.pipeline));
        let tmp = self.root.join("tmp").join(format!("journal-{}", unique()));
        let bytes = serde_json::to_vec_pretty(journal).expect("journals serialize");
        let written = fs::write(&tmp, bytes).and_then(|()| fs::rename(&tmp, &path));
        match written {
            Ok(()) => Ok(()),
            Err(e) if is_read_only(&e) => Err(self.read_only("record the run's journal")),
            Err(e) => {
                let _ = fs::remove_file(&tmp);
                Err(io_err("write", &path)(e))
            }
        }
    }

    fn journal_path(&self, file: &Path) -> PathBuf {
        self.root
            .join("runs")
            .join(format!("{}.json", pipeline_tag(file)))
    }

    /// Every journal (one per pipeline that ran), and the files that are not one.
    pub fn journals(&self) -> Result<Journals, StoreError> {
        let dir = self.root.join("runs");
        let mut out = Journals {
            journals: Vec::new(),
            unreadable: Vec::new(),
        };
        for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
            let entry = entry.map_err(io_err("list", &dir))?;
            let parsed = read_regular(&entry.path(), MAX_JOURNAL_BYTES)
                .ok()
                .and_then(|bytes| serde_json::from_slice(&bytes).ok());
            match parsed {
                Some(j) => out.journals.push(j),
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

    /// Removes everything the latest run of each pipeline does not use, and stale staging.
    /// Fails if a run is in progress. While any journal is unreadable no record is removed
    /// (what it used cannot be told), and the report names the journal. Under `slurm/`, each
    /// submission's folder is kept when `live_runs` (asked while the cache is held) names it.
    pub fn gc(
        &self,
        dry_run: bool,
        live_runs: &dyn Fn(&LocalStore) -> BTreeSet<String>,
    ) -> Result<GcReport, StoreError> {
        let _guard = self.exclusive()?;
        let journals = self.journals()?;
        let mut keep_records = BTreeSet::new();
        for j in &journals.journals {
            keep_records.extend(j.instances.iter().filter_map(|e| e.fingerprint));
        }
        let keep_all = !journals.unreadable.is_empty();
        let mut keep_blobs = BTreeSet::new();
        let mut report = GcReport {
            unreadable_journals: journals.unreadable,
            ..GcReport::default()
        };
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

/// `<stem>-<digest of the absolute path>`: names what the cache keeps per pipeline file.
pub(crate) fn pipeline_tag(file: &Path) -> String {
    let abs = fs::canonicalize(file).unwrap_or_else(|_| file.to_path_buf());
    let stem = file
        .file_stem()
        .map_or_else(|| "pipeline".into(), |s| s.to_string_lossy().into_owned());
    let tag = Digest::of(abs.to_string_lossy().as_bytes()).short();
    format!("{stem}-{tag}")
}
