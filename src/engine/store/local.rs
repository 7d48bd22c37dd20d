//! [`LocalStore`]: the store in a local folder, `cache/v1/`.
//!
//! ```text
//! cache/v1/ac/<fingerprint>      result records (create-only: written to tmp/, then hard-linked)
//! cache/v1/cas/<digest>          blobs, read-only files named by their blake3
//! cache/v1/views/<outputs>/      an artifact's files laid out for consumers (hard links into cas/)
//! cache/v1/tmp/                  staging: reservations write here; nothing here is ever read
//! cache/v1/locks/<fingerprint>   who computes a key right now (flock)
//! cache/v1/runs/<pipeline>.json  the latest run of each pipeline (for `pipe why` and gc)
//! cache/v1/quarantine/           corrupt entries set aside, kept for inspection
//! cache/v1/gc.lock               runs hold it shared, gc exclusively
//! ```

use std::collections::BTreeSet;
use std::fs::{self, File};
use std::io::{ErrorKind, Read as _};
use std::os::unix::fs::{MetadataExt as _, PermissionsExt as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::engine::fingerprint::{Digest, Fingerprint, KeyComponents, canonical_json};
use crate::engine::store::{
    Artifact, Check, FileEntry, Lookup, Manifest, RECORD_SCHEMA, Record, RecordDraft, Reservation,
    Store, StoreError, io_err,
};

/// The store under a local folder.
#[derive(Clone, Debug)]
pub struct LocalStore {
    root: PathBuf,
}

static NONCE: AtomicU64 = AtomicU64::new(0);

fn unique() -> String {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    format!(
        "{}-{}-{}",
        std::process::id(),
        nanos,
        NONCE.fetch_add(1, Ordering::Relaxed)
    )
}

/// A record as read back: parsed, or why it could not be.
pub type RecordRead = Result<Record, String>;

/// Holds the cache open for a run: gc waits until no run holds one.
pub struct RunGuard {
    _file: File,
}

impl LocalStore {
    /// The store in `cache_dir` (its `v1/` subfolder), created if missing.
    pub fn open(cache_dir: &Path) -> Result<LocalStore, StoreError> {
        let root = cache_dir.join("v1");
        for sub in ["ac", "cas", "views", "tmp", "locks", "runs", "quarantine"] {
            let d = root.join(sub);
            fs::create_dir_all(&d).map_err(io_err("create", &d))?;
        }
        Ok(LocalStore { root })
    }

    /// `cache/v1`.
    pub fn root(&self) -> &Path {
        &self.root
    }

    pub(crate) fn record_path(&self, key: &Fingerprint) -> PathBuf {
        self.root.join("ac").join(key.to_hex())
    }

    pub(crate) fn blob_path(&self, digest: &Digest) -> PathBuf {
        self.root.join("cas").join(digest.to_hex())
    }

    fn lock_file(&self, path: &Path) -> Result<File, StoreError> {
        File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(path)
            .map_err(io_err("open lock", path))
    }

    /// Takes the cache for a run (shared with other runs, exclusive of gc).
    pub fn begin_run(&self) -> Result<RunGuard, StoreError> {
        let path = self.root.join("gc.lock");
        let file = self.lock_file(&path)?;
        file.lock_shared().map_err(io_err("lock", &path))?;
        Ok(RunGuard { _file: file })
    }

    /// Takes the cache exclusively (for gc), failing at once if a run holds it.
    pub(crate) fn exclusive(&self) -> Result<RunGuard, StoreError> {
        let path = self.root.join("gc.lock");
        let file = self.lock_file(&path)?;
        match file.try_lock() {
            Ok(()) => Ok(RunGuard { _file: file }),
            Err(fs::TryLockError::WouldBlock) => Err(StoreError::Busy {
                path,
                why: "a `pipe run` is using it; try again when it ends".to_string(),
            }),
            Err(fs::TryLockError::Error(e)) => Err(io_err("lock", &path)(e)),
        }
    }

    /// Hashes `path` (memory-mapped, in parallel for large files).
    fn hash_file(path: &Path) -> Result<(Digest, u64), StoreError> {
        let mut hasher = blake3::Hasher::new();
        hasher
            .update_mmap_rayon(path)
            .map_err(io_err("hash", path))?;
        let size = fs::metadata(path).map_err(io_err("stat", path))?.len();
        Ok((Digest::from_hash(hasher.finalize()), size))
    }

    /// Checks one blob against its digest (and expected size).
    pub(crate) fn verify_blob(&self, digest: &Digest, size: Option<u64>) -> Result<(), String> {
        let path = self.blob_path(digest);
        let meta = match fs::metadata(&path) {
            Ok(m) => m,
            Err(e) if e.kind() == ErrorKind::NotFound => {
                return Err(format!("blob `{}` is missing", digest.short()));
            }
            Err(e) => return Err(format!("blob `{}` is unreadable: {e}", digest.short())),
        };
        if let Some(size) = size
            && meta.len() != size
        {
            return Err(format!(
                "blob `{}` has {} bytes, expected {size}",
                digest.short(),
                meta.len()
            ));
        }
        match Self::hash_file(&path) {
            Ok((actual, _)) if actual == *digest => Ok(()),
            Ok(_) => Err(format!(
                "blob `{}` does not match its digest",
                digest.short()
            )),
            Err(e) => Err(e.to_string()),
        }
    }

    /// Moves `file` into `cas/` under its digest (replacing a same-named blob, which is
    /// either identical or corrupt).
    fn put_file(&self, file: &Path) -> Result<(Digest, u64), StoreError> {
        let (digest, size) = Self::hash_file(file)?;
        let dest = self.blob_path(&digest);
        let mut perms = fs::metadata(file)
            .map_err(io_err("stat", file))?
            .permissions();
        perms.set_mode(perms.mode() & 0o555 | 0o444);
        fs::set_permissions(file, perms).map_err(io_err("chmod", file))?;
        fs::rename(file, &dest).map_err(io_err("publish", &dest))?;
        Ok((digest, size))
    }

    fn put_bytes(&self, bytes: &[u8]) -> Result<Digest, StoreError> {
        let tmp = self.root.join("tmp").join(format!("blob-{}", unique()));
        fs::write(&tmp, bytes).map_err(io_err("write", &tmp))?;
        Ok(self.put_file(&tmp)?.0)
    }

    fn read_manifest(&self, digest: &Digest) -> Result<Manifest, String> {
        let bytes = self.read_blob(digest).map_err(|e| e.to_string())?;
        serde_json::from_slice(&bytes)
            .map_err(|e| format!("manifest `{}` does not parse: {e}", digest.short()))
    }

    fn read_record(&self, key: &Fingerprint) -> Result<Option<Result<Record, String>>, StoreError> {
        let path = self.record_path(key);
        match fs::read(&path) {
            Ok(bytes) => Ok(Some(
                serde_json::from_slice::<Record>(&bytes)
                    .map_err(|e| format!("record does not parse: {e}"))
                    .and_then(|r| {
                        if r.fingerprint == *key && r.key.fingerprint() == *key {
                            Ok(r)
                        } else {
                            Err("record does not belong to its key".to_string())
                        }
                    }),
            )),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io_err("read", &path)(e)),
        }
    }

    /// Moves a bad record and its bad blobs into `quarantine/`.
    fn quarantine(&self, key: &Fingerprint) -> Result<(), StoreError> {
        let q = self.root.join("quarantine");
        let record = self.record_path(key);
        if let Ok(Some(Ok(r))) = self.read_record(key) {
            let _ = fs::remove_dir_all(self.root.join("views").join(r.outputs.to_hex()));
            let mut blobs = vec![(r.outputs, None), (r.log, None)];
            if let Ok(m) = self.read_manifest(&r.outputs) {
                blobs.extend(m.files.values().map(|f| (f.digest, Some(f.size))));
            }
            for (d, size) in blobs {
                if self.verify_blob(&d, size).is_err() {
                    let _ = fs::rename(
                        self.blob_path(&d),
                        q.join(format!("{}.{}", d.to_hex(), unique())),
                    );
                }
            }
        }
        match fs::rename(
            &record,
            q.join(format!("{}.record.{}", key.to_hex(), unique())),
        ) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(()),
            Err(e) => Err(io_err("quarantine", &record)(e)),
        }
    }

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

    /// The latest run of the pipeline called `name` (at `file`), if any.
    pub fn journal(&self, file: &Path) -> Result<Option<Journal>, StoreError> {
        let path = self.journal_path(file);
        match fs::read(&path) {
            Ok(bytes) => Ok(serde_json::from_slice(&bytes).ok()),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io_err("read", &path)(e)),
        }
    }

    /// Replaces the latest-run journal of its pipeline (atomically).
    pub fn write_journal(&self, journal: &Journal) -> Result<(), StoreError> {
        let path = self.journal_path(Path::new(&journal.pipeline));
        let tmp = self.root.join("tmp").join(format!("journal-{}", unique()));
        let bytes = serde_json::to_vec_pretty(journal).expect("journals serialize");
        fs::write(&tmp, bytes).map_err(io_err("write", &tmp))?;
        fs::rename(&tmp, &path).map_err(io_err("write", &path))
    }

    fn journal_path(&self, file: &Path) -> PathBuf {
        let abs = fs::canonicalize(file).unwrap_or_else(|_| file.to_path_buf());
        let stem = file
            .file_stem()
            .map_or_else(|| "pipeline".into(), |s| s.to_string_lossy().into_owned());
        let tag = Digest::of(abs.to_string_lossy().as_bytes()).short();
        self.root.join("runs").join(format!("{stem}-{tag}.json"))
    }

    /// Every journal (one per pipeline that ran).
    pub fn journals(&self) -> Result<Vec<Journal>, StoreError> {
        let dir = self.root.join("runs");
        let mut out = Vec::new();
        for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
            let entry = entry.map_err(io_err("list", &dir))?;
            if let Ok(bytes) = fs::read(entry.path())
                && let Ok(j) = serde_json::from_slice(&bytes)
            {
                out.push(j);
            }
        }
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

    fn check_artifact(&self, r: &Record) -> Result<Manifest, String> {
        let manifest = self.read_manifest(&r.outputs)?;
        for (path, f) in &manifest.files {
            self.verify_blob(&f.digest, Some(f.size))
                .map_err(|e| format!("output `{path}`: {e}"))?;
        }
        self.verify_blob(&r.log, None)
            .map_err(|e| format!("log: {e}"))?;
        Ok(manifest)
    }

    /// Removes everything the latest run of each pipeline does not use, and stale staging.
    /// Fails if a run is in progress.
    pub fn gc(&self, dry_run: bool) -> Result<GcReport, StoreError> {
        let _guard = self.exclusive()?;
        let mut keep_records = BTreeSet::new();
        for j in self.journals()? {
            keep_records.extend(j.instances.iter().filter_map(|e| e.fingerprint));
        }
        let mut keep_blobs = BTreeSet::new();
        let mut report = GcReport::default();
        for (key, record) in self.records()? {
            let live = keep_records.contains(&key);
            match record {
                Ok(r) if live => {
                    keep_blobs.insert(r.outputs);
                    keep_blobs.insert(r.log);
                    if let Ok(m) = self.read_manifest(&r.outputs) {
                        keep_blobs.extend(m.files.values().map(|f| f.digest));
                    }
                }
                _ => {
                    report.records += 1;
                    if !dry_run {
                        let p = self.record_path(&key);
                        fs::remove_file(&p).map_err(io_err("remove", &p))?;
                    }
                }
            }
        }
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
                    fs::remove_file(entry.path()).map_err(io_err("remove", &entry.path()))?;
                }
            }
        }
        for sub in ["views", "tmp", "locks"] {
            let dir = self.root.join(sub);
            for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
                let entry = entry.map_err(io_err("list", &dir))?;
                let keep = sub == "views"
                    && entry
                        .file_name()
                        .to_string_lossy()
                        .parse::<Digest>()
                        .is_ok_and(|d| keep_blobs.contains(&d));
                if !keep && !dry_run {
                    let p = entry.path();
                    let _ = if p.is_dir() {
                        fs::remove_dir_all(&p)
                    } else {
                        fs::remove_file(&p)
                    };
                }
            }
        }
        Ok(report)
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

