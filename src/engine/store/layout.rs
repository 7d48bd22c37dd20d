//! An instance's private, read-only layout of its inputs: one folder per bound artifact,
//! built inside its reservation from hard links to verified blobs, and checked again when
//! the stage ends. No other instance ever reads it and nothing else ever removes it, so a
//! concurrent run, a blob published again or a stale view can never pull an input out from
//! under a running stage; a stage that writes into its inputs (possible for root, whom
//! permissions do not stop) fails instead of recording a result from changed inputs.

use std::collections::BTreeSet;
use std::fs;
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

use crate::engine::regular_file::Stamp;
use crate::engine::store::{Manifest, StoreError, io_err};

/// What was laid out, to check after the stage.
#[derive(Debug, Default)]
pub(crate) struct Layout {
    /// Each file: its path and the stamp of the blob it links to.
    files: Vec<(PathBuf, Stamp)>,
    /// Each folder and the names it holds.
    dirs: Vec<(PathBuf, BTreeSet<String>)>,
}

/// Lays `manifest`'s files out under `dest` (which must not exist) as hard links to
/// `blob(digest)`, copying where a link cannot be made; folders end read-only.
pub(crate) fn lay_out(
    manifest: &Manifest,
    dest: &Path,
    blob: impl Fn(&crate::engine::fingerprint::Digest) -> PathBuf,
    layout: &mut Layout,
) -> Result<(), StoreError> {
    fs::create_dir_all(dest).map_err(io_err("create", dest))?;
    let mut dirs: std::collections::BTreeMap<PathBuf, BTreeSet<String>> =
        std::collections::BTreeMap::new();
    dirs.insert(dest.to_path_buf(), BTreeSet::new());
    for (rel, f) in &manifest.files {
        // Checked when the manifest was read; again here, where a path would be followed.
        crate::engine::store::check_output_path(rel).map_err(|reason| StoreError::Corrupt {
            path: dest.to_path_buf(),
            reason: format!("the manifest of this input: {reason}"),
        })?;
        let target = dest.join(rel);
        // Every ancestor between `dest` and the file, each naming its child.
        let mut child = target.as_path();
        while let Some(parent) = child.parent() {
            if !parent.starts_with(dest) {
                break;
            }
            let name = child
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            dirs.entry(parent.to_path_buf()).or_default().insert(name);
            if parent == dest {
                break;
            }
            child = parent;
        }
        if let Some(parent) = target.parent() {
            fs::create_dir_all(parent).map_err(io_err("create", parent))?;
        }
        let source = blob(&f.digest);
        if fs::hard_link(&source, &target).is_err() {
            fs::copy(&source, &target).map_err(io_err("copy", &source))?;
            let mut perms = fs::metadata(&target)
                .map_err(io_err("stat", &target))?
                .permissions();
            perms.set_mode(0o444);
            fs::set_permissions(&target, perms).map_err(io_err("chmod", &target))?;
        }
        let meta = fs::metadata(&target).map_err(io_err("stat", &target))?;
        layout.files.push((target, Stamp::of(&meta)));
    }
    // Deepest first, so a parent is made read-only after its children are complete.
    for (dir, names) in dirs.into_iter().rev() {
        fs::set_permissions(&dir, fs::Permissions::from_mode(0o555))
            .map_err(io_err("chmod", &dir))?;
        layout.dirs.push((dir, names));
    }
    Ok(())
}

impl Layout {
    /// Whether every laid-out file and folder is as it was laid out; else what changed.
    pub(crate) fn check(&self) -> Result<(), String> {
        for (dir, expected) in &self.dirs {
            let found: BTreeSet<String> = fs::read_dir(dir)
                .map_err(|e| format!("input folder `{}` is unreadable: {e}", dir.display()))?
                .filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect();
            if let Some(extra) = found.difference(expected).next() {
                return Err(format!(
                    "the stage created `{}` in its input folder `{}`",
                    extra,
                    dir.display()
                ));
            }
            if let Some(gone) = expected.difference(&found).next() {
                return Err(format!(
                    "the stage removed `{}` from its input folder `{}`",
                    gone,
                    dir.display()
                ));
            }
        }
        for (file, stamp) in &self.files {
            let now = fs::symlink_metadata(file).map(|m| Stamp::of(&m));
            if now.as_ref().ok() != Some(stamp) {
                return Err(format!(
                    "the stage changed its input file `{}`",
                    file.display()
                ));
            }
        }
        Ok(())
    }
}

/// Makes every folder under `root` writable again, so that it can be removed.
pub(crate) fn make_removable(root: &Path) {
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(meta) = fs::symlink_metadata(&dir) else {
            continue;
        };
        if !meta.is_dir() {
            continue;
        }
        if meta.permissions().mode() & 0o200 == 0 {
            let _ = fs::set_permissions(&dir, fs::Permissions::from_mode(0o755));
        }
        if let Ok(rd) = fs::read_dir(&dir) {
            stack.extend(rd.filter_map(Result::ok).map(|e| e.path()));
        }
    }
}
