//! [`LocalStore`]: the store in a local folder, `cache/v1/`.
//!
//! ```text
//! cache/v1/ac/<fingerprint>      result records (create-only: written to tmp/, then hard-linked)
//! cache/v1/cas/<digest>          blobs, read-only files named by their blake3; immutable once
//!                                published (an identical blob is never replaced, a corrupt one
//!                                is moved to quarantine/ and only then replaced)
//! cache/v1/views/<outputs>/      an artifact's files laid out for people (`pipe show`); stages
//!                                read private layouts inside their own reservation instead
//! cache/v1/tmp/                  staging: reservations and their input layouts; never shared
//! cache/v1/locks/<fingerprint>   who computes a key right now (flock)
//! cache/v1/runs/<pipeline>.json  the latest run of each pipeline (for `pipe why` and gc)
//! cache/v1/failed/<fingerprint>  the log of the latest failed attempt at a key (never served)
//! cache/v1/quarantine/           corrupt entries set aside, kept for inspection
//! cache/v1/gc.lock               runs hold it shared, gc exclusively
//! ```
//!
//! Only regular files are read (`files.rs`); anything else where a record, blob, log or lock
//! should be is corrupt, set aside and recomputed. A cache the user cannot write serves
//! every read-only operation; an operation that must write says so.

