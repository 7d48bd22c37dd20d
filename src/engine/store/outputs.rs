//! What a stage wrote: the files under its output folder, walked the same way by every
//! store's commit.

use std::fs;
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

use crate::engine::store::{StoreError, io_err};

/// One output file.
pub(crate) struct OutputFile {
    /// Its path below the output folder, with `/`.
    pub(crate) rel: String,
    /// Where it is now.
    pub(crate) path: PathBuf,
    /// Whether it is executable.
    pub(crate) executable: bool,
}

/// Every plain file below `out`; a link or special file is an error (stages write plain
/// files and folders only).
pub(crate) fn walk(out: &Path) -> Result<Vec<OutputFile>, StoreError> {
    let mut files = Vec::new();
    let mut stack = vec![out.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in fs::read_dir(&dir).map_err(io_err("list", &dir))? {
            let entry = entry.map_err(io_err("list", &dir))?;
            let path = entry.path();
            let ty = entry.file_type().map_err(io_err("stat", &path))?;
            if ty.is_dir() {
                stack.push(path);
            } else if ty.is_file() {
                let rel = path
                    .strip_prefix(out)
                    .expect("under out")
                    .to_string_lossy()
                    .replace('\\', "/");
                let executable = entry
                    .metadata()
                    .map_err(io_err("stat", &path))?
                    .permissions()
                    .mode()
                    & 0o111
                    != 0;
                files.push(OutputFile {
                    rel,
                    path,
                    executable,
                });
            } else {
                return Err(StoreError::Corrupt {
                    path,
                    reason: "stages may write plain files and folders only (found a link or special file)".into(),
                });
            }
        }
    }
    Ok(files)
}

/// This machine's name, for records.
pub(crate) fn hostname() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| fs::read_to_string("/etc/hostname"))
        .map_or_else(|_| "unknown".to_string(), |s| s.trim().to_string())
}
