//! The objects of a [`LocalStore`]: blobs put and verified (a stamp cache spares re-hashing
//! an unchanged blob), records and manifests read and checked against their keys, corrupt
//! entries quarantined, views laid out for people, and results imported from a remote.

use std::fs::{self};
use std::io::ErrorKind;
use std::io::Write as _;
use std::os::unix::fs::{MetadataExt as _, OpenOptionsExt as _, PermissionsExt as _};
use std::path::{Path, PathBuf};

use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::regular_file::{Stamp, hash_regular, read_regular};
use crate::engine::store::layout::{self, Layout};
use crate::engine::store::stamps;
use crate::engine::store::{Artifact, Manifest, Record, Reservation, Store, StoreError, io_err};

use crate::engine::store::local::{LocalStore, MAX_METADATA_BYTES, is_read_only, unique};

impl LocalStore {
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
    pub(super) fn put_file(&self, file: &Path) -> Result<(Digest, u64), StoreError> {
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
        self.link_blob(staged, &digest, size)?;
        if staged != file {
            let _ = fs::remove_file(staged);
        }
        Ok((digest, size))
    }

    /// Publishes the read-only file `staged`, of `digest` and `size`, as that blob (an intact
    /// copy already there stays; a damaged one is set aside).
    fn link_blob(&self, staged: &Path, digest: &Digest, size: u64) -> Result<(), StoreError> {
        let dest = self.blob_path(digest);
        for _ in 0..3 {
            match fs::hard_link(staged, &dest) {
                Ok(()) => {
                    self.remember(digest, &dest);
                    break;
                }
                Err(e) if e.kind() == ErrorKind::AlreadyExists => {
                    if self.known_good(digest, &dest) {
                        break;
                    }
                    if self.verify_blob(digest, Some(size)).is_ok() {
                        self.remember(digest, &dest);
                        break;
                    }
                    self.set_aside(&dest, "corrupt")?;
                }
                Err(e) if is_read_only(&e) => return Err(self.read_only("store a blob")),
                Err(e) => return Err(io_err("publish", &dest)(e)),
            }
        }
        Ok(())
    }

    /// Notes the stamp of a blob this process just published or verified.
    pub(super) fn remember(&self, digest: &Digest, path: &Path) {
        if let Ok(meta) = fs::symlink_metadata(path) {
            let mut known = self
                .verified
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            known.insert(*digest, Stamp::of(&meta));
        }
    }

    /// Whether `path` is still exactly the blob this process published or verified.
    pub(super) fn known_good(&self, digest: &Digest, path: &Path) -> bool {
        let known = self
            .verified
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        known.get(digest).is_some_and(|stamp| {
            fs::symlink_metadata(path)
                .is_ok_and(|m| m.file_type().is_file() && Stamp::of(&m) == *stamp)
        })
    }

    /// Publishes `bytes`, already checked to have `digest`, as that blob; nothing is written
    /// when an intact copy is there.
    fn put_checked_bytes(&self, digest: &Digest, bytes: &[u8]) -> Result<(), StoreError> {
        if self.known_good(digest, &self.blob_path(digest)) {
            return Ok(());
        }
        let tmp = self.root.join("tmp").join(format!("blob-{}", unique()));
        let written = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o444)
            .open(&tmp)
            .and_then(|mut f| f.write_all(bytes));
        if let Err(e) = written {
            let _ = fs::remove_file(&tmp);
            return Err(io_err("write", &tmp)(e));
        }
        let linked = self.link_blob(&tmp, digest, bytes.len() as u64);
        let _ = fs::remove_file(&tmp);
        linked
    }

    pub(super) fn put_bytes(&self, bytes: &[u8]) -> Result<Digest, StoreError> {
        let digest = Digest::of(bytes);
        self.put_checked_bytes(&digest, bytes)?;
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
    pub(super) fn quarantine(&self, key: &Fingerprint) -> Result<(), StoreError> {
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
    pub(super) fn verify_artifact(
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
    pub(super) fn check_artifact_stamped(
        &self,
        key: &Fingerprint,
        r: &Record,
    ) -> Result<Manifest, String> {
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
    pub(super) fn publish_record(
        &self,
        reservation: &Reservation,
        record: &Record,
    ) -> Result<(), StoreError> {
        let tmp = self.root.join("tmp").join(format!("record-{}", unique()));
        let bytes = serde_json::to_vec_pretty(record).expect("records serialize");
        fs::write(&tmp, bytes).map_err(io_err("write", &tmp))?;
        let dest = self.record_path(&reservation.key);
        let linked = fs::hard_link(&tmp, &dest);
        let _ = fs::remove_file(&tmp);
        match linked {
            Ok(()) => {}
            Err(e) if e.kind() == ErrorKind::AlreadyExists => {}
            Err(e) => return Err(io_err("publish", &dest)(e)),
        }
        let _ = fs::remove_file(self.failed_log_path(&reservation.key));
        Ok(())
    }

    /// Publishes a result pulled from a remote: each verified blob — downloaded to a file,
    /// or checked bytes (`inline`) — into `cas/`, then `record`, as a commit does.
    pub(crate) fn import(
        &self,
        reservation: Reservation,
        record: Record,
        manifest: &Manifest,
        blobs: &[(Digest, PathBuf)],
        inline: &[(Digest, &[u8])],
    ) -> Result<Artifact, StoreError> {
        for (digest, bytes) in inline {
            self.put_checked_bytes(digest, bytes)?;
        }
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