use std::collections::HashMap;
use std::fs::{self, File};
use std::io::ErrorKind;
use std::os::unix::fs::{MetadataExt as _, OpenOptionsExt as _, PermissionsExt as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::engine::fingerprint::{Digest, Fingerprint, canonical_json};
use crate::engine::regular_file::{self as files, Stamp, hash_regular, read_regular};
use crate::engine::store::layout::{self, Layout};
use crate::engine::store::{
    Artifact, Check, FileEntry, Lookup, Manifest, Record, RecordDraft, Reservation, Store,
    StoreError, io_err,
};
use crate::engine::store::{outputs, stamps};

/// The largest record, journal or manifest read back (they are small JSON files).
const MAX_METADATA_BYTES: u64 = 256 << 20;

/// The store under a local folder.
#[derive(Clone, Debug)]
pub struct LocalStore {
    pub(crate) root: PathBuf,
    /// Blobs this process published or verified, with the stamp they had then: blobs are
    /// immutable, so one whose stamp is unchanged needs no second hash when a later output
    /// has the same digest.
    verified: Arc<Mutex<HashMap<Digest, Stamp>>>,
}

static NONCE: AtomicU64 = AtomicU64::new(0);

pub(crate) fn unique() -> String {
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

/// Whether an error says the filesystem or its permissions forbid writing.
pub(crate) fn is_read_only(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        ErrorKind::ReadOnlyFilesystem | ErrorKind::PermissionDenied
    ) || e.raw_os_error() == Some(libc::EPERM)
}

/// A record as read back: parsed, or why it could not be.
pub type RecordRead = Result<Record, String>;

/// Holds the cache open for a run: gc waits until no run holds one.
pub struct RunGuard {
    _file: Option<File>,
}

const SUBDIRS: [&str; 10] = [
    "ac",
    "stamps",
    "cas",
    "views",
    "tmp",
    "locks",
    "runs",
    "failed",
    "quarantine",
    "slurm",
];

impl LocalStore {
    /// The store in `cache_dir` (its `v1/` subfolder), created if missing. A cache that
    /// cannot be written opens too: reads work, writes fail naming the cache.
    pub fn open(cache_dir: &Path) -> Result<LocalStore, StoreError> {
        let root = cache_dir.join("v1");
        for sub in SUBDIRS {
            let d = root.join(sub);
            match fs::create_dir_all(&d) {
                Ok(()) => {}
                Err(e) if is_read_only(&e) => {}
                Err(e) => return Err(io_err("create", &d)(e)),
            }
        }
        Ok(LocalStore {
            root,
            verified: Arc::default(),
        })
    }

    /// `cache/v1`.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The folder it was opened at (`cache`), which [`open`](Self::open) takes.
    pub fn cache_dir(&self) -> &Path {
        self.root.parent().unwrap_or(&self.root)
    }

    pub(crate) fn record_path(&self, key: &Fingerprint) -> PathBuf {
        self.root.join("ac").join(key.to_hex())
    }

    pub(crate) fn blob_path(&self, digest: &Digest) -> PathBuf {
        self.root.join("cas").join(digest.to_hex())
    }

    fn failed_log_path(&self, key: &Fingerprint) -> PathBuf {
        self.root.join("failed").join(key.to_hex())
    }

    /// Moves whatever is at `path` into `quarantine/` (a directory or FIFO where a file
    /// should be, a corrupt blob), so the name can be used again.
    pub(crate) fn set_aside(&self, path: &Path, what: &str) -> Result<(), StoreError> {
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let dest = self
            .root
            .join("quarantine")
            .join(format!("{name}.{what}.{}", unique()));
        match fs::rename(path, &dest) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(()),
            Err(e) => Err(io_err("quarantine", path)(e)),
        }
    }

    /// Opens (creating) the lock file at `path`. A lock path that is not a regular file is
    /// set aside and made anew; a cache that cannot be written gives a read-only handle
    /// (flock works on it), or none when the file does not exist.
    fn lock_file(&self, path: &Path) -> Result<Option<File>, StoreError> {
        for _ in 0..3 {
            let opened = File::options()
                .create(true)
                .truncate(false)
                .write(true)
                .custom_flags(libc::O_NONBLOCK | libc::O_NOFOLLOW)
                .open(path);
            let file = match opened {
                Ok(f) => f,
                Err(e) if is_read_only(&e) => {
                    return match files::open_regular(path) {
                        Ok((f, _)) => Ok(Some(f)),
                        Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
                        Err(e) => Err(io_err("open lock", path)(e)),
                    };
                }
                Err(e)
                    if matches!(
                        e.raw_os_error(),
                        Some(libc::EISDIR | libc::ELOOP | libc::ENXIO)
                    ) =>
                {
                    self.set_aside(path, "not-a-lock")?;
                    continue;
                }
                Err(e) => return Err(io_err("open lock", path)(e)),
            };
            let meta = file.metadata().map_err(io_err("stat", path))?;
            if meta.file_type().is_file() {
                return Ok(Some(file));
            }
            drop(file);
            self.set_aside(path, "not-a-lock")?;
        }
        Err(StoreError::Corrupt {
            path: path.to_path_buf(),
            reason: "keeps being replaced by something that is not a regular file".into(),
        })
    }

    /// Takes the cache for a run (shared with other runs, exclusive of gc).
    pub fn begin_run(&self) -> Result<RunGuard, StoreError> {
        let path = self.root.join("gc.lock");
        let file = self.lock_file(&path)?;
        if let Some(f) = &file {
            f.lock_shared().map_err(io_err("lock", &path))?;
        }
        Ok(RunGuard { _file: file })
    }

    /// Takes the cache exclusively (for gc), failing at once if a run holds it.
    pub(crate) fn exclusive(&self) -> Result<RunGuard, StoreError> {
        let path = self.root.join("gc.lock");
        let file = self
            .lock_file(&path)?
            .ok_or_else(|| self.read_only("lock it for gc"))?;
        match file.try_lock() {
            Ok(()) => Ok(RunGuard { _file: Some(file) }),
            Err(fs::TryLockError::WouldBlock) => Err(StoreError::Busy {
                path,
                why: "a `pipe run` is using it; try again when it ends".to_string(),
            }),
            Err(fs::TryLockError::Error(e)) => Err(io_err("lock", &path)(e)),
        }
    }

    pub(crate) fn read_only(&self, action: &'static str) -> StoreError {
        StoreError::ReadOnly {
            location: self.location(),
            action,
        }
    }

    /// Checks one blob against its digest (and expected size); the stamp of what it hashed.
    pub(crate) fn verify_blob(&self, digest: &Digest, size: Option<u64>) -> Result<Stamp, String> {
        let path = self.blob_path(digest);
        match hash_regular(&path) {
            Ok((actual, len, stamp)) => {
                if let Some(size) = size
                    && len != size
                {
                    return Err(format!(
                        "blob `{}` has {len} bytes, expected {size}",
                        digest.short()
                    ));
                }
                if actual == *digest {
                    Ok(stamp)
                } else {
                    Err(format!(
                        "blob `{}` does not match its digest",
                        digest.short()
                    ))
                }
            }
            Err(e) if e.kind() == ErrorKind::NotFound => {
                Err(format!("blob `{}` is missing", digest.short()))
            }
            Err(e) => Err(format!("blob `{}` is unreadable: {e}", digest.short())),
        }
    }

    /// Publishes the staged file `file` into `cas/` under its digest. A file with other
    /// links (a stage may hard-link a user's file into its outputs) is copied first, so
    /// nothing outside the cache changes mode or content. An identical blob already there is
    /// kept as it is (never replaced: readers may hold links to it); a corrupt one is set
    /// aside first.
    fn put_file(&self, file: &Path) -> Result<(Digest, u64), StoreError> {
        let meta = fs::symlink_metadata(file).map_err(io_err("stat", file))?;
        let executable = meta.permissions().mode() & 0o111 != 0;
        let own;
        let staged = if meta.nlink() > 1 {
            own = self.root.join("tmp").join(format!("copy-{}", unique()));
            fs::copy(file, &own).map_err(io_err("copy", file))?;
            own.as_path()
        } else {
            file
        };
        let (digest, size, _) = hash_regular(staged).map_err(io_err("hash", staged))?;
        let mode = if executable { 0o555 } else { 0o444 };
        fs::set_permissions(staged, fs::Permissions::from_mode(mode))
            .map_err(io_err("chmod", staged))?;
        let dest = self.blob_path(&digest);
        for _ in 0..3 {
            match fs::hard_link(staged, &dest) {
                Ok(()) => {
                    self.remember(&digest, &dest);
                    break;
                }
                Err(e) if e.kind() == ErrorKind::AlreadyExists => {
                    if self.known_good(&digest, &dest) {
                        break;
                    }
                    if self.verify_blob(&digest, Some(size)).is_ok() {
                        self.remember(&digest, &dest);
                        break;
                    }
                    self.set_aside(&dest, "corrupt")?;
                }
                Err(e) if is_read_only(&e) => return Err(self.read_only("store a blob")),
                Err(e) => return Err(io_err("publish", &dest)(e)),
            }
        }
        if staged != file {
            let _ = fs::remove_file(staged);
        }
        Ok((digest, size))
    }

    /// Notes the stamp of a blob this process just published or verified.
    fn remember(&self, digest: &Digest, path: &Path) {
        if let Ok(meta) = fs::symlink_metadata(path) {
            let mut known = self
                .verified
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            known.insert(*digest, Stamp::of(&meta));
        }
    }

    /// Whether `path` is still exactly the blob this process published or verified.
    fn known_good(&self, digest: &Digest, path: &Path) -> bool {
        let known = self
            .verified
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        known.get(digest).is_some_and(|stamp| {
            fs::symlink_metadata(path)
                .is_ok_and(|m| m.file_type().is_file() && Stamp::of(&m) == *stamp)
        })
    }

    fn put_bytes(&self, bytes: &[u8]) -> Result<Digest, StoreError> {
        let tmp = self.root.join("tmp").join(format!("blob-{}", unique()));
        fs::write(&tmp, bytes).map_err(io_err("write", &tmp))?;
        let digest = self.put_file(&tmp)?.0;
        let _ = fs::remove_file(&tmp);
        Ok(digest)
    }

    pub(crate) fn read_manifest(&self, digest: &Digest) -> Result<Manifest, String> {
        let bytes = self.read_blob(digest).map_err(|e| e.to_string())?;
        serde_json::from_slice(&bytes)
            .map_err(|e| format!("manifest `{}` does not parse: {e}", digest.short()))
    }

    pub(crate) fn read_record(
        &self,
        key: &Fingerprint,
    ) -> Result<Option<Result<Record, String>>, StoreError> {
        let path = self.record_path(key);
        match read_regular(&path, MAX_METADATA_BYTES) {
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
            Err(e) if e.kind() == ErrorKind::InvalidData => Ok(Some(Err(format!("record {e}")))),
            Err(e) => Err(io_err("read", &path)(e)),
        }
    }

    /// Moves a bad record and its bad blobs into `quarantine/`.
    fn quarantine(&self, key: &Fingerprint) -> Result<(), StoreError> {
        if let Ok(Some(Ok(r))) = self.read_record(key) {
            let mut blobs = vec![(r.outputs, None), (r.log, None)];
            if let Ok(m) = self.read_manifest(&r.outputs) {
                blobs.extend(m.files.values().map(|f| (f.digest, Some(f.size))));
            }
            for (d, size) in blobs {
                if self.verify_blob(&d, size).is_err() {
                    self.set_aside(&self.blob_path(&d), "corrupt")?;
                }
            }
        }
        stamps::remove(&self.root, key);
        self.set_aside(&self.record_path(key), "record")
    }

    /// Checks a record's blobs against their digests, except those whose stat is still
    /// the one `trusted` (given the manifest) recorded when they last verified. Returns the
    /// manifest and the stamps of the blobs worth one ([`stamps::MIN_SIZE`]), as verified.
    fn verify_artifact(
        &self,
        r: &Record,
        trusted: impl FnOnce(&Manifest) -> stamps::Stamps,
    ) -> Result<(Manifest, stamps::Stamps), String> {
        let manifest = self.read_manifest(&r.outputs)?;
        let trusted = trusted(&manifest);
        let unchanged = |digest: &Digest, path: &Path| {
            trusted.get(digest).copied().filter(|t| {
                fs::symlink_metadata(path)
                    .is_ok_and(|m| m.file_type().is_file() && Stamp::of(&m) == *t)
            })
        };
        let blobs = manifest
            .files
            .iter()
            .map(|(path, f)| (format!("output `{path}`"), f.digest, Some(f.size)))
            .chain([("log".to_string(), r.log, None)]);
        let mut verified = stamps::Stamps::new();
        for (what, digest, size) in blobs {
            let stamp = match unchanged(&digest, &self.blob_path(&digest)) {
                Some(stamp) => stamp,
                None => self
                    .verify_blob(&digest, size)
                    .map_err(|e| format!("{what}: {e}"))?,
            };
            if stamp.parts().2 >= stamps::MIN_SIZE {
                verified.insert(digest, stamp);
            }
        }
        Ok((manifest, verified))
    }

    /// Checks a record's blobs for a hit: those of [`stamps::MIN_SIZE`] or more are rehashed
    /// only when their stat changed since they last verified (`stamps.rs`).
    fn check_artifact_stamped(&self, key: &Fingerprint, r: &Record) -> Result<Manifest, String> {
        let mut known = None;
        let (manifest, verified) = self.verify_artifact(r, |m| {
            // Results made only of small blobs have no stamp file to read.
            let read = if m.files.values().any(|f| f.size >= stamps::MIN_SIZE) {
                stamps::read(&self.root, key)
            } else {
                stamps::Stamps::new()
            };
            known = Some(read.clone());
            read
        })?;
        if known.is_some_and(|k| k != verified) {
            stamps::write(&self.root, key, &verified, &unique());
        }
        Ok(manifest)
    }

    /// Checks every blob of a record by rehashing it (`pipe cache verify`).
    pub(crate) fn check_artifact(&self, r: &Record) -> Result<Manifest, String> {
        Ok(self.verify_artifact(r, |_| stamps::Stamps::new())?.0)
    }

    /// A folder of an artifact's files for a person to look at (`pipe show`): hard links
    /// into `cas/`, built privately and renamed into place. A view whose links no longer
    /// point at the blobs is moved aside under a new name (gc removes it), never deleted
    /// under someone reading it.
    pub fn view(&self, outputs: &Digest, manifest: &Manifest) -> Result<PathBuf, StoreError> {
        let dest = self.root.join("views").join(outputs.to_hex());
        if dest.is_dir() {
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
            match fs::rename(&dest, &stale) {
                Ok(()) => {}
                Err(e) if e.kind() == ErrorKind::NotFound => {}
                Err(e) if is_read_only(&e) => return Err(self.read_only("lay out a view")),
                Err(e) => return Err(io_err("replace", &dest)(e)),
            }
        }
        let tmp = self.root.join("tmp").join(format!("view-{}", unique()));
        layout::lay_out(
            manifest,
            &tmp,
            |d| self.blob_path(d),
            &mut Layout::default(),
        )
        .map_err(|e| match e {
            StoreError::Io { source, .. } if is_read_only(&source) => {
                self.read_only("lay out a view")
            }
            e => e,
        })?;
        match fs::rename(&tmp, &dest) {
            Ok(()) => Ok(dest),
            Err(_) if dest.is_dir() => {
                layout::make_removable(&tmp);
                let _ = fs::remove_dir_all(&tmp);
                Ok(dest)
            }
            Err(e) => Err(io_err("publish", &dest)(e)),
        }
    }

    /// Writes `record` for `reservation`'s key, create-only (a record another process
    /// published first stays), after its blobs.
    fn publish_record(&self, reservation: &Reservation, record: &Record) -> Result<(), StoreError> {
        let tmp = reservation.dir.join("record");
        let bytes = serde_json::to_vec_pretty(record).expect("records serialize");
        fs::write(&tmp, bytes).map_err(io_err("write", &tmp))?;
        let dest = self.record_path(&reservation.key);
        match fs::hard_link(&tmp, &dest) {
            Ok(()) => {}
            Err(e) if e.kind() == ErrorKind::AlreadyExists => {}
            Err(e) => return Err(io_err("publish", &dest)(e)),
        }
        let _ = fs::remove_file(self.failed_log_path(&reservation.key));
        Ok(())
    }

    /// Publishes a result pulled from a remote: each verified blob file into `cas/`, then
    /// `record`, as a commit does.
    pub(crate) fn import(
        &self,
        reservation: Reservation,
        record: Record,
        manifest: &Manifest,
        blobs: &[(Digest, PathBuf)],
    ) -> Result<Artifact, StoreError> {
        for (digest, path) in blobs {
            let (got, _) = self.put_file(path)?;
            if got != *digest {
                return Err(StoreError::Corrupt {
                    path: path.clone(),
                    reason: "a pulled blob changed while it was published".into(),
                });
            }
        }
        self.publish_record(&reservation, &record)?;
        drop(reservation);
        Ok(Artifact {
            record,
            manifest: manifest.clone(),
        })
    }

    /// The log of the latest failed attempt at `key`, if one was kept.
    pub fn failed_log(&self, key: &Fingerprint) -> Option<Vec<u8>> {
        read_regular(&self.failed_log_path(key), MAX_METADATA_BYTES).ok()
    }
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
        match self.check_artifact_stamped(key, &record) {
            Ok(manifest) => Ok(Check::Hit(Box::new(Artifact { record, manifest }))),
            Err(e) => Ok(Check::Corrupt(e)),
        }
    }

    fn reserve(&self, key: &Fingerprint) -> Result<Lookup, StoreError> {
        let lock_path = self.root.join("locks").join(key.to_hex());
        let lock = self
            .lock_file(&lock_path)?
            .ok_or_else(|| self.read_only("compute a result"))?;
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
        match fs::create_dir_all(&out) {
            Ok(()) => {}
            Err(e) if is_read_only(&e) => return Err(self.read_only("compute a result")),
            Err(e) => return Err(io_err("create", &out)(e)),
        }
        let log = dir.join("log");
        File::create(&log).map_err(io_err("create", &log))?;
        Ok(Lookup::Miss(Reservation {
            key: *key,
            dir,
            layout: Layout::default(),
            _lock: Box::new(lock),
        }))
    }

    fn lay_out(
        &self,
        reservation: &mut Reservation,
        slot: &str,
        manifest: &Manifest,
    ) -> Result<PathBuf, StoreError> {
        let dest = reservation.dir.join(format!("in-{slot}"));
        layout::lay_out(
            manifest,
            &dest,
            |d| self.blob_path(d),
            &mut reservation.layout,
        )?;
        Ok(dest)
    }

    fn commit(&self, reservation: Reservation, draft: RecordDraft) -> Result<Artifact, StoreError> {
        let mut manifest = Manifest::default();
        for file in outputs::walk(&reservation.out_dir())? {
            let (digest, size) = self.put_file(&file.path)?;
            manifest.files.insert(
                file.rel,
                FileEntry {
                    digest,
                    size,
                    executable: file.executable,
                },
            );
        }
        let outputs = self.put_bytes(&canonical_json(&manifest))?;
        let (log, _) = self.put_file(&reservation.log_path())?;
        let record = draft.into_record(reservation.key, outputs, log);
        self.publish_record(&reservation, &record)?;
        // Every blob was hashed on its way in: its stat is the verified one.
        let published: stamps::Stamps = manifest
            .files
            .values()
            .map(|f| f.digest)
            .chain([log])
            .filter_map(|d| {
                let m = fs::symlink_metadata(self.blob_path(&d)).ok()?;
                (m.len() >= stamps::MIN_SIZE).then(|| (d, Stamp::of(&m)))
            })
            .collect();
        if !published.is_empty() {
            stamps::write(&self.root, &reservation.key, &published, &unique());
        }
        drop(reservation);
        Ok(Artifact { record, manifest })
    }

    fn keep_failed_log(&self, reservation: &Reservation) {
        let dest = self.failed_log_path(&reservation.key);
        let tmp = self.root.join("tmp").join(format!("failed-{}", unique()));
        if fs::copy(reservation.log_path(), &tmp).is_ok() && fs::rename(&tmp, &dest).is_err() {
            let _ = fs::remove_file(&tmp);
        }
    }

    fn read_blob(&self, digest: &Digest) -> Result<Vec<u8>, StoreError> {
        let path = self.blob_path(digest);
        let bytes = read_regular(&path, u64::MAX / 2).map_err(|e| {
            if e.kind() == ErrorKind::InvalidData {
                StoreError::Corrupt {
                    path: path.clone(),
                    reason: e.to_string(),
                }
            } else {
                io_err("read", &path)(e)
            }
        })?;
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
