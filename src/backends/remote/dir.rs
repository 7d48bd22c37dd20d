//! A remote in a folder (a shared filesystem): objects are files under it, written to a
//! private name in its `tmp/` and renamed into place.

use std::fs::{self, File};
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};

use crate::backends::remote::{Listed, Remote, RemoteError};
use crate::engine::store::local::unique;

/// A folder holding `cas/`, `ac/` and `tmp/`.
pub struct DirRemote {
    name: String,
    root: PathBuf,
    writable: bool,
}

impl DirRemote {
    /// The remote `name` in `root` (which must exist: a missing folder is an unreachable
    /// remote, not an empty one).
    pub fn new(name: &str, root: &Path, writable: bool) -> DirRemote {
        DirRemote {
            name: name.to_string(),
            root: root.to_path_buf(),
            writable,
        }
    }

    fn reachable(&self) -> Result<(), RemoteError> {
        match fs::metadata(&self.root) {
            Ok(m) if m.is_dir() => Ok(()),
            Ok(_) => Err(self.unreachable("it is not a folder")),
            Err(e) => Err(self.unreachable(&e.to_string())),
        }
    }

    fn unreachable(&self, detail: &str) -> RemoteError {
        RemoteError::Unreachable {
            remote: self.describe(),
            detail: detail.to_string(),
        }
    }

    fn object_error(&self, action: &'static str, name: &str, e: &std::io::Error) -> RemoteError {
        if e.kind() == ErrorKind::PermissionDenied || e.raw_os_error() == Some(libc::EROFS) {
            return RemoteError::Denied {
                remote: self.describe(),
                detail: format!("{action} `{name}`: {e}"),
            };
        }
        RemoteError::Object {
            remote: self.describe(),
            action,
            name: name.to_string(),
            detail: e.to_string(),
        }
    }
}

impl Remote for DirRemote {
    fn describe(&self) -> String {
        format!("`{}` (dir {})", self.name, self.root.display())
    }

    fn writable(&self) -> bool {
        self.writable
    }

    fn cheap_reads(&self) -> bool {
        true
    }

    fn get(&self, name: &str, sink: &mut dyn Write, limit: u64) -> Result<bool, RemoteError> {
        self.reachable()?;
        // Only a regular file is read: a FIFO planted where an object should be would block
        // the read forever, a link could point anywhere.
        let file = match crate::engine::regular_file::open_regular(&self.root.join(name)) {
            Ok((f, _)) => f,
            Err(e) if e.kind() == ErrorKind::NotFound => return Ok(false),
            Err(e) => return Err(self.object_error("read", name, &e)),
        };
        super::copy_bounded(self, name, file, sink, limit)
    }

    fn size(&self, name: &str) -> Result<Option<u64>, RemoteError> {
        self.reachable()?;
        Ok(fs::symlink_metadata(self.root.join(name))
            .ok()
            .filter(std::fs::Metadata::is_file)
            .map(|m| m.len()))
    }

    fn put(&self, name: &str, from: &Path) -> Result<(), RemoteError> {
        if !self.writable {
            return Err(RemoteError::ReadOnly {
                remote: self.describe(),
            });
        }
        self.reachable()?;
        let dest = self.root.join(name);
        let tmp_dir = self.root.join("tmp");
        let tmp = tmp_dir.join(format!("put-{}", unique()));
        let written = (|| {
            fs::create_dir_all(&tmp_dir)?;
            if let Some(parent) = dest.parent() {
                fs::create_dir_all(parent)?;
            }
            fs::copy(from, &tmp)?;
            File::open(&tmp)?.sync_all()?;
            fs::rename(&tmp, &dest)
        })();
        if let Err(e) = written {
            let _ = fs::remove_file(&tmp);
            return Err(self.object_error("write", name, &e));
        }
        Ok(())
    }

    fn list(&self, folder: &str) -> Result<Vec<Listed>, RemoteError> {
        self.reachable()?;
        let entries = match fs::read_dir(self.root.join(folder)) {
            Ok(rd) => rd,
            Err(e) if e.kind() == ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(self.object_error("list", folder, &e)),
        };
        let mut out = Vec::new();
        for e in entries {
            let e = e.map_err(|e| self.object_error("list", folder, &e))?;
            // Links and special files are no objects (`DirEntry::metadata` does not follow).
            let Ok(meta) = e.metadata() else { continue };
            if !meta.file_type().is_file() {
                continue;
            }
            out.push(Listed {
                name: format!("{folder}{}", e.file_name().to_string_lossy()),
                size: meta.len(),
                modified: meta
                    .modified()
                    .ok()
                    .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                    .map(|d| d.as_secs()),
            });
        }
        Ok(out)
    }

    fn delete(&self, name: &str) -> Result<(), RemoteError> {
        if !self.writable {
            return Err(RemoteError::ReadOnly {
                remote: self.describe(),
            });
        }
        match fs::remove_file(self.root.join(name)) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(()),
            Err(e) => Err(self.object_error("delete", name, &e)),
        }
    }
}