impl Store for LocalStore {
    fn location(&self) -> String {
        self.root.display().to_string()
    }

    fn check(&self, key: &Fingerprint) -> Result<Check, StoreError> {
        let record = match self.read_record(key)? {
            None => return Ok(Check::Miss),
            Some(Err(e)) => return Ok(Check::Corrupt(e)),
            Some(Ok(r)) => r,
        };
        match self.check_artifact(&record) {
            Ok(manifest) => Ok(Check::Hit(Box::new(Artifact { record, manifest }))),
            Err(e) => Ok(Check::Corrupt(e)),
        }
    }

    fn reserve(&self, key: &Fingerprint) -> Result<Lookup, StoreError> {
        let lock_path = self.root.join("locks").join(key.to_hex());
        let lock = self.lock_file(&lock_path)?;
        lock.lock().map_err(io_err("lock", &lock_path))?;
        match self.check(key)? {
            Check::Hit(a) => return Ok(Lookup::Hit(a)),
            Check::Corrupt(_) => self.quarantine(key)?,
            Check::Miss => {}
        }
        let dir = self
            .root
            .join("tmp")
            .join(format!("{}-{}", key.short(), unique()));
        let out = dir.join("out");
        fs::create_dir_all(&out).map_err(io_err("create", &out))?;
        let log = dir.join("log");
        File::create(&log).map_err(io_err("create", &log))?;
        Ok(Lookup::Miss(Reservation {
            key: *key,
            dir,
            _lock: Box::new(lock),
        }))
    }

