//! Moving one result between the local cache and a remote, verified on the way in.

use std::fs::{self, File};
use std::io::{self, Write};
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

use crate::backends::remote::{Remote, RemoteError};
use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::store::{
    Artifact, Check, LocalStore, Lookup, Manifest, RECORD_SCHEMA, Record, Store,
};

/// The largest record or manifest taken from a remote.
pub(super) const MAX_METADATA_BYTES: u64 = 64 << 20;
/// The largest log taken from a remote.
const MAX_LOG_BYTES: u64 = 1 << 30;

/// What a blob's size must be: what its manifest says, or (for the manifest and the log,
/// whose sizes no record holds) at most a bound.
#[derive(Clone, Copy)]
enum Size {
    Exactly(u64),
    AtMost(u64),
}

/// The folder of blobs on a remote, and of records.
pub(super) const BLOBS: &str = "cas/";
pub(super) const RECORDS: &str = "ac/";

pub(super) fn blob_name(d: &Digest) -> String {
    format!("{BLOBS}{}", d.to_hex())
}

pub(super) fn record_name(fp: &Fingerprint) -> String {
    format!("{RECORDS}{}", fp.to_hex())
}

/// A remote's record for a key, as read and checked.
pub(super) enum RemoteRecord {
    /// The remote has none.
    Absent,
    /// It parses, has this cache format and belongs to its key.
    Valid(Box<Record>),
    /// It is of another cache format (another `pipe`'s): why, for messages.
    OtherFormat(String),
    /// It cannot be served: why.
    Broken(String),
}

/// Reads and checks the record `remote` holds for `fp`.
pub(super) fn read_record(
    remote: &dyn Remote,
    fp: &Fingerprint,
) -> Result<RemoteRecord, RemoteError> {
    let name = record_name(fp);
    let mut bytes = Vec::new();
    match remote.get(&name, &mut bytes, MAX_METADATA_BYTES) {
        Ok(true) => {}
        Ok(false) => return Ok(RemoteRecord::Absent),
        Err(e @ RemoteError::TooLarge { .. }) => return Ok(RemoteRecord::Broken(e.to_string())),
        Err(e) => return Err(e),
    }
    let value: serde_json::Value = match serde_json::from_slice(&bytes) {
        Ok(v) => v,
        Err(e) => {
            return Ok(RemoteRecord::Broken(format!(
                "record {name} is not JSON: {e}"
            )));
        }
    };
    let schema = value.get("schema").and_then(serde_json::Value::as_u64);
    if schema != Some(u64::from(RECORD_SCHEMA)) {
        return Ok(RemoteRecord::OtherFormat(format!(
            "record {name} is of another cache format (schema {}; this pipe reads {RECORD_SCHEMA})",
            schema.map_or_else(|| "none".to_string(), |s| s.to_string())
        )));
    }
    let record: Record = match serde_json::from_value(value) {
        Ok(r) => r,
        Err(e) => {
            return Ok(RemoteRecord::Broken(format!(
                "record {name} does not parse: {e}"
            )));
        }
    };
    if record.fingerprint != *fp || record.key.fingerprint() != *fp {
        return Ok(RemoteRecord::Broken(format!(
            "record {name} does not belong to its key"
        )));
    }
    Ok(RemoteRecord::Valid(Box::new(record)))
}

/// What a pull of one key found.
#[derive(Debug)]
pub enum Pulled {
    /// The result is in the local cache now (or already was), with the bytes downloaded.
    Got(Box<Artifact>, u64),
    /// The remote does not have it.
    Absent,
    /// The remote's copy is wrong: the message names remote and object; nothing of it
    /// entered the local cache.
    Rejected(String),
}

/// A file being downloaded, hashed as it is written.
struct Hashing {
    file: File,
    hasher: blake3::Hasher,
    len: u64,
}

