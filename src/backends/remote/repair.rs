//! Mending a remote where a wrong blob sits under a right name. Blobs are content-addressed,
//! so a push skips one the remote already has; but a writer of the bucket can plant wrong
//! bytes of the right size at a name before the honest push, and a push that only compared
//! sizes would skip it for good while every pull rejected it. So a push looks harder at a
//! blob it would skip when:
//!
//! - the remote is cheap to read (a `dir`): always, by hashing what is there;
//! - this cache's own pull rejected that blob ([`suspect`]: a mark in `suspects/` of the
//!   local cache, cleared once the blob is found right or replaced);
//! - `pipe cache push --repair` asks, whatever the remote.
//!
//! A blob found wrong is uploaded again over it.

use std::fs;
use std::io::{self, Write};
use std::path::PathBuf;

use crate::backends::remote::wire::blob_name;
use crate::backends::remote::{Remote, RemoteError};
use crate::engine::fingerprint::Digest;
use crate::engine::store::LocalStore;

fn mark(store: &LocalStore, d: &Digest) -> PathBuf {
    store.root().join("suspects").join(d.to_hex())
}

/// Notes that a remote served wrong bytes for blob `d` (best effort: a mark that cannot be
/// written only costs the repair).
pub(super) fn suspect(store: &LocalStore, d: &Digest) {
    let path = mark(store, d);
    if let Some(dir) = path.parent() {
        let _ = fs::create_dir_all(dir);
    }
    let _ = fs::write(path, b"");
}

/// Whether a pull of this cache found blob `d` wrong on a remote.
fn suspected(store: &LocalStore, d: &Digest) -> bool {
    fs::symlink_metadata(mark(store, d)).is_ok()
}

/// Forgets a suspicion once the remote's blob is right.
fn cleared(store: &LocalStore, d: &Digest) {
    let _ = fs::remove_file(mark(store, d));
}

/// A sink that only hashes.
struct Hasher(blake3::Hasher, u64);

impl Write for Hasher {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.update(buf);
        self.1 += buf.len() as u64;
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// Whether `remote` holds blob `d` of `len` bytes intact: its size, and, where the module's
/// rules ask (`repair`: always), its bytes.
pub(super) fn holds(
    store: &LocalStore,
    remote: &dyn Remote,
    d: &Digest,
    len: u64,
    repair: bool,
) -> Result<bool, RemoteError> {
    let name = blob_name(d);
    if remote.size(&name)? != Some(len) {
        return Ok(false);
    }
    if !(repair || remote.cheap_reads() || suspected(store, d)) {
        return Ok(true);
    }
    let mut sink = Hasher(blake3::Hasher::new(), 0);
    let intact = match remote.get(&name, &mut sink, len) {
        Ok(found) => found && sink.1 == len && Digest::from_hash(sink.0.finalize()) == *d,
        Err(RemoteError::TooLarge { .. }) => false,
        Err(e) => return Err(e),
    };
    if intact {
        cleared(store, d);
    }
    Ok(intact)
}

/// After blob `d` was uploaded again.
pub(super) fn replaced(store: &LocalStore, d: &Digest) {
    cleared(store, d);
}