    fn commit(&self, reservation: Reservation, draft: RecordDraft) -> Result<Artifact, StoreError> {
        let out = reservation.out_dir();
        let mut manifest = Manifest::default();
        let mut stack = vec![out.clone()];
        while let Some(dir) = stack.pop() {
            for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
                let entry = entry.map_err(io_err("list", &dir))?;
                let path = entry.path();
                let ty = entry.file_type().map_err(io_err("stat", &path))?;
                if ty.is_dir() {
                    stack.push(path);
                } else if ty.is_file() {
                    let rel = path
                        .strip_prefix(&out)
                        .expect("under out")
                        .to_string_lossy()
                        .replace('\\', "/");
                    let executable = entry
                        .metadata()
                        .map_err(io_err("stat", &path))?
                        .permissions()
                        .mode()
                        & 0o111
                        != 0;
                    let (digest, size) = self.put_file(&path)?;
                    manifest.files.insert(
                        rel,
                        FileEntry {
                            digest,
                            size,
                            executable,
                        },
                    );
                } else {
                    return Err(StoreError::Corrupt {
                        path,
                        reason: "stages may write plain files and folders only (found a link or special file)".into(),
                    });
                }
            }
        }
        let outputs = self.put_bytes(&canonical_json(&manifest))?;
        let (log, _) = self.put_file(&reservation.log_path())?;
        let record = Record {
            schema: RECORD_SCHEMA,
            fingerprint: reservation.key,
            key: draft.key,
            instance: draft.instance,
            outputs,
            log,
            started_unix: draft.started_unix,
            duration_s: draft.duration_s,
            host: hostname(),
            pipe_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        let tmp = reservation.dir.join("record");
        let bytes = serde_json::to_vec_pretty(&record).expect("records serialize");
        fs::write(&tmp, bytes).map_err(io_err("write", &tmp))?;
        let dest = self.record_path(&reservation.key);
        match fs::hard_link(&tmp, &dest) {
            Ok(()) => {}
            Err(e) if e.kind() == ErrorKind::AlreadyExists => {}
            Err(e) => return Err(io_err("publish", &dest)(e)),
        }
        drop(reservation);
        Ok(Artifact { record, manifest })
    }

