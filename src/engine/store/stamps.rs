//! Stat records of verified results: `stamps/<fingerprint>` lists, for every blob a record
//! names (manifest, outputs, log), the (device, inode, size, mtime) it had when it was last
//! hashed and found to match its digest. A cache hit rehashes only the blobs whose stat
//! changed since (Bazel's and make's trade-off: a blob rewritten with its old size and
//! mtime restored is not noticed; blobs are read-only files, and `pipe cache verify`
//! rehashes everything regardless). A missing or unreadable stamp file only means
//! rehashing. Blobs under [`MIN_SIZE`] are not stamped: hashing them costs no more than
//! reading their stamp, and a result made only of them has no stamp file at all.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::regular_file::{Stamp, read_regular};

/// The smallest blob worth a stamp.
pub(crate) const MIN_SIZE: u64 = 64 << 10;

/// The stamps of one record's blobs.
pub(crate) type Stamps = BTreeMap<Digest, Stamp>;

fn path(root: &Path, key: &Fingerprint) -> PathBuf {
    root.join("stamps").join(key.to_hex())
}

/// The stamps recorded for `key` (none when absent or unreadable).
pub(crate) fn read(root: &Path, key: &Fingerprint) -> Stamps {
    let Ok(bytes) = read_regular(&path(root, key), 1 << 20) else {
        return Stamps::new();
    };
    String::from_utf8_lossy(&bytes)
        .lines()
        .filter_map(|line| match Stamp::parse_line(line)? {
            (digest, stamp, "") => Some((digest, stamp)),
            _ => None,
        })
        .collect()
}

/// Records `stamps` for `key`, atomically (a private file renamed into place).
pub(crate) fn write(root: &Path, key: &Fingerprint, stamps: &Stamps, unique: &str) {
    let mut text = String::new();
    for (d, s) in stamps {
        text.push_str(&s.line(d));
        text.push('\n');
    }
    let tmp = root.join("tmp").join(format!("stamps-{unique}"));
    if fs::write(&tmp, text).is_ok() && fs::rename(&tmp, path(root, key)).is_err() {
        let _ = fs::remove_file(&tmp);
    }
}

/// Forgets the stamps of `key` (its record is being set aside).
pub(crate) fn remove(root: &Path, key: &Fingerprint) {
    let _ = fs::remove_file(path(root, key));
}
