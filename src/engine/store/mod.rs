//! Where results live: the [`Store`] trait, and the records and manifests it keeps.
//!
//! Layout (REAPI-shaped, versioned in its path): `ac/<fingerprint>` holds a [`Record`],
//! `cas/<digest>` holds content-addressed blobs (every output file, each output
//! [`Manifest`], each log). Publishing writes blobs first and the record last, and records
//! are create-only, so a reader that finds a record finds everything it names, and a killed
//! writer leaves no entry at all. Every blob is checked against its digest when read back.
//!
//! The trait is small so that a shared directory, an HTTP cache with the Bazel layout or
//! an S3 bucket can sit behind it: none of its operations needs a conditional write, since
//! blobs are idempotent and a record is only ever written once its blobs are in place.

pub(crate) mod layout;
pub(crate) mod local;
mod local_objects;
mod maintenance;
mod manifest_paths;
mod memory;
mod outputs;
mod read_only;
mod stamps;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use local::{LocalStore, RecordRead, RunGuard};
pub(crate) use maintenance::pipeline_tag;
pub use maintenance::{
    Experiment, GcReport, Journal, JournalEntry, JournalName, Journals, Usage, VerifyReport,
    project_path, valid_experiment_name,
};
pub use manifest_paths::check_output_path;
pub use memory::MemoryStore;
pub use read_only::ReadOnly;

use crate::engine::fingerprint::{Digest, Fingerprint, KeyComponents};

/// The result of one instance: what produced it and where its outputs are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// Record format version.
    pub schema: u32,
    /// Its key.
    pub fingerprint: Fingerprint,
    /// What the key was computed from (for `pipe why` and `pipe show`).
    pub key: KeyComponents,
    /// The instance's name when it ran (informational; not part of the key).
    pub instance: String,
    /// Digest of the output [`Manifest`] blob: the "output digest" consumers hash.
    pub outputs: Digest,
    /// Digest of the log blob.
    pub log: Digest,
    /// When it started, seconds since the Unix epoch.
    pub started_unix: u64,
    /// How long it ran.
    pub duration_s: f64,
    /// Which machine ran it.
    pub host: String,
    /// Which `pipe` ran it.
    pub pipe_version: String,
    /// What decided its bytes besides its key, for results computed with libtorch: the
    /// libtorch version and the instruction-set pin (`engine::isa_pin`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub numerics: BTreeMap<String, String>,
}

/// The current record format.
pub const RECORD_SCHEMA: u32 = 1;

/// The files a stage wrote: relative path (with `/`) → blob. Every path is checked when a
/// manifest is read ([`manifest_paths`]), wherever it comes from, so none can leave the
/// folder it is laid out or published in.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "manifest_paths::Unchecked")]
pub struct Manifest {
    /// Path → entry.
    pub files: BTreeMap<String, FileEntry>,
}

/// One output file.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileEntry {
    /// Its blob.
    pub digest: Digest,
    /// Its size in bytes.
    pub size: u64,
    /// Whether it was executable.
    pub executable: bool,
}

/// A committed result, checked.
#[derive(Clone, Debug)]
pub struct Artifact {
    /// Its record.
    pub record: Record,
    /// Its files.
    pub manifest: Manifest,
}

impl Artifact {
    /// Every blob it holds: its files, its manifest, its log.
    pub fn blobs(&self) -> impl Iterator<Item = Digest> + '_ {
        blobs_of(&self.record, &self.manifest)
    }
}

/// Every blob of the result `record` with files `manifest`: its files, the manifest, the log.
pub fn blobs_of<'a>(
    record: &'a Record,
    manifest: &'a Manifest,
) -> impl Iterator<Item = Digest> + 'a {
    manifest
        .files
        .values()
        .map(|f| f.digest)
        .chain([record.outputs, record.log])
}

/// What a non-blocking look at a key found.
#[derive(Debug)]
pub enum Check {
    /// A complete, verified result.
    Hit(Box<Artifact>),
    /// Nothing.
    Miss,
    /// A record whose blobs are missing or do not match their digests; it is recomputed
    /// (never served) by the next reservation.
    Corrupt(String),
}

/// What a reservation found.
pub enum Lookup {
    /// Someone committed the key while we waited for its lock.
    Hit(Box<Artifact>),
    /// The key is ours to compute.
    Miss(Reservation),
}

/// The right to compute one key: its lock plus an empty staging folder, where the stage's
/// private input layout is built too. Committing it is the only way to create a record;
/// dropping it leaves nothing behind in the store.
pub struct Reservation {
    pub(crate) key: Fingerprint,
    pub(crate) dir: PathBuf,
    pub(crate) layout: layout::Layout,
    pub(crate) _lock: Box<dyn Send>,
}