impl Write for Hashing {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.file.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.len += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

/// Downloads blob `digest` to `to`, checking its digest and `size` while it streams.
/// `Ok(Err(why))` when the remote's bytes are wrong or missing.
fn fetch_blob(
    remote: &dyn Remote,
    digest: &Digest,
    size: Size,
    to: &Path,
) -> Result<Result<(), String>, RemoteError> {
    let name = blob_name(digest);
    let file = File::create(to).map_err(|e| RemoteError::Object {
        remote: remote.describe(),
        action: "stage",
        name: name.clone(),
        detail: e.to_string(),
    })?;
    let mut sink = Hashing {
        file,
        hasher: blake3::Hasher::new(),
        len: 0,
    };
    let limit = match size {
        Size::Exactly(n) | Size::AtMost(n) => n,
    };
    let found = match remote.get(&name, &mut sink, limit) {
        Ok(found) => found,
        Err(RemoteError::TooLarge { .. }) => {
            return Ok(Err(format!(
                "blob {name} is larger than {}",
                match size {
                    Size::Exactly(_) => "its record says".to_string(),
                    Size::AtMost(n) => format!("{n} bytes"),
                }
            )));
        }
        Err(e) => return Err(e),
    };
    if !found {
        return Ok(Err(format!("blob {name} is missing")));
    }
    if let Size::Exactly(n) = size
        && n != sink.len
    {
        return Ok(Err(format!(
            "blob {name} has {} bytes, its record says {n}",
            sink.len
        )));
    }
    if Digest::from_hash(sink.hasher.finalize()) != *digest {
        return Ok(Err(format!("blob {name} does not match its digest")));
    }
    Ok(Ok(()))
}

/// Pulls the result `fp` from `remote` into `store`, verified (see the module notes).
pub fn pull(
    store: &LocalStore,
    remote: &dyn Remote,
    fp: &Fingerprint,
) -> Result<Pulled, RemoteError> {
    let reservation = match store.reserve(fp)? {
        Lookup::Hit(a) => return Ok(Pulled::Got(a, 0)),
        Lookup::Miss(r) => r,
    };
    let reject = |why: String| Ok(Pulled::Rejected(format!("{}: {why}", remote.describe())));
    let record = match read_record(remote, fp)? {
        RemoteRecord::Absent => return Ok(Pulled::Absent),
        RemoteRecord::Valid(r) => *r,
        RemoteRecord::OtherFormat(why) | RemoteRecord::Broken(why) => return reject(why),
    };
    let staging = reservation.out_dir().with_file_name("pulled");
    fs::create_dir_all(&staging).map_err(crate::engine::store::io_err("create", &staging))?;
    let mut downloaded = 0u64;
    let manifest_path = staging.join("manifest");
    if let Err(why) = fetch_blob(
        remote,
        &record.outputs,
        Size::AtMost(MAX_METADATA_BYTES),
        &manifest_path,
    )? {
        return reject(why);
    }
    let manifest: Manifest = match fs::read(&manifest_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
    {
        Some(m) => m,
        None => {
            return reject(format!(
                "manifest {} does not parse",
                blob_name(&record.outputs)
            ));
        }
    };
    let mut blobs: Vec<(Digest, PathBuf)> = vec![(record.outputs, manifest_path)];
    let log_path = staging.join("log");
    if let Err(why) = fetch_blob(remote, &record.log, Size::AtMost(MAX_LOG_BYTES), &log_path)? {
        return reject(why);
    }
    blobs.push((record.log, log_path));
    for (k, entry) in manifest.files.values().enumerate() {
        if blobs.iter().any(|(d, _)| *d == entry.digest) {
            continue;
        }
        let to = staging.join(format!("file-{k}"));
        if let Err(why) = fetch_blob(remote, &entry.digest, Size::Exactly(entry.size), &to)? {
            return reject(why);
        }
        if entry.executable {
            let _ = fs::set_permissions(&to, fs::Permissions::from_mode(0o755));
        }
        downloaded += entry.size;
        blobs.push((entry.digest, to));
    }
    let artifact = store.import(reservation, record, &manifest, &blobs)?;
    Ok(Pulled::Got(Box::new(artifact), downloaded))
}

/// What a push of one result did.
#[derive(Debug, Default, Clone, Copy)]
pub struct Pushed {
    /// Blobs uploaded (those the remote lacked).
    pub blobs: usize,
    /// Their bytes.
    pub bytes: u64,
}

/// Pushes the result `fp` of `store` to `remote`: blobs it lacks, then the record.
pub fn push(
    store: &LocalStore,
    remote: &dyn Remote,
    fp: &Fingerprint,
) -> Result<Pushed, RemoteError> {
    if !remote.writable() {
        return Err(RemoteError::ReadOnly {
            remote: remote.describe(),
        });
    }
    let artifact = match store.check(fp)? {
        Check::Hit(a) => a,
        Check::Miss | Check::Corrupt(_) => {
            return Err(RemoteError::Object {
                remote: remote.describe(),
                action: "push",
                name: record_name(fp),
                detail: "it is not (intact) in the local cache".to_string(),
            });
        }
    };
    let mut pushed = Pushed::default();
    for d in artifact.blobs() {
        let name = blob_name(&d);
        let path = store.blob_path(&d);
        let len = fs::metadata(&path)
            .map_err(crate::engine::store::io_err("read", &path))?
            .len();
        // A blob of its size is taken as there (blobs are content-addressed); one of another
        // size (truncated, replaced) is uploaded again.
        if remote.size(&name)? == Some(len) {
            continue;
        }
        remote.put(&name, &path)?;
        pushed.blobs += 1;
        pushed.bytes += len;
    }
    remote.put(&record_name(fp), &store.record_path(fp))?;
    Ok(pushed)
}

/// The record `remote` holds for `fp`, if it has one that parses and belongs to its key.
pub fn remote_record(remote: &dyn Remote, fp: &Fingerprint) -> Result<Option<Record>, RemoteError> {
    Ok(match read_record(remote, fp)? {
        RemoteRecord::Valid(r) => Some(*r),
        _ => None,
    })
}