    fn view(&self, outputs: &Digest, manifest: &Manifest) -> Result<PathBuf, StoreError> {
        let dest = self.root.join("views").join(outputs.to_hex());
        if dest.is_dir() {
            // A view is hard links into cas/; trust it only while every link is still the
            // blob (a blob replaced after corruption leaves old views pointing elsewhere).
            let current = manifest.files.iter().all(|(rel, f)| {
                match (
                    fs::metadata(dest.join(rel)),
                    fs::metadata(self.blob_path(&f.digest)),
                ) {
                    (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
                    _ => false,
                }
            });
            if current {
                return Ok(dest);
            }
            let stale = self
                .root
                .join("tmp")
                .join(format!("stale-view-{}", unique()));
            fs::rename(&dest, &stale).map_err(io_err("replace", &dest))?;
            let _ = fs::remove_dir_all(&stale);
        }
        let tmp = self.root.join("tmp").join(format!("view-{}", unique()));
        for (rel, f) in &manifest.files {
            let target = tmp.join(rel);
            if let Some(parent) = target.parent() {
                fs::create_dir_all(parent).map_err(io_err("create", parent))?;
            }
            let blob = self.blob_path(&f.digest);
            if fs::hard_link(&blob, &target).is_err() {
                fs::copy(&blob, &target).map_err(io_err("copy", &blob))?;
            }
        }
        fs::create_dir_all(&tmp).map_err(io_err("create", &tmp))?;
        match fs::rename(&tmp, &dest) {
            Ok(()) => Ok(dest),
            Err(_) if dest.is_dir() => {
                let _ = fs::remove_dir_all(&tmp);
                Ok(dest)
            }
            Err(e) => Err(io_err("publish", &dest)(e)),
        }
    }

    fn read_blob(&self, digest: &Digest) -> Result<Vec<u8>, StoreError> {
        let path = self.blob_path(digest);
        let mut bytes = Vec::new();
        File::open(&path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(io_err("read", &path))?;
        if Digest::of(&bytes) != *digest {
            return Err(StoreError::Corrupt {
                path,
                reason: "contents do not match the digest".into(),
            });
        }
        Ok(bytes)
    }

    fn record(&self, key: &Fingerprint) -> Result<Option<Record>, StoreError> {
        Ok(self.read_record(key)?.and_then(Result::ok))
    }
}

fn hostname() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| fs::read_to_string("/etc/hostname"))
        .map_or_else(|_| "unknown".to_string(), |s| s.trim().to_string())
}
