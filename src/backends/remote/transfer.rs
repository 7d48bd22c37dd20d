//! Moving one result between the local cache and a remote, verified on the way in (the
//! record's own checks are [`wire`](crate::backends::remote::wire)'s).

use std::fs::{self, File};
use std::io::{self, Write};
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

use crate::backends::remote::wire::{
    INLINE_MAX, INLINE_TOTAL, RemoteRecord, Served, blob_name, encode, read_record, record_name,
};
use crate::backends::remote::{Remote, RemoteError};
use crate::backends::remote::{parallel, repair};
use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::store::{Artifact, Check, LocalStore, Lookup, Store};

/// The largest log taken from a remote.
const MAX_LOG_BYTES: u64 = 1 << 30;

/// What a blob's size must be: what its manifest says, or (for the manifest and the log,
/// whose sizes no record holds) at most a bound.
#[derive(Clone, Copy)]
enum Size {
    Exactly(u64),
    AtMost(u64),
}

/// What a pull of one key found.
#[derive(Debug)]
pub enum Pulled {
    /// The result is in the local cache now, with the bytes downloaded (inlined ones apart).
    Got(Box<Artifact>, u64),
    /// It already was (another process put it there).
    Local(Box<Artifact>),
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

/// Puts blob `digest` of `served` at `to`: from the record when inlined there (its digest was
/// checked on reading), else downloaded and checked.
fn stage_blob(
    remote: &dyn Remote,
    served: &Served,
    digest: &Digest,
    size: Size,
    to: &Path,
) -> Result<Result<(), String>, RemoteError> {
    let Some(bytes) = served.inline.get(digest) else {
        return fetch_blob(remote, digest, size, to);
    };
    if let Err(why) = size_fits(digest, size, bytes) {
        return Ok(Err(why));
    }
    fs::write(to, bytes).map_err(|e| RemoteError::Object {
        remote: remote.describe(),
        action: "stage",
        name: blob_name(digest),
        detail: e.to_string(),
    })?;
    Ok(Ok(()))
}

/// Pulls the result `fp` from `remote` into `store`, verified (see the module notes): one
/// request for the record (which carries the small blobs), then the other blobs, up to
/// `transfers` at once (pulls running together share the remote's bound).
pub fn pull(
    store: &LocalStore,
    remote: &dyn Remote,
    fp: &Fingerprint,
    transfers: usize,
) -> Result<Pulled, RemoteError> {
    let reservation = match store.reserve_import(fp)? {
        Lookup::Hit(a) => return Ok(Pulled::Local(a)),
        Lookup::Miss(r) => r,
    };
    let reject = |why: String| Ok(Pulled::Rejected(format!("{}: {why}", remote.describe())));
    let served = match read_record(remote, fp)? {
        RemoteRecord::Absent => return Ok(Pulled::Absent),
        RemoteRecord::Valid(r) => *r,
        RemoteRecord::OtherFormat(why) | RemoteRecord::Broken(why) => return reject(why),
    };
    let record = &served.record;
    let (manifest, manifest_bytes) = match served.manifest(remote)? {
        Ok(m) => m,
        Err(why) => {
            if !served.inline.contains_key(&record.outputs) {
                repair::suspect(store, &record.outputs);
            }
            return reject(format!("record {}: {why}", record_name(fp)));
        }
    };
    // Downloads go to a folder of the reservation, made only if something is downloaded.
    let staging = reservation.out_dir().with_file_name("pulled");
    // Every other blob once: the log, then the files (a digest may recur). Inlined ones are
    // published from the record's bytes (an executable one through a file, for its mode).
    let mut wanted: Vec<(Digest, Size, bool)> =
        vec![(record.log, Size::AtMost(MAX_LOG_BYTES), false)];
    for entry in manifest.files.values() {
        if entry.digest != record.outputs && wanted.iter().all(|w| w.0 != entry.digest) {
            wanted.push((entry.digest, Size::Exactly(entry.size), entry.executable));
        }
    }
    // The manifest's bytes are checked against its digest already, inlined or not.
    let mut inline: Vec<(Digest, &[u8])> = vec![(record.outputs, &manifest_bytes)];
    let mut fetch: Vec<(Digest, Size, PathBuf, bool)> = Vec::new();
    for (d, size, exec) in wanted {
        match served.inline.get(&d) {
            Some(bytes) if !exec => {
                if let Err(why) = size_fits(&d, size, bytes) {
                    return reject(why);
                }
                inline.push((d, bytes));
            }
            _ => fetch.push((d, size, staging.join(format!("blob-{}", fetch.len())), exec)),
        }
    }
    if !fetch.is_empty() {
        fs::create_dir_all(&staging).map_err(crate::engine::store::io_err("create", &staging))?;
    }
    let fetched = parallel::each(&fetch, transfers, |(d, size, to, exec)| {
        let got = stage_blob(remote, &served, d, *size, to)?;
        if got.is_ok() && *exec {
            let _ = fs::set_permissions(to, fs::Permissions::from_mode(0o755));
        }
        // A wrong blob stops the others as an error would.
        got.map_err(Stop::Rejected)
    });
    let mut downloaded = 0u64;
    for (w, r) in fetch.iter().zip(fetched) {
        match r {
            Some(Ok(())) => {}
            Some(Err(Stop::Rejected(why))) => {
                if !served.inline.contains_key(&w.0) {
                    repair::suspect(store, &w.0);
                }
                return reject(why);
            }
            Some(Err(Stop::Failed(e))) => return Err(e),
            None => continue, // skipped after another's failure, which is returned above
        }
        if let Size::Exactly(n) = w.1
            && !served.inline.contains_key(&w.0)
        {
            downloaded += n;
        }
    }
    let files: Vec<(Digest, PathBuf)> = fetch.into_iter().map(|(d, _, to, _)| (d, to)).collect();
    let artifact = store.import(
        reservation,
        served.record.clone(),
        &manifest,
        &files,
        &inline,
    )?;
    Ok(Pulled::Got(Box::new(artifact), downloaded))
}

/// Why inlined `bytes` cannot be blob `d` of `size`, if they cannot.
fn size_fits(d: &Digest, size: Size, bytes: &[u8]) -> Result<(), String> {
    match size {
        Size::Exactly(n) if n != bytes.len() as u64 => Err(format!(
            "inline part {} has {} bytes, its record says {n}",
            d.short(),
            bytes.len()
        )),
        Size::AtMost(n) if bytes.len() as u64 > n => Err(format!(
            "inline part {} is larger than {n} bytes",
            d.short()
        )),
        _ => Ok(()),
    }
}

/// Why a transfer among several stopped the rest.
enum Stop {
    /// The remote's bytes are wrong: why.
    Rejected(String),
    /// The remote or the local cache failed.
    Failed(RemoteError),
}

impl From<RemoteError> for Stop {
    fn from(e: RemoteError) -> Stop {
        Stop::Failed(e)
    }
}

/// What a push of one result did.
#[derive(Debug, Default, Clone, Copy)]
pub struct Pushed {
    /// Blobs uploaded (those the remote lacked).
    pub blobs: usize,
    /// Their bytes.
    pub bytes: u64,
}

/// Pushes the result `fp` of `store` to `remote`: the blobs too large to inline that it
/// lacks or holds wrong ([`repair`]; `repair`: every one checked), up to `transfers` at
/// once, then the record, which carries the small ones and is signed where this client has
/// a key.
pub fn push(
    store: &LocalStore,
    remote: &dyn Remote,
    fp: &Fingerprint,
    transfers: usize,
    repair: bool,
) -> Result<Pushed, RemoteError> {
    if !remote.writable() {
        return Err(RemoteError::ReadOnly {
            remote: remote.describe(),
        });
    }
    let signing = &remote.policy().signing;
    if let Some(why) = signing.push_refusal(&remote.describe()) {
        return Err(RemoteError::Denied {
            remote: remote.describe(),
            detail: why,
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
    let mut blobs: Vec<(Digest, PathBuf, u64)> = Vec::new();
    for d in artifact.blobs() {
        if blobs.iter().any(|b| b.0 == d) {
            continue;
        }
        let path = store.blob_path(&d);
        let len = fs::metadata(&path)
            .map_err(crate::engine::store::io_err("read", &path))?
            .len();
        blobs.push((d, path, len));
    }
    // The smallest blobs inline, within the record's bound; the rest are uploaded.
    blobs.sort_by_key(|b| b.2);
    let mut inline: Vec<(Digest, Vec<u8>)> = Vec::new();
    let mut inlined = 0u64;
    let mut upload = Vec::new();
    for (d, path, len) in blobs {
        if len <= INLINE_MAX && inlined + len <= INLINE_TOTAL {
            inline.push((d, store.read_blob(&d)?));
            inlined += len;
        } else {
            upload.push((d, path, len));
        }
    }
    let sent = parallel::each(&upload, transfers, |(d, path, len)| {
        // A blob of its size is taken as there (blobs are content-addressed) unless the rules
        // of `repair` look at its bytes; one of another size (truncated, replaced) is
        // uploaded again.
        if repair::holds(store, remote, d, *len, repair)? {
            return Ok(None);
        }
        remote.put(&blob_name(d), path)?;
        repair::replaced(store, d);
        Ok::<_, RemoteError>(Some(*len))
    });
    let mut pushed = Pushed::default();
    for r in sent.into_iter().flatten() {
        if let Some(len) = r? {
            pushed.blobs += 1;
            pushed.bytes += len;
        }
    }
    let record = &artifact.record;
    let signature = signing.sign(fp, &record.outputs, &record.log);
    let bytes = encode(record, &inline, signature.as_ref());
    let staged = store
        .root()
        .join("tmp")
        .join(format!("push-{}", crate::engine::store::local::unique()));
    fs::write(&staged, bytes).map_err(crate::engine::store::io_err("write", &staged))?;
    let put = remote.put(&record_name(fp), &staged);
    let _ = fs::remove_file(&staged);
    put?;
    Ok(pushed)
}
