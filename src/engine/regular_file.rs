//! Opening what the cache holds: only regular files are ever read, a symbolic link is never
//! followed, and a FIFO or device where a record, blob or log should be is reported at once
//! instead of blocking the reader (it is opened non-blocking, then checked with `fstat`).

use std::fs::{File, Metadata};
use std::io::{self, ErrorKind, Read as _};
use std::os::unix::fs::{FileTypeExt as _, MetadataExt as _, OpenOptionsExt as _};
use std::path::Path;

use crate::engine::fingerprint::Digest;

/// What identifies one version of a file on disk: a change of content through any path
/// (a hard link included) changes its size or modification time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Stamp {
    dev: u64,
    ino: u64,
    size: u64,
    mtime_ns: i128,
}

impl Stamp {
    pub(crate) fn new(dev: u64, ino: u64, size: u64, mtime_ns: i128) -> Stamp {
        Stamp {
            dev,
            ino,
            size,
            mtime_ns,
        }
    }

    /// (device, inode, size, mtime in ns).
    pub(crate) fn parts(&self) -> (u64, u64, u64, i128) {
        (self.dev, self.ino, self.size, self.mtime_ns)
    }

    /// `<digest> <dev> <ino> <size> <mtime_ns>`: a line of a stamp file (blob stamps and
    /// dep stamps alike), without its newline.
    pub(crate) fn line(&self, digest: &Digest) -> String {
        format!(
            "{digest} {} {} {} {}",
            self.dev, self.ino, self.size, self.mtime_ns
        )
    }

    /// The digest and stamp of a [`line`](Self::line), and what follows it (after one
    /// space; empty when nothing does); `None` for a malformed line.
    pub(crate) fn parse_line(line: &str) -> Option<(Digest, Stamp, &str)> {
        let mut f = line.splitn(6, ' ');
        let digest = f.next()?.parse::<Digest>().ok()?;
        let mut num = || f.next()?.parse::<u64>().ok();
        let (dev, ino, size) = (num()?, num()?, num()?);
        let mtime_ns = f.next()?.parse::<i128>().ok()?;
        Some((
            digest,
            Stamp::new(dev, ino, size, mtime_ns),
            f.next().unwrap_or(""),
        ))
    }

    pub(crate) fn of(meta: &Metadata) -> Stamp {
        Stamp {
            dev: meta.dev(),
            ino: meta.ino(),
            size: meta.len(),
            mtime_ns: i128::from(meta.mtime()) * 1_000_000_000 + i128::from(meta.mtime_nsec()),
        }
    }
}

/// What a non-regular file is, for messages.
pub(crate) fn describe(meta: &Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a regular file"
    }
}

/// The error for a path that exists but is no regular file.
pub(crate) fn not_regular(what: &str) -> io::Error {
    io::Error::new(
        ErrorKind::InvalidData,
        format!("is {what}, not a regular file"),
    )
}

/// Opens `path` for reading if it is a regular file: never follows a final symbolic link,
/// never blocks on a FIFO, never opens a device's driver for reading.
pub(crate) fn open_regular(path: &Path) -> io::Result<(File, Metadata)> {
    let file = File::options()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOFOLLOW | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(libc::ELOOP) => not_regular("a symbolic link"),
            Some(libc::ENXIO) => not_regular("a socket or a device without a reader"),
            _ => e,
        })?;
    let meta = file.metadata()?;
    if !meta.file_type().is_file() {
        return Err(not_regular(describe(&meta)));
    }
    Ok((file, meta))
}

/// The whole of a regular file, refusing one larger than `limit` bytes without reading it.
pub(crate) fn read_regular(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let (file, meta) = open_regular(path)?;
    if meta.len() > limit {
        return Err(io::Error::new(
            ErrorKind::InvalidData,
            format!("has {} bytes, more than the limit of {limit}", meta.len()),
        ));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    // `take` guards against a file that grows while it is read.
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(io::Error::new(
            ErrorKind::InvalidData,
            format!("grew past the limit of {limit} bytes while it was read"),
        ));
    }
    Ok(bytes)
}

/// The digest, size and stamp of a regular file, hashed through the opened file (in
/// parallel for large files).
pub(crate) fn hash_regular(path: &Path) -> io::Result<(Digest, u64, Stamp)> {
    let (mut file, meta) = open_regular(path)?;
    let mut hasher = blake3::Hasher::new();
    // Sized to the file (most blobs are small): a fresh 1 MiB buffer per hash would cost an
    // mmap and munmap each time.
    let cap = usize::try_from(meta.len())
        .unwrap_or(usize::MAX)
        .clamp(1, 1 << 20)
        + 1;
    let mut buf = vec![0u8; cap];
    let mut size = 0u64;
    loop {
        let n = match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        size += n as u64;
        if n >= 128 * 1024 {
            hasher.update_rayon(&buf[..n]);
        } else {
            hasher.update(&buf[..n]);
        }
    }
    Ok((Digest::from_hash(hasher.finalize()), size, Stamp::of(&meta)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_open() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, b"abc").unwrap();
        assert_eq!(read_regular(&file, 10).unwrap(), b"abc");
        assert!(read_regular(&file, 2).is_err(), "over the limit");
        let (d, size, _) = hash_regular(&file).unwrap();
        assert_eq!((d, size), (Digest::of(b"abc"), 3));

        let link = dir.path().join("l");
        std::os::unix::fs::symlink(&file, &link).unwrap();
        let e = open_regular(&link).unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        let e = open_regular(dir.path()).unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
        let e = open_regular(Path::new("/dev/zero")).unwrap_err();
        assert!(e.to_string().contains("character device"), "{e}");
    }
}