impl Reservation {
    /// The key being computed.
    pub fn key(&self) -> &Fingerprint {
        &self.key
    }

    /// Where the stage writes its outputs.
    pub fn out_dir(&self) -> PathBuf {
        self.dir.join("out")
    }

    /// Where the stage's log goes.
    pub fn log_path(&self) -> PathBuf {
        self.dir.join("log")
    }

    /// Whether the inputs laid out for the stage are still exactly what was laid out: a
    /// result is only recorded from inputs verified complete and unchanged.
    pub fn check_inputs(&self) -> Result<(), String> {
        self.layout.check()
    }
}

impl Drop for Reservation {
    fn drop(&mut self) {
        layout::make_removable(&self.dir);
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The parts of a record the executor knows; the store adds the digests.
#[derive(Clone, Debug)]
pub struct RecordDraft {
    /// The key components.
    pub key: KeyComponents,
    /// The instance's name.
    pub instance: String,
    /// Start time, seconds since the Unix epoch.
    pub started_unix: u64,
    /// Run time.
    pub duration_s: f64,
    /// What decided the bytes (the libtorch version and pin of the process that computed it).
    pub numerics: BTreeMap<String, String>,
}

impl RecordDraft {
    /// The record of the result committed under `key`, with its manifest and log blobs.
    pub(crate) fn into_record(self, key: Fingerprint, outputs: Digest, log: Digest) -> Record {
        Record {
            schema: RECORD_SCHEMA,
            fingerprint: key,
            key: self.key,
            instance: self.instance,
            outputs,
            log,
            started_unix: self.started_unix,
            duration_s: self.duration_s,
            host: self::outputs::hostname(),
            pipe_version: env!("CARGO_PKG_VERSION").to_string(),
            numerics: self.numerics,
        }
    }
}

/// A store operation that failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A filesystem operation failed.
    #[error("failed to {action} `{}`", path.display())]
    Io {
        /// What was being done ("write", "read", "lock", …).
        action: &'static str,
        /// On what.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Something in the store is not what its name says.
    #[error("corrupt cache entry `{}`: {reason}", path.display())]
    Corrupt {
        /// The entry.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A write was attempted through a read-only store.
    #[error("the cache at `{location}` is open read-only and cannot {action}")]
    ReadOnly {
        /// The store.
        location: String,
        /// What was attempted.
        action: &'static str,
    },
    /// Another process holds what this operation needs.
    #[error("the cache at `{}` is busy: {why}", path.display())]
    Busy {
        /// The lock.
        path: PathBuf,
        /// Who holds it.
        why: String,
    },
}

pub(crate) fn io_err(
    action: &'static str,
    path: &Path,
) -> impl FnOnce(std::io::Error) -> StoreError {
    let path = path.to_path_buf();
    move |source| StoreError::Io {
        action,
        path,
        source,
    }
}

/// A place results are kept.
pub trait Store: Send + Sync {
    /// Where it is, for messages.
    fn location(&self) -> String;

    /// Looks at `key` without waiting: a verified hit, nothing, or a corrupt entry.
    fn check(&self, key: &Fingerprint) -> Result<Check, StoreError>;

    /// Waits for `key`'s lock, then looks again: a hit someone else just committed, or a
    /// reservation to compute it. A corrupt entry is set aside first.
    fn reserve(&self, key: &Fingerprint) -> Result<Lookup, StoreError>;

    /// Publishes what the reservation's stage wrote: blobs, then the manifest, then the
    /// record.
    fn commit(&self, reservation: Reservation, draft: RecordDraft) -> Result<Artifact, StoreError>;

    /// Lays an input artifact's files out, read-only, in the reservation's private input
    /// folder `slot` (a name the caller makes unique per input) and returns that folder.
    fn lay_out(
        &self,
        reservation: &mut Reservation,
        slot: &str,
        manifest: &Manifest,
    ) -> Result<PathBuf, StoreError>;

    /// Keeps the log of a failed attempt (for `pipe show`); it is never served as a result.
    fn keep_failed_log(&self, _reservation: &Reservation) {}

    /// A blob's bytes, checked against its digest.
    fn read_blob(&self, digest: &Digest) -> Result<Vec<u8>, StoreError>;

    /// The record for `key`, unchecked (for `pipe show` and `pipe why`).
    fn record(&self, key: &Fingerprint) -> Result<Option<Record>, StoreError>;
}
