//! [`MemoryStore`]: records and blobs in memory, for engine tests that need no cache folder
//! and for embedding the engine. It keeps the local store's contract — a reservation per
//! key (a second reserver waits, then finds the hit), blobs before the record, every blob
//! checked against its digest when served — and stages still read and write real folders:
//! a scratch folder, removed with the store, holds staging and laid-out inputs.

use std::collections::{HashMap, HashSet};
use std::fs;
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};

use crate::engine::fingerprint::{Digest, Fingerprint, canonical_json};
use crate::engine::store::layout::{self, Layout};
use crate::engine::store::{
    Artifact, Check, FileEntry, Lookup, Manifest, Record, RecordDraft, Reservation, Store,
    StoreError, io_err, outputs,
};

/// A store in memory (see the module doc).
pub struct MemoryStore {
    inner: Arc<Inner>,
    scratch: PathBuf,
}

#[derive(Default)]
struct Inner {
    records: Mutex<HashMap<Fingerprint, Record>>,
    blobs: Mutex<HashMap<Digest, Vec<u8>>>,
    busy: Mutex<HashSet<Fingerprint>>,
    freed: Condvar,
}

/// Holds one key's reservation until dropped.
struct KeyLock {
    inner: Arc<Inner>,
    key: Fingerprint,
}

