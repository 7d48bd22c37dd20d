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
use std::os::unix::fs::OpenOptionsExt as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::engine::fingerprint::{Digest, Fingerprint, canonical_json};
use crate::engine::regular_file::{self as files, Stamp, read_regular};
use crate::engine::store::layout::{self, Layout};
use crate::engine::store::{
    Artifact, Check, FileEntry, Lookup, Manifest, Record, RecordDraft, Reservation, Store,
    StoreError, io_err,
};
use crate::engine::store::{outputs, stamps};

/// The largest record, journal or manifest read back (they are small JSON files).
pub(super) const MAX_METADATA_BYTES: u64 = 256 << 20;

/// The store under a local folder.
#[derive(Clone, Debug)]
pub struct LocalStore {
    pub(crate) root: PathBuf,
    /// Blobs this process published or verified, with the stamp they had then: blobs are
    /// immutable, so one whose stamp is unchanged needs no second hash when a later output
    /// has the same digest.
    pub(super) verified: Arc<Mutex<HashMap<Digest, Stamp>>>,
}

static NONCE: AtomicU64 = AtomicU64::new(0);

pub(crate) fn unique() -> String {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    // The process id once (a system call each time otherwise, several per pulled result).
    static PID: std::sync::OnceLock<u32> = std::sync::OnceLock::new();
    format!(
        "{}-{}-{}",
        PID.get_or_init(std::process::id),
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

    pub(super) fn failed_log_path(&self, key: &Fingerprint) -> PathBuf {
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
        self.reserve_folder(key, true)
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

impl LocalStore {
    /// A reservation for a result pulled from a remote: locked and checked as
    /// [`reserve`](Store::reserve)'s, its folder not made (a pull makes it only when it
    /// downloads blobs into it).
    pub(crate) fn reserve_import(&self, key: &Fingerprint) -> Result<Lookup, StoreError> {
        self.reserve_folder(key, false)
    }

    /// [`reserve`](Store::reserve), with its folder, `out/` and `log` made when `make`.
    fn reserve_folder(&self, key: &Fingerprint, make: bool) -> Result<Lookup, StoreError> {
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
        if make {
            let out = dir.join("out");
            match fs::create_dir_all(&out) {
                Ok(()) => {}
                Err(e) if is_read_only(&e) => return Err(self.read_only("compute a result")),
                Err(e) => return Err(io_err("create", &out)(e)),
            }
            let log = dir.join("log");
            File::create(&log).map_err(io_err("create", &log))?;
        }
        Ok(Lookup::Miss(Reservation {
            key: *key,
            dir,
            layout: Layout::default(),
            _lock: Box::new(lock),
        }))
    }
}
