//! [`DepStamps`]: the digests of the project files that `deps:` name, remembered by their
//! stat (device, inode, size, mtime) so that an unchanged file costs a `stat`, not a read —
//! the same trade-off as the stamps of cache blobs. The table lives in the cache folder
//! (`v1/dep-stamps`, machine-local: it holds absolute paths but never joins a key). A
//! stamp is only remembered once the file is a couple of seconds old, so a file written
//! again within its timestamp's resolution right after it was hashed is hashed again
//! (git's "racily clean" rule). Losing the table, or a concurrent run's write to it, only
//! costs rehashing.

use std::collections::HashMap;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::engine::fingerprint::Digest;
use crate::engine::regular_file::{Stamp, hash_regular, read_regular};

/// How old a file's mtime must be before its stamp is trusted by a later run.
const SETTLED_NS: i128 = 2_000_000_000;

/// The largest table read back.
const MAX_TABLE_BYTES: u64 = 256 << 20;

/// Remembered digests of dep files, by path.
#[derive(Debug, Default)]
pub struct DepStamps {
    file: Option<PathBuf>,
    known: Mutex<HashMap<PathBuf, (Stamp, Digest)>>,
    /// Whether a file was hashed since the table was read (else `save` has nothing to do).
    changed: AtomicBool,
}

impl DepStamps {
    /// No table: every file is hashed once per process.
    pub fn none() -> DepStamps {
        DepStamps::default()
    }

    /// The table of the cache folder at `cache_root` (`<cache>/v1`), read now.
    pub fn of_cache(cache_root: &Path) -> DepStamps {
        let file = cache_root.join("dep-stamps");
        let known = read_table(&file);
        DepStamps {
            file: Some(file),
            known: Mutex::new(known),
            changed: AtomicBool::new(false),
        }
    }

    /// The digest and stamp of the regular file at `path`: remembered when its stat is
    /// unchanged, else hashed.
    pub(crate) fn digest(&self, path: &Path) -> io::Result<(Digest, Stamp)> {
        let meta = fs::symlink_metadata(path)?;
        let stamp = Stamp::of(&meta);
        if let Some((s, d)) = self.known.lock().expect("stamps lock").get(path)
            && *s == stamp
        {
            return Ok((*d, stamp));
        }
        let (digest, _, stamp) = hash_regular(path)?;
        self.known
            .lock()
            .expect("stamps lock")
            .insert(path.to_path_buf(), (stamp, digest));
        self.changed.store(true, Ordering::Relaxed);
        Ok((digest, stamp))
    }

    /// Writes what was learned back to the table (merged with what another run wrote
    /// meanwhile), atomically; a failure only means rehashing next time.
    pub fn save(&self) {
        let Some(file) = &self.file else { return };
        if !self.changed.swap(false, Ordering::Relaxed) {
            return;
        }
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| i128::try_from(d.as_nanos()).unwrap_or(i128::MAX));
        let mut table = read_table(file);
        for (path, (stamp, digest)) in self.known.lock().expect("stamps lock").iter() {
            if now - stamp.parts().3 >= SETTLED_NS {
                table.insert(path.clone(), (*stamp, *digest));
            } else {
                table.remove(path);
            }
        }
        let mut text = String::new();
        for (path, (stamp, digest)) in &table {
            if let Some(p) = path.to_str().filter(|p| !p.is_empty() && !p.contains('\n')) {
                text.push_str(&format!("{} {p}\n", stamp.line(digest)));
            }
        }
        let tmp = file.with_extension(format!("tmp-{}", std::process::id()));
        if fs::write(&tmp, text).is_err() || fs::rename(&tmp, file).is_err() {
            let _ = fs::remove_file(&tmp);
        }
    }
}

fn read_table(file: &Path) -> HashMap<PathBuf, (Stamp, Digest)> {
    let Ok(bytes) = read_regular(file, MAX_TABLE_BYTES) else {
        return HashMap::new();
    };
    String::from_utf8_lossy(&bytes)
        .lines()
        .filter_map(|line| match Stamp::parse_line(line)? {
            (_, _, "") => None,
            (digest, stamp, path) => Some((PathBuf::from(path), (stamp, digest))),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unchanged_file_is_not_read_again() {
        let t = tempfile::tempdir().unwrap();
        let f = t.path().join("a.txt");
        fs::write(&f, "one").unwrap();
        let stamps = DepStamps::of_cache(t.path());
        let (d, _) = stamps.digest(&f).unwrap();
        assert_eq!(d, Digest::of(b"one"));
        // A poisoned table entry with the file's real stamp is believed: proof that the
        // digest came from the table, not from reading the file.
        let stamp = Stamp::of(&fs::symlink_metadata(&f).unwrap());
        stamps
            .known
            .lock()
            .unwrap()
            .insert(f.clone(), (stamp, Digest::of(b"remembered")));
        assert_eq!(stamps.digest(&f).unwrap().0, Digest::of(b"remembered"));
        fs::write(&f, "two!").unwrap();
        assert_eq!(stamps.digest(&f).unwrap().0, Digest::of(b"two!"));
    }

    #[test]
    fn the_table_survives_the_process_once_files_settle() {
        let t = tempfile::tempdir().unwrap();
        let old = t.path().join("old.txt");
        let new = t.path().join("new.txt");
        fs::write(&old, "o").unwrap();
        fs::write(&new, "n").unwrap();
        let past = std::time::SystemTime::now() - std::time::Duration::from_secs(60);
        fs::File::options()
            .write(true)
            .open(&old)
            .unwrap()
            .set_modified(past)
            .unwrap();
        let stamps = DepStamps::of_cache(t.path());
        stamps.digest(&old).unwrap();
        stamps.digest(&new).unwrap();
        stamps.save();
        let again = DepStamps::of_cache(t.path());
        let known = again.known.lock().unwrap();
        assert!(known.contains_key(&old));
        assert!(
            !known.contains_key(&new),
            "a file written just now is not trusted yet"
        );
    }
}