impl Drop for KeyLock {
    fn drop(&mut self) {
        lock(&self.inner.busy).remove(&self.key);
        self.inner.freed.notify_all();
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl MemoryStore {
    /// An empty store, its scratch folder under the system's temporary folder.
    pub fn new() -> Result<MemoryStore, StoreError> {
        let scratch = std::env::temp_dir().join(format!(
            "pipe-memory-store-{}",
            crate::engine::store::local::unique()
        ));
        fs::create_dir_all(scratch.join("cas")).map_err(io_err("create", &scratch))?;
        Ok(MemoryStore {
            inner: Arc::default(),
            scratch,
        })
    }

    /// How many records it holds.
    pub fn records(&self) -> usize {
        lock(&self.inner.records).len()
    }

    /// Replaces a blob's bytes (tests of corruption).
    pub fn tamper(&self, digest: &Digest, bytes: Vec<u8>) {
        lock(&self.inner.blobs).insert(*digest, bytes);
    }

    fn put(&self, bytes: Vec<u8>) -> Digest {
        let digest = Digest::of(&bytes);
        lock(&self.inner.blobs).entry(digest).or_insert(bytes);
        digest
    }

    fn verified(&self, digest: &Digest) -> Result<Vec<u8>, String> {
        match lock(&self.inner.blobs).get(digest) {
            None => Err(format!("blob `{}` is missing", digest.short())),
            Some(b) if Digest::of(b) != *digest => Err(format!(
                "blob `{}` does not match its digest",
                digest.short()
            )),
            Some(b) => Ok(b.clone()),
        }
    }

    fn artifact(&self, record: &Record) -> Result<Manifest, String> {
        let bytes = self.verified(&record.outputs)?;
        let manifest: Manifest =
            serde_json::from_slice(&bytes).map_err(|e| format!("manifest does not parse: {e}"))?;
        for (path, f) in &manifest.files {
            self.verified(&f.digest)
                .map_err(|e| format!("output `{path}`: {e}"))?;
        }
        self.verified(&record.log)
            .map_err(|e| format!("log: {e}"))?;
        Ok(manifest)
    }

    /// A blob as a read-only file of the scratch folder, for laying inputs out.
    fn blob_file(&self, digest: &Digest) -> Result<PathBuf, StoreError> {
        let path = self.scratch.join("cas").join(digest.to_hex());
        if !path.exists() {
            let bytes = self
                .verified(digest)
                .map_err(|reason| StoreError::Corrupt {
                    path: path.clone(),
                    reason,
                })?;
            let tmp = self
                .scratch
                .join(format!("blob-{}", crate::engine::store::local::unique()));
            fs::write(&tmp, bytes).map_err(io_err("write", &tmp))?;
            fs::set_permissions(&tmp, fs::Permissions::from_mode(0o444))
                .map_err(io_err("chmod", &tmp))?;
            fs::rename(&tmp, &path).map_err(io_err("publish", &path))?;
        }
        Ok(path)
    }
}

impl Drop for MemoryStore {
    fn drop(&mut self) {
        layout::make_removable(&self.scratch);
        let _ = fs::remove_dir_all(&self.scratch);
    }
}

impl Store for MemoryStore {
    fn location(&self) -> String {
        "memory".to_string()
    }

    fn check(&self, key: &Fingerprint) -> Result<Check, StoreError> {
        let Some(record) = lock(&self.inner.records).get(key).cloned() else {
            return Ok(Check::Miss);
        };
        Ok(match self.artifact(&record) {
            Ok(manifest) => Check::Hit(Box::new(Artifact { record, manifest })),
            Err(why) => Check::Corrupt(why),
        })
    }

    fn reserve(&self, key: &Fingerprint) -> Result<Lookup, StoreError> {
        {
            let mut busy = lock(&self.inner.busy);
            while busy.contains(key) {
                busy = self
                    .inner
                    .freed
                    .wait(busy)
                    .unwrap_or_else(PoisonError::into_inner);
            }
            busy.insert(*key);
        }
        let key_lock = KeyLock {
            inner: Arc::clone(&self.inner),
            key: *key,
        };
        match self.check(key)? {
            Check::Hit(a) => return Ok(Lookup::Hit(a)),
            Check::Corrupt(_) => {
                lock(&self.inner.records).remove(key);
            }
            Check::Miss => {}
        }
        let dir = self.scratch.join(format!(
            "{}-{}",
            key.short(),
            crate::engine::store::local::unique()
        ));
        fs::create_dir_all(dir.join("out")).map_err(io_err("create", &dir))?;
        fs::write(dir.join("log"), b"").map_err(io_err("create", &dir))?;
        Ok(Lookup::Miss(Reservation {
            key: *key,
            dir,
            layout: Layout::default(),
            _lock: Box::new(key_lock),
        }))
    }

    fn commit(&self, reservation: Reservation, draft: RecordDraft) -> Result<Artifact, StoreError> {
        let mut manifest = Manifest::default();
        for file in outputs::walk(&reservation.out_dir())? {
            let bytes = fs::read(&file.path).map_err(io_err("read", &file.path))?;
            let size = bytes.len() as u64;
            manifest.files.insert(
                file.rel,
                FileEntry {
                    digest: self.put(bytes),
                    size,
                    executable: file.executable,
                },
            );
        }
        let outputs = self.put(canonical_json(&manifest));
        let log_path = reservation.log_path();
        let log = self.put(fs::read(&log_path).map_err(io_err("read", &log_path))?);
        let record = draft.into_record(reservation.key, outputs, log);
        lock(&self.inner.records)
            .entry(reservation.key)
            .or_insert_with(|| record.clone());
        drop(reservation);
        Ok(Artifact { record, manifest })
    }

    fn lay_out(
        &self,
        reservation: &mut Reservation,
        slot: &str,
        manifest: &Manifest,
    ) -> Result<PathBuf, StoreError> {
        let mut files = HashMap::new();
        for f in manifest.files.values() {
            files.insert(f.digest, self.blob_file(&f.digest)?);
        }
        let dest = reservation.dir.join(format!("in-{slot}"));
        layout::lay_out(
            manifest,
            &dest,
            |d| files.get(d).cloned().unwrap_or_default(),
            &mut reservation.layout,
        )?;
        Ok(dest)
    }

    fn read_blob(&self, digest: &Digest) -> Result<Vec<u8>, StoreError> {
        self.verified(digest).map_err(|reason| StoreError::Corrupt {
            path: Path::new("memory").join(digest.to_hex()),
            reason,
        })
    }

    fn record(&self, key: &Fingerprint) -> Result<Option<Record>, StoreError> {
        Ok(lock(&self.inner.records).get(key).cloned())
    }
}
